"""Whether the link-state classifier's errors belong to places or to draws: several full-mode readings per receiver.

At random receivers of each task's radio map, ``--draws`` beam-sweep readings are made at random offsets within
the receiver's cell and random headings, as full mode makes them along a path. It prints how often a reading
agrees with its receiver's most frequent class, and how often a single reading and that most frequent class
are right. When the two accuracies match and the agreement is high, one reading per receiver (``fast_readings:
measured``) stands in fairly for a reading at every step. The last line is JSON.

    python benchmarks/reading_spread.py --tasks P7,Q8,R5,S9,T4,U8
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from piprl.jobs import one_core
from piprl.navigation.simulator import SimConfig, WinSimulator
from piprl.navigation.tasks import task_by_id


def spread(task_ids: list[str], receivers: int, draws: int, seed: int) -> dict:
    one_core()
    rng = np.random.default_rng(seed)
    agree = right = right_mode = total = sites = 0
    seconds = 0.0
    for task_id in task_ids:
        sim = WinSimulator(task_by_id(task_id), SimConfig(mode="full"))
        rm, half = sim.radio_map, 1.5 * sim.plan.resolution_m  # the lattice is 3 cells apart
        for i in rng.choice(len(rm.link_state), min(receivers, len(rm.link_state)), replace=False):
            x_m, y_m = rm.paths.rx_xy_m[i]
            states = []
            for _ in range(draws):
                t0 = time.perf_counter()
                channel = rm.channel_at(x_m + rng.uniform(-half, half), y_m + rng.uniform(-half, half))
                heading = float(rng.uniform(-180.0, 180.0))
                est = sim.sweep.estimate(sim.sweep.measure(channel, heading, rng), heading)
                states.append(int(sim.classifier.predict(est, sim.config.link_state_bias)))
                seconds += time.perf_counter() - t0
            values, counts = np.unique(states, return_counts=True)
            truth = int(rm.link_state[i])
            agree += int(counts.max())
            right += sum(s == truth for s in states)
            right_mode += int(values[np.argmax(counts)] == truth)
            total += draws
            sites += 1
    return {"tasks": task_ids, "receivers": sites, "draws": draws,
            "agree_with_receiver_mode": round(agree / total, 3), "reading_accuracy": round(right / total, 3),
            "receiver_mode_accuracy": round(right_mode / sites, 3), "ms_per_reading": round(1000 * seconds / total, 2)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default="P7,Q8,R5,S9,T4,U8", help="comma-separated task ids")
    ap.add_argument("--receivers", type=int, default=150, help="receivers per task")
    ap.add_argument("--draws", type=int, default=8, help="readings per receiver")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    out = spread(args.tasks.split(","), args.receivers, args.draws, args.seed)
    print(f"{out['receivers']} receivers × {out['draws']} readings: {out['agree_with_receiver_mode']:.1%} agree with "
          f"their receiver's most frequent class; a reading is right {out['reading_accuracy']:.1%} of the time, the "
          f"receiver's most frequent class {out['receiver_mode_accuracy']:.1%}; {out['ms_per_reading']} ms per reading")
    print(json.dumps(out))
