"""The WIN tasks: per map (bundled, or a user's floor-plan file) a start pose and 10 targets (3 LOS, 3 first-order
NLOS, 4 higher-order), kept in a task file; reading it and choosing tasks from it (making one:
:mod:`piprl.navigation.task_generator`)."""

from __future__ import annotations

import hashlib
import logging
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from piprl.errors import BadValue, UnknownName
from piprl.files import InputFileError, read_json
from piprl.radio.config import RadioConfig
from piprl.world.maps import is_bundled, parse_map_range
from piprl.world.robot import Pose

TASKS_VERSION = 2  # 2: targets confirmed on radio maps whose walls let 28 GHz through
# the task files that ship, by the name --tasks takes: A–U as the generator chose them under each radio world
# (``paper`` and ``wan`` for the default, ``physical``, ``quick``; ``physical_generated`` is the physical one's name
# from before it was that world's default, which its runs recorded), the quick world's starts and targets as another
# world classes them (``wan_relabelled``, ``physical_relabelled``: `piprl tasks relabel`, the sets each world ran
# before it had its own), and the unseen benchmark split
TASK_FILE = f"tasks_wan_v{TASKS_VERSION}.json"
PHYSICAL_FILE = f"tasks_physical_v{TASKS_VERSION}.json"
TASK_SETS = {"paper": TASK_FILE, "wan": TASK_FILE, "physical": PHYSICAL_FILE, "physical_generated": PHYSICAL_FILE,
             "quick": f"tasks_quick_v{TASKS_VERSION}.json", "unseen": f"tasks_unseen_v{TASKS_VERSION}.json",
             "wan_relabelled": f"tasks_wan_relabelled_v{TASKS_VERSION}.json",
             "physical_relabelled": f"tasks_physical_relabelled_v{TASKS_VERSION}.json"}
# the A–U sets, each made for its own radio (paper_task_set picks by it)
PAPER_SETS = ("paper", "physical", "quick")
_LABEL = re.compile(r"[A-Za-z0-9_-]*[A-Za-z_-]")  # a task id is its map's label and a number


def check_label(label: str) -> str:
    """A map label of a task file: letters, digits, ``_`` and ``-``, not ending in a digit (task ids are the
    label followed by the target's number: ``willow7``)."""
    if not isinstance(label, str) or not _LABEL.fullmatch(label) or len(label) > 40:
        raise BadValue(f"map label {label!r}: use up to 40 letters, digits, '_' or '-', not ending in a digit")
    return label


def label_for(path: str | Path) -> str:
    """A default label for a floor-plan file: its name without suffixes, made a valid label."""
    stem = Path(path).name.split(".")[0]
    label = re.sub(r"[^A-Za-z0-9_-]", "_", stem)[:39] or "map"
    return label if not label[-1].isdigit() else label + "_"


@dataclass(frozen=True)
class Target:
    """One transmitter position: ``id`` like ``"A7"``; link state seen from the start (true, ray-traced)."""

    id: str
    x_m: float
    y_m: float
    link_state: int
    geodesic_m: float


@dataclass(frozen=True)
class Task:
    """One navigation task: reach ``target`` from ``start`` in map ``label``."""

    label: str
    scene: str
    start: Pose
    target: Target

    @property
    def id(self) -> str:
        return self.target.id

    @property
    def fingerprint(self) -> str:
        """12 hex digits that change with the floor plan's name, the start, the target's place and its class:
        a run folder keeps them, so episodes of another task under the same id (another task set) are refused."""
        s, t = self.start, self.target
        text = (f"{Path(self.scene).name}|{s.x_m:.3f},{s.y_m:.3f},{s.heading_deg:.1f}|{t.x_m:.3f},{t.y_m:.3f}|"
                f"{t.link_state}")
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def fingerprint_clashes(held: dict[str, str], tasks: list[Task]) -> list[str]:
    """The ids of ``tasks`` under which ``held`` (fingerprints by task id, as a run folder keeps them) holds
    another task."""
    return [t.id for t in tasks if held.get(t.id, t.fingerprint) != t.fingerprint]


def id_list(ids: list[str], at_most: int = 5) -> str:
    """Task ids for a message: the first ``at_most``, then an ellipsis."""
    return ", ".join(ids[:at_most]) + (" …" if len(ids) > at_most else "")


@dataclass(frozen=True)
class MapTasks:
    label: str
    scene: str
    start: Pose
    targets: tuple[Target, ...]

    def tasks(self) -> list[Task]:
        return [Task(self.label, self.scene, self.start, t) for t in self.targets]


def paper_task_set(radio: RadioConfig | None = None) -> str:
    """The name of the shipped set of the paper's targets made under ``radio``: ``paper`` for the default radio,
    a radio world's name (``physical``) for that world's; ``paper`` when none was made under it (the tables then
    warn that a target's class may not hold, :func:`check_task_radio`)."""
    if radio is not None:
        for name in PAPER_SETS:
            if read_json(task_file(name)).get("radio_config") == radio.digest():
                return name
    return "paper"


def task_file(path: str | Path | None = None, radio: RadioConfig | None = None) -> Path:
    """A task file's path: ``path``, or a shipped task set by name (:data:`TASK_SETS`); None: the paper's
    targets, as made under ``radio`` where a set was (:func:`paper_task_set`)."""
    name = paper_task_set(radio) if path is None else str(path)
    if name in TASK_SETS and not Path(name).is_file():
        return Path(str(resources.files("piprl.navigation") / "data" / TASK_SETS[name]))
    return Path(path)


def load_tasks(path: str | Path | None = None, radio: RadioConfig | None = None) -> dict[str, MapTasks]:
    """The task file ``path``, or a shipped task set by name (default: the paper's targets, made under ``radio``
    where a set was: :func:`task_file`), by map label.

    Raises:
        InputFileError: the file is not a task file of this version; the message names the file and the key.
    """
    path = task_file(path, radio)
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("version") != TASKS_VERSION:
        found = doc.get("version") if isinstance(doc, dict) else type(doc).__name__
        hint = ("; its targets' link states were chosen under an older radio, so make a new one with `piprl tasks "
                "generate`" if isinstance(found, int) and found < TASKS_VERSION else "")
        raise InputFileError(path, f"not a version-{TASKS_VERSION} task file (version {found!r}){hint}")
    if not isinstance(doc.get("maps"), dict) or not doc["maps"]:
        raise InputFileError(path, "'maps' must be an object of map label: tasks")
    maps = {str(label): _map_tasks(path, str(label), m) for label, m in doc["maps"].items()}
    seen: dict[str, str] = {}  # task ids are looked up in any case, so two that differ only in case collide too
    for label, m in maps.items():
        for i, t in enumerate(m.targets):
            key = f"maps.{label}.targets[{i}].id"
            if re.fullmatch(rf"{re.escape(label)}(\d+)", t.id, flags=re.IGNORECASE) is None:
                raise InputFileError(path, f"{key} {t.id!r} is not its map's label followed by a number "
                                           f"({label}1, {label}2, …)")
            if t.id.upper() in seen:
                raise InputFileError(path, f"{key} {t.id!r} is given twice (first at {seen[t.id.upper()]}): every "
                                           "target needs an id of its own")
            seen[t.id.upper()] = key
    return maps


def check_task_radio(path: str | Path | None, radio: RadioConfig) -> bool:
    """Whether the task file was made under ``radio``; if not, say so (its targets' link-state classes, and so
    the tables' LOS / 1-NLOS / 2+-NLOS columns, were computed under the radio settings it was made with)."""
    path = task_file(path, radio)
    held = read_json(path).get("radio_config")
    if held == radio.digest():
        return True
    logging.getLogger("piprl").warning(
        "the tasks of %s were chosen under other radio settings; the link-state class each target is listed under "
        "may not hold under these (make a task file under them with `piprl tasks generate --config …`)", path)
    return False


def _scene(path, where: str, scene: str) -> str:
    """A bundled scene name, or a floor-plan file resolved against the task file's folder."""
    if is_bundled(scene):
        return scene
    p = (Path(scene) if Path(scene).is_absolute() else Path(path).resolve().parent / scene).resolve()
    if not p.is_file():
        raise InputFileError(path, f"{where}.scene {scene!r} is neither a bundled map nor a floor-plan file "
                                   f"(looked for {p})")
    return str(p)


def _number(path, key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        raise InputFileError(path, f"{key} must be a finite number, got {v!r}")
    return float(v)


def _map_tasks(path, label: str, m) -> MapTasks:
    """One map's entry of a task file, every value checked."""
    where = f"maps.{label}"
    try:
        check_label(label)
    except ValueError as e:
        raise InputFileError(path, str(e)) from None
    if not isinstance(m, dict) or not isinstance(m.get("scene"), str):
        raise InputFileError(path, f"{where} must be an object with a 'scene' name, a 'start' and 'targets'")
    start = m.get("start")
    if not isinstance(start, list) or len(start) != 3:
        raise InputFileError(path, f"{where}.start must be [x_m, y_m, heading_deg], got {start!r}")
    start_pose = Pose(*(_number(path, f"{where}.start[{i}]", v) for i, v in enumerate(start)))
    targets = m.get("targets")
    if not isinstance(targets, list) or not targets:
        raise InputFileError(path, f"{where}.targets must be a non-empty list")
    out = []
    for i, t in enumerate(targets):
        key = f"{where}.targets[{i}]"
        if not isinstance(t, dict) or set(t) != {"id", "x_m", "y_m", "link_state", "geodesic_m"}:
            raise InputFileError(path, f"{key} must have exactly id, x_m, y_m, link_state and geodesic_m")
        if not isinstance(t["id"], str) or not t["id"]:
            raise InputFileError(path, f"{key}.id must be a non-empty string, got {t['id']!r}")
        state = t["link_state"]
        if isinstance(state, bool) or not isinstance(state, int) or state not in (0, 1, 2, 3):
            raise InputFileError(path, f"{key}.link_state must be 0, 1, 2 or 3, got {state!r}")
        out.append(Target(t["id"], _number(path, f"{key}.x_m", t["x_m"]), _number(path, f"{key}.y_m", t["y_m"]),
                          state, _number(path, f"{key}.geodesic_m", t["geodesic_m"])))
    return MapTasks(label, _scene(path, where, m["scene"]), start_pose, tuple(out))


def split_task_id(task_id: str, labels) -> tuple[str, int]:
    """``("willow", 7)`` for ``"willow7"``: the longest known label (any case) followed by a number."""
    m = re.fullmatch(r"(.+?)(\d+)", task_id.strip())
    if m is None:
        raise UnknownName(f"{task_id!r} is not a task id (a map label and a number: 'A1' … 'U10', 'willow7')")
    by_case = {str(label).upper(): label for label in labels}
    if m.group(1).upper() not in by_case:
        raise UnknownName(f"no tasks for map {m.group(1)!r} in this task file (maps: {', '.join(labels)})")
    return by_case[m.group(1).upper()], int(m.group(2))


def task_by_id(task_id: str, path: str | Path | None = None, radio: RadioConfig | None = None) -> Task:
    """A task by id (``"P7"``; ``"willow7"`` in a user's task file), in the task file ``path`` (default: the
    paper's, as made under ``radio``: :func:`task_file`)."""
    return find_task(task_id, load_tasks(path, radio))


def find_task(task_id: str, maps: dict[str, MapTasks]) -> Task:
    """A task by id among the maps of a loaded task file."""
    if Path(task_id).suffix or "/" in task_id:
        raise UnknownName(f"{task_id!r} is a file name, not a task id: make tasks for a floor plan with "
                       "'piprl tasks generate FILE --out tasks.json', then pass --tasks tasks.json")
    label, _ = split_task_id(task_id, list(maps))
    for t in maps[label].tasks():
        if t.id.upper() == task_id.strip().upper():
            return t
    raise UnknownName(f"no task {task_id!r}; map {label} has {', '.join(t.id for t in maps[label].tasks())}")


def select_map_tasks(spec: str, maps: dict[str, MapTasks]) -> list[Task]:
    """The tasks that ``spec`` names, comma-separated: maps as :func:`select_maps` reads them (every task of
    each), task ids and ranges of one map's task ids (``"A-O"``, ``"A,B3,U1"``, ``"G5-G10"`` or ``"G5-10"``),
    in the order given, each once."""
    out: list[Task] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        try:
            out += [t for m in select_maps(part, maps) for t in m.tasks()]
        except KeyError:
            if not part[-1].isdigit():
                raise
            try:
                out.append(find_task(part, maps))
            except KeyError:
                span = task_range(part, maps)
                if span is None:
                    raise
                out += span
    if not out:
        raise UnknownName(f"{spec!r} names no task")
    return list(dict.fromkeys(out))


def task_range(part: str, maps: dict[str, MapTasks]) -> list[Task] | None:
    """The tasks of ``"G5-G10"`` (or ``"G5-10"``), both ends included, in the map's order; None when ``part`` is
    not a range of task ids. A range that runs across maps, backwards or past the map's tasks is refused."""
    bad_end = None
    for k, dash in enumerate(part):
        if dash not in "-–":
            continue
        left, right = part[:k].strip(), part[k + 1:].strip()
        try:  # a label may hold a dash itself ("wing-2"), so every dash is tried as the range's
            label, lo = split_task_id(left, list(maps))
        except KeyError:
            continue
        try:
            end_label, hi = (label, int(right)) if right.isdigit() else split_task_id(right, list(maps))
        except KeyError as e:
            bad_end = bad_end or e
            continue
        if end_label != label:
            first, last = maps[end_label].tasks()[0].id, maps[label].tasks()[-1].id
            raise UnknownName(f"task range {part!r} runs from map {label} into map {end_label}: give each map's "
                           f"tasks on their own ('{left}-{last},{first}-{right}')")
        if lo > hi:
            raise UnknownName(f"empty task range {part!r}: {label}{lo} comes after {label}{hi}")
        for end in (lo, hi):
            find_task(f"{label}{end}", maps)  # an end the map lacks is named, with the tasks it has
        return [t for t in maps[label].tasks() if lo <= split_task_id(t.id, [label])[1] <= hi]
    if bad_end is not None:
        raise UnknownName(f"task range {part!r} ends in no task: {bad_end.args[0]}")
    return None


def select_maps(spec: str, maps: dict[str, MapTasks]) -> list[MapTasks]:
    """The maps of a task file that ``spec`` names: ``"all"``, labels (any case), or for the bundled maps ranges
    and scene names (``"A-O"``, ``"P,Bowlus"``), in the order given."""
    if spec.strip().lower() == "all":
        return list(maps.values())
    by_case = {label.upper(): label for label in maps}
    out: list[MapTasks] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        if part.upper() in by_case:
            out.append(maps[by_case[part.upper()]])
            continue
        try:
            entries = parse_map_range(part)
        except KeyError:
            entries = []
        missing = [e.label for e in entries if e.label not in maps]
        if not entries or missing:
            raise UnknownName(f"no map {part!r} in this task file (maps: {', '.join(maps)})")
        out += [maps[e.label] for e in entries]
    if not out:
        raise UnknownName(f"{spec!r} names no map")
    return list(dict.fromkeys(out))
