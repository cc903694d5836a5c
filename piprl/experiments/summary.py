"""What an agent's evaluation episodes come to: NPL per target and class, class means with intervals (and their bar
chart), and the verdict of an ordering between two agents."""

from __future__ import annotations

from dataclasses import asdict

from piprl.experiments.classes import CLASSES, report_class
from piprl.experiments.stats import Interval, mean_interval, per_target_means


def npl_by_target(episodes, key: str = "npl") -> dict[str, dict[str, list[float]]]:
    """class (:func:`report_class`) -> task -> NPL (or ``key``: ``oracle_npl``) of each repeat; episodes
    without it are left out."""
    out: dict[str, dict[str, list[float]]] = {c: {} for c in CLASSES}
    for e in episodes:
        v = getattr(e, key)
        if v is not None:
            out[report_class(e.link_state)].setdefault(e.task, []).append(float(v))
    return out


def evaluation_figures(episodes) -> dict:
    """One evaluation's figures: episodes and successes, the per-map table (:func:`~piprl.experiments.evaluate.
    summarise`), each target's mean NPL by class (raw and over the oracle) and [successes, episodes], and each
    class's mean over targets with its 95 % interval."""
    from piprl.experiments.evaluate import summarise

    found: dict[str, list[int]] = {}
    for e in episodes:
        found.setdefault(e.task, [0, 0])
        found[e.task][0] += int(e.success)
        found[e.task][1] += 1
    means = {c: per_target_means(t) for c, t in npl_by_target(episodes).items()}
    oracle_means = {c: per_target_means(t) for c, t in npl_by_target(episodes, "oracle_npl").items()}
    return {"episodes": len(episodes), "successes": sum(e.success for e in episodes),
            "summary": summarise(episodes), "per_target": means, "per_target_oracle": oracle_means,
            "found_per_target": dict(sorted(found.items())),
            "class_mean": {c: asdict(mean_interval(m)) for c, m in means.items() if m},
            "class_mean_oracle": {c: asdict(mean_interval(m)) for c, m in oracle_means.items() if m}}


def ordering(claim: str, interval: Interval, want_below: float = 0.0) -> dict:
    """A claim with its interval and verdict: it *holds* when the whole interval lies below ``want_below``, *does
    not hold* when it lies above, and is *not told apart* otherwise."""
    lo, hi = interval.low, interval.high
    verdict = "holds" if hi < want_below else "does not hold" if lo > want_below else "not told apart"
    return {"claim": claim, **asdict(interval), "verdict": verdict}


def class_bars(ax, evaluations: dict, labels: dict[str, str] | None = None) -> None:
    """Each agent's class means of ``{agent: evaluation_figures(...)}`` as bars with their 95 % intervals, a group
    per class; ``labels`` renames agents in the legend."""
    width = 0.8 / max(len(evaluations), 1)
    for i, (n, d) in enumerate(evaluations.items()):
        cm = d["class_mean"]
        x = [k + i * width for k, c in enumerate(CLASSES) if c in cm]
        m = [cm[c]["estimate"] for c in CLASSES if c in cm]
        err = [[cm[c]["estimate"] - cm[c]["low"] for c in CLASSES if c in cm],
               [cm[c]["high"] - cm[c]["estimate"] for c in CLASSES if c in cm]]
        ax.bar(x, m, width, yerr=err, capsize=2, label=(labels or {}).get(n, n))
    ax.set_xticks([k + 0.4 - width / 2 for k in range(len(CLASSES))], CLASSES)
    ax.axhline(1.0, color="#888888", lw=0.8)
    if evaluations:
        ax.legend(fontsize=8, ncols=2)
