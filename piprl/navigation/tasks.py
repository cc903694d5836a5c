"""The WIN tasks: per map (bundled, or a user's floor-plan file) a start pose and 10 targets (3 LOS, 3 first-order
NLOS, 4 higher-order), kept in a task file."""

from __future__ import annotations

import json
import logging
import os
import re
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from scipy import ndimage

from piprl.errors import BadValue, UnknownName
from piprl.files import InputFileError, read_json
from piprl.radio.cache import load_or_build
from piprl.radio.config import RadioConfig
from piprl.radio.radiomap import LinkState, true_link_state
from piprl.radio.tracer import receiver_grid, trace
from piprl.world.floorplan import FloorPlan
from piprl.world.maps import MapEntry, is_bundled, load_scene, parse_map_range
from piprl.world.robot import Pose

TASKS_VERSION = 2  # 2: targets confirmed on radio maps whose walls let 28 GHz through
TASK_FILE = f"tasks_v{TASKS_VERSION}.json"
CLASS_QUOTA = {LinkState.LOS: 3, LinkState.NLOS1: 3, LinkState.NLOS2: 4}  # targets 1-3, 4-6, 7-10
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
class TaskGenerator:
    """How targets are chosen; stored in the task file.

    Attributes:
        min_geodesic_m: every target is at least this far from the start along the floor.
        start_clearance_m: the start keeps this much room around the robot.
        target_clearance_m: targets keep this much clearance (the transmitter stands in the open).
        candidate_starts: start positions tried, in a seeded order, until all classes can be filled.
        max_tries_per_class: candidates confirmed on their own radio map before a start is given up.
        seed: base seed; each map adds a number derived from its label (CRC-32).
    """

    min_geodesic_m: float = 3.0
    start_clearance_m: float = 0.4
    target_clearance_m: float = 0.25
    candidate_starts: int = 12
    max_tries_per_class: int = 12
    seed: int = 2024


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


@dataclass(frozen=True)
class MapTasks:
    label: str
    scene: str
    start: Pose
    targets: tuple[Target, ...]

    def tasks(self) -> list[Task]:
        return [Task(self.label, self.scene, self.start, t) for t in self.targets]


def _spread(points: np.ndarray, k: int, rng: np.random.Generator) -> list[int]:
    """Up to ``k`` indices of well-spread points: a random first one, then farthest-point sampling."""
    chosen = [int(rng.integers(len(points)))]
    d = np.hypot(*(points - points[chosen[0]]).T)
    while len(chosen) < min(k, len(points)):
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.hypot(*(points - points[i]).T))
    return chosen


def _option_reaches(plan: FloorPlan, entry: MapEntry, start_xy: tuple[float, float], target_xy: tuple[float, float]
                    ) -> bool:
    """Whether the waypoint Option, sent straight to the target on the true map with exact motion (the
    known-target oracle in fast mode), reaches it within the horizon from each of four start headings (the
    start's own is drawn later): a target a robot of steps and turns cannot get to dependably (behind a
    squeeze its moves enter only from some directions) is no task."""
    from piprl.navigation.simulator import SimConfig, WinSimulator

    for heading in (0.0, 90.0, 180.0, -90.0):
        task = Task(entry.label, entry.scene, Pose(*start_xy, heading), Target("check", *target_xy, 0, 0.0))
        sim = WinSimulator(task, SimConfig(mode="fast"), plan=plan)
        sim.reset(np.random.default_rng(0))
        while not sim.done:
            sim.drive_to(target_xy, max_steps=sim.config.horizon)
        if not sim.success:
            return False
    return True


def generate_map_tasks(plan: FloorPlan, entry: MapEntry, radio: RadioConfig = RadioConfig(),
                       gen: TaskGenerator = TaskGenerator(), cache_dir: Path | None = None,
                       log: Callable[[str], None] = lambda s: None, start: Pose | None = None) -> MapTasks:
    """Choose a start and 10 targets for one map, reproducibly.

    Start and targets sit on the radio receiver lattice, in the largest region the robot can reach.
    Candidates are found with one trace from the start (propagation is reciprocal and both antennas are
    1.5 m high); each chosen target is then confirmed on its own radio map (transmitter at the target,
    cached for the environments), because shooting rays from either end finds slightly different paths.
    A candidate whose radio map disagrees is skipped for the next well-spread one, and so is one the
    waypoint Option cannot reach. ``start`` fixes the start pose (moved to the nearest receiver lattice point
    of the largest open region); otherwise starts are drawn until every class can be filled.
    """
    rng = np.random.default_rng(gen.seed + zlib.crc32(entry.label.encode()))
    lattice = receiver_grid(plan, radio)
    rows, cols = plan.world_to_cell(lattice[:, 0], lattice[:, 1])
    labels, _ = ndimage.label(plan.traversable())
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    region = labels[rows, cols] == np.argmax(sizes)
    clearance = plan.clearance_m[rows, cols]
    starts = np.flatnonzero(region & (clearance >= gen.start_clearance_m))
    if not len(starts):
        raise BadValue(f"{entry.scene}: no open floor with {gen.start_clearance_m} m of clearance for a start")
    candidates = rng.permutation(starts)[: gen.candidate_starts]
    if start is not None:
        nearest = starts[np.argmin(np.hypot(*(lattice[starts] - (start.x_m, start.y_m)).T))]
        if np.hypot(*(lattice[nearest] - (start.x_m, start.y_m))) > 0.5:
            raise BadValue(f"{entry.scene}: the start ({start.x_m:.2f}, {start.y_m:.2f}) is not on open floor "
                             f"with {gen.start_clearance_m} m of clearance (nearest such point "
                             f"({lattice[nearest][0]:.2f}, {lattice[nearest][1]:.2f}))")
        candidates = np.array([nearest])
    for attempt, s in enumerate(candidates):
        start_xy = tuple(lattice[s])
        geo = plan.geodesic_distance_m(*start_xy)[rows, cols]
        ok = region & (clearance >= gen.target_clearance_m) & (geo >= gen.min_geodesic_m) & np.isfinite(geo)
        paths = trace(plan, start_xy, lattice[ok], radio)
        state = true_link_state(paths, radio)
        counts = {c: int((state == c).sum()) for c in CLASS_QUOTA}
        log(f"{entry.label} {entry.scene}: start {attempt + 1} at ({start_xy[0]:.2f}, {start_xy[1]:.2f}): "
            f"candidates LOS {counts[LinkState.LOS]}, 1-NLOS {counts[LinkState.NLOS1]}, "
            f"2+-NLOS {counts[LinkState.NLOS2]}")
        if any(counts[c] < q for c, q in CLASS_QUOTA.items()):
            continue
        idx = np.flatnonzero(ok)
        targets: list[Target] = []
        for cls, quota in CLASS_QUOTA.items():
            members = idx[state == cls]
            found = 0
            for j in _spread(lattice[members], gen.max_tries_per_class, rng):
                i = members[j]
                xy = (round(float(lattice[i, 0]), 6), round(float(lattice[i, 1]), 6))  # no 13.700000000000001
                seen = load_or_build(plan, xy, radio, cache_dir).link_state_at(*start_xy)
                if seen != cls:
                    log(f"  candidate ({xy[0]:.2f}, {xy[1]:.2f}) reads {LinkState(seen).name} from its own "
                        f"radio map, not {cls.name}: skipped")
                    continue
                if not _option_reaches(plan, entry, start_xy, xy):
                    log(f"  candidate ({xy[0]:.2f}, {xy[1]:.2f}) cannot be reached by the waypoint Option "
                        "driving straight to it: skipped")
                    continue
                targets.append(Target(f"{entry.label}{len(targets) + 1}", *xy, int(cls), round(float(geo[i]), 3)))
                found += 1
                if found == quota:
                    break
            if found < quota:
                break
        if len(targets) < sum(CLASS_QUOTA.values()):
            continue
        heading = float(rng.integers(-17, 19) * 10) if start is None else float(start.heading_deg)
        return MapTasks(entry.label, entry.scene, Pose(*map(float, start_xy), heading), tuple(targets))
    tried = "the given start" if start is not None else f"no start among {len(candidates)} candidates"
    raise BadValue(f"{entry.scene}: {tried} has enough targets of every link state (3 LOS, 3 first-order, "
                       f"4 higher-order NLOS) at {gen.min_geodesic_m} m or more along the floor")


def save_tasks(maps: list[MapTasks], path: str | Path, radio: RadioConfig, gen: TaskGenerator) -> None:
    """Write a task file. A floor-plan file is stored relative to the task file's folder, so the two can move
    together (:func:`load_tasks` resolves it the same way)."""
    path = Path(path)

    def scene(m: MapTasks) -> str:
        if is_bundled(m.scene):
            return m.scene
        return os.path.relpath(Path(m.scene).resolve(), path.resolve().parent)

    doc = {
        "version": TASKS_VERSION,
        "generator": asdict(gen),
        "radio_config": radio.digest(),
        "maps": {check_label(m.label): {"scene": scene(m), "start": [m.start.x_m, m.start.y_m, m.start.heading_deg],
                                        "targets": [asdict(t) for t in m.targets]} for m in maps},
    }
    path.write_text(json.dumps(doc, indent=1) + "\n")


def _generate_one(entry: MapEntry, radio: RadioConfig, gen: TaskGenerator, cache_dir: str | None,
                  start: Pose | None) -> MapTasks:
    """Worker: one map's tasks (its radio maps traced into the cache on the way)."""
    return generate_map_tasks(load_scene(entry.scene), entry, radio, gen, Path(cache_dir) if cache_dir else None,
                              start=start)


def generate_tasks(entries: list[MapEntry], radio: RadioConfig = RadioConfig(), gen: TaskGenerator = TaskGenerator(),
                   cache_dir: Path | None = None, processes: int = 2, start: Pose | None = None) -> list[MapTasks]:
    """Every map's tasks, maps in parallel processes, with a progress bar; in the order of ``entries``.

    An entry's ``scene`` is a bundled scene or a floor-plan file; ``start`` fixes the start of every map.
    Each map traces about 11 radio maps (one from the start, one per target, more when a candidate is skipped).
    """
    from tqdm import tqdm

    from piprl.experiments.parallel import Backend, run_jobs

    for e in entries:
        check_label(e.label)
    out: dict[str, MapTasks] = {}
    jobs = [(e, radio, gen, str(cache_dir) if cache_dir else None, start) for e in entries]
    with tqdm(total=len(entries), unit="map", desc="tasks (ray tracing)") as bar:
        for i, m in run_jobs(_generate_one, jobs, Backend(workers=processes)):
            out[entries[i].label] = m
            bar.update(1)
            bar.set_postfix_str(entries[i].label)
    return [out[e.label] for e in entries]


def load_tasks(path: str | Path | None = None) -> dict[str, MapTasks]:
    """The task file (default: the one shipped with piprl), by map label.

    Raises:
        InputFileError: the file is not a task file of this version; the message names the file and the key.
    """
    if path is None:
        path = Path(str(resources.files("piprl.navigation") / "data" / TASK_FILE))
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
    if path is None:
        path = Path(str(resources.files("piprl.navigation") / "data" / TASK_FILE))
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
    p = Path(scene) if Path(scene).is_absolute() else Path(path).resolve().parent / scene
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


def task_by_id(task_id: str, path: str | Path | None = None) -> Task:
    """A task by id (``"P7"``; ``"willow7"`` in a user's task file), in the task file ``path`` (default: the
    shipped one)."""
    return find_task(task_id, load_tasks(path))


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
