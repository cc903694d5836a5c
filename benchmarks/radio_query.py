"""Per-query cost of the mmWave observation: channel lookup + beam-sweep synthesis + WAN estimation."""

from __future__ import annotations

import statistics
import time

import numpy as np

from piprl.navigation.tasks import load_tasks
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import LinkStateClassifier
from piprl.radio.measurement import BeamSweep
from piprl.world import load_bundled


def run(queries: int = 500, repeats: int = 5) -> None:
    task = load_tasks()["A"].tasks()[6]
    rm = load_or_build(load_bundled(task.scene), (task.target.x_m, task.target.y_m))
    sweep, clf = BeamSweep(), LinkStateClassifier.load()
    rng = np.random.default_rng(0)
    xy = rm.paths.rx_xy_m[rng.choice(len(rm.paths.rx_xy_m), size=queries)]
    per_query_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x, y in xy:
            est = sweep.estimate(sweep.measure(rm.channel_at(x, y), 30.0, rng), 31.0)
            clf.predict(est)
        per_query_ms.append((time.perf_counter() - t0) / queries * 1e3)
    print(f"measurement + estimation + link-state classifier on Bowlus: median {statistics.median(per_query_ms):.2f} "
          f"ms/query over {repeats} runs of {queries} (min {min(per_query_ms):.2f}, max {max(per_query_ms):.2f})")


if __name__ == "__main__":
    run()
