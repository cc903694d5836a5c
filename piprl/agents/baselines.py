"""The non-learning agents on the Option environment: the paper's WAN and V-SLAM, and the known-target oracle.

Every agent sees only what :class:`~piprl.navigation.envs.WinOptionEnv` gives it (the observation and
``info``) and answers with one of its actions: ``(ANGLE, k)``, ``(WAYPOINT, [x_m, y_m])`` or ``(EXPLORE, 0)``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from piprl.navigation.envs import EXPLORE, WAYPOINT
from piprl.radio.features import AOA, LINK_STATE


@dataclass(frozen=True)
class WanConfig:
    """WAN (Yin et al. 2022) as its navigation code runs it (nyu-wireless/mmwRobotNav,
    ``navigation/code/2_aoa_when_los_or_first-order_nlos.py``).

    Attributes:
        lookahead_m: the goal lies this far along the strongest path's AoA (12 cells of 5 cm).
        replan_actions: the goal is set again every this many low-level actions (WAN's global step; its README
            suggests 10–20), wherever the robot got to; ``None`` sets it again only when the Option ends
            (piprl's first reading: arrival, a blocked way or 40 actions).
        visit_limit: the anti-loop rule: standing in a cell (``cell_m``) of the pose estimate for the
            ``visit_limit``-th time hands over to exploration.
        explore_first, explore_growth: the first hand-over lasts ``explore_first`` goals (WAN: 2 + 3), each
            later one ``explore_growth`` more (8, 11, …).
        loop_radius_m, loop_age, explore_after_loop: the earlier anti-loop rule, for ``replan_actions=None``:
            coming back within ``loop_radius_m`` of a position from ``loop_age`` or more reverse-AoA goals ago
            hands over to exploration for ``explore_after_loop`` goals.
    """

    lookahead_m: float = 0.6
    replan_actions: int | None = 15
    visit_limit: int = 15
    cell_m: float = 0.05
    explore_first: int = 5
    explore_growth: int = 3
    loop_radius_m: float = 0.4
    loop_age: int = 6
    explore_after_loop: int = 3


class WanAgent:
    """Reverse AoA when the link-state estimate is LOS or first-order NLOS; frontier exploration otherwise
    (outage and higher-order NLOS), and for a while after the robot is caught in a loop."""

    def __init__(self, config: WanConfig = WanConfig()):
        self.config = config
        self.name = "wan" if config.replan_actions is not None else "wan-arrival"
        self.reset_options = {"option_actions": config.replan_actions} if config.replan_actions else {}

    def reset(self, rng: np.random.Generator) -> None:
        self.visits: Counter = Counter()
        self.history: list[tuple[float, float]] = []
        self.exploring, self.next_spell = 0, self.config.explore_first

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]:
        cfg = self.config
        x, y, _ = info["program_state"]["pose_estimate"]
        if cfg.replan_actions is not None:
            self._count_visits(info["path_estimate_m"])
        if self.exploring == 0 and int(obs[LINK_STATE]) in (1, 2):
            if cfg.replan_actions is not None or not self._looped(x, y):
                aoa = math.radians(float(obs[AOA][0]))
                return (WAYPOINT, np.array([x + cfg.lookahead_m * math.cos(aoa), y + cfg.lookahead_m * math.sin(aoa)])
                        ), "reverse AoA"
            self.exploring, self.history = cfg.explore_after_loop, []
        self.exploring = max(0, self.exploring - 1)
        return (EXPLORE, 0), "explore"

    def _count_visits(self, path_xy: np.ndarray) -> None:
        for px, py in path_xy:
            cell = (round(px / self.config.cell_m), round(py / self.config.cell_m))
            self.visits[cell] += 1
            if self.exploring == 0 and self.visits[cell] >= self.config.visit_limit:
                self.visits[cell] -= 1
                self.exploring = self.next_spell
                self.next_spell += self.config.explore_growth

    def _looped(self, x: float, y: float) -> bool:
        cfg = self.config
        looped = len(self.history) >= cfg.loop_age and any(
            math.hypot(x - hx, y - hy) < cfg.loop_radius_m for hx, hy in self.history[:-cfg.loop_age])
        if not looped:
            self.history.append((x, y))
        return looped


class VSlamAgent:
    """No radio: explore frontiers; once the camera's detector sees the transmitter, go to it.

    The detection (``info["detection"]``, from :class:`~piprl.perception.detector.Detector`) is relative to
    the robot; the agent places it with its pose estimate, so its localisation error carries into the
    approach. At the estimated spot without having found the target it explores and looks again.
    """

    name = "vslam"

    def __init__(self, arrive_m: float = 0.25):
        self.arrive_m = arrive_m

    def reset(self, rng: np.random.Generator) -> None:
        self.seen_at: tuple[float, float] | None = None

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]:
        x, y, heading = info["program_state"]["pose_estimate"]
        seen = info.get("detection")
        if self.seen_at is None and seen is not None:
            forward, left = seen
            th = math.radians(heading)
            self.seen_at = (x + forward * math.cos(th) - left * math.sin(th),
                            y + forward * math.sin(th) + left * math.cos(th))
        if self.seen_at is not None:
            if math.hypot(x - self.seen_at[0], y - self.seen_at[1]) > self.arrive_m:
                return (WAYPOINT, np.array(self.seen_at)), "approach"
            self.seen_at = None
        return (EXPLORE, 0), "explore"


class OracleAgent:
    """Knows where the transmitter is and sends the Option straight there: every agent's floor (WAN's "known
    target" baseline). It does not know the map: in full mode the Option plans on the SLAM map."""

    name = "oracle"
    reset_options = {"reveal_target": True}  # noqa: RUF012 - read, never changed
    # settings that change only the link-state estimate, which the oracle never reads (nor do they draw on the
    # episode's random numbers): its episodes serve an agent evaluated under other values (--oracle-from)
    ignores_settings = ("classifier", "link_state_bias")

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]:
        return (WAYPOINT, np.asarray(info["target_xy_m"], dtype=float)), "target"
