"""The LoCoBot-fitted actuation and odometry noise of Active Neural SLAM, as Gaussian mixtures."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class GaussianMixture:
    """A mixture of axis-aligned Gaussians over ``(dx_m, dy_m, dtheta_deg)`` in the robot's body frame.

    Attributes:
        weights: ``(K,)`` component probabilities (sum to 1).
        means: ``(K, 3)`` component means.
        stds: ``(K, 3)`` component standard deviations.
    """

    weights: tuple[float, ...]
    means: tuple[tuple[float, float, float], ...]
    stds: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        if not np.isclose(sum(self.weights), 1.0, atol=1e-3):
            raise ValueError(f"mixture weights must sum to 1, got {sum(self.weights)}")

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One draw, shape ``(3,)``."""
        cdf, means, stds = self._arrays
        # what rng.choice(K, p=weights) draws (one uniform against the cumulative weights), without its checks
        k = int(cdf.searchsorted(rng.random(), side="right"))
        return rng.normal(means[k], stds[k])

    @cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cumulative weights ``(K,)`` normalised as ``Generator.choice`` normalises them, means and stds."""
        cdf = (np.asarray(self.weights) / sum(self.weights)).cumsum()
        cdf /= cdf[-1]
        return cdf, np.asarray(self.means, dtype=float), np.asarray(self.stds, dtype=float)

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.weights) @ np.asarray(self.means)

    def mirrored(self) -> GaussianMixture:
        """The same mixture seen in a frame whose y axis and angles are flipped."""
        flip = np.array([1.0, -1.0, -1.0])
        return GaussianMixture(
            self.weights, tuple(tuple(float(v) for v in np.asarray(m) * flip) for m in self.means), self.stds
        )


def _wrap180(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


# Active Neural SLAM's fitted models (DESIGN.md), written in ANS's own frame. ANS reports a left turn as
# -11.2 deg with a -2 cm sideways shift, so its y axis and angles run clockwise; piprl's run
# counter-clockwise (heading from +x, y up). ``ANS_*`` below are converted once with ``mirrored()``.
_ANS_ACTUATION = {
    "F": GaussianMixture((0.5796, 0.4204), ((0.24499, 0.00221, 0.01246), (0.24652, 0.00181, 0.00472)),
                         ((0.00371, 0.00259, 0.00568), (0.00334, 0.00261, 0.00616))),
    "L": GaussianMixture((0.5685, 0.4315),
                         ((-0.00152, -0.02006, _wrap180(348.484)), (-0.00156, -0.01903, _wrap180(349.071))),
                         ((0.00191, 0.00155, 0.324), (0.00212, 0.00139, 0.265))),
    "R": GaussianMixture((1.0,), ((-0.00078, 0.01947, 11.090),), ((0.00229, 0.00153, 0.484),)),
}
_ANS_ODOMETRY = {
    "F": GaussianMixture((0.8448, 0.1552), ((0.00101, -0.00108, 6e-5), (0.00378, 5e-5, -0.00057)),
                         ((0.00247, 0.00228, 0.0022), (0.0029, 0.00222, 0.00236))),
    "L": GaussianMixture((1.0,), ((0.00200, 0.01957, 0.1981),), ((0.00144, 0.00156, 0.0836),)),
    "R": GaussianMixture((0.5605, 0.4395), ((0.00169, -0.01929, -0.0392), (0.00229, -0.01952, 0.0677)),
                         ((0.00143, 0.00163, 0.0665), (0.00149, 0.00137, 0.0615))),
}

#: Actual motion per action (body frame, piprl's counter-clockwise convention): what the robot does.
ACTUATION_NOISE: dict[str, GaussianMixture] = {k: m.mirrored() for k, m in _ANS_ACTUATION.items()}
#: Error added to the true motion in the odometry reading (body frame), per action.
ODOMETRY_NOISE: dict[str, GaussianMixture] = {k: m.mirrored() for k, m in _ANS_ODOMETRY.items()}
