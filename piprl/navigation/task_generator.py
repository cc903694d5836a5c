"""Making a task file: a start pose and 10 targets per floor plan (3 LOS, 3 first-order NLOS, 4 higher-order),
chosen by ray tracing and confirmed with the waypoint Option."""

from __future__ import annotations

import json
import os
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from piprl.errors import BadValue
from piprl.files import write_text_atomically
from piprl.navigation.simulator import SimConfig, WinSimulator
from piprl.navigation.tasks import TASKS_VERSION, MapTasks, Target, Task, check_label
from piprl.radio.cache import load_or_build
from piprl.radio.config import RadioConfig
from piprl.radio.radiomap import LinkState, true_link_state
from piprl.radio.tracer import receiver_grid, trace
from piprl.world.floorplan import FloorPlan
from piprl.world.maps import MapEntry, is_bundled, load_scene
from piprl.world.robot import Pose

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


def relabel_tasks(maps: list[MapTasks], radio: RadioConfig, cache_dir: Path | None = None
                  ) -> tuple[list[MapTasks], dict[str, list[int]]]:
    """The same starts and targets, each target's link state read again from its own radio map under ``radio``
    (traced into the cache where missing, one at a time: ``piprl radio build --all-tasks`` traces them in
    parallel beforehand). Returns the maps and, for every target whose class changed, ``[before, after]``.

    This is how one set of targets is carried into another radio world: the targets stay where they are, so an
    agent's NPL on each can be compared across worlds, and only the class a target counts under may change (the
    3 / 3 / 4 split of a map then no longer holds)."""
    from tqdm import tqdm

    out, changed = [], {}
    with tqdm(total=sum(len(m.targets) for m in maps), unit="target", desc="link states (radio maps)") as bar:
        for m in maps:
            plan, targets = load_scene(m.scene), []
            for t in m.targets:
                state = int(load_or_build(plan, (t.x_m, t.y_m), radio, cache_dir).link_state_at(m.start.x_m,
                                                                                               m.start.y_m))
                if state != t.link_state:
                    changed[t.id] = [t.link_state, state]
                targets.append(Target(t.id, t.x_m, t.y_m, state, t.geodesic_m))
                bar.update(1)
                bar.set_postfix_str(t.id)
            out.append(MapTasks(m.label, m.scene, m.start, tuple(targets)))
    return out, changed


def save_tasks(maps: list[MapTasks], path: str | Path, radio: RadioConfig, gen: TaskGenerator,
               dropped: dict[str, str] | None = None, relabelled: dict | None = None) -> None:
    """Write a task file. A floor-plan file is stored relative to the task file's folder, so the two can move
    together (:func:`load_tasks` resolves it the same way). ``dropped`` (map label: why it holds no task set) is
    kept in the file beside the maps, so a split says which maps it left out; ``relabelled`` says which task file
    the targets came from and which changed class (:func:`relabel_tasks`)."""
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
        **({"dropped": dropped} if dropped else {}),
        **({"relabelled": relabelled} if relabelled is not None else {}),
    }
    write_text_atomically(path, json.dumps(doc, indent=1) + "\n")  # a run saves after every map


def _generate_one(entry: MapEntry, radio: RadioConfig, gen: TaskGenerator, cache_dir: str | None,
                  start: Pose | None, keep_going: bool = False) -> MapTasks | str:
    """Worker: one map's tasks (its radio maps traced into the cache on the way); with ``keep_going``, why the
    map holds none instead of the error."""
    try:
        return generate_map_tasks(load_scene(entry.scene), entry, radio, gen, Path(cache_dir) if cache_dir else None,
                                  start=start)
    except BadValue as e:
        if not keep_going:
            raise
        return str(e)


def largest_first(entries: list[MapEntry]) -> list[int]:
    """The indices of ``entries`` by navigable area, largest first (a floor plan that cannot be read counts as 0: its
    worker reports why). A map's traces cost about in proportion to its receivers, so starting the largest first
    keeps a large map started last from running alone at the end (the unseen split's Willow wing, 175 m², took as
    long as four of its Gibson grids)."""
    def area_m2(e: MapEntry) -> float:
        try:
            return load_scene(e.scene).navigable_area_m2
        except (BadValue, OSError):
            return 0.0

    areas = [area_m2(e) for e in entries]
    return sorted(range(len(entries)), key=lambda k: -areas[k])


def generate_tasks(entries: list[MapEntry], radio: RadioConfig = RadioConfig(), gen: TaskGenerator = TaskGenerator(),
                   cache_dir: Path | None = None, processes: int = 2, start: Pose | None = None,
                   dropped: dict[str, str] | None = None,
                   on_map: Callable[[str, MapTasks | str], None] | None = None) -> list[MapTasks]:
    """Every map's tasks, maps in parallel processes, with a progress bar; in the order of ``entries``.

    An entry's ``scene`` is a bundled scene or a floor-plan file; ``start`` fixes the start of every map.
    Each map traces about 11 radio maps (one from the start, one per target, more when a candidate is skipped).
    A map that cannot hold a task set stops the run, unless ``dropped`` is given: it is then left out and
    ``dropped[label]`` says why. ``on_map(label, tasks or why)`` is called as each map is done (in the order they
    finish), so a caller can save what a long run has made so far. With more maps than processes the largest are
    started first (:func:`largest_first`); what a map gets does not depend on when it runs.
    """
    from tqdm import tqdm

    from piprl.jobs import Backend, run_jobs

    for e in entries:
        check_label(e.label)
    out: dict[str, MapTasks] = {}
    order = largest_first(entries) if len(entries) > processes > 1 else list(range(len(entries)))
    jobs = [(entries[k], radio, gen, str(cache_dir) if cache_dir else None, start, dropped is not None) for k in order]
    with tqdm(total=len(entries), unit="map", desc="tasks (ray tracing)") as bar:
        # a process per map: what Dr.Jit holds after a map's dozen traces goes with it (a run of 30 maps in one
        # process passed 14 GB; two such workers would not fit in 24 GiB)
        for j, m in run_jobs(_generate_one, jobs, Backend(workers=processes), fresh_process=True):
            i = order[j]
            if isinstance(m, str):
                dropped[entries[i].label] = m
            else:
                out[entries[i].label] = m
            if on_map is not None:
                on_map(entries[i].label, m)
            bar.update(1)
            bar.set_postfix_str(entries[i].label)
    return [out[e.label] for e in entries if e.label in out]
