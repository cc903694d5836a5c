"""Outage share by how much wall the straight line to the transmitter crosses: WAN's Bowlus labels beside ours.

A radio world's outage share over the task maps depends on where their transmitters stand as much as on the
walls' loss: a transmitter deep in a room puts most receivers behind walls. This benchmark separates the two.
Each receiver is binned by the metres of wall cells on its straight line to the transmitter (sampled every
2.5 cm). Printed per bin: receivers and outage share for WAN's Wireless InSite labels of Bowlus transmitter 3,
for our true link states on the same receivers, and for every cached task radio map of ``--maps``.

Only radio maps already in the cache are read (``piprl radio build --all-tasks`` makes them), so it runs in
seconds; the count of those read is printed. ``--config`` (a settings file or a radio world: ``physical``,
``wan``) and ``--set`` choose the radio. The last line is JSON.

    python benchmarks/outage_by_walls.py --config wan --maps P-U
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

from piprl.navigation.tasks import load_tasks, select_map_tasks
from piprl.radio.cache import load_or_build, radio_map_path
from piprl.radio.config import RadioConfig
from piprl.radio.wan_reference import WAN_TX3_XY_M, bundled_wan_csv, read_wan_csv, receivers_on_lattice
from piprl.world import FloorPlan, load_scene
from piprl.world.maps import load_bundled

BIN_EDGES_M = (0.0, 0.3, 0.6, 1.0, 2.0)  # a bin is (edge_i, edge_i+1]; the first bin is exactly no wall
STEP_M = 0.025


def bin_names() -> list[str]:
    edges = [f"{e:g}" for e in BIN_EDGES_M]
    return ["no wall"] + [f"{a}-{b} m" for a, b in itertools.pairwise(edges)] + [f"> {edges[-1]} m"]


def wall_metres_bin(plan: FloorPlan, tx_xy_m: tuple[float, float], rx_xy_m: np.ndarray) -> np.ndarray:
    """``(N,)`` bin index (into :func:`bin_names`) of the wall metres on each receiver's line to the transmitter."""
    tx = np.asarray(tx_xy_m, dtype=float)
    length_m = np.hypot(*(rx_xy_m - tx).T)
    t = np.linspace(0.0, 1.0, int(length_m.max() / STEP_M) + 2)
    row, col = plan.world_to_cell(tx[0] + (rx_xy_m[:, :1] - tx[0]) * t, tx[1] + (rx_xy_m[:, 1:] - tx[1]) * t)
    inside = plan.inside(row, col)
    wall = np.zeros(row.shape, dtype=bool)
    wall[inside] = plan.mask("wall")[row[inside], col[inside]]
    metres = wall.sum(axis=1) * length_m / (len(t) - 1)
    return np.digitize(metres, np.array(BIN_EDGES_M) + 1e-9)


def tally(bins: np.ndarray, outage: np.ndarray) -> dict:
    names = bin_names()
    return {names[b]: {"receivers": int(np.sum(bins == b)),
                       "outage": round(float(np.mean(outage[bins == b])), 3) if np.any(bins == b) else None}
            for b in range(len(names))}


def outage_by_walls(spec: str, config: RadioConfig = RadioConfig()) -> dict:
    plan = load_bundled("Bowlus")
    wan = read_wan_csv(bundled_wan_csv())
    rm = load_or_build(plan, WAN_TX3_XY_M, config)
    index = receivers_on_lattice(rm, wan["xy"])
    ours = index >= 0
    bins = wall_metres_bin(plan, WAN_TX3_XY_M, wan["xy"][ours])
    out = {"maps": spec, "radio_config": config.digest(),
           "bowlus_wan": tally(bins, wan["link_state"][ours] == 0),
           "bowlus_ours": tally(bins, rm.link_state[index[ours]] == 0)}
    tasks = select_map_tasks(spec, load_tasks())
    all_bins, all_outage = [], []
    for task in tasks:
        scene, tx = load_scene(task.scene), (task.target.x_m, task.target.y_m)
        if not radio_map_path(scene, tx, config).exists():
            continue
        rm = load_or_build(scene, tx, config)
        all_bins.append(wall_metres_bin(scene, tx, rm.paths.rx_xy_m))
        all_outage.append(rm.link_state == 0)
    out["task_radio_maps"] = {"read": len(all_bins), "of": len(tasks)}
    if all_bins:
        out["task_maps"] = tally(np.concatenate(all_bins), np.concatenate(all_outage))
    return out


def shadowed(rows: dict) -> tuple[float, float]:
    """The share of receivers behind any wall and the outage share among them."""
    behind = [r for name, r in rows.items() if name != "no wall" and r["receivers"]]
    n = sum(r["receivers"] for r in behind)
    total = n + rows["no wall"]["receivers"]
    return n / total, sum(r["receivers"] * r["outage"] for r in behind) / max(n, 1)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", default="P-U", help="maps, task ids or ranges of the task file")
    ap.add_argument("--config", default=None, help="a settings file or a radio world (physical, wan)")
    ap.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE")
    args = ap.parse_args()
    from piprl.experiments.settings import load_settings

    out = outage_by_walls(args.maps, load_settings(args.config, args.settings)[0].radio)
    columns = [("Bowlus tx 3, WAN", "bowlus_wan"), ("Bowlus tx 3, ours", "bowlus_ours")]
    if "task_maps" in out:
        columns.append((f"task maps {out['maps']}", "task_maps"))
    print(f"outage share by metres of wall on the line to the transmitter (radio {out['radio_config']}; "
          f"{out['task_radio_maps']['read']} of {out['task_radio_maps']['of']} task radio maps cached)")
    print(f"{'wall on the line':>18} | " + " | ".join(f"{name:>24}" for name, _ in columns))
    for b in bin_names():
        cells = [out[key][b] for _, key in columns]
        print(f"{b:>18} | " + " | ".join(
            f"{c['receivers']:>9,} rx {c['outage']:>9.1%}" if c["outage"] is not None else f"{'-':>24}"
            for c in cells))
    print(f"{'behind any wall':>18} | " + " | ".join(
        "{:>10.0%} of rx {:>6.1%}".format(*shadowed(out[key])) for _, key in columns))
    print(json.dumps(out))
