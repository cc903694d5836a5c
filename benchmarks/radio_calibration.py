"""Calibration against WAN's Bowlus reference: how tracing depth and wall loss trade WAN's classes off.

Each setting traces Bowlus for WAN's transmitter 3 (7.3, -9.3) and compares our true link states with WAN's
Wireless InSite labels on WAN's receivers (``piprl radio compare-wan`` for one setting). The settings are the
product of the ``--vary FIELD=V1,V2,…`` lists (RadioConfig fields; by default tracing depth 4-6 and a loss of
0-60 dB/m inside walls), each over ``--config`` (a settings file or a radio world: ``wan``) and ``--set``.
Printed per setting: same class, recall of WAN's outage / LOS / 1-NLOS / 2+-NLOS, our outage share, how far our
median strongest SNR (estimated by the same beam sweep as WAN's) is from WAN's in each of WAN's classes, and
whether a radio world's targets are met: same class >= 94 %, every class's recall >= 0.75, outage within 3
points of WAN's, median SNR by class within 6 dB of WAN's.

Bowlus alone can mislead: a loss per metre inside wall regions also hits the thick regions around other
buildings. ``--task-outage`` therefore also traces the 210 task radio maps of every setting (about 11 minutes a
setting on 2 cores) and prints their outage share: the mean, the worst radio map, and the floor plan whose
radio maps average worst (what ``piprl radio build --all-tasks`` prints). Radio maps are cached (``--cache-dir``),
so a second run only compares. The last line is JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
from pathlib import Path

import numpy as np
import yaml

from piprl.jobs import Backend, run_jobs
from piprl.radio.config import RadioConfig

WAN_CSV = Path(__file__).resolve().parents[2] / "shared" / "data" / "wan_bowlus" / "Bowlus_Tx_3_beam_search.csv.gz"
TARGETS = {"same_class": 0.94, "recall": 0.75, "outage_points": 0.03, "median_snr_db": 6.0}


def _config(base: RadioConfig, settings: dict) -> RadioConfig:
    return dataclasses.replace(base, **settings)


def _compare(csv: str, base: RadioConfig, settings: dict, cache_dir: str | None) -> dict:
    from piprl.radio.wan_reference import WAN_TX3_XY_M, compare_with_wan

    r = compare_with_wan(Path(csv), WAN_TX3_XY_M, Path(cache_dir) if cache_dir else None, _config(base, settings))
    recall = r["recall"]
    snr = r["median_snr_db"]
    off = {c: None if v["piprl_estimated"] is None else round(v["piprl_estimated"] - v["wan_estimated"], 1)
           for c, v in snr.items()}
    row = {**settings, "same_class": r["same_class"], "recall": recall, "outage_share": r["outage_share"]["piprl"],
           "wan_outage_share": r["outage_share"]["wan"], "median_snr_db": snr, "snr_off_db": off}
    row["meets"] = bool(r["same_class"] >= TARGETS["same_class"] and min(recall.values()) >= TARGETS["recall"]
                        and abs(row["outage_share"] - row["wan_outage_share"]) <= TARGETS["outage_points"]
                        and all(v is not None and abs(v) <= TARGETS["median_snr_db"] for v in off.values()))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("csv", nargs="?", default=None,
                    help=f"WAN's Bowlus_Tx_3_beam_search.csv.gz (default: {WAN_CSV}, if it is there)")
    ap.add_argument("--vary", action="append", default=[], metavar="FIELD=V1,V2",
                    help="a RadioConfig field and its values (repeatable; default max_depth=4,5,6 and "
                         "wall_core_db_per_m=0,15,30,60)")
    ap.add_argument("--config", default=None, help="the settings the grid varies (a file, or a world: physical, wan)")
    ap.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE",
                    help="one setting over --config (radio.samples_per_src=25000)")
    ap.add_argument("--task-outage", action="store_true", help="also the outage share over the 210 task maps (slow)")
    ap.add_argument("--jobs", type=int, default=None, help="parallel processes (default: every core)")
    ap.add_argument("--cache-dir", default=None, help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
    args = ap.parse_args()
    if args.csv is None and not WAN_CSV.is_file():  # `make bench` on a clone without the shared data
        print(f"radio_calibration: skipped, no WAN reference at {WAN_CSV}; pass its path")
        return
    args.csv = args.csv or str(WAN_CSV)
    if not Path(args.csv).is_file():
        ap.error(f"no such file: {args.csv}")
    from piprl.experiments.settings import load_settings

    try:
        base = load_settings(args.config, args.settings)[0].radio
        varied = {}
        for item in args.vary or ["max_depth=4,5,6", "wall_core_db_per_m=0,15,30,60"]:
            key, _, values = item.partition("=")
            varied[key.removeprefix("radio.")] = [yaml.safe_load(v) for v in values.split(",")]
        grid = [dict(zip(varied, combo, strict=True)) for combo in itertools.product(*varied.values())]
        for settings in grid:
            _config(base, settings)  # a field that does not exist, or a value out of range, is refused here
    except (ValueError, TypeError) as e:
        ap.error(f"--vary FIELD=V1,V2 over RadioConfig's fields: {e}")
    backend = Backend(workers=args.jobs)
    rows: list[dict] = [{}] * len(grid)
    for i, row in run_jobs(_compare, [(args.csv, base, s, args.cache_dir) for s in grid], backend):
        rows[i] = row
    if args.task_outage:
        from piprl.cli.radio import _task_jobs
        from piprl.radio.batch import build_many, outage_by_scene

        for row, settings in zip(rows, grid, strict=True):
            cache = Path(args.cache_dir) if args.cache_dir else None
            results = build_many(_task_jobs("all"), _config(base, settings), cache,
                                 Backend(workers=args.jobs or os.cpu_count() or 1))
            by_scene = outage_by_scene(results)
            worst_scene = max(by_scene, key=by_scene.get)
            shares = [r.outage_share for r in results]
            row["task_outage"] = {"mean": round(float(np.mean(shares)), 4), "radio_maps": len(shares),
                                  "worst_radio_map": round(max(shares), 4), "worst_floor_plan": worst_scene,
                                  "worst_floor_plan_mean": round(by_scene[worst_scene], 4)}
    print(f"Bowlus against WAN (WAN's outage share {rows[0]['wan_outage_share']:.1%}); a world's targets: same class "
          ">= 94 %, every recall >= 0.75, outage within 3 points of WAN's, median SNR by class within 6 dB")
    names = {k: max(len(k), 9) for k in varied}
    header = (" ".join(f"{k:>{w}}" for k, w in names.items()) + f" {'same':>6} {'outage':>7} {'LOS':>5} {'1-NLOS':>6} "
              f"{'2+-NLOS':>7} {'our outage':>10} {'SNR off dB (LOS/1/2+)':>22} {'meets':>6}")
    print(header + ("  task maps' outage: mean, worst radio map, worst plan" if args.task_outage else ""))
    for r in rows:
        rc = r["recall"]
        line = (" ".join(f"{r[k]!s:>{w}}" for k, w in names.items()) + f" {r['same_class']:>6.1%} {rc['outage']:>7.2f} "
                f"{rc['LOS']:>5.2f} {rc['1-NLOS']:>6.2f} {rc['2+-NLOS']:>7.2f} {r['outage_share']:>10.1%} "
                f"{'/'.join(str(v) for v in r['snr_off_db'].values()):>22} {'yes' if r['meets'] else 'no':>6}")
        if "task_outage" in r:
            t = r["task_outage"]
            line += (f"  {t['mean']:.1%}, {t['worst_radio_map']:.1%}, {t['worst_floor_plan']} "
                     f"{t['worst_floor_plan_mean']:.1%}")
        print(line)
    print(json.dumps({"targets": TARGETS, "base": dataclasses.asdict(base), "settings": rows}))


if __name__ == "__main__":
    main()
