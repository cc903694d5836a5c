"""Rays in a band of the horizontal against rays over the whole sphere: the same link states for fewer rays?

One transmitter's radio map is traced once as the reference (``--reference``, default 100,000 rays over the whole
sphere; cached) and then once per ``--runs`` entry ``ELEVATION@RAYS[@SEED]`` (``2@25000``: 25,000 rays within 2° of
the horizontal, ``90@25000@43``: the whole sphere under solver seed 43), each compared with the reference receiver
by receiver: the share in the same link state, the outage share, the strongest path's SNR change, and the CPU
seconds of the trace. The last line is JSON.

    python benchmarks/ray_band.py --config physical --target P7 --runs 90@25000 2@25000 1@25000
    python benchmarks/ray_band.py --config wan --target P7 --runs 2@25000 2@50000 90@100000@43
    python benchmarks/ray_band.py --config wan --target Bowlus:7.3,-9.3 --runs 2@25000
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
from radio_convergence import _target


def compare(config: str | None, target: str, reference: str, runs: list[str]) -> dict:
    from piprl.experiments.settings import load_settings
    from piprl.radio.cache import load_or_build
    from piprl.radio.radiomap import beamformed_snr_db, true_link_state
    from piprl.radio.tracer import receiver_grid, trace
    from piprl.world import load_scene

    def radio_of(spec: str):
        elevation, rays, *seed = spec.split("@")
        return replace(base, ray_elevation_deg=float(elevation), samples_per_src=int(rays),
                       seed=int(seed[0]) if seed else base.seed)

    base = load_settings(config)[0].radio
    scene, tx = _target(target)
    plan = load_scene(scene)
    ref = load_or_build(plan, tx, radio_of(reference))
    ref_state, ref_snr = ref.link_state, ref.strongest_snr_db
    out = {"config": config, "target": target, "reference": reference, "receivers": len(ref_state),
           "reference_outage": round(float((ref_state == 0).mean()), 4), "runs": {}}
    for spec in runs:
        radio = radio_of(spec)
        t0 = time.process_time()
        paths = trace(plan, tx, receiver_grid(plan, radio), radio)
        cpu_s = time.process_time() - t0
        state, snr = true_link_state(paths, radio), beamformed_snr_db(paths.power_dbm[:, 0], radio)
        both = np.isfinite(snr) & np.isfinite(ref_snr)
        out["runs"][spec] = {
            "cpu_s": round(cpu_s, 1), "same_state": round(float((state == ref_state).mean()), 4),
            "outage": round(float((state == 0).mean()), 4),
            "snr_change_db_p95": round(float(np.percentile(np.abs(snr[both] - ref_snr[both]), 95)), 2),
            "reference_class_left": {c: int(((ref_state == k) & (state != k)).sum())
                                     for k, c in enumerate(("outage", "LOS", "1-NLOS", "2+-NLOS"))}}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=None, help="the radio (a settings file or a world: physical, wan)")
    p.add_argument("--target", default="P7", help="a task id or SCENE:X,Y")
    p.add_argument("--reference", default="90@100000", help="ELEVATION@RAYS[@SEED] of the reference map")
    p.add_argument("--runs", nargs="+", default=["90@25000", "2@25000"], help="ELEVATION@RAYS[@SEED] each")
    args = p.parse_args()
    result = compare(args.config, args.target, args.reference, args.runs)
    print(f"{args.target} ({args.config or 'default radio'}): {result['receivers']} receivers, reference "
          f"{args.reference} with {result['reference_outage']:.2%} outage")
    print(f"{'run':<16}{'CPU s':>8}{'same state':>12}{'outage':>9}{'SNR change p95':>16}  reference class left")
    for spec, r in result["runs"].items():
        print(f"{spec:<16}{r['cpu_s']:>8.1f}{r['same_state']:>12.2%}{r['outage']:>9.2%}"
              f"{r['snr_change_db_p95']:>14.2f} dB  {r['reference_class_left']}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
