"""SLAM: a 2-channel occupancy map from depth scans and a pose estimate from odometry corrected by scan matching."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from piprl.checks import Range, check_ranges, positive, whole
from piprl.errors import BadValue
from piprl.world.depth import DepthSensorConfig
from piprl.world.floorplan import FloorPlan
from piprl.world.noise import ODOMETRY_NOISE
from piprl.world.raycast import integrate_scan
from piprl.world.robot import Action, Pose

MAX_MATCH_POSES = 100_000  # poses the scan matcher scores per step


@dataclass(frozen=True)
class SlamConfig:
    """Mapping and localisation settings.

    Attributes:
        hit_logodds, miss_logodds: log-odds added to a cell a ray ends in / passes through.
        clamp_logodds: log-odds are kept within ±this.
        calibrated_odometry: subtract the odometry sensor's known mean error for the action taken (the mean of
            ANS's fitted sensor model) before dead reckoning, as a calibrated wheel odometry or ANS's learned
            pose estimator does. ANS's turns shift the robot about 2 cm sideways that the raw reading does not
            report: uncalibrated, a half turn in place leaves the estimate about 0.2 m off.
        scan_matching: correct the odometry pose by matching each scan against the map built so far. Off by
            default: the grid search's steps (2.5 cm, 0.5°) are coarser than what calibrated odometry gets
            wrong per action (a few mm, under 0.1°), and matching new geometry against a half-built map pulls
            the estimate towards what it has seen (``benchmarks/slam_error.py`` measures both).
        search_xy_m, step_xy_m: translation window and step of the correlative scan matcher.
        search_deg, step_deg: rotation window and step.
        sigma_m: spread of the likelihood field the scan is scored on.
        odometry_sigma_m, odometry_sigma_deg: spread of the prior that keeps the estimate near odometry.
        min_points: scans with fewer range returns are not matched.
        min_gain: a correction must raise the mean per-point log-likelihood by this much.
        obstacle_logodds: a cell is an obstacle above this log-odds (0.85 is one hit, 1.7 two).
        collision_logodds: log-odds a collision adds to the cells it marks: strong evidence, yet rays that later
            pass through a wrongly marked cell (the pose estimate was off) clear it again.
        known_map: the robot is given the building's map: SLAM's map starts as the true floor plan, every cell
            explored and as certain as the map ever gets (``±clamp_logodds``), and scans go on updating it.
            The pose is still estimated. Separates what exploring an unknown building costs from what the
            Option and the pose estimate cost (``benchmarks/oracle_npl.py --known-map both``).
    """

    hit_logodds: float = 0.85
    miss_logodds: float = -0.4
    clamp_logodds: float = 6.0
    calibrated_odometry: bool = True
    scan_matching: bool = False
    search_xy_m: float = 0.075
    step_xy_m: float = 0.025
    search_deg: float = 3.0
    step_deg: float = 0.5
    sigma_m: float = 0.05
    odometry_sigma_m: float = 0.02
    odometry_sigma_deg: float = 1.0
    min_points: int = 15
    min_gain: float = 0.03
    obstacle_logodds: float = 0.0
    collision_logodds: float = 2.0
    known_map: bool = False

    RANGES: ClassVar[dict[str, Range]] = {
        "hit_logodds": positive(50), "miss_logodds": Range(-50, 0, high_open=True), "clamp_logodds": positive(100),
        "search_xy_m": Range(0, 1), "step_xy_m": positive(1, why="the matcher window is also capped at 100,000 poses"),
        "search_deg": Range(0, 45), "step_deg": positive(45),
        "sigma_m": positive(10), "odometry_sigma_m": positive(10), "odometry_sigma_deg": positive(180),
        "min_points": whole(0, 100_000), "min_gain": Range(0, 100), "obstacle_logodds": Range(-100, 100),
        "collision_logodds": Range(0, 100)}

    def __post_init__(self):
        check_ranges(self, self.RANGES)
        # the scan matcher scores every pose of its window: keep the window's poses countable
        poses = (2 * self.search_xy_m / self.step_xy_m + 1) ** 2 * (2 * self.search_deg / self.step_deg + 1)
        if poses > MAX_MATCH_POSES:
            raise BadValue(f"SlamConfig.step_xy_m: the scan matcher's window (search_xy_m, step_xy_m, search_deg, "
                             f"step_deg) holds {poses:,.0f} poses; at most {MAX_MATCH_POSES:,}")


# the odometry sensor's mean error per action: what calibration removes (the random part stays)
_ODOMETRY_BIAS = {a: ODOMETRY_NOISE[a.code].mean for a in Action}


class Slam:
    """Builds the map ``m_t`` (obstacle and explored probability, 5 cm cells) and the pose estimate ``p̂_t``.

    The map shares the floor plan's frame and size (the robot knows its start pose, as ANS assumes); the
    floor plan's cells are never read (a map given in advance comes as ``known_obstacles``). Each
    :meth:`update` composes the (calibrated) odometry reading with the last estimate, optionally refines it by
    correlative scan matching (a grid search over a small pose window maximising the scan's robust
    log-likelihood on the current map plus a Gaussian prior around the odometry), then ray-casts the scan
    into the map.
    """

    def __init__(self, plan: FloorPlan, start: Pose, depth: DepthSensorConfig = DepthSensorConfig(),
                 config: SlamConfig = SlamConfig(), known_obstacles: np.ndarray | None = None):
        self.frame, self.depth, self.config = plan, depth, config
        self.logodds = np.zeros(plan.shape, dtype=np.float32)
        self.explored = np.zeros(plan.shape, dtype=bool)
        self.changed = np.zeros(0, dtype=np.int64)  # cells the last scan turned obstacle or free (flat indices)
        self._mark = np.zeros(plan.shape, dtype=np.uint8)  # scratch for integrate (zeros between calls)
        self.pose = start
        res = plan.resolution_m
        self._ray_steps = np.arange(0.0, depth.max_range_m, res / 2)  # (K,)
        n = round(config.search_xy_m / config.step_xy_m)
        m = round(config.search_deg / config.step_deg)
        self._rotations_deg = np.arange(-m, m + 1) * config.step_deg  # (R,)
        tx, ty = np.meshgrid(np.arange(-n, n + 1) * config.step_xy_m, np.arange(-n, n + 1) * config.step_xy_m,
                             indexing="ij")
        self._shifts_m = np.c_[tx.ravel(), ty.ravel()]  # (T, 2)
        # the likelihood field of the distance to the nearest obstacle cell (cell centres), kept current cell by
        # cell: per squared distance up to 3 sigma, how many obstacle cells lie that far (farther, a point only
        # meets the robust floor, log 0.1)
        k = max(1, round(3 * config.sigma_m / res))
        yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
        d2 = (yy**2 + xx**2).ravel()
        self._levels = [np.c_[yy.ravel()[d2 == v], xx.ravel()[d2 == v]] for v in np.unique(d2[d2 <= k * k])]
        self._level_field = np.log(0.1 + np.exp(-0.5 * np.unique(d2[d2 <= k * k]) * res**2 / config.sigma_m**2))
        self._k = k
        padded = (plan.shape[0] + 2 * k, plan.shape[1] + 2 * k)
        self._ring_counts = np.zeros((len(self._levels), *padded), dtype=np.int16)
        self._field = np.full(padded, np.log(0.1))
        self._obstacles = 0
        if known_obstacles is not None:  # (H, W) bool: the map the robot is given before it moves
            known = np.asarray(known_obstacles, dtype=bool)
            if known.shape != plan.shape:
                raise ValueError(f"Slam: known_obstacles has shape {known.shape}, the map {plan.shape}")
            self.logodds[:] = np.where(known, config.clamp_logodds, -config.clamp_logodds)
            self.explored[:] = True
            if config.scan_matching:
                cells = np.flatnonzero(known)
                self._update_field(cells, np.ones(len(cells), dtype=bool))

    # ---------------------------------------------------------------------------------- map
    @property
    def obstacle_probability(self) -> np.ndarray:
        return 1.0 / (1.0 + np.exp(-self.logodds))

    def obstacle_map(self) -> np.ndarray:
        """``(H, W)`` bool: cells whose log-odds of being occupied exceed ``obstacle_logodds``."""
        return self.logodds > self.config.obstacle_logodds

    def as_channels(self) -> np.ndarray:
        """``(2, H, W)`` float32: obstacle probability, explored (0/1)."""
        return np.stack([self.obstacle_probability, self.explored.astype(np.float32)]).astype(np.float32)

    def integrate(self, pose: Pose, scan_m: np.ndarray) -> None:
        """Ray-cast one depth scan taken at ``pose`` into the map."""
        cfg = self.config
        ang = np.radians(pose.heading_deg + self.depth.ray_offsets_deg)
        f32 = np.float32
        self.changed = integrate_scan(  # flat indices of cells that turned obstacle or free
            self.logodds, self.explored, self._mark, *self.frame.grid_frame, float(pose.x_m), float(pose.y_m),
            np.cos(ang), np.sin(ang), self._ray_steps, np.asarray(scan_m, dtype=np.float64),
            float(self.depth.max_range_m), f32(cfg.miss_logodds), f32(cfg.hit_logodds), f32(cfg.clamp_logodds),
            f32(cfg.obstacle_logodds))
        if len(self.changed) and self.config.scan_matching:
            self._update_field(self.changed, self.logodds.flat[self.changed] > cfg.obstacle_logodds)

    def mark(self, cells: np.ndarray) -> None:
        """Add collision evidence to the flat-indexed ``cells`` (after a blocked move); they join ``changed``."""
        cfg = self.config
        cells = np.unique(np.asarray(cells, dtype=np.int64))
        if not len(cells):
            return
        was = self.logodds.flat[cells] > cfg.obstacle_logodds
        self.logodds.flat[cells] = np.minimum(self.logodds.flat[cells] + cfg.collision_logodds, cfg.clamp_logodds)
        self.explored.flat[cells] = True
        flipped = cells[~was & (self.logodds.flat[cells] > cfg.obstacle_logodds)]
        if len(flipped):
            if self.config.scan_matching:
                self._update_field(flipped, np.ones(len(flipped), dtype=bool))
            self.changed = np.union1d(self.changed, flipped)

    def _update_field(self, cells: np.ndarray, now_obstacle: np.ndarray) -> None:
        """Account for ``cells`` (flat indices) that turned obstacle (True) or free in the likelihood field."""
        sign = np.where(now_obstacle, 1, -1).astype(np.int16)
        self._obstacles += int(sign.sum())
        r, c = np.divmod(cells, self.frame.shape[1])
        k, w = self._k, self.frame.shape[1] + 2 * self._k
        touched = []
        for counts, offsets in zip(self._ring_counts, self._levels, strict=True):
            idx = ((r[:, None] + k + offsets[None, :, 0]) * w + (c[:, None] + k + offsets[None, :, 1])).ravel()
            np.add.at(counts.ravel(), idx, np.repeat(sign, len(offsets)))
            touched.append(idx)
        touched = np.unique(np.concatenate(touched))
        has = self._ring_counts.reshape(len(self._levels), -1)[:, touched] > 0  # (levels, cells), nearest first
        self._field.ravel()[touched] = np.where(has.any(axis=0), self._level_field[np.argmax(has, axis=0)], np.log(0.1))

    # ----------------------------------------------------------------------------- localise
    def match(self, predicted: Pose, scan_m: np.ndarray) -> Pose:
        """The pose near ``predicted`` where the scan's end points best fit the current map.

        A grid search over rotations × shifts; each end point scores ``log(0.1 + exp(-d² / 2 sigma²))`` with ``d``
        its distance to the nearest mapped obstacle cell: a point far from any mapped obstacle (new geometry)
        costs little. A Gaussian prior keeps the pose near odometry. Needs ``scan_matching`` on: the likelihood
        field is kept current only then.
        """
        cfg = self.config
        if not cfg.scan_matching:
            raise ValueError("Slam.match needs SlamConfig(scan_matching=True): only then is its likelihood field kept")
        hit = np.asarray(scan_m) < self.depth.max_range_m - 1e-6
        if hit.sum() < cfg.min_points or self._obstacles <= 0:
            return predicted
        res, (ox, oy), k = self.frame.resolution_m, self.frame.origin_m, self._k
        rel = np.radians(self.depth.ray_offsets_deg[hit])
        rng = np.asarray(scan_m)[hit]
        th = np.radians(predicted.heading_deg + self._rotations_deg)[:, None] + rel[None, :]  # (R, P)
        ex, ey = np.cos(th) * rng, np.sin(th) * rng
        cx = (predicted.x_m - ox + self._shifts_m[:, 0])[None, :, None] + ex[:, None, :]  # (R, T, P)
        cy = (oy - predicted.y_m - self._shifts_m[:, 1])[None, :, None] - ey[:, None, :]
        cols = np.clip(np.rint(cx / res).astype(int) + k, 0, self._field.shape[1] - 1)
        rows = np.clip(np.rint(cy / res).astype(int) + k, 0, self._field.shape[0] - 1)
        fit = self._field[rows, cols].sum(axis=2)  # (R, T)
        # the odometry reading is evidence too: a Gaussian prior on the correction
        prior = -0.5 * ((self._shifts_m**2).sum(axis=1)[None, :] / cfg.odometry_sigma_m**2
                        + self._rotations_deg[:, None] ** 2 / cfg.odometry_sigma_deg**2)
        best_r, best_t = np.unravel_index(int(np.argmax(fit + prior)), fit.shape)
        centre = fit[len(self._rotations_deg) // 2, len(self._shifts_m) // 2]  # no correction
        if (fit[best_r, best_t] - centre) / len(rng) < cfg.min_gain:
            return predicted  # the map does not clearly prefer another pose (aliasing, sparse geometry)
        dx, dy = self._shifts_m[best_t]
        return Pose(predicted.x_m + dx, predicted.y_m + dy, predicted.heading_deg + self._rotations_deg[best_r])

    def update(self, odometry: tuple[float, float, float], scan_m: np.ndarray, action: Action | None = None) -> Pose:
        """Dead-reckon with ``odometry`` (body-frame dx_m, dy_m, dtheta_deg) of ``action`` (calibrated when
        given), correct, map; return the estimate."""
        if action is not None and self.config.calibrated_odometry:
            odometry = tuple(np.asarray(odometry, dtype=float) - _ODOMETRY_BIAS[Action(action)])
        predicted = self.pose.compose(*odometry)
        pose = self.match(predicted, scan_m) if self.config.scan_matching else predicted
        self.pose = Pose(pose.x_m, pose.y_m, (pose.heading_deg + 180.0) % 360.0 - 180.0)
        self.integrate(self.pose, scan_m)
        return self.pose


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """Position error (m) and absolute heading error (deg) between two poses."""
    return math.hypot(a.x_m - b.x_m, a.y_m - b.y_m), abs((a.heading_deg - b.heading_deg + 180) % 360 - 180)
