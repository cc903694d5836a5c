"""Seconds to trace one radio map, per setting, on the largest bundled map (Bowlus, about 5,000 receivers).

Each setting trades fidelity for time; the first trace in a process also pays Dr.Jit's kernel compilation, so
a warm-up trace runs first and the figures are steady-state medians.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from piprl.radio.config import RadioConfig
from piprl.radio.scene import sionna_scene
from piprl.radio.tracer import receiver_grid, trace
from piprl.radio.wan_reference import WAN_TX3_XY_M
from piprl.world import load_bundled

SETTINGS = {  # the radio as given first, then one change each
    "as given": {},
    "no refraction (opaque walls)": {"refraction": False},
    "no diffraction": {"diffraction": False},
    "depth 4": {"max_depth": 4},
    "depth 6": {"max_depth": 6},
    "10k rays": {"samples_per_src": 10_000},
    "wall core loss 30 dB/m": {"wall_core_db_per_m": 30.0},
}


def describe(config: RadioConfig) -> str:
    """The settings that set a trace's cost, from the configuration itself."""
    on = lambda flag: "on" if flag else "off"  # noqa: E731
    core = f", {config.wall_core_db_per_m:g} dB/m inside walls" if config.wall_core_db_per_m else ""
    return (f"{config.samples_per_src:,} rays, depth {config.max_depth}, refraction {on(config.refraction)}, "
            f"diffraction {on(config.diffraction)}{core}")


def run(repeats: int, which: list[str], base: RadioConfig = RadioConfig()) -> None:
    plan = load_bundled("Bowlus")
    tx = WAN_TX3_XY_M
    for name in which:
        config = dataclasses.replace(base, **SETTINGS[name])
        scene = sionna_scene(plan, config)
        rx = receiver_grid(plan, config)
        trace(plan, tx, rx[:50], config, scene=scene)  # warm-up: kernel compilation
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            paths = trace(plan, tx, rx, config, scene=scene)
            times.append(time.perf_counter() - t0)
        per_rx = (paths.power_dbm == paths.power_dbm).sum(1).mean()
        print(f"{name} ({describe(config)}): median {statistics.median(times):.1f} s over {repeats} "
              f"(min {min(times):.1f}), {len(rx)} receivers, {per_rx:.1f} paths kept per receiver")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--all", action="store_true", help="every setting (default: only the radio as given)")
    ap.add_argument("--config", help="a settings file or a radio world (quick, physical, wan; default: the defaults)")
    args = ap.parse_args()
    from piprl.experiments.settings import load_settings

    run(args.repeats, list(SETTINGS) if args.all else [next(iter(SETTINGS))], load_settings(args.config)[0].radio)
