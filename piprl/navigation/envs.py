"""Gymnasium environments of the WIN task: low-level F/L/R actions, and waypoint angles executed by the Option."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from piprl.navigation.npl import npl
from piprl.navigation.simulator import Mode, SimConfig, WinSimulator
from piprl.navigation.tasks import Task, task_by_id
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.radio.features import NUM_FEATURES
from piprl.world.floorplan import FloorPlan
from piprl.world.robot import Action, wrap_deg

# bounds of the 17 features: 5 AoA, 5 AoD (deg), 5 SNR and the total (dB, -250 = missing), link state
_LOW = np.array([-180.0] * 10 + [-250.0] * 6 + [0.0], dtype=np.float32)
_HIGH = np.array([180.0] * 10 + [250.0] * 6 + [3.0], dtype=np.float32)
WIRELESS_SPACE = spaces.Box(_LOW, _HIGH, (NUM_FEATURES,), np.float32)


def _features(f: np.ndarray) -> np.ndarray:
    return np.clip(f, _LOW, _HIGH).astype(np.float32)


class _WinEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, task: str | Task = "P7", mode: Mode = "full", cache_dir: str | Path | None = None,
                 config: SimConfig | None = None, classifier=None, plan: FloorPlan | None = None):
        self.task = task_by_id(task) if isinstance(task, str) else task
        cfg = replace(config or SimConfig(), mode=mode)
        self.sim = WinSimulator(self.task, cfg, Path(cache_dir) if cache_dir else None, classifier, plan)

    def _episode_info(self) -> dict[str, Any]:
        sim = self.sim
        info: dict[str, Any] = {"success": sim.success, "actions": sim.actions, "fewest_actions": sim.fewest_actions,
                                "pose": tuple(sim.robot.pose.as_array()), "link_state": self._state}
        if sim.done:
            taken = sim.actions if sim.success else sim.config.horizon
            info["npl"] = npl(taken, sim.fewest_actions)
            info["path_xy_m"] = np.array([(p.x_m, p.y_m) for p in sim.path])
        return info


class WinWaypointEnv(_WinEnv):
    """Choose a waypoint angle; the visual-control Option drives there.

    Action: ``Discrete(36)``, index k → angle ``-170 + 10 k`` degrees in the world frame; the waypoint lies
    ``waypoint_m`` (2.5 m) along it from the pose estimate. Observation: the 17 wireless features
    (``Box(17,)``: 5 AoA and 5 AoD in degrees, 5 SNR and the total in dB with -250 for missing paths, the
    link-state estimate). Reward: ``-c``, the geodesic distance (m) on the true map from the waypoint to
    the target. Terminates on success (within 0.5 m); truncates at 1000 low-level actions. ``info`` holds
    the low-level actions of the step, how the Option ended, the values programs read
    (``program_state``) and, at the end, ``npl`` and the path.
    """

    def __init__(self, task: str | Task = "P7", mode: Mode = "full", waypoint_m: float = 2.5,
                 cache_dir: str | Path | None = None, config: SimConfig | None = None, classifier=None,
                 plan: FloorPlan | None = None):
        super().__init__(task, mode, cache_dir, config, classifier, plan)
        self.waypoint_m = waypoint_m
        self.action_space = spaces.Discrete(len(WAYPOINT_ANGLES_DEG))
        self.observation_space = WIRELESS_SPACE

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.sim.reset(self.np_random)
        feats, _, self._state = self.sim.sense()
        self._last = {"pose": self.sim.pose_estimate, "snr": float(feats[15]), "state": self._state}
        self._feats = feats
        return _features(feats), {**self._episode_info(), "program_state": self.program_state(feats, feats)}

    def waypoint(self, angle_deg: float) -> tuple[float, float]:
        p = self.sim.pose_estimate
        th = math.radians(angle_deg)
        return p.x_m + self.waypoint_m * math.cos(th), p.y_m + self.waypoint_m * math.sin(th)

    def step(self, action):
        angle = float(WAYPOINT_ANGLES_DEG[int(action)])
        return self.step_to(self.waypoint(angle), angle=angle)

    def step_to(self, waypoint_xy: tuple[float, float], angle: float | None = None):
        """Drive to any waypoint (used by symbolic policies such as reverse AoA)."""
        before = self._feats
        start = self.sim.pose_estimate
        self._last = {"pose": start, "snr": float(before[15]), "state": self._state}
        result = self.sim.drive_to(waypoint_xy)
        end = self.sim.pose_estimate
        blocked = result.reason != "success" and math.hypot(end.x_m - start.x_m, end.y_m - start.y_m) < 0.1
        cost = self.sim.distance_to_target_m(*waypoint_xy)
        feats, _, self._state = self.sim.sense()
        self._feats = feats
        info = {**self._episode_info(), "low_level_actions": [a.code for a in result.actions],
                "option_end": result.reason, "waypoint_xy_m": waypoint_xy, "cost_m": cost,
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
        clearance = self.sim.clearance_m(float(feats[0])) if feats[10] > -250 else 0.0
        return {"S": feats, "pose_estimate": p.as_array(), "last_pose_estimate": last.as_array(),
                "aoa": feats[0:5].copy(), "aod": feats[5:10].copy(), "path_snr": feats[10:15].copy(),
                "snr": float(feats[15]),
                "last_snr": float(before[15]),
                "link_state_estimate": int(feats[16]), "last_link_state_estimate": int(self._last["state"]),
                "movement_angle": float(wrap_deg(moved)), "goal_reached": self.sim.success,
                "waypoint_reached": True, "option_blocked": blocked, "aoa_clearance": clearance,
                "Pi": WAYPOINT_ANGLES_DEG.copy(), "angle": angle,
                "cost": cost, "replaced": False}


class WinLowLevelEnv(_WinEnv):
    """Drive the robot with its own actions.

    Action: ``Discrete(3)``: 0 forward 0.25 m, 1 turn left 10°, 2 turn right 10°. Observation: a dict of
    ``pose_estimate`` (``Box(3,)``: x_m, y_m, heading_deg), ``depth`` (``Box(91,)`` metres over the 90°
    view, left to right) and ``wireless`` (the 17 features). Reward: progress along the floor towards the
    target (m, geodesic on the true map) minus 0.01 per action. Terminates on success, truncates at 1000
    actions.
    """

    def __init__(self, task: str | Task = "P7", mode: Mode = "full", cache_dir: str | Path | None = None,
                 config: SimConfig | None = None, classifier=None, plan: FloorPlan | None = None):
        super().__init__(task, mode, cache_dir, config, classifier, plan)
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
        self.sim.reset(self.np_random)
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
