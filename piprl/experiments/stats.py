"""Confidence intervals for NPL: bootstrap over targets, paired when two agents ran the same targets."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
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


def runs_difference_interval(runs: np.ndarray, reference: np.ndarray, seed: int = 0, resamples: int = 9999,
                             ratio: float = 1.0) -> Interval:
    """``mean(runs) − ratio · mean(reference)`` with a two-level 95 % interval: training runs, then targets.

    ``runs`` is ``(R, T)``, R training runs of one agent × T targets (each a mean over its repeats);
    ``reference`` is ``(Q, T)`` on the same targets (Q = 1 for an agent that trains nothing). Each resample draws
    R and Q runs and T targets with replacement, the same targets on both sides, so the interval holds the
    spread between training seeds as well as between targets; with one run a side it is the paired bootstrap
    over targets. An interval wholly below 0 says the agent's NPL is lower at 95 %.
    """
    runs, reference = np.asarray(runs, dtype=float), np.asarray(reference, dtype=float)
    if runs.ndim != 2 or reference.ndim != 2 or runs.shape[1] != reference.shape[1]:
        raise ValueError(f"runs {runs.shape} and reference {reference.shape} must be (runs, targets) on the same "
                         "targets")
    (r, t), q = runs.shape, len(reference)
    d = float(runs.mean() - ratio * reference.mean())
    if t < 2:
        return Interval(d, d, d, t)
    rng = np.random.default_rng(seed)
    bounds = np.repeat([r, q, t], [r, q, t])  # one resample: R runs, Q reference runs, T targets
    draws = []
    for start in range(0, resamples, 1000):  # in blocks, so that many runs and targets stay within memory
        idx = rng.integers(0, np.broadcast_to(bounds, (min(1000, resamples - start), r + q + t)))
        rows, refs, cols = idx[:, :r], idx[:, r:r + q], idx[:, r + q:]
        draws.append(runs[rows[:, :, None], cols[:, None, :]].mean(axis=(1, 2))
                     - ratio * reference[refs[:, :, None], cols[:, None, :]].mean(axis=(1, 2)))
    low, high = np.percentile(np.concatenate(draws), [2.5, 97.5])
    return Interval(d, float(low), float(high), t)


def runs_interval(runs: Sequence[Mapping[str, float]], reference: Sequence[Mapping[str, float]], ratio: float = 1.0,
                  seed: int = 0, resamples: int = 9999) -> Interval | None:
    """``mean(runs) − ratio · mean(reference)`` over the targets every run of both sides holds, each run a
    ``{target: NPL}``: with one run a side the paired bootstrap over targets (:func:`difference_interval`), with
    more the two-level one (:func:`runs_difference_interval`); None when the runs share no target."""
    if not runs or not reference:
        return None
    common = sorted(set.intersection(*(set(m) for m in (*runs, *reference))))
    if not common:
        return None
    if len(runs) == len(reference) == 1:
        return difference_interval(runs[0], reference[0], ratio, seed, resamples)
    return runs_difference_interval(np.array([[m[t] for t in common] for m in runs]),
                                    np.array([[m[t] for t in common] for m in reference]), seed, resamples, ratio)
