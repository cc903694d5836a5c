"""Where the strongest traced path comes from, by the receiver's true link state, and whether its AoA points home.

Over every receiver of the task radio maps of ``--maps``, grouped by true link state: what the strongest path
does (line of sight, straight through walls or furniture without a bounce, bounces with or without crossings)
and how far its angle of arrival lies from the bearing to the transmitter. Reverse AoA walks along that angle,
so where it points at the transmitter, walking it back is a good policy whatever the link state says.

``--config`` (a settings file or a radio world: ``physical``, ``wan``) and ``--set`` trace under another radio.
Also printed: the radio maps' outage share, and the targets whose class (the link state at the start, as the
task generator decides it) is not the task file's under this radio: a world where many change needs its own
task file. The last line is JSON.

    python benchmarks/strongest_path.py --maps P-U
    python benchmarks/strongest_path.py --maps P-U --config wan
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from piprl.navigation.tasks import load_tasks, select_map_tasks
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import CLASS_NAMES
from piprl.radio.config import RadioConfig
from piprl.radio.tracer import DIFFRACTION, REFRACTION, SPECULAR
from piprl.world import load_scene, wrap_deg


def path_kind(bounces: int, crossings: int) -> str:
    """A strongest path's kind from its numbers of bounces (reflections, diffractions) and refractions."""
    if bounces == 0:
        return "through walls or furniture" if crossings else "line of sight"
    return f"{bounces} bounce{'s' if bounces > 1 else ''}" + (" and crossings" if crossings else "")


def strongest_paths(spec: str, within_deg: float, config: RadioConfig = RadioConfig()) -> dict:
    kinds: dict[int, Counter] = {c: Counter() for c in (1, 2, 3)}
    errors: dict[int, list[np.ndarray]] = {c: [] for c in (1, 2, 3)}
    tasks = select_map_tasks(spec, load_tasks())
    outage, changed = [], []
    for task in tasks:
        rm = load_or_build(load_scene(task.scene), (task.target.x_m, task.target.y_m), config)
        p, state = rm.paths, rm.link_state
        outage.append(float(np.mean(state == 0)))
        at_start = int(rm.link_state_at(task.start.x_m, task.start.y_m))
        if at_start != task.target.link_state:
            changed.append({"task": task.id, "task_file": CLASS_NAMES[task.target.link_state],
                            "here": CLASS_NAMES[at_start]})
        to_tx = np.degrees(np.arctan2(task.target.y_m - p.rx_xy_m[:, 1], task.target.x_m - p.rx_xy_m[:, 0]))
        error = np.abs(wrap_deg(p.aoa_deg[:, 0] - to_tx))
        first = p.interactions[:, 0]
        bounces = ((first == SPECULAR) | (first == DIFFRACTION)).sum(axis=-1)
        crossings = (first == REFRACTION).sum(axis=-1)
        for c in kinds:
            sel = state == c
            errors[c].append(error[sel])
            kinds[c].update(path_kind(int(b), int(r)) for b, r in zip(bounces[sel], crossings[sel], strict=True))
    out = {"maps": spec, "radio_maps": len(tasks), "within_deg": within_deg, "radio_config": config.digest(),
           "outage_share_mean": round(float(np.mean(outage)), 4), "outage_share_worst": round(float(max(outage)), 4),
           "targets_changing_class": changed, "classes": {}}
    for c, counts in kinds.items():
        e = np.concatenate(errors[c])
        total = sum(counts.values())
        out["classes"][CLASS_NAMES[c]] = {
            "receivers": total, "aoa_error_median_deg": round(float(np.median(e)), 1),
            "aoa_within": round(float(np.mean(e <= within_deg)), 3),
            "kinds": {k: round(v / total, 3) for k, v in counts.most_common()}}
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", default="P-U", help="maps, task ids or ranges of the task file")
    ap.add_argument("--within-deg", type=float, default=20.0, help="an AoA this close to the bearing points home")
    ap.add_argument("--config", default=None, help="a settings file or a radio world (physical, wan)")
    ap.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE")
    args = ap.parse_args()
    from piprl.experiments.settings import load_settings

    out = strongest_paths(args.maps, args.within_deg, load_settings(args.config, args.settings)[0].radio)
    print(f"{out['radio_maps']} radio maps of {out['maps']}, the strongest traced path by true link state:")
    for name, c in out["classes"].items():
        kinds = ", ".join(f"{k} {v:.0%}" for k, v in c["kinds"].items() if v >= 0.005)
        print(f"  {name}: {c['receivers']:,} receivers; AoA within {args.within_deg:g}° of the transmitter for "
              f"{c['aoa_within']:.0%} (median {c['aoa_error_median_deg']}°); {kinds}")
    print(f"outage: {out['outage_share_mean']:.1%} of receivers on average, {out['outage_share_worst']:.1%} on the "
          f"worst radio map; {len(out['targets_changing_class'])} of {out['radio_maps']} targets change class here"
          + "".join(f"\n  {c['task']}: {c['task_file']} in the task file, {c['here']} here"
                    for c in out["targets_changing_class"]))
    print(json.dumps(out))
