"""Gymnasium environments of the WIN task: low-level F/L/R actions; waypoint angles, waypoints and exploration
executed by the Option."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from piprl.navigation.exploration import frontier_waypoint
from piprl.navigation.npl import npl
from piprl.navigation.simulator import Mode, SimConfig, WinSimulator
from piprl.navigation.tasks import Task, task_by_id
from piprl.perception.detector import Detector
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.radio.features import AOA, AOD, LINK_STATE, MISSING_SNR_DB, NUM_FEATURES, PATH_SNR, TOTAL_SNR
from piprl.world.floorplan import FloorPlan
from piprl.world.robot import Action, wrap_deg


def _bounds() -> tuple[np.ndarray, np.ndarray]:
    """The 17 features' bounds, group by group (:mod:`piprl.radio.features`): angles in degrees, SNRs in dB
    (``MISSING_SNR_DB`` for a missing path), the link state 0 to 3."""
    low, high = np.zeros(NUM_FEATURES, dtype=np.float32), np.zeros(NUM_FEATURES, dtype=np.float32)
    low[AOA], high[AOA] = low[AOD], high[AOD] = -180.0, 180.0
    low[PATH_SNR], high[PATH_SNR] = low[TOTAL_SNR], high[TOTAL_SNR] = MISSING_SNR_DB, -MISSING_SNR_DB
    low[LINK_STATE], high[LINK_STATE] = 0.0, 3.0
    return low, high


_LOW, _HIGH = _bounds()
WIRELESS_SPACE = spaces.Box(_LOW, _HIGH, (NUM_FEATURES,), np.float32)


def _features(f: np.ndarray) -> np.ndarray:
    return np.clip(f, _LOW, _HIGH).astype(np.float32)


class _WinEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, task: str | Task = "P7", mode: Mode | None = None, cache_dir: str | Path | None = None,
                 config: SimConfig | None = None, classifier=None, plan: FloorPlan | None = None,
                 tasks_file: str | Path | None = None, render_mode: str | None = None):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r}: this environment renders 'rgb_array' (or None)")
        self.render_mode = render_mode
        # one source for the mode: the keyword when given (gym.make(..., mode="fast")), else the config's
        cfg = config or SimConfig()
        self.task = task_by_id(task, tasks_file, cfg.radio) if isinstance(task, str) else task
        if mode is not None:
            cfg = replace(cfg, mode=mode)
        self.sim = WinSimulator(self.task, cfg, Path(cache_dir) if cache_dir else None, classifier, plan)
        self.detector = Detector(self.sim.plan, self.sim.target_xy, cfg.detector) if cfg.detector is not None else None

    def render(self):
        """With ``render_mode="rgb_array"``: an ``(H, W, 3)`` uint8 picture of the episode so far (floor plan,
        true path, robot, start, transmitter, the last waypoint; actions and link-state estimate above)."""
        if self.render_mode != "rgb_array":
            return None
        from piprl.navigation.render import episode_frame

        return episode_frame(self.sim, getattr(self, "_state", 0), getattr(self, "_last_waypoint", None))

    def _start_episode(self, options: dict | None) -> None:
        options = dict(options or {})
        unknown = set(options) - {"reveal_target", "option_actions", "waypoint_to_wall"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; this environment takes 'reveal_target' "
                             "(bool), 'option_actions' (int) and 'waypoint_to_wall' (bool)")
        budget = options.get("option_actions")
        if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int | np.integer)
                                   or budget < 1):
            raise ValueError(f"option_actions must be a positive whole number of actions, got {budget!r}")
        self._reveal = bool(options.get("reveal_target", False))
        self._to_wall = bool(options.get("waypoint_to_wall", False))
        self._last_waypoint = None
        self._option_actions = int(budget) if budget is not None else None
        self.sim.reset(self.np_random)
        # the detector's misses and the explorer's ties draw from their own streams, so adding a look or an
        # exploration never shifts the robot's noise
        self._look_rng, self._explore_rng = self.np_random.spawn(2)

    def _episode_info(self, since: int | None = None) -> dict[str, Any]:
        sim = self.sim
        info: dict[str, Any] = {"success": sim.success, "actions": sim.actions, "fewest_actions": sim.fewest_actions,
                                "true_pose": tuple(sim.robot.pose.as_array()), "link_state": self._state}
        if since is not None:
            info["path_estimate_m"] = np.array(sim.estimates[since + 1:], dtype=float).reshape(-1, 3)[:, :2]
        if self.detector is not None:
            info["detection"] = self.detector.look(sim.robot.pose, self._look_rng)
        if self._reveal:
            info["target_xy_m"] = sim.target_xy
        if sim.done:
            taken = sim.actions if sim.success else sim.config.horizon
            info["npl"] = npl(taken, sim.fewest_actions)
            info["path_xy_m"] = np.array([(p.x_m, p.y_m) for p in sim.path])
        return info


WALL_MIN_STEP_M = 0.5  # reverse AoA's MIN_STEP: a shorter free run is no step, so the waypoint stays whole


def wall_reach_m(free_m: float, waypoint_m: float) -> float:
    """How far along an angle a waypoint stopping at the wall lies, m: the free run ``free_m`` when it is at least
    :data:`WALL_MIN_STEP_M` and shorter than ``waypoint_m``, else ``waypoint_m`` (reverse AoA's ``min(D,
    aoa_clearance)``)."""
    return min(waypoint_m, free_m) if free_m >= WALL_MIN_STEP_M else waypoint_m


class WinWaypointEnv(_WinEnv):
    """Choose a waypoint angle; the visual-control Option drives there.

    Action: ``Discrete(36)``, index k → angle ``-170 + 10 k`` degrees in the world frame; the waypoint lies
    ``waypoint_m`` (2.5 m) along it from the pose estimate. Observation: the 17 wireless features
    (``Box(17,)``, :data:`~piprl.radio.features.FEATURE_NAMES`: 5 AoA and 5 AoD in degrees, 5 SNR and the
    total in dB with -250 for missing paths, the link-state estimate). Reward: ``-c``, the geodesic distance
    (m) on the true map from the waypoint to the target. Terminates on success (within 0.5 m); truncates at
    1000 low-level actions.

    ``info`` holds what the robot knows: the values programs read (``program_state``, with the pose estimate),
    the estimated positions after each low-level action of the step (``path_estimate_m``, ``(k, 2)`` m), the
    detector's sighting of the transmitter (``detection``: ``(forward_m, left_m)`` from the camera, or None),
    the low-level actions and how the Option ended; and, for records and scoring only, the true pose
    (``true_pose``), the episode's ``npl`` and true path at the end. Reset options: ``reveal_target`` puts
    the transmitter's position in every ``info`` (``target_xy_m``, for the known-target oracle);
    ``option_actions`` caps each Option at that many low-level actions (default 40); ``waypoint_to_wall``
    stops an angle's waypoint where the robot's free run along the angle on its planner's map ends, when that
    run is at least :data:`WALL_MIN_STEP_M` and shorter than ``waypoint_m`` (reverse AoA's ``min(D,
    aoa_clearance)`` for any angle; a shorter run keeps the full waypoint, for the planner to drive round).

    ``task`` is a task id of the shipped task file, or of ``tasks_file`` (``piprl tasks generate``), or a
    :class:`~piprl.navigation.tasks.Task`; ``plan`` overrides the task's floor plan.
    """

    def __init__(self, task: str | Task = "P7", mode: Mode | None = None, waypoint_m: float = 2.5,
                 cache_dir: str | Path | None = None, config: SimConfig | None = None, classifier=None,
                 plan: FloorPlan | None = None, tasks_file: str | Path | None = None,
                 render_mode: str | None = None):
        super().__init__(task, mode, cache_dir, config, classifier, plan, tasks_file, render_mode)
        self.waypoint_m = waypoint_m
        self.action_space = spaces.Discrete(len(WAYPOINT_ANGLES_DEG))
        self.observation_space = WIRELESS_SPACE

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._start_episode(options)
        feats, _, self._state = self.sim.sense()
        self._last = {"pose": self.sim.pose_estimate, "state": self._state}
        self._feats = feats
        return _features(feats), {**self._episode_info(0), "program_state": self.program_state(feats, feats)}

    def waypoint(self, angle_deg: float) -> tuple[float, float]:
        """The waypoint ``waypoint_m`` along ``angle_deg`` (world frame) from the pose estimate (nearer, at the
        wall, with the reset option ``waypoint_to_wall``), m."""
        p = self.sim.pose_estimate
        reach_m = self.waypoint_m
        if self._to_wall:
            reach_m = wall_reach_m(self.sim.clearance_m(angle_deg, max_m=self.waypoint_m), self.waypoint_m)
        th = math.radians(angle_deg)
        return p.x_m + reach_m * math.cos(th), p.y_m + reach_m * math.sin(th)

    def step(self, action):
        angle = float(WAYPOINT_ANGLES_DEG[int(action)])
        return self._drive(self.waypoint(angle), angle=angle)

    def _drive(self, waypoint_xy: tuple[float, float], angle: float | None = None):
        before = self._feats
        start = self.sim.pose_estimate
        since = self.sim.actions
        self._last = {"pose": start, "state": self._state}
        self._last_waypoint = waypoint_xy
        result = self.sim.drive_to(waypoint_xy, self._option_actions)
        end = self.sim.pose_estimate
        blocked = result.reason != "success" and math.hypot(end.x_m - start.x_m, end.y_m - start.y_m) < 0.1
        cost = self.sim.distance_to_target_m(*waypoint_xy)
        feats, _, self._state = self.sim.sense()
        self._feats = feats
        info = {**self._episode_info(since), "low_level_actions": [a.code for a in result.actions],
                "option_end": result.reason, "waypoint_xy_m": tuple(map(float, waypoint_xy)), "cost_m": cost,
                "program_state": self.program_state(feats, before, angle=angle, cost=cost, blocked=blocked)}
        terminated = self.sim.success
        truncated = not terminated and self.sim.actions >= self.sim.config.horizon
        return _features(feats), -cost, terminated, truncated, info

    def program_state(self, feats: np.ndarray, before: np.ndarray, angle: float | None = None,
                      cost: float | None = None, blocked: bool = False) -> dict[str, Any]:
        """The vocabulary values (``piprl program vocabulary``) at this decision."""
        p, last = self.sim.pose_estimate, self._last["pose"]
        moved = math.degrees(math.atan2(p.y_m - last.y_m, p.x_m - last.x_m)) if (p.x_m, p.y_m) != (last.x_m, last.y_m) \
            else p.heading_deg
        feats = feats.copy()  # every info owns its arrays (Gymnasium's rule)
        detected = feats[PATH_SNR][0] > MISSING_SNR_DB
        clearance = self.sim.clearance_m(float(feats[AOA][0])) if detected else 0.0
        return {"S": feats, "pose_estimate": p.as_array(), "last_pose_estimate": last.as_array(),
                "aoa": feats[AOA].copy(), "aod": feats[AOD].copy(), "path_snr": feats[PATH_SNR].copy(),
                "snr": float(feats[TOTAL_SNR]),
                "last_snr": float(before[TOTAL_SNR]),
                "link_state_estimate": int(feats[LINK_STATE]), "last_link_state_estimate": int(self._last["state"]),
                "movement_angle": float(wrap_deg(moved)), "goal_reached": self.sim.success,
                "waypoint_reached": True, "option_blocked": blocked, "aoa_clearance": clearance,
                "Pi": WAYPOINT_ANGLES_DEG.copy(), "angle": angle,
                "cost": cost, "replaced": False, "policy_draw": False}


ANGLE, WAYPOINT, EXPLORE = 0, 1, 2  # the kinds of WinOptionEnv actions


class WinOptionEnv(WinWaypointEnv):
    """The waypoint environment with every Option an agent calls, as one action space.

    Action: ``OneOf((Discrete(36), Box(2,), Discrete(1)))``, a pair ``(kind, value)``:

    - ``(0, k)`` (:data:`ANGLE`): the waypoint angle index ``k``, exactly :class:`WinWaypointEnv`'s action;
    - ``(1, [x_m, y_m])`` (:data:`WAYPOINT`): drive to a waypoint in world metres (reverse AoA, an approach);
    - ``(2, 0)`` (:data:`EXPLORE`): drive to the nearest frontier of the robot's map (SLAM's in full mode;
      a random angle when no frontier is left); a frontier whose Option ended within 10 cm of where it
      started is not chosen again in the episode (nor any within 0.5 m of it).

    Observation, reward, ``info`` and reset options are :class:`WinWaypointEnv`'s; the reward is ``-c`` for
    whatever waypoint the Option drove to (``info["waypoint_xy_m"]``).
    """

    def __init__(self, task: str | Task = "P7", mode: Mode | None = None, waypoint_m: float = 2.5,
                 cache_dir: str | Path | None = None, config: SimConfig | None = None, classifier=None,
                 plan: FloorPlan | None = None, tasks_file: str | Path | None = None,
                 render_mode: str | None = None):
        super().__init__(task, mode, waypoint_m, cache_dir, config, classifier, plan, tasks_file, render_mode)
        x0, x1, y0, y1 = self.sim.plan.extent_m
        self.action_space = spaces.OneOf((
            spaces.Discrete(len(WAYPOINT_ANGLES_DEG)),
            spaces.Box(np.array([x0, y0]), np.array([x1, y1]), (2,), np.float64),
            spaces.Discrete(1)))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        out = super().reset(seed=seed, options=options)
        self._spent_frontiers: list[tuple[float, float]] = []  # explore goals whose Option got nowhere
        return out

    def step(self, action):
        kind, value = action
        kind = int(kind)
        if kind == ANGLE:
            return super().step(int(value))
        if kind == WAYPOINT:
            xy = np.asarray(value, dtype=float).reshape(-1)
            if xy.shape != (2,) or not np.isfinite(xy).all():
                raise ValueError(f"a waypoint action needs two finite coordinates in metres, got {value!r}")
            return self._drive((float(xy[0]), float(xy[1])))
        if kind == EXPLORE:
            rng = self._explore_rng
            frontier = frontier_waypoint(self.sim, rng=rng, avoid=self._spent_frontiers)
            obs, reward, terminated, truncated, info = self._drive(
                frontier or self.waypoint(float(rng.choice(WAYPOINT_ANGLES_DEG))))
            if frontier is not None and info["program_state"]["option_blocked"]:
                # the Option ended within 10 cm of where it started: sent there again, it would again (V-SLAM
                # on R8 turned left and right for 130 actions towards one frontier)
                self._spent_frontiers.append(frontier)
            return obs, reward, terminated, truncated, info
        raise ValueError(f"unknown action kind {kind}; 0 angle, 1 waypoint, 2 explore")


class WinLowLevelEnv(_WinEnv):
    """Drive the robot with its own actions.

    Action: ``Discrete(3)``: 0 forward 0.25 m, 1 turn left 10°, 2 turn right 10°. Observation: a dict of
    ``pose_estimate`` (``Box(3,)``: x_m, y_m, heading_deg), ``depth`` (``Box(91,)`` metres over the 90°
    view, left to right) and ``wireless`` (the 17 features). Reward: progress along the floor towards the
    target (m, geodesic on the true map) minus 0.01 per action. Terminates on success, truncates at 1000
    actions. ``info``: ``detection``, ``true_pose`` and ``collided``; the reset option ``reveal_target`` as for
    :class:`WinWaypointEnv`.
    """

    def __init__(self, task: str | Task = "P7", mode: Mode | None = None, cache_dir: str | Path | None = None,
                 config: SimConfig | None = None, classifier=None, plan: FloorPlan | None = None,
                 tasks_file: str | Path | None = None, render_mode: str | None = None):
        super().__init__(task, mode, cache_dir, config, classifier, plan, tasks_file, render_mode)
        x0, x1, y0, y1 = self.sim.plan.extent_m
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Dict({
            "pose_estimate": spaces.Box(np.array([x0 - 50, y0 - 50, -180], np.float32),
                                        np.array([x1 + 50, y1 + 50, 180], np.float32), (3,), np.float32),
            "depth": spaces.Box(0.0, self.sim.config.depth.max_range_m, (self.sim.config.depth.num_rays,), np.float32),
            "wireless": WIRELESS_SPACE,
        })

    def _obs(self) -> dict[str, np.ndarray]:
        feats, _, self._state = self.sim.sense()
        return {"pose_estimate": self.sim.pose_estimate.as_array().astype(np.float32),
                "depth": self.sim.scan.astype(np.float32), "wireless": _features(feats)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        for name in ("option_actions", "waypoint_to_wall"):
            if options and name in options:
                raise ValueError(f"{name} shapes the waypoint Option; the low-level environment has none")
        self._start_episode(options)
        p = self.sim.robot.pose
        self._dist = self.sim.distance_to_target_m(p.x_m, p.y_m)
        return self._obs(), self._episode_info()

    def step(self, action):
        result = self.sim.step(Action(int(action)))
        d = self.sim.distance_to_target_m(result.pose.x_m, result.pose.y_m)
        reward, self._dist = self._dist - d - 0.01, d
        obs = self._obs()
        terminated = self.sim.success
        truncated = not terminated and self.sim.actions >= self.sim.config.horizon
        return obs, float(reward), terminated, truncated, {**self._episode_info(), "collided": result.collided}
