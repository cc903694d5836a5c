"""The WIN tasks: per bundled map a fixed start pose and 10 targets (3 LOS, 3 first-order NLOS, 4 higher-order)."""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from scipy import ndimage

from piprl.files import InputFileError, read_json
from piprl.radio.cache import load_or_build
from piprl.radio.config import RadioConfig
from piprl.radio.radiomap import LinkState, true_link_state
from piprl.radio.tracer import receiver_grid, trace
from piprl.world.floorplan import FloorPlan
from piprl.world.maps import MapEntry
from piprl.world.robot import Pose

TASKS_VERSION = 2  # 2: targets confirmed on radio maps whose walls let 28 GHz through
TASK_FILE = f"tasks_v{TASKS_VERSION}.json"
CLASS_QUOTA = {LinkState.LOS: 3, LinkState.NLOS1: 3, LinkState.NLOS2: 4}  # targets 1-3, 4-6, 7-10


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
                       log: Callable[[str], None] = lambda s: None) -> MapTasks:
    """Choose a start and 10 targets for one map, reproducibly.

    Start and targets sit on the radio receiver lattice, in the largest region the robot can reach.
    Candidates are found with one trace from the start (propagation is reciprocal and both antennas are
    1.5 m high); each chosen target is then confirmed on its own radio map (transmitter at the target,
    cached for the environments), because shooting rays from either end finds slightly different paths.
    A candidate whose radio map disagrees is skipped for the next well-spread one, and so is one the
    waypoint Option cannot reach.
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
    for attempt, s in enumerate(rng.permutation(starts)[: gen.candidate_starts]):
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
        heading = float(rng.integers(-17, 19) * 10)
        return MapTasks(entry.label, entry.scene, Pose(*map(float, start_xy), heading), tuple(targets))
    raise RuntimeError(f"{entry.scene}: no start among {gen.candidate_starts} candidates has enough targets "
                       f"of every link state at {gen.min_geodesic_m} m or more")


def save_tasks(maps: list[MapTasks], path: str | Path, radio: RadioConfig, gen: TaskGenerator) -> None:
    doc = {
        "version": TASKS_VERSION,
        "generator": asdict(gen),
        "radio_config": radio.digest(),
        "maps": {m.label: {"scene": m.scene, "start": [m.start.x_m, m.start.y_m, m.start.heading_deg],
                           "targets": [asdict(t) for t in m.targets]} for m in maps},
    }
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


def _generate_one(scene: str, label: str, radio: RadioConfig, gen: TaskGenerator, cache_dir: str | None) -> MapTasks:
    """Worker: one bundled map's tasks (its radio maps traced into the cache on the way)."""
    from piprl.world.maps import load_bundled, map_entry

    return generate_map_tasks(load_bundled(scene), map_entry(label), radio, gen,
                              Path(cache_dir) if cache_dir else None)


def generate_tasks(entries: list[MapEntry], radio: RadioConfig = RadioConfig(), gen: TaskGenerator = TaskGenerator(),
                   cache_dir: Path | None = None, processes: int = 2) -> list[MapTasks]:
    """Every map's tasks, maps in parallel processes, with a progress bar; in the order of ``entries``."""
    from concurrent.futures import ProcessPoolExecutor

    from tqdm import tqdm

    out: dict[str, MapTasks] = {}
    with ProcessPoolExecutor(max_workers=processes) as pool, tqdm(total=len(entries), unit="map", desc="tasks") as bar:
        futures = {pool.submit(_generate_one, e.scene, e.label, radio, gen, str(cache_dir) if cache_dir else None):
                   e.label for e in entries}
        for f in as_completed(futures):
            out[futures[f]] = f.result()
            bar.update(1)
            bar.set_postfix_str(futures[f])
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
        raise InputFileError(path, f"not a version-{TASKS_VERSION} task file (version {found!r})")
    if not isinstance(doc.get("maps"), dict) or not doc["maps"]:
        raise InputFileError(path, "'maps' must be an object of map label: tasks")
    return {str(label): _map_tasks(path, str(label), m) for label, m in doc["maps"].items()}


def _number(path, key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        raise InputFileError(path, f"{key} must be a finite number, got {v!r}")
    return float(v)


def _map_tasks(path, label: str, m) -> MapTasks:
    """One map's entry of a task file, every value checked."""
    where = f"maps.{label}"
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
    return MapTasks(label, m["scene"], start_pose, tuple(out))


def task_by_id(task_id: str, path: str | Path | None = None) -> Task:
    """A task by id (``"P7"``)."""
    maps = load_tasks(path)
    label = task_id[:1].upper()
    if label not in maps:
        raise KeyError(f"no tasks for map {label!r} (task ids look like 'A1' … 'U10')")
    for t in maps[label].tasks():
        if t.id.upper() == task_id.upper():
            return t
    raise KeyError(f"no task {task_id!r}; map {label} has {', '.join(t.id for t in maps[label].tasks())}")
