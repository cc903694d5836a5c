"""One WIN episode's world: robot, SLAM, planner, radio map and sensing, in `full` or `fast` fidelity."""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from scipy import ndimage

from piprl.checks import MAX_HORIZON, Range, check_ranges, positive, whole
from piprl.errors import BadValue
from piprl.navigation.inflation import InflatedMap, disc_offsets
from piprl.navigation.kernels import clear_run_m
from piprl.navigation.npl import fewest_actions
from piprl.navigation.planner import Planner, PlannerConfig
from piprl.navigation.tasks import Task
from piprl.perception.detector import DetectorConfig
from piprl.perception.slam import Slam, SlamConfig
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import LinkStateClassifier
from piprl.radio.config import RadioConfig
from piprl.radio.features import wireless_features
from piprl.radio.measurement import BeamSweep, PathEstimate
from piprl.radio.radiomap import beamformed_snr_db
from piprl.world.depth import DepthSensor, DepthSensorConfig
from piprl.world.floorplan import FloorPlan
from piprl.world.maps import load_scene
from piprl.world.robot import HEADINGS, TURN_DEG, Action, Pose, Robot, RobotConfig, StepResult, wrap_deg

Mode = Literal["full", "fast"]
FastReadings = Literal["exact", "measured"]


def _pose_key(x_m: float, y_m: float, heading_deg: float) -> tuple[int, int, int]:
    return round(x_m / 0.05), round(y_m / 0.05), round(heading_deg / TURN_DEG) % HEADINGS


class _task_cached:  # lower case: used like functools.cached_property
    """A property computed once per task and kept in the simulator's task cache (which siblings may share)."""

    def __init__(self, fn):
        self.fn, self.name, self.__doc__ = fn, fn.__name__, fn.__doc__

    def __get__(self, sim, owner=None):
        if sim is None:
            return self
        cache = sim._task_cache
        if self.name not in cache:
            cache[self.name] = self.fn(sim)
        return cache[self.name]


@dataclass(frozen=True)
class SimConfig:
    """Episode settings.

    Attributes:
        mode: ``"full"``: actuation and odometry noise, SLAM map and pose estimate, measured and estimated
            paths, classified link state. ``"fast"``: noiseless motion, the true map and pose, the radio map's
            five strongest paths and true link state (no measurement noise), for cheap training.
        fast_readings: what the robot hears in fast mode. ``"exact"``: the radio map's five strongest paths and
            the true link state. ``"measured"``: what full mode hears, once per receiver of the lattice: one
            beam-sweep measurement at the receiver (seeded by task and receiver), its estimated paths and the
            classifier's link state, so training meets the estimator's errors that evaluation meets. Full mode
            measures at every step either way.
        success_radius_m: the target counts as found within this distance (PIRL, 0.5 m).
        horizon: most low-level actions per episode (WAN, 1000).
        option_steps: most low-level actions the waypoint Option takes per waypoint.
        arrive_m: the Option ends within this distance of its waypoint.
        slide: the robot slides along an obstacle on a blocked forward move (Habitat-Sim's default).
        radio: the ray-traced radio: materials, tracer, receiver lattice, link budget.
        planner: the waypoint Option's Fast-Marching planner and controller.
        slam: the occupancy map and pose estimate that full mode plans on.
        depth: the depth camera that SLAM maps with.
        detector: the camera's object detector (``info["detection"]``; V-SLAM's sensor), None for none.
        classifier: the link-state classifier's weights in full mode (``piprl radio classifier --train --out
            FILE``), a radio world's shipped ones by name (``physical``), None for the shipped ones trained under
            ``radio`` if any were, else the default radio's (``piprl.radio.classifier.shipped_for``).
        link_state_bias: log-odds the classifier adds to LOS and first-order NLOS before it decides, in full
            mode and in fast mode's measured readings: above 0, a receiver is read more readily as one whose
            strongest path can be walked back along (``piprl.radio.classifier.decide``); 0 is the plain argmax.
            2 was chosen on the training maps A-O, with PiPRL's and WAN's NPL (docs/learning.md).
    """

    mode: Mode = "full"
    fast_readings: FastReadings = "exact"
    success_radius_m: float = 0.5
    horizon: int = 1000
    option_steps: int = 40
    arrive_m: float = 0.25
    slide: bool = True
    radio: RadioConfig = field(default_factory=RadioConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    slam: SlamConfig = field(default_factory=SlamConfig)
    depth: DepthSensorConfig = field(default_factory=DepthSensorConfig)
    detector: DetectorConfig | None = field(default_factory=DetectorConfig)
    classifier: str | None = None
    link_state_bias: float = 2.0

    RANGES: ClassVar[dict[str, Range]] = {
        "success_radius_m": positive(10), "horizon": whole(1, MAX_HORIZON, why="an episode's records grow with it"),
        "option_steps": whole(1, 10_000), "arrive_m": positive(10), "link_state_bias": Range(-100, 100)}

    def __post_init__(self):
        check_ranges(self, self.RANGES)
        if self.mode not in ("full", "fast"):
            raise BadValue(f"SimConfig.mode: must be 'full' or 'fast', got {self.mode!r}")
        if self.fast_readings not in ("exact", "measured"):
            raise BadValue(f"SimConfig.fast_readings: must be 'exact' or 'measured', got {self.fast_readings!r}")


@dataclass(frozen=True)
class OptionResult:
    """How the waypoint Option ended: ``arrived``, ``budget``, ``unreachable``, ``success`` or ``horizon``."""

    reason: str
    actions: tuple[Action, ...]


class WinSimulator:
    """The state of one episode on one task; environments and agents drive it.

    What an episode does not need is not computed: the radio map, the classifier, the geodesic distance to the
    target and the fewest-actions count are made on first use and kept for later episodes of the task; in
    ``fast`` mode the depth camera and SLAM run only when something reads :attr:`scan` or :attr:`slam` (the
    map is then built from every pose of the episode so far, exactly as if it had been built step by step),
    and Option outcomes are replayed when the same Option starts from the same pose again.
    """

    MEMO_SIZE = 20_000  # Option outcomes kept per task in fast mode
    LOOP_VISITS = 3  # an Option that holds one pose estimate (5 cm cell, 10° heading) this often is looping
    # (a blocked forward move holds the pose too, but it marks what it hit and the next plan differs: not counted)
    batch = True  # fast mode applies each run of identical actions at once (tests compare with one at a time)

    def __init__(self, task: Task, config: SimConfig = SimConfig(), cache_dir: Path | None = None,
                 classifier: LinkStateClassifier | None = None, plan: FloorPlan | None = None):
        self.task, self.config = task, config
        self.plan = plan if plan is not None else load_scene(task.scene)
        self.target_xy = (task.target.x_m, task.target.y_m)
        self.cache_dir = cache_dir
        self._classifier = classifier
        self.depth = DepthSensor(self.plan, config.depth)
        self.true_obstacles = ~self.plan.free
        self._memo: dict[tuple, tuple[tuple[Action, ...], tuple[Pose, ...], str]] = {}
        self._task_cache: dict[str, object] = {}  # what _task_cached properties computed

    def share_task_caches(self, other: WinSimulator) -> None:
        """Keep per-task results (radio map, distances, Option outcomes) in ``other``'s caches, so several
        environments on one task compute and hold them once. Both must run the same task and configuration."""
        if other.task != self.task or other.config != self.config:
            raise ValueError("only simulators of the same task and configuration can share their caches")
        self._task_cache, self._memo = other._task_cache, other._memo

    @_task_cached
    def radio_map(self):
        return load_or_build(self.plan, self.target_xy, self.config.radio, self.cache_dir)

    @_task_cached
    def sweep(self) -> BeamSweep:
        return BeamSweep(radio=self.config.radio)

    @_task_cached
    def classifier(self) -> LinkStateClassifier:
        if self._classifier is not None:
            return self._classifier
        return LinkStateClassifier.load(self.config.classifier, self.config.radio)

    @_task_cached
    def target_distance(self) -> np.ndarray:
        """``(H, W)`` geodesic distance in metres on the true map from every cell to the target."""
        return self.plan.geodesic_distance_m(*self._traversable_target())

    @_task_cached
    def fewest_actions(self) -> int:
        return fewest_actions(self.plan, self.task.start, self.target_xy, self.config.success_radius_m)

    def _traversable_target(self) -> tuple[float, float]:
        r, c = self.plan.world_to_cell(*self.target_xy)
        ok = self.plan.traversable()
        if ok[r, c]:
            return self.target_xy
        rr, cc = self._true_inflated.nearest_free(int(r), int(c))
        x, y = self.plan.cell_to_world(rr, cc)
        return float(x), float(y)

    # ------------------------------------------------------------------------------- episode
    @property
    def fast(self) -> bool:
        return self.config.mode == "fast"

    def reset(self, rng: np.random.Generator) -> None:
        cfg = self.config
        self.rng = rng
        robot_cfg = RobotConfig.noiseless(slide=cfg.slide) if self.fast else RobotConfig(slide=cfg.slide)
        self.robot = Robot(self.plan, self.task.start, rng, robot_cfg)
        self.actions = 0
        self.path: list[Pose] = [self.robot.pose]
        start = self.task.start  # the pose estimate after each action (x_m, y_m, heading_deg)
        self.estimates: list[tuple[float, float, float]] = [(start.x_m, start.y_m, start.heading_deg)]
        self._slam: Slam | None = None
        self._slam_poses = 0  # poses of self.path already integrated into the SLAM map
        self._scan: tuple[int, np.ndarray] | None = None
        self._blocked_at: set[int] = set()  # actions (1-based) that were blocked forward moves (full mode)
        if self.fast:
            self._inflated = self._true_inflated  # the true map never changes: inflated once per task
        else:
            self._slam = Slam(self.plan, self.task.start, cfg.depth, cfg.slam, self._known_obstacles)
            self._slam.integrate(self.task.start, self.scan)
            self._slam_poses = 1
            self._inflated = InflatedMap(self._slam.obstacle_map(), cfg.planner.radius_m, self.plan.resolution_m,
                                         cfg.planner.squeeze_m, cfg.planner.berth_m)
        self.planner = Planner(self.plan, self._inflated, cfg.planner,
                               None if self.fast else self._slam.explored)
        self.planner.visit(self.task.start.x_m, self.task.start.y_m)

    @property
    def scan(self) -> np.ndarray:
        """``(num_rays,)`` the depth scan at the robot's current pose, m."""
        if self._scan is None or self._scan[0] != self.actions:
            self._scan = (self.actions, self.depth.scan(self.robot.pose))
        return self._scan[1]

    @property
    def slam(self) -> Slam:
        """The SLAM map and pose estimate. In fast mode (exact poses, no scan matching) it is built on demand
        from the depth scans at every pose of the episode so far."""
        if self._slam is None:
            self._slam = Slam(self.plan, self.task.start, self.config.depth,
                              replace(self.config.slam, scan_matching=False), self._known_obstacles)
        if self.fast:
            for pose in self.path[self._slam_poses:]:
                self._slam.integrate(pose, self.depth.scan(pose))
                self._slam.pose = pose
            self._slam_poses = len(self.path)
        return self._slam

    @property
    def _known_obstacles(self) -> np.ndarray | None:
        """The true obstacles when the robot is given the building's map (``slam.known_map``), else None."""
        return self.true_obstacles if self.config.slam.known_map else None

    @property
    def pose_estimate(self) -> Pose:
        return self.robot.pose if self.fast else self._slam.pose

    @property
    def success(self) -> bool:
        p = self.robot.pose
        return math.hypot(p.x_m - self.target_xy[0], p.y_m - self.target_xy[1]) <= self.config.success_radius_m

    @property
    def done(self) -> bool:
        return self.success or self.actions >= self.config.horizon

    def distance_to_target_m(self, x_m: float, y_m: float) -> float:
        """Geodesic distance on the true map from a point to the target (nearest reachable cell if blocked)."""
        r, c = self.plan.cell_of(x_m, y_m, clip=True)
        d = self.target_distance[r, c]
        if np.isfinite(d):
            return float(d)
        rr, cc = self._reachable_cell[:, r, c]
        x, y = self.plan.cell_to_world(rr, cc)
        return float(self.target_distance[rr, cc] + math.hypot(float(x) - x_m, float(y) - y_m))

    @_task_cached
    def _reachable_cell(self) -> np.ndarray:
        """``(2, H, W)``: for every cell, the nearest cell from which the target can be reached."""
        _, idx = ndimage.distance_transform_edt(~np.isfinite(self.target_distance), return_indices=True)
        return idx

    def step(self, action: Action) -> StepResult:
        """One low-level action. Full mode: move, sense depth, update SLAM, and after a blocked forward move mark
        what the robot hit in SLAM's map; fast mode: move (the map is the true one, sensing waits until asked)."""
        result = self.robot.step(action)
        self.actions += 1
        self.path.append(self.robot.pose)
        if not self.fast:
            self._slam.update(result.odometry, self.scan, action)
            self._slam_poses = len(self.path)
            if action == Action.FORWARD and result.moved_m < self.config.planner.blocked_move_m:
                self._blocked_at.add(self.actions)
                # a blocked move is evidence of an obstacle ahead, kept in the map like a depth hit
                w = self.plan.shape[1]
                self._slam.mark([r * w + c for r, c in self.planner.collision_cells(self.pose_estimate)])
            changed = self._slam.changed  # the planner's map follows SLAM's, inflated cell by cell
            self._inflated.update(changed, self._slam.logodds.ravel()[changed] > self.config.slam.obstacle_logodds)
        p = self.pose_estimate
        self.estimates.append((p.x_m, p.y_m, p.heading_deg))
        self.planner.visit(p.x_m, p.y_m)
        return result

    # ------------------------------------------------------------------------------ planning
    @property
    def inflated(self) -> InflatedMap:
        """The planner's map inflated by the robot radius (true map in fast mode, SLAM's plus marks in full)."""
        return self._inflated

    def obstacles(self) -> np.ndarray:
        """The map the planner plans on: SLAM's, collisions included (full), or the true one (fast)."""
        return self.true_obstacles if self.fast else self.slam.obstacle_map()

    def drive_to(self, waypoint_xy: tuple[float, float], max_steps: int | None = None) -> OptionResult:
        """The waypoint Option: Fast-Marching planner + local controller until arrival, budget or no way.

        The goal is the waypoint's cell, or the nearest cell the robot can stand on if the waypoint is blocked
        or off the map; the Option arrives within ``arrive_m`` of either. It ends ``unreachable`` when no way
        closer exists (after one turn towards the waypoint if it has not acted yet: time always passes).
        """
        steps = max_steps or self.config.option_steps
        budget = min(steps, self.config.horizon - self.actions)
        pose = self.pose_estimate
        goal_rc = self.planner.goal_cell(waypoint_xy)
        key = (pose.x_m, pose.y_m, pose.heading_deg, goal_rc, budget, waypoint_xy) if self.fast else None
        if key is not None and key in self._memo:
            return self._replay(*self._memo[key])
        start = len(self.path)
        reason, taken = self._drive(waypoint_xy, goal_rc, steps)
        if key is not None:
            if len(self._memo) >= self.MEMO_SIZE:
                self._memo.pop(next(iter(self._memo)))
            self._memo[key] = (tuple(taken), tuple(self.path[start:]), reason)
        return OptionResult(reason, tuple(taken))

    def _replay(self, taken: tuple[Action, ...], poses: tuple[Pose, ...], reason: str) -> OptionResult:
        """Apply a remembered fast-mode Option outcome: the same actions from the same pose, same poses."""
        self.robot.pose = poses[-1] if poses else self.robot.pose
        self.actions += len(taken)
        self.path.extend(poses)
        for p in poses:
            self.estimates.append((p.x_m, p.y_m, p.heading_deg))
            self.planner.visit(p.x_m, p.y_m)
        return OptionResult(reason, taken)

    def _drive(self, waypoint_xy: tuple[float, float], goal_rc: tuple[int, int], steps: int
               ) -> tuple[str, list[Action]]:
        cfg = self.config
        taken: list[Action] = []
        gx, gy = (float(v) for v in self.plan.cell_to_world(*goal_rc))
        self.planner.forget()  # one distance field per waypoint, planned from where the Option starts
        poses_held: dict[tuple[int, int, int], int] = {}
        checked = len(self.estimates) - 1
        run_looped = False  # a batched run counts its own poses and says whether the last one looped
        while True:
            looped, run_looped = run_looped, False
            for i in range(checked, len(self.estimates)):
                if i in self._blocked_at:
                    continue
                key = _pose_key(*self.estimates[i])
                poses_held[key] = poses_held.get(key, 0) + 1
                looped |= poses_held[key] >= self.LOOP_VISITS
            checked = len(self.estimates)
            if self.success:
                return "success", taken
            if self.actions >= cfg.horizon:
                return "horizon", taken
            pose = self.pose_estimate
            if min(math.hypot(pose.x_m - waypoint_xy[0], pose.y_m - waypoint_xy[1]),
                   math.hypot(pose.x_m - gx, pose.y_m - gy)) <= cfg.arrive_m:
                if not taken:  # already there: time still passes, so an agent repeating itself cannot stall
                    self.step(Action.LEFT)
                    taken.append(Action.LEFT)
                return "arrived", taken
            if len(taken) >= steps:
                return "budget", taken
            robot_rc = self.planner.grid_cell(pose.x_m, pose.y_m)
            if not self.fast and self.planner.goal_blocked(goal_rc):
                goal_rc = self.planner.goal_cell(waypoint_xy)
                gx, gy = (float(v) for v in self.plan.cell_to_world(*goal_rc))
            f = self.planner.field(goal_rc, robot_rc, cfg.arrive_m)
            if f is not None and self._arrives_ahead(f, pose, waypoint_xy, (gx, gy)):
                self.step(Action.FORWARD)  # the last step: cheaper than turning to face the waypoint first
                taken.append(Action.FORWARD)
                continue
            stg = self.planner.short_term_goal(f, pose) if f is not None else None
            if stg is None or self._stuck(taken) or looped:
                if not taken:  # no way closer: turn once towards the waypoint, then give up
                    bearing = math.degrees(math.atan2(waypoint_xy[1] - pose.y_m, waypoint_xy[0] - pose.x_m))
                    turn = Action.LEFT if wrap_deg(bearing - pose.heading_deg) > 0 else Action.RIGHT
                    self.step(turn)
                    taken.append(turn)
                return "unreachable", taken
            if self.fast and self.batch:
                run, run_looped = self._run(f, pose, stg, steps - len(taken), waypoint_xy, (gx, gy), taken,
                                            poses_held)
                taken += run
                checked = len(self.estimates)
                continue
            action = self.planner.action_towards(f, pose, stg)
            self.step(action)
            taken.append(action)

    def _arrives_ahead(self, f, pose: Pose, waypoint_xy: tuple[float, float], goal_xy: tuple[float, float]) -> bool:
        """Whether one clear forward step from ``pose`` ends within ``arrive_m`` of the waypoint or its goal cell."""
        th, step = math.radians(pose.heading_deg), self.config.planner.forward_m
        x, y = pose.x_m + math.cos(th) * step, pose.y_m + math.sin(th) * step
        near = min(math.hypot(x - waypoint_xy[0], y - waypoint_xy[1]), math.hypot(x - goal_xy[0], y - goal_xy[1]))
        return near <= self.config.arrive_m and bool(self.planner.forward_clear(f, pose)[0])

    def clearance_m(self, angle_deg: float, max_m: float = 10.0) -> float:
        """Free distance from the pose estimate along ``angle_deg`` on the planner's map, m.

        The robot's disc must fit (the planner's inflation by the robot radius, without the berth) at every 5 cm
        step; unexplored cells count as free, as for the planner. 0 when the first step is already blocked.
        """
        p, res = self.pose_estimate, self.plan.resolution_m
        th = math.radians(angle_deg)
        return clear_run_m(self.inflated.obstacle, self._robot_disc, *self.plan.grid_frame, float(p.x_m),
                           float(p.y_m), math.cos(th), math.sin(th), int(max_m / res), float(max_m))

    @_task_cached
    def _robot_disc(self) -> np.ndarray:
        """``(D, 2)`` the cells round a cell that the robot's disc overlaps (the planner's radius)."""
        return disc_offsets(self.config.planner.radius_m, self.plan.resolution_m)

    @_task_cached
    def _true_inflated(self) -> InflatedMap:
        """The true map inflated by the robot radius (built once per task; never changed), with its nearest-free
        table: every blocked waypoint's goal cell is looked up, whatever the episodes before asked."""
        inflated = InflatedMap(self.true_obstacles, self.config.planner.radius_m, self.plan.resolution_m)
        inflated.nearest_table()
        return inflated

    def _run(self, f, pose: Pose, stg: tuple[int, int], budget: int, waypoint_xy: tuple[float, float],
             goal_xy: tuple[float, float], taken: list[Action], poses_held: dict) -> tuple[list[Action], bool]:
        """Fast mode: the run of identical actions the controller takes from here, applied at once (exactly what
        one decision per action would do on the exact map with exact motion), and whether its last pose is one
        held a third time. The run's poses are counted in ``poses_held``."""
        cfg = self.config
        limit = min(budget, cfg.horizon - self.actions)
        turning = 0
        for a in reversed(taken):
            if a == Action.FORWARD:
                break
            turning += 1
        tx, ty = self.target_xy
        wx, wy = waypoint_xy
        gx, gy = goal_xy

        def stop(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
            return ((np.hypot(xs - tx, ys - ty) <= cfg.success_radius_m)
                    | (np.minimum(np.hypot(xs - wx, ys - wy), np.hypot(xs - gx, ys - gy)) <= cfg.arrive_m))

        action, poses = self.planner.run(f, pose, stg, limit, stop)
        if action != Action.FORWARD:
            poses = poses[:max(1, HEADINGS - turning)]  # the stuck rule looks again after a full circle of turns
            for i, p in enumerate(poses[:-1]):  # a heading from which one step arrives ends the turning
                if self._arrives_ahead(f, p, waypoint_xy, goal_xy):
                    poses = poses[:i + 1]
                    break
        looped = False
        for i, p in enumerate(poses):  # the loop rule looks again at a pose held for the third time
            key = _pose_key(p.x_m, p.y_m, p.heading_deg)
            poses_held[key] = poses_held.get(key, 0) + 1
            if poses_held[key] >= self.LOOP_VISITS:
                poses, looped = poses[:i + 1], True
                break
        for p in poses:
            self.robot.pose = p
            self.actions += 1
            self.path.append(p)
            self.estimates.append((p.x_m, p.y_m, p.heading_deg))
            self.planner.visit(p.x_m, p.y_m)
        return [action] * len(poses), looped

    @staticmethod
    def _stuck(taken: list[Action]) -> bool:
        """Turning on the spot for a full circle: the controller cannot make progress. (A loop through other
        poses, such as into a pocket and out again, shows as a pose estimate held a third time.)"""
        return len(taken) >= HEADINGS and all(a != Action.FORWARD for a in taken[-HEADINGS:])

    # ------------------------------------------------------------------------------ wireless
    def sense(self) -> tuple[np.ndarray, PathEstimate, int]:
        """The 17 features, the path estimate and the link-state estimate at the robot's current pose."""
        pose = self.robot.pose
        if self.config.mode == "fast":  # a receiver's reading never changes: made once per task and receiver
            i = int(self.radio_map.nearest(pose.x_m, pose.y_m))
            if i not in self._readings:
                self._readings[i] = self._reading(i)
            feats, est, state = self._readings[i]
            return feats.copy(), est, state
        est, state = self._measure(pose.x_m, pose.y_m, pose.heading_deg, self.pose_estimate.heading_deg, self.rng)
        return wireless_features(est, state), est, state

    def _measure(self, x_m: float, y_m: float, heading_deg: float, heading_estimate_deg: float,
                 rng: np.random.Generator) -> tuple[PathEstimate, int]:
        """One beam sweep at a world point with the robot's panels at ``heading_deg``, its paths estimated in the
        world frame the robot believes in (``heading_estimate_deg``), and the classifier's link state."""
        window = self.sweep.measure(self.radio_map.channel_at(x_m, y_m), heading_deg, rng)
        est = self.sweep.estimate(window, heading_estimate_deg)
        return est, self.classifier.predict(est, self.config.link_state_bias)

    @_task_cached
    def _readings(self) -> dict[int, tuple[np.ndarray, PathEstimate, int]]:
        """Fast mode's readings by receiver, made as they are first needed."""
        return {}

    def _reading(self, i: int) -> tuple[np.ndarray, PathEstimate, int]:
        """Fast mode's reading at receiver ``i``: its five strongest paths (those above the outage threshold) and
        its true link state, or what one measurement there estimates (``fast_readings="measured"``)."""
        p = self.radio_map.paths
        if self.config.fast_readings == "measured":
            # seeded by task and receiver, not by the episode: every episode of the task hears the same there
            rng = np.random.default_rng((zlib.crc32(self.task.id.encode()), i))
            x_m, y_m = (float(v) for v in p.rx_xy_m[i])
            est, state = self._measure(x_m, y_m, 0.0, 0.0, rng)
        else:
            snr = beamformed_snr_db(p.power_dbm[i, :5], self.config.radio)
            ok = np.isfinite(snr) & (snr >= self.config.radio.outage_snr_db)
            est = PathEstimate(np.where(ok, p.aoa_deg[i, :5], np.nan), np.where(ok, p.aod_deg[i, :5], np.nan),
                               np.where(ok, snr, np.nan))
            state = int(self.radio_map.link_state[i])
        for a in (est.aoa_deg, est.aod_deg, est.snr_db):
            a.setflags(write=False)  # kept for the task: every later reading at this receiver returns it
        return wireless_features(est, state), est, state
