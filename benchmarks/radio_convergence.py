"""Has the radio map converged? Link states and strongest-path powers as the rays per transmitter grow.

For each (map, transmitter) and each ray count, the radio map is traced (cached under its own key, so a stopped
run continues) in a process of its own, which reports its CPU seconds and peak memory. Between consecutive ray
counts it reports the share of receivers whose true link state changes, the median and 95th-percentile change
of the strongest path's power, and each count's outage share. A ray count has converged when fewer than 1 % of
receivers change on the next doubling.

Sionna RT draws at random which edge a ray diffracts on, so a diffracted path that few rays find can be there at
one count and gone at the next. ``--seeds 42,43`` traces every count under each solver seed too and reports the
share of receivers whose link state differs between the first seed and each other one at the same count: the
sampling noise left at that count, whatever the next count does. The last line is JSON.

    python benchmarks/radio_convergence.py --rays 3000,6000,12000,25000,50000,100000
    python benchmarks/radio_convergence.py --targets P7 --rays 25000,50000,100000 --seeds 42,43
    python benchmarks/radio_convergence.py --targets A:7.3,-9.3 P7 U9 --rays 3000,100000,1000000
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import time
from dataclasses import replace

import numpy as np

from piprl.radio.config import RadioConfig

DEFAULT_TARGETS = ("Bowlus:7.3,-9.3", "P7", "U9")  # WAN's transmitter 3 of Bowlus and two higher-order test targets


def _target(spec: str) -> tuple[str, tuple[float, float]]:
    """``SCENE:X,Y`` or a task id, as (scene, transmitter)."""
    if ":" in spec:
        scene, xy = spec.split(":")
        x, y = (float(v) for v in xy.split(","))
        return scene, (x, y)
    from piprl.navigation.tasks import task_by_id

    t = task_by_id(spec)
    return t.scene, (t.target.x_m, t.target.y_m)


def _trace(scene: str, tx: tuple[float, float], config: RadioConfig, queue) -> None:
    """Child process: trace (or read) one radio map; send its link states, strongest powers, CPU s, peak MB."""
    import resource

    from piprl.jobs import one_core
    from piprl.radio.cache import load_or_build
    from piprl.world import load_scene

    one_core()
    t0 = time.process_time()
    rm = load_or_build(load_scene(scene), tx, config)
    queue.put({"link_state": rm.link_state.tolist(), "power_dbm": np.nan_to_num(rm.paths.power_dbm[:, 0],
                                                                                 nan=-999.0).tolist(),
               "cpu_s": time.process_time() - t0, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})


def trace_in_child(scene: str, tx: tuple[float, float], rays: int, seed: int = 42,
                   base: RadioConfig = RadioConfig()) -> dict:
    """One radio map, ``base`` at ``rays`` and ``seed``, traced (or read from the cache) in a process of its own,
    so its peak memory is its own."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    config = replace(base, samples_per_src=rays, seed=seed)
    p = ctx.Process(target=_trace, args=(scene, tx, config, queue))
    p.start()
    out = queue.get()
    p.join()
    return out


def compare(a: dict, b: dict) -> dict:
    """What changes from one ray count to the next, over the receivers both traced."""
    la, lb = np.array(a["link_state"]), np.array(b["link_state"])
    pa, pb = np.array(a["power_dbm"]), np.array(b["power_dbm"])
    heard = (pa > -999) & (pb > -999)
    dp = np.abs(pa[heard] - pb[heard])
    return {"state_changed": round(float(np.mean(la != lb)), 4),
            "power_change_db_median": round(float(np.median(dp)), 2) if dp.size else None,
            "power_change_db_p95": round(float(np.percentile(dp, 95)), 2) if dp.size else None}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--targets", nargs="+", default=list(DEFAULT_TARGETS), help="SCENE:X,Y or task ids")
    p.add_argument("--rays", default="3000,6000,12000,25000,50000,100000")
    p.add_argument("--seeds", default="42", help="solver seeds; the first is the one doubling is measured with")
    p.add_argument("--config", default=None, help="the radio to trace under (a settings file or a world: wan)")
    p.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE",
                   help="one setting over --config (radio.max_depth=6)")
    args = p.parse_args()
    rays = [int(r) for r in args.rays.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    from piprl.experiments.settings import changed_settings, load_settings

    sim = load_settings(args.config, args.settings)[0]
    base = sim.radio
    out = {"rays": rays, "seeds": seeds, "settings": changed_settings(sim), "targets": {}}
    for spec in args.targets:
        scene, tx = _target(spec)
        runs, noise = {}, {}
        for r in rays:
            runs[r] = trace_in_child(scene, tx, r, seeds[0], base)
            outage = float(np.mean(np.array(runs[r]["link_state"]) == 0))
            print(f"{spec} {r:>9,} rays: {runs[r]['cpu_s']:7.1f} CPU-s, peak {runs[r]['peak_mb']:6.0f} MB, "
                  f"outage {outage:.1%}", flush=True)
            for seed in seeds[1:]:
                c = compare(runs[r], trace_in_child(scene, tx, r, seed, base))
                noise.setdefault(r, {})[seed] = c
                print(f"  {r:>9,} rays, seed {seeds[0]} → {seed}: {c['state_changed']:.2%} of receivers change link "
                      f"state; strongest power moves {c['power_change_db_p95']} dB (95th)", flush=True)
        rows = []
        for a, b in itertools.pairwise(rays):
            c = compare(runs[a], runs[b])
            rows.append({"from": a, "to": b, **c})
            print(f"  {a:>9,} → {b:>9,}: {c['state_changed']:.2%} of receivers change link state; strongest power "
                  f"moves {c['power_change_db_median']} dB (median), {c['power_change_db_p95']} dB (95th)")
        out["targets"][spec] = {
            "receivers": len(runs[rays[0]]["link_state"]), "changes": rows, "seed_noise": noise,
            "per_rays": {r: {"cpu_s": round(v["cpu_s"], 1), "peak_mb": round(v["peak_mb"]),
                             "outage": round(float(np.mean(np.array(v["link_state"]) == 0)), 4)}
                         for r, v in runs.items()}}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
