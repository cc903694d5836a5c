"""Calibration against WAN's Bowlus reference: how tracing depth and wall loss trade WAN's classes off.

Each setting traces Bowlus for WAN's transmitter 3 (7.3, -9.3) and compares our true link states with WAN's
Wireless InSite labels on WAN's receivers (``piprl radio compare-wan`` for one setting). Printed per setting:
same class, recall of WAN's outage / LOS / 1-NLOS / 2+-NLOS, our outage share and the median strongest-path SNR
in WAN's 2+-NLOS, and whether the radio issue's Bowlus targets are met (same class >= 94 %, 2+-NLOS recall
>= 0.75, outage recall >= 0.80, outage <= 7 %).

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

from piprl.jobs import Backend, run_jobs
from piprl.radio.config import RadioConfig

WAN_CSV = Path(__file__).resolve().parents[2] / "shared" / "data" / "wan_bowlus" / "Bowlus_Tx_3_beam_search.csv.gz"
TARGETS = {"same_class": 0.94, "nlos2_recall": 0.75, "outage_recall": 0.80, "outage_share_max": 0.07}


def _config(settings: dict) -> RadioConfig:
    return dataclasses.replace(RadioConfig(), **settings)


def _compare(csv: str, settings: dict, cache_dir: str | None) -> dict:
    from piprl.radio.wan_reference import WAN_TX3_XY_M, compare_with_wan

    r = compare_with_wan(Path(csv), WAN_TX3_XY_M, Path(cache_dir) if cache_dir else None, _config(settings))
    recall = r["recall"]
    row = {**settings, "same_class": r["same_class"], "recall": recall, "outage_share": r["outage_share"]["piprl"],
           "wan_outage_share": r["outage_share"]["wan"],
           "nlos2_median_snr_db": r["median_snr_db"]["2+-NLOS"]["piprl_traced"]}
    row["meets"] = (r["same_class"] >= TARGETS["same_class"] and recall["2+-NLOS"] >= TARGETS["nlos2_recall"]
                    and recall["outage"] >= TARGETS["outage_recall"]
                    and row["outage_share"] <= TARGETS["outage_share_max"])
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("csv", nargs="?", default=None,
                    help=f"WAN's Bowlus_Tx_3_beam_search.csv.gz (default: {WAN_CSV}, if it is there)")
    ap.add_argument("--depths", default="4,5,6", help="radio.max_depth values")
    ap.add_argument("--wall-core", default="0,15,30,60", help="radio.wall_core_db_per_m values, dB/m")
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
    try:
        grid = [{"max_depth": int(d), "wall_core_db_per_m": float(c)}
                for d, c in itertools.product(args.depths.split(","), args.wall_core.split(","))]
        for settings in grid:
            _config(settings)  # out-of-range values are refused here, before any tracing
    except ValueError as e:
        ap.error(f"--depths takes whole numbers and --wall-core numbers, comma-separated: {e}")
    backend = Backend(workers=args.jobs)
    rows: list[dict] = [{}] * len(grid)
    for i, row in run_jobs(_compare, [(args.csv, s, args.cache_dir) for s in grid], backend):
        rows[i] = row
    if args.task_outage:
        from piprl.cli.radio import _task_jobs
        from piprl.radio.batch import build_many, outage_by_scene

        for row, settings in zip(rows, grid, strict=True):
            results = build_many(_task_jobs("all"), _config(settings), Path(args.cache_dir) if args.cache_dir else None,
                                 Backend(workers=args.jobs or os.cpu_count() or 1))
            by_scene = outage_by_scene(results)
            worst_scene = max(by_scene, key=by_scene.get)
            shares = [r.outage_share for r in results]
            row["task_outage"] = {"mean": round(float(np.mean(shares)), 4), "radio_maps": len(shares),
                                  "worst_radio_map": round(max(shares), 4), "worst_floor_plan": worst_scene,
                                  "worst_floor_plan_mean": round(by_scene[worst_scene], 4)}
    print(f"Bowlus against WAN (WAN's outage share {rows[0]['wan_outage_share']:.1%}); targets: same class >= 94 %, "
          "2+-NLOS recall >= 0.75, outage recall >= 0.80, outage <= 7 %")
    header = (f"{'depth':>5} {'core dB/m':>9} {'same':>6} {'outage':>7} {'LOS':>5} {'1-NLOS':>6} {'2+-NLOS':>7} "
              f"{'our outage':>10} {'2+ SNR dB':>9} {'meets':>6}")
    print(header + ("  task maps' outage: mean, worst radio map, worst plan" if args.task_outage else ""))
    for r in rows:
        rc = r["recall"]
        line = (f"{r['max_depth']:>5} {r['wall_core_db_per_m']:>9g} {r['same_class']:>6.1%} {rc['outage']:>7.2f} "
                f"{rc['LOS']:>5.2f} {rc['1-NLOS']:>6.2f} {rc['2+-NLOS']:>7.2f} {r['outage_share']:>10.1%} "
                f"{r['nlos2_median_snr_db']:>9} {'yes' if r['meets'] else 'no':>6}")
        if "task_outage" in r:
            t = r["task_outage"]
            line += (f"  {t['mean']:.1%}, {t['worst_radio_map']:.1%}, {t['worst_floor_plan']} "
                     f"{t['worst_floor_plan_mean']:.1%}")
        print(line)
    print(json.dumps({"targets": TARGETS, "settings": rows}))


if __name__ == "__main__":
    main()
