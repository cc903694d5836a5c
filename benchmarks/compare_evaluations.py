"""NPL of the same agents in two sets of evaluation folders (before and after a change), per link-state class.

Each folder is what ``piprl evaluate --out`` wrote (``episodes.csv``). Per agent and class: targets found, the
mean NPL over targets (each target's mean over its repeats) with its 95 % bootstrap interval, the same over
the known-target oracle's actions where the folder has them, and the paired difference after − before over
the targets both ran. ``--seeds`` keeps only some repeats (compare 3 new repeats with the same 3 of an older
20-repeat run).

    python benchmarks/compare_evaluations.py runs/reproduce/eval runs/issue10 --agents oracle,wan --seeds 0-2
"""

from __future__ import annotations

import argparse
from pathlib import Path

from piprl.experiments.evaluate import read_episodes_csv
from piprl.experiments.stats import difference_interval, mean_interval, per_target_means
from piprl.experiments.summary import CLASSES, npl_by_target


def read(folder: Path, seeds: set[int] | None) -> tuple[int, int, dict[str, dict[str, dict[str, float]]]]:
    """(found, episodes, {column: {class: {target: mean over repeats}}}) of one evaluation folder."""
    episodes = [e for e in read_episodes_csv(folder / "episodes.csv") if seeds is None or e.seed in seeds]
    means = {key: {c: per_target_means(t) for c, t in npl_by_target(episodes, key).items()}
             for key in ("npl", "oracle_npl")}
    return sum(e.success for e in episodes), len(episodes), means


def seed_set(text: str | None) -> set[int] | None:
    if not text:
        return None
    lo, _, hi = text.partition("-")
    return set(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before", type=Path, help="folder holding one evaluation folder per agent")
    ap.add_argument("after", type=Path, help="the same after the change")
    ap.add_argument("--agents", default="oracle,piprl,wan,vslam")
    ap.add_argument("--seeds", help="repeats to keep, e.g. 0-2 (default: all)")
    args = ap.parse_args()
    seeds = seed_set(args.seeds)
    for agent in args.agents.split(","):
        missing = [str(d / agent) for d in (args.before, args.after) if not (d / agent / "episodes.csv").is_file()]
        if missing:
            print(f"{agent}: no episodes.csv in {', '.join(missing)}")
            continue
        (fb, nb, b), (fa, na, a) = read(args.before / agent, seeds), read(args.after / agent, seeds)
        print(f"{agent}: found {fb}/{nb} before, {fa}/{na} after")
        for c in CLASSES:
            line = [f"  {c:8s} NPL {mean_interval(b['npl'].get(c, {}))} -> {mean_interval(a['npl'].get(c, {}))}",
                    f"change {difference_interval(a['npl'].get(c, {}), b['npl'].get(c, {}))}"]
            if agent != "oracle" and b["oracle_npl"].get(c) and a["oracle_npl"].get(c):
                line.append(f"over the oracle {mean_interval(b['oracle_npl'][c]).estimate:.2f} -> "
                            f"{mean_interval(a['oracle_npl'][c]).estimate:.2f}")
            print("; ".join(line))


if __name__ == "__main__":
    main()
