"""Where a radio map's tracing time goes: the rays shot once per solver call, and the work per receiver.

Sionna RT shoots every ray again in each solver call, and a call takes at most ``RadioConfig.receivers_per_call``
receivers (their product with the rays is capped for memory). So a map of ``N`` receivers costs about
``calls × shoot + N × per_receiver``, with ``calls = ceil(N / receivers_per_call)``. This benchmark times solver
calls of one transmitter with 1 receiver and with a full call's worth (after a warm-up call that compiles the
kernels), takes the intercept as the shooting and the slope as the per-receiver cost, and prints what each
part comes to for the whole map: medians of ``--repeats`` calls, wall-clock seconds on one core.

    python benchmarks/radio_time_split.py --target P7 --rays 25000,100000
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from dataclasses import replace

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default="P7", help="a task id: its floor plan and transmitter")
    ap.add_argument("--rays", default="25000,100000", help="rays per transmitter, comma-separated")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--config", default=None, help="settings file or radio world (wan) to trace under")
    args = ap.parse_args()

    from piprl.experiments.settings import load_settings
    from piprl.jobs import one_core
    from piprl.navigation.tasks import task_by_id
    from piprl.radio.scene import sionna_scene
    from piprl.radio.tracer import receiver_grid, trace
    from piprl.world import load_scene

    one_core()
    task = task_by_id(args.target)
    plan = load_scene(task.scene)
    tx = (task.target.x_m, task.target.y_m)
    base = load_settings(args.config)[0].radio
    rows = []
    for rays in (int(r) for r in args.rays.split(",")):
        config = replace(base, samples_per_src=rays)
        rx = receiver_grid(plan, config)
        per_call = min(config.receivers_per_call, len(rx))
        scene = sionna_scene(plan, config)
        pick = np.random.default_rng(0).choice(len(rx), per_call, replace=False)
        trace(plan, tx, rx[pick[:1]], config, scene=scene)  # compiles the kernels
        times = {}
        for k in (1, per_call):
            samples = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                trace(plan, tx, rx[pick[:k]], config, scene=scene)
                samples.append(time.perf_counter() - t0)
            times[k] = statistics.median(samples)
        per_receiver = max(0.0, (times[per_call] - times[1]) / max(per_call - 1, 1))
        shoot = max(0.0, times[1] - per_receiver)
        calls = math.ceil(len(rx) / per_call)
        row = {"rays": rays, "receivers": len(rx), "receivers_per_call": per_call, "calls": calls,
               "call_1_s": round(times[1], 2), "call_full_s": round(times[per_call], 2),
               "shoot_s": round(shoot, 2), "per_receiver_ms": round(1000 * per_receiver, 2),
               "map_shooting_s": round(calls * shoot, 1), "map_receivers_s": round(len(rx) * per_receiver, 1)}
        rows.append(row)
        total = row["map_shooting_s"] + row["map_receivers_s"]
        print(f"{args.target} {rays:>8,} rays: {per_call} receivers a call, {calls} calls; a call with 1 receiver "
              f"{times[1]:.2f} s, with {per_call} {times[per_call]:.2f} s → the map: shooting {calls} × {shoot:.2f} s "
              f"= {row['map_shooting_s']} s ({row['map_shooting_s'] / max(total, 1e-9):.0%}), receivers "
              f"{len(rx)} × {1000 * per_receiver:.1f} ms = {row['map_receivers_s']} s", flush=True)
    print(json.dumps({"target": args.target, "rows": rows}))


if __name__ == "__main__":
    main()
