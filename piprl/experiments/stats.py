"""Confidence intervals for NPL: bootstrap over targets, paired when two agents ran the same targets."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Interval:
    """An estimate with its 95 % bootstrap interval (percentile method over targets)."""

    estimate: float
    low: float
    high: float
    n: int  # targets

    def __str__(self) -> str:
        return f"{self.estimate:.2f} [{self.low:.2f}, {self.high:.2f}]"


def per_target_means(npl_by_episode: Mapping[str, list[float]]) -> dict[str, float]:
    """Each target's mean NPL over its repeats: the unit the bootstrap resamples (episodes of one target
    are not independent draws of the agent's quality, targets are). Targets and repeats are taken in sorted
    order, so the figures do not depend on the order in which parallel jobs finished (to the last bit)."""
    return {t: float(np.mean(sorted(v))) for t, v in sorted(npl_by_episode.items()) if len(v)}


def mean_interval(values: Mapping[str, float], seed: int = 0, resamples: int = 9999) -> Interval:
    """The mean over targets and its 95 % interval (targets in sorted order, as the resampling draws them)."""
    x = np.array([values[t] for t in sorted(values)], dtype=float)
    if len(x) < 2:
        m = float(x.mean()) if len(x) else float("nan")
        return Interval(m, m, m, len(x))
    res = stats.bootstrap((x,), np.mean, n_resamples=resamples, confidence_level=0.95, method="percentile",
                          rng=np.random.default_rng(seed))
    return Interval(float(x.mean()), float(res.confidence_interval.low), float(res.confidence_interval.high), len(x))


def difference_interval(a: Mapping[str, float], b: Mapping[str, float], ratio: float = 1.0, seed: int = 0,
                        resamples: int = 9999) -> Interval:
    """``mean(a) − ratio · mean(b)`` over the targets both have, resampling targets in pairs; an interval
    wholly below 0 says ``a < ratio · b`` at 95 %."""
    common = sorted(set(a) & set(b))
    x = np.array([a[t] for t in common], dtype=float)
    y = np.array([b[t] for t in common], dtype=float)
    d = float(x.mean() - ratio * y.mean()) if common else float("nan")
    if len(common) < 2:
        return Interval(d, d, d, len(common))

    def statistic(u, v, axis=-1):
        return np.mean(u, axis=axis) - ratio * np.mean(v, axis=axis)

    res = stats.bootstrap((x, y), statistic, paired=True, vectorized=True, n_resamples=resamples,
                          confidence_level=0.95, method="percentile", rng=np.random.default_rng(seed))
    return Interval(d, float(res.confidence_interval.low), float(res.confidence_interval.high), len(common))
