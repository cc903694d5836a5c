"""SLAM: a 2-channel occupancy map from depth scans and a pose estimate from odometry corrected by scan matching."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from piprl.world.depth import DepthSensorConfig
from piprl.world.floorplan import FloorPlan
from piprl.world.robot import Pose


@dataclass(frozen=True)
class SlamConfig:
    """Mapping and localisation settings.

    Attributes:
        hit_logodds, miss_logodds: log-odds added to a cell a ray ends in / passes through.
        clamp_logodds: log-odds are kept within ±this.
        scan_matching: correct the odometry pose by matching each scan against the map built so far.
        search_xy_m, step_xy_m: translation window and step of the correlative scan matcher.
        search_deg, step_deg: rotation window and step.
        sigma_m: spread of the likelihood field the scan is scored on.
        odometry_sigma_m, odometry_sigma_deg: spread of the prior that keeps the estimate near odometry.
        window_m: the likelihood field is computed within this distance of the robot.
        min_points: scans with fewer range returns are not matched.
        min_gain: a correction must raise the mean per-point log-likelihood by this much.
    """

    hit_logodds: float = 0.85
    miss_logodds: float = -0.4
    clamp_logodds: float = 6.0
    scan_matching: bool = True
    search_xy_m: float = 0.075
    step_xy_m: float = 0.025
    search_deg: float = 3.0
    step_deg: float = 1.0
    sigma_m: float = 0.05
    odometry_sigma_m: float = 0.02
    odometry_sigma_deg: float = 1.0
    window_m: float = 4.0
    min_points: int = 15
    min_gain: float = 0.03


class Slam:
    """Builds the map ``m_t`` (obstacle and explored probability, 5 cm cells) and the pose estimate ``p̂_t``.

    The map shares the floor plan's frame and size (the robot knows its start pose, as ANS assumes); the
    floor plan's cells are never read. Each :meth:`update` composes the odometry reading with the last
    estimate, refines it by correlative scan matching (a grid search over a small pose window maximising
    the scan's robust log-likelihood on the current map plus a Gaussian prior around the odometry), then
    ray-casts the scan into the map.
    """

    def __init__(self, plan: FloorPlan, start: Pose, depth: DepthSensorConfig = DepthSensorConfig(),
                 config: SlamConfig = SlamConfig()):
        self.frame, self.depth, self.config = plan, depth, config
        self.logodds = np.zeros(plan.shape, dtype=np.float32)
        self.explored = np.zeros(plan.shape, dtype=bool)
        self.pose = start
        res = plan.resolution_m
        self._ray_steps = np.arange(0.0, depth.max_range_m, res / 2)  # (K,)
        n = round(config.search_xy_m / config.step_xy_m)
        m = round(config.search_deg / config.step_deg)
        dx, dy, dth = np.meshgrid(np.arange(-n, n + 1) * config.step_xy_m, np.arange(-n, n + 1) * config.step_xy_m,
                                  np.arange(-m, m + 1) * config.step_deg, indexing="ij")
        self._candidates = np.c_[dx.ravel(), dy.ravel(), dth.ravel()]

    # ---------------------------------------------------------------------------------- map
    @property
    def obstacle_probability(self) -> np.ndarray:
        return 1.0 / (1.0 + np.exp(-self.logodds))

    def obstacle_map(self) -> np.ndarray:
        """``(H, W)`` bool: cells more likely occupied than not."""
        return self.logodds > 0

    def as_channels(self) -> np.ndarray:
        """``(2, H, W)`` float32: obstacle probability, explored (0/1)."""
        return np.stack([self.obstacle_probability, self.explored.astype(np.float32)]).astype(np.float32)

    def integrate(self, pose: Pose, scan_m: np.ndarray) -> None:
        """Ray-cast one depth scan taken at ``pose`` into the map."""
        cfg = self.config
        ang = np.radians(pose.heading_deg + self.depth.ray_offsets_deg)
        steps = self._ray_steps
        r = np.asarray(scan_m)[:, None]
        xs = pose.x_m + np.cos(ang)[:, None] * steps[None, :]
        ys = pose.y_m + np.sin(ang)[:, None] * steps[None, :]
        rows, cols = self.frame.world_to_cell(xs, ys)
        ok = self.frame.inside(rows, cols)
        free = ok & (steps[None, :] < r - self.frame.resolution_m / 2)
        fr, fc = rows[free], cols[free]
        cells = np.unique(fr * self.frame.shape[1] + fc)
        self.explored.flat[cells] = True
        self.logodds.flat[cells] += cfg.miss_logodds
        hit = np.asarray(scan_m) < self.depth.max_range_m - 1e-6
        hx = pose.x_m + np.cos(ang[hit]) * r[hit, 0]
        hy = pose.y_m + np.sin(ang[hit]) * r[hit, 0]
        hr, hc = self.frame.world_to_cell(hx, hy)
        inside = self.frame.inside(hr, hc)
        hcells = np.unique(hr[inside] * self.frame.shape[1] + hc[inside])
        self.logodds.flat[hcells] += cfg.hit_logodds - cfg.miss_logodds * 0  # a hit outweighs passing rays
        self.explored.flat[hcells] = True
        np.clip(self.logodds, -cfg.clamp_logodds, cfg.clamp_logodds, out=self.logodds)

    # ----------------------------------------------------------------------------- localise
    def match(self, predicted: Pose, scan_m: np.ndarray) -> Pose:
        """The pose near ``predicted`` where the scan's end points best fit the current map."""
        cfg = self.config
        hit = np.asarray(scan_m) < self.depth.max_range_m - 1e-6
        if hit.sum() < cfg.min_points or not self.obstacle_map().any():
            return predicted
        res = self.frame.resolution_m
        r0, c0 = self.frame.world_to_cell(predicted.x_m, predicted.y_m)
        k = int(cfg.window_m / res)
        h, w = self.frame.shape
        rs, cs = slice(max(0, r0 - k), min(h, r0 + k)), slice(max(0, c0 - k), min(w, c0 + k))
        occ = self.obstacle_map()[rs, cs]
        if not occ.any():
            return predicted
        dist = ndimage.distance_transform_edt(~occ) * res
        # robust per-point log-likelihood: a point far from any mapped obstacle (new geometry) costs little
        field = np.log(0.1 + np.exp(-0.5 * (dist / cfg.sigma_m) ** 2))
        rel = np.radians(self.depth.ray_offsets_deg[hit])
        rng = np.asarray(scan_m)[hit]
        cand = self._candidates
        th = np.radians(predicted.heading_deg + cand[:, 2])[:, None] + rel[None, :]  # (C, P)
        bx = predicted.x_m + cand[:, 0:1] + np.cos(th) * rng[None, :]
        by = predicted.y_m + cand[:, 1:2] + np.sin(th) * rng[None, :]
        rows, cols = self.frame.world_to_cell(bx, by)
        rows, cols = rows - rs.start, cols - cs.start
        ok = (rows >= 0) & (rows < field.shape[0]) & (cols >= 0) & (cols < field.shape[1])
        fit = np.where(ok, field[np.clip(rows, 0, field.shape[0] - 1), np.clip(cols, 0, field.shape[1] - 1)],
                       np.log(0.1)).sum(axis=1)
        # the odometry reading is evidence too: a Gaussian prior on the correction
        prior = -0.5 * ((cand[:, 0] ** 2 + cand[:, 1] ** 2) / cfg.odometry_sigma_m**2
                        + cand[:, 2] ** 2 / cfg.odometry_sigma_deg**2)
        best = int(np.argmax(fit + prior))
        centre = len(cand) // 2  # no correction
        if (fit[best] - fit[centre]) / len(rng) < cfg.min_gain:
            return predicted  # the map does not clearly prefer another pose (aliasing, sparse geometry)
        dx, dy, dth = cand[best]
        return Pose(predicted.x_m + dx, predicted.y_m + dy, predicted.heading_deg + dth)

    def update(self, odometry: tuple[float, float, float], scan_m: np.ndarray) -> Pose:
        """Dead-reckon with ``odometry`` (body-frame dx_m, dy_m, dtheta_deg), correct, map; return the estimate."""
        predicted = self.pose.compose(*odometry)
        pose = self.match(predicted, scan_m) if self.config.scan_matching else predicted
        self.pose = Pose(pose.x_m, pose.y_m, (pose.heading_deg + 180.0) % 360.0 - 180.0)
        self.integrate(self.pose, scan_m)
        return self.pose


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """Position error (m) and absolute heading error (deg) between two poses."""
    return math.hypot(a.x_m - b.x_m, a.y_m - b.y_m), abs((a.heading_deg - b.heading_deg + 180) % 360 - 180)
