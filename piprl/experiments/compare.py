"""An agent's evaluations, one per training run, against a reference's: NPL per class with seeds resampled."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piprl.errors import BadValue
from piprl.experiments.evaluate import read_episodes_csv, read_evaluation_stamp
from piprl.experiments.stats import per_target_means, runs_interval
from piprl.experiments.summary import CLASSES, npl_by_target


def class_means(folder: str | Path, key: str = "npl") -> dict[str, dict[str, float]]:
    """``{class: {target: mean NPL over its repeats}}`` of one ``piprl evaluate --out`` folder; ``key``
    ``"oracle_npl"`` for the NPL over the known-target oracle's actions."""
    path = Path(folder) / "episodes.csv"
    if not path.is_file():
        raise BadValue(f"{folder}: no episodes.csv (give folders that `piprl evaluate --out` wrote)")
    return {c: per_target_means(t) for c, t in npl_by_target(read_episodes_csv(path), key).items()}


def check_same_targets(folders: list[str | Path]) -> None:
    """Refuse folders that hold episodes of different targets under one task id (evaluated on different task
    sets), where their ``run.json`` files keep the tasks' fingerprints (:func:`~piprl.experiments.evaluate.
    task_fingerprints`): pairing them by id would compare different tasks."""
    seen: dict[str, tuple[str, Path]] = {}
    for folder in map(Path, folders):
        tasks = read_evaluation_stamp(folder).get("tasks", {}) if (folder / "run.json").is_file() else {}
        clash = [t for t, fp in tasks.items() if seen.get(t, (fp,))[0] != fp]
        if clash:
            raise BadValue(f"{seen[clash[0]][1]} and {folder} hold episodes of different targets under the ids "
                           f"{', '.join(clash[:5])}{' …' if len(clash) > 5 else ''}: they were evaluated on "
                           "different task sets, so their targets cannot be paired")
        for t, fp in tasks.items():
            seen.setdefault(t, (fp, folder))


def verdict(low: float, high: float) -> str:
    """What an interval of ``agent − reference`` says."""
    return "lower" if high < 0 else "higher" if low > 0 else "not told apart"


def compare(runs: list[str | Path], reference: list[str | Path], key: str = "npl", seed: int = 0,
            resamples: int = 9999) -> dict:
    """Per link-state class: each run's mean NPL over the targets every folder holds, the mean over runs, and
    ``agent − reference`` with its interval (:func:`~piprl.experiments.stats.runs_interval`: two-level, runs then
    targets; with one folder a side the paired bootstrap over targets, as ``piprl reproduce`` reports it). A
    class that fewer than two common targets hold is left out."""
    check_same_targets([*runs, *reference])
    agent = [class_means(f, key) for f in runs]
    refs = [class_means(f, key) for f in reference]
    out: dict = {"runs": [str(f) for f in runs], "reference": [str(f) for f in reference], "key": key, "classes": {}}
    for c in CLASSES:
        targets = sorted(set.intersection(*(set(m.get(c, {})) for m in agent + refs)))
        if len(targets) < 2:
            continue
        a = np.array([[m[c][t] for t in targets] for m in agent])
        b = np.array([[m[c][t] for t in targets] for m in refs])
        d = runs_interval([m[c] for m in agent], [m[c] for m in refs], seed=seed, resamples=resamples)
        out["classes"][c] = {"targets": len(targets), "per_run": [round(float(v), 3) for v in a.mean(axis=1)],
                             "mean": round(float(a.mean()), 3),
                             "reference_per_run": [round(float(v), 3) for v in b.mean(axis=1)],
                             "reference": round(float(b.mean()), 3),
                             "difference": [round(d.estimate, 3), round(d.low, 3), round(d.high, 3)],
                             "verdict": verdict(d.low, d.high)}
    if not out["classes"]:
        raise BadValue("the folders share no class with two or more targets: were they evaluated on the same "
                         "maps?")
    return out


def compare_lines(result: dict) -> list[str]:
    """One line per class, as ``piprl compare`` prints them."""
    lines = []
    for c, r in result["classes"].items():
        d, low, high = r["difference"]
        lines.append(f"{c}: {r['targets']} targets; runs {' / '.join(f'{m:.2f}' for m in r['per_run'])}, mean "
                     f"{r['mean']:.2f}; reference {' / '.join(f'{m:.2f}' for m in r['reference_per_run'])}, mean "
                     f"{r['reference']:.2f}; difference {d:+.2f} [{low:+.2f}, {high:+.2f}]: {r['verdict']}")
    return lines
