"""Per-query cost of the mmWave observation: channel lookup + beam-sweep synthesis + WAN estimation.

Runs alternate between the BLAS library's own thread count and one thread (what piprl's jobs use,
:func:`piprl.jobs.one_core`). ``--busy N`` keeps N other processes spinning meanwhile, as the
other jobs of a parallel run keep the cores busy. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import time

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from piprl.navigation.tasks import load_tasks
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import LinkStateClassifier
from piprl.radio.measurement import BeamSweep
from piprl.world import load_bundled


def _spin() -> None:
    while True:
        pass


def run(queries: int = 500, repeats: int = 5, busy: int = 0) -> dict:
    task = load_tasks()["A"].tasks()[6]
    rm = load_or_build(load_bundled(task.scene), (task.target.x_m, task.target.y_m))
    sweep, clf = BeamSweep(), LinkStateClassifier.load()
    rng = np.random.default_rng(0)
    xy = rm.paths.rx_xy_m[rng.choice(len(rm.paths.rx_xy_m), size=queries)]
    own = max((p["num_threads"] for p in threadpool_info()), default=1)
    per_query_ms: dict[str, list[float]] = {f"{own} BLAS threads": [], "1 BLAS thread": []}
    spinners = [multiprocessing.get_context("spawn").Process(target=_spin, daemon=True) for _ in range(busy)]
    for p in spinners:
        p.start()
    try:
        for _ in range(repeats):
            for label, limit in zip(per_query_ms, (own, 1), strict=True):
                with threadpool_limits(limit):
                    t0 = time.perf_counter()
                    for x, y in xy:
                        est = sweep.estimate(sweep.measure(rm.channel_at(x, y), 30.0, rng), 31.0)
                        clf.predict(est)
                    per_query_ms[label].append((time.perf_counter() - t0) / queries * 1e3)
    finally:
        for p in spinners:
            p.terminate()
    medians = {k: statistics.median(v) for k, v in per_query_ms.items()}
    others = f"{busy} other busy process{'' if busy == 1 else 'es'}"
    for k, v in per_query_ms.items():
        print(f"measurement + estimation + link-state classifier on Bowlus, {k}, {others}: "
              f"median {medians[k]:.2f} ms/query over {repeats} runs of {queries} (min {min(v):.2f}, max {max(v):.2f})")
    ratio = medians[f"{own} BLAS threads"] / medians["1 BLAS thread"]
    print(f"one thread is {ratio:.2f}x as fast")
    return {"busy": busy, "ms_per_query": {k: round(v, 3) for k, v in medians.items()}, "ratio": round(ratio, 2)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--queries", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--busy", type=int, default=0, help="other processes kept spinning during the runs")
    args = ap.parse_args()
    print(json.dumps(run(args.queries, args.repeats, args.busy)))
