"""One agent trained on several seeds against a reference: NPL per class with the training seed resampled.

A comparison that rests on one training run mixes the agent with its seed (``results/training_budget``). Given
the evaluation folders of one agent trained with different seeds (``piprl evaluate --out``, ``episodes.csv``)
and those of a reference (one folder for WAN, which trains nothing; one per training seed for a trained one),
this prints per link-state class: each run's mean NPL over targets, the mean over runs, and the difference
agent − reference with a 95 % interval from a two-level bootstrap that draws each side's training runs, then
targets, with replacement (a run is one draw of its training; a target's repeats stay together; the same
targets on both sides). Only targets every folder holds count. The last line is JSON.

    python benchmarks/training_seeds.py results/reproduce/eval/piprl results/training_budget/piprl_seed1/eval \\
        results/training_seeds/piprl_seed*/eval --reference results/reproduce/eval/wan
    python benchmarks/training_seeds.py ABLATION_RUN ... --reference PIPRL_RUN ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from piprl.experiments.evaluate import read_episodes_csv
from piprl.experiments.reproduce import CLASSES, npl_by_target
from piprl.experiments.stats import per_target_means


def class_means(folder: Path) -> dict[str, dict[str, float]]:
    """``{class: {target: mean NPL over its repeats}}`` of one evaluation folder."""
    return {c: per_target_means(t) for c, t in npl_by_target(read_episodes_csv(folder / "episodes.csv")).items()}


def two_level_interval(runs: np.ndarray, reference: np.ndarray, resamples: int = 9999, seed: int = 0
                       ) -> tuple[float, float, float]:
    """``mean(runs) − mean(reference)`` and its 95 % percentile interval.

    ``runs`` is ``(R, T)``: R training runs × T targets; ``reference`` is ``(Q, T)``, Q of its runs (1 for an
    agent that trains nothing). Each resample draws R and Q runs and T targets with replacement, the same
    targets on both sides (paired).
    """
    rng = np.random.default_rng(seed)
    (r, t), q = runs.shape, len(reference)
    estimate = float(runs.mean() - reference.mean())
    draws = np.empty(resamples)
    for b in range(resamples):
        rows, refs, cols = rng.integers(r, size=r), rng.integers(q, size=q), rng.integers(t, size=t)
        draws[b] = runs[np.ix_(rows, cols)].mean() - reference[np.ix_(refs, cols)].mean()
    low, high = np.percentile(draws, [2.5, 97.5])
    return estimate, float(low), float(high)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path, nargs="+", help="evaluation folders of the agent, one per training run")
    ap.add_argument("--reference", type=Path, nargs="+", required=True,
                    help="evaluation folder(s) of the reference: one per training run (one for WAN)")
    ap.add_argument("--resamples", type=int, default=9999)
    args = ap.parse_args()
    if len(args.runs) < 2:
        ap.error("give at least two training runs")
    agent = [class_means(f) for f in args.runs]
    refs = [class_means(f) for f in args.reference]
    out: dict = {"runs": [str(f) for f in args.runs], "reference": [str(f) for f in args.reference], "classes": {}}
    for c in CLASSES:
        targets = sorted(set.intersection(*(set(m.get(c, {})) for m in agent + refs)))
        if len(targets) < 2:
            continue
        runs = np.array([[a[c][t] for t in targets] for a in agent])
        reference = np.array([[m[c][t] for t in targets] for m in refs])
        d, low, high = two_level_interval(runs, reference, args.resamples)
        per_run = [round(float(m), 3) for m in runs.mean(axis=1)]
        per_ref = [round(float(m), 3) for m in reference.mean(axis=1)]
        out["classes"][c] = {"targets": len(targets), "per_run": per_run, "mean": round(float(runs.mean()), 3),
                             "reference_per_run": per_ref, "reference": round(float(reference.mean()), 3),
                             "difference": [round(d, 3), round(low, 3), round(high, 3)]}
        print(f"{c}: {len(targets)} targets; runs {' / '.join(f'{m:.2f}' for m in per_run)}, mean {runs.mean():.2f}; "
              f"reference {' / '.join(f'{m:.2f}' for m in per_ref)}, mean {reference.mean():.2f}; "
              f"difference {d:+.2f} [{low:+.2f}, {high:+.2f}]")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
