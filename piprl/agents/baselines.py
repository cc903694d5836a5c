"""The non-learning agents on the waypoint environment: the paper's WAN and V-SLAM, and the known-target oracle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piprl.agents.exploration import explore_waypoint
from piprl.navigation.envs import WinWaypointEnv


@dataclass(frozen=True)
class WanConfig:
    """WAN (Yin et al. 2022) as piprl runs it.

    Attributes:
        lookahead_m: waypoint distance along the strongest path's AoA (WAN: 0.6 m).
        loop_radius_m, loop_age: the anti-loop rule: while following AoA, coming back within ``loop_radius_m``
            of a position from ``loop_age`` or more decisions ago counts as a loop (DESIGN.md names the rule
            but not its form; this is piprl's reading).
        explore_after_loop: decisions spent exploring after a loop before AoA is trusted again.
    """

    lookahead_m: float = 0.6
    loop_radius_m: float = 0.4
    loop_age: int = 6
    explore_after_loop: int = 3


class WanAgent:
    """Reverse AoA when the link-state estimate is LOS or first-order NLOS; frontier exploration otherwise."""

    name = "wan"

    def __init__(self, config: WanConfig = WanConfig()):
        self.config = config

    def reset(self, env: WinWaypointEnv, rng: np.random.Generator) -> None:
        self.rng, self.history, self.exploring = rng, [], 0

    def act(self, env: WinWaypointEnv, obs: np.ndarray, info: dict | None = None) -> tuple[tuple[float, float], str]:
        """The next waypoint and why."""
        sim, cfg = env.sim, self.config
        p = sim.pose_estimate
        state = int(obs[16])
        if state in (1, 2) and self.exploring == 0:
            looped = any(math.hypot(p.x_m - x, p.y_m - y) < cfg.loop_radius_m
                         for x, y in self.history[:-cfg.loop_age] if len(self.history) >= cfg.loop_age)
            if not looped:
                self.history.append((p.x_m, p.y_m))
                aoa = math.radians(float(obs[0]))
                return (p.x_m + cfg.lookahead_m * math.cos(aoa), p.y_m + cfg.lookahead_m * math.sin(aoa)), "reverse AoA"
            self.exploring, self.history = cfg.explore_after_loop, []
        self.exploring = max(0, self.exploring - 1)
        return explore_waypoint(env, self.rng), "explore"


@dataclass(frozen=True)
class DetectorConfig:
    """V-SLAM's object detector (YOLO in the paper) as a geometric model.

    The target is seen when it lies inside the camera's 90° view, in line of sight on the true map and within
    ``range_m``; a visible target is still missed with probability ``miss_probability`` per look.
    """

    range_m: float = 6.0
    fov_deg: float = 90.0
    miss_probability: float = 0.1


class VSlamAgent:
    """No radio: explore frontiers; once the detector sees the transmitter, go to it."""

    name = "vslam"

    def __init__(self, config: DetectorConfig = DetectorConfig()):
        self.config = config

    def reset(self, env: WinWaypointEnv, rng: np.random.Generator) -> None:
        self.rng, self.seen_at = rng, None

    def sees_target(self, env: WinWaypointEnv) -> bool:
        sim, cfg = env.sim, self.config
        p = sim.robot.pose
        tx, ty = sim.target_xy
        dist = math.hypot(tx - p.x_m, ty - p.y_m)
        off = (math.degrees(math.atan2(ty - p.y_m, tx - p.x_m)) - p.heading_deg + 180) % 360 - 180
        if dist > cfg.range_m or abs(off) > cfg.fov_deg / 2:
            return False
        n = max(2, int(dist / (sim.plan.resolution_m / 2)))
        xs, ys = np.linspace(p.x_m, tx, n), np.linspace(p.y_m, ty, n)
        if not sim.plan.is_free(xs, ys).all():
            return False
        return bool(self.rng.random() >= cfg.miss_probability)

    def act(self, env: WinWaypointEnv, obs: np.ndarray, info: dict | None = None) -> tuple[tuple[float, float], str]:
        sim = env.sim
        if self.seen_at is None and self.sees_target(env):
            # the detector gives the target relative to the robot; the robot places it with its pose estimate
            true, est = sim.robot.pose, sim.pose_estimate
            dx, dy, _ = true.delta_to(type(true)(*sim.target_xy, 0.0))
            tgt = est.compose(dx, dy, 0.0)
            self.seen_at = (tgt.x_m, tgt.y_m)
        if self.seen_at is not None:
            p = sim.pose_estimate
            if math.hypot(p.x_m - self.seen_at[0], p.y_m - self.seen_at[1]) > sim.config.arrive_m:
                return self.seen_at, "approach"
            self.seen_at = None  # at the estimated spot but not at the target: explore and look again
        return explore_waypoint(env, self.rng), "explore"


class OracleAgent:
    """Knows where the transmitter is and sends the Option straight there: every agent's floor (WAN's "known
    target" baseline). It does not know the map: in full mode the Option plans on the SLAM map."""

    name = "oracle"

    def reset(self, env: WinWaypointEnv, rng: np.random.Generator) -> None:
        pass

    def act(self, env: WinWaypointEnv, obs: np.ndarray, info: dict | None = None) -> tuple[tuple[float, float], str]:
        return env.sim.target_xy, "target"
