"""One WIN episode's world: robot, SLAM, planner, radio map and sensing, in `full` or `fast` fidelity."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from piprl.navigation.npl import fewest_actions
from piprl.navigation.planner import Planner, PlannerConfig, nearest_free
from piprl.navigation.tasks import Task
from piprl.perception.slam import Slam, SlamConfig
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import LinkStateClassifier
from piprl.radio.config import RadioConfig
from piprl.radio.features import wireless_features
from piprl.radio.measurement import BeamSweep, PathEstimate
from piprl.radio.radiomap import beamformed_snr_db
from piprl.world.depth import DepthSensor, DepthSensorConfig
from piprl.world.floorplan import FloorPlan
from piprl.world.maps import load_bundled
from piprl.world.robot import Action, Pose, Robot, RobotConfig, StepResult, wrap_deg

Mode = Literal["full", "fast"]


@dataclass(frozen=True)
class SimConfig:
    """Episode settings.

    Attributes:
        mode: ``"full"``: actuation and odometry noise, SLAM map and pose estimate, measured and estimated
            paths, classified link state. ``"fast"``: noiseless motion, the true map and pose, the radio map's
            five strongest paths and true link state (no measurement noise), for cheap training.
        success_radius_m: the target counts as found within this distance (PIRL, 0.5 m).
        horizon: most low-level actions per episode (WAN, 1000).
        option_steps: most low-level actions the waypoint Option takes per waypoint.
        arrive_m: the Option ends within this distance of its waypoint.
    """

    mode: Mode = "full"
    success_radius_m: float = 0.5
    horizon: int = 1000
    option_steps: int = 40
    arrive_m: float = 0.25
    radio: RadioConfig = field(default_factory=RadioConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    slam: SlamConfig = field(default_factory=SlamConfig)
    depth: DepthSensorConfig = field(default_factory=DepthSensorConfig)


@dataclass(frozen=True)
class OptionResult:
    """How the waypoint Option ended: ``arrived``, ``budget``, ``unreachable``, ``success`` or ``horizon``."""

    reason: str
    actions: tuple[Action, ...]


class WinSimulator:
    """The state of one episode on one task; environments and agents drive it."""

    def __init__(self, task: Task, config: SimConfig = SimConfig(), cache_dir: Path | None = None,
                 classifier: LinkStateClassifier | None = None, plan: FloorPlan | None = None):
        self.task, self.config = task, config
        self.plan = plan if plan is not None else load_bundled(task.scene)
        self.target_xy = (task.target.x_m, task.target.y_m)
        self.radio_map = load_or_build(self.plan, self.target_xy, config.radio, cache_dir)
        self.sweep = BeamSweep(radio=config.radio)
        self.classifier = classifier if classifier is not None else LinkStateClassifier.load()
        self.depth = DepthSensor(self.plan, config.depth)
        self.true_obstacles = ~self.plan.free
        self.target_distance = self.plan.geodesic_distance_m(*self._traversable_target())
        self.fewest_actions = fewest_actions(self.plan, task.start, self.target_xy, config.success_radius_m)

    def _traversable_target(self) -> tuple[float, float]:
        r, c = self.plan.world_to_cell(*self.target_xy)
        ok = self.plan.traversable()
        if ok[r, c]:
            return self.target_xy
        rr, cc = nearest_free(~ok, (int(r), int(c)))
        x, y = self.plan.cell_to_world(rr, cc)
        return float(x), float(y)

    # ------------------------------------------------------------------------------- episode
    def reset(self, rng: np.random.Generator) -> None:
        cfg = self.config
        noisy = cfg.mode == "full"
        self.rng = rng
        robot_cfg = RobotConfig() if noisy else RobotConfig.noiseless()
        self.robot = Robot(self.plan, self.task.start, rng, robot_cfg)
        self.planner = Planner(self.plan, cfg.planner)
        self.collisions = np.zeros(self.plan.shape, dtype=bool)
        # fast mode keeps a SLAM map too (for exploration), but dead-reckons noiseless odometry: exact poses
        slam_cfg = cfg.slam if noisy else replace(cfg.slam, scan_matching=False)
        self.slam = Slam(self.plan, self.task.start, cfg.depth, slam_cfg)
        self.scan = self.depth.scan(self.robot.pose)  # the latest depth scan, shared by SLAM and observers
        self.slam.integrate(self.task.start, self.scan)
        self.actions = 0
        self.path: list[Pose] = [self.robot.pose]

    @property
    def pose_estimate(self) -> Pose:
        return self.slam.pose if self.config.mode == "full" else self.robot.pose

    @property
    def success(self) -> bool:
        p = self.robot.pose
        return math.hypot(p.x_m - self.target_xy[0], p.y_m - self.target_xy[1]) <= self.config.success_radius_m

    @property
    def done(self) -> bool:
        return self.success or self.actions >= self.config.horizon

    def distance_to_target_m(self, x_m: float, y_m: float) -> float:
        """Geodesic distance on the true map from a point to the target (nearest reachable cell if blocked)."""
        r, c = self.plan.world_to_cell(x_m, y_m)
        h, w = self.plan.shape
        r, c = int(np.clip(r, 0, h - 1)), int(np.clip(c, 0, w - 1))
        d = self.target_distance[r, c]
        if np.isfinite(d):
            return float(d)
        rr, cc = nearest_free(~np.isfinite(self.target_distance), (r, c))
        x, y = self.plan.cell_to_world(rr, cc)
        return float(self.target_distance[rr, cc] + math.hypot(float(x) - x_m, float(y) - y_m))

    def step(self, action: Action) -> StepResult:
        """One low-level action: move, sense depth, update SLAM, mark a collision if blocked."""
        result = self.robot.step(action)
        self.actions += 1
        self.scan = self.depth.scan(self.robot.pose)
        self.slam.update(result.odometry, self.scan)
        if action == Action.FORWARD and result.moved_m < self.config.planner.blocked_move_m:
            self.planner.mark_collision(self.collisions, self.pose_estimate)
        self.path.append(self.robot.pose)
        return result

    # ------------------------------------------------------------------------------ planning
    def obstacles(self) -> np.ndarray:
        """The map the planner plans on: SLAM's (full) or the true one (fast), plus collision marks."""
        base = self.slam.obstacle_map() if self.config.mode == "full" else self.true_obstacles
        return base | self.collisions

    def drive_to(self, waypoint_xy: tuple[float, float], max_steps: int | None = None) -> OptionResult:
        """The waypoint Option: Fast-Marching planner + local controller until arrival, budget or no path."""
        steps = max_steps or self.config.option_steps
        taken: list[Action] = []
        while True:
            if self.success:
                return OptionResult("success", tuple(taken))
            if self.actions >= self.config.horizon:
                return OptionResult("horizon", tuple(taken))
            pose = self.pose_estimate
            if math.hypot(pose.x_m - waypoint_xy[0], pose.y_m - waypoint_xy[1]) <= self.config.arrive_m:
                if not taken:  # already there: time still passes, so an agent repeating itself cannot stall
                    turn = Action.LEFT
                    self.step(turn)
                    taken.append(turn)
                return OptionResult("arrived", tuple(taken))
            if len(taken) >= steps:
                return OptionResult("budget", tuple(taken))
            field = self.planner.field(self.obstacles(), waypoint_xy, (pose.x_m, pose.y_m))
            stg = self.planner.short_term_goal(field, pose)
            r, c = self.plan.world_to_cell(pose.x_m, pose.y_m)
            if stg is None or stg == (int(r), int(c)) or (taken and self._stuck(taken)):
                # no way closer: turn once towards the waypoint (time always passes), then give up
                if not taken:
                    bearing = math.degrees(math.atan2(waypoint_xy[1] - pose.y_m, waypoint_xy[0] - pose.x_m))
                    turn = Action.LEFT if wrap_deg(bearing - pose.heading_deg) > 0 else Action.RIGHT
                    self.step(turn)
                    taken.append(turn)
                return OptionResult("unreachable", tuple(taken))
            action = self.planner.action_towards(pose, stg)
            self.step(action)
            taken.append(action)

    def clearance_m(self, angle_deg: float, max_m: float = 10.0) -> float:
        """Free distance from the pose estimate along ``angle_deg`` on the planner's map, m.

        A disc of the robot's radius must fit at every 5 cm step; unexplored cells count as free, as for
        the planner. 0 when the first step is already blocked.
        """
        p, res = self.pose_estimate, self.plan.resolution_m
        blocked = self.obstacles()
        steps = np.arange(1, int(max_m / res) + 1) * res
        th = math.radians(angle_deg)
        r, c = self.plan.world_to_cell(p.x_m + steps * math.cos(th), p.y_m + steps * math.sin(th))
        k = math.ceil(self.config.planner.radius_m / res)
        dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
        disc = (dr**2 + dc**2) * res**2 <= self.config.planner.radius_m**2
        rr = np.asarray(r)[:, None] + dr[disc][None, :]
        cc = np.asarray(c)[:, None] + dc[disc][None, :]
        h, w = blocked.shape
        outside = (rr < 0) | (rr >= h) | (cc < 0) | (cc >= w)
        hit = outside | blocked[np.clip(rr, 0, h - 1), np.clip(cc, 0, w - 1)]
        first = np.flatnonzero(hit.any(axis=1))
        return float(steps[first[0] - 1]) if len(first) and first[0] > 0 else (0.0 if len(first) else float(max_m))

    @staticmethod
    def _stuck(taken: list[Action]) -> bool:
        """Turning on the spot for a full circle: the controller cannot make progress."""
        return len(taken) >= 36 and all(a != Action.FORWARD for a in taken[-36:])

    # ------------------------------------------------------------------------------ wireless
    def sense(self) -> tuple[np.ndarray, PathEstimate, int]:
        """The 17 features, the path estimate and the link-state estimate at the robot's current pose."""
        pose = self.robot.pose
        if self.config.mode == "fast":
            i = int(self.radio_map.nearest(pose.x_m, pose.y_m))
            p = self.radio_map.paths
            snr = beamformed_snr_db(p.power_dbm[i, :5], self.config.radio)
            ok = np.isfinite(snr) & (snr >= self.config.radio.outage_snr_db)
            est = PathEstimate(np.where(ok, p.aoa_deg[i, :5], np.nan), np.where(ok, p.aod_deg[i, :5], np.nan),
                               np.where(ok, snr, np.nan))
            state = int(self.radio_map.link_state[i])
        else:
            channel = self.radio_map.channel_at(pose.x_m, pose.y_m)
            window = self.sweep.measure(channel, pose.heading_deg, self.rng)
            est = self.sweep.estimate(window, self.pose_estimate.heading_deg)
            state = self.classifier.predict(est)
        return wireless_features(est, state), est, state
