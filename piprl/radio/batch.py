"""Build many radio maps at once: one job per floor plan, several plans in parallel processes."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from piprl.radio.cache import load_or_build, radio_map_path
from piprl.radio.config import RadioConfig


@dataclass(frozen=True)
class BuildResult:
    scene: str
    tx_xy_m: tuple[float, float]
    path: str
    seconds: float
    cached: bool
    outage_share: float  # receivers with no detectable path, of all receivers


def outage_by_scene(results: Sequence[BuildResult]) -> dict[str, float]:
    """Each floor plan's outage share, the mean over its radio maps (fractions), in the order plans first occur."""
    shares: dict[str, list[float]] = {}
    for r in results:
        shares.setdefault(r.scene, []).append(r.outage_share)
    return {scene: sum(v) / len(v) for scene, v in shares.items()}


def _build_plan(scene: str, txs: Sequence[tuple[float, float]], config: RadioConfig, cache_dir: str | None,
                threads: int) -> list[BuildResult]:
    """Worker: every transmitter of one plan (bundled, or a floor-plan file), reusing one Sionna scene."""
    from piprl.radio.llvm import import_sionna
    from piprl.radio.scene import sionna_scene
    from piprl.world.maps import load_scene

    import_sionna()
    import drjit as dr

    dr.set_thread_count(threads)
    plan = load_scene(scene)
    cdir = Path(cache_dir) if cache_dir else None
    scene_obj = None
    out = []
    for tx in txs:
        path = radio_map_path(plan, tx, config, cdir)
        cached = path.exists()
        t0 = time.perf_counter()
        if not cached and scene_obj is None:
            scene_obj = sionna_scene(plan, config)
        rm = load_or_build(plan, tx, config, cdir, scene=scene_obj)
        out.append(BuildResult(scene, tx, str(path), time.perf_counter() - t0, cached,
                               float((rm.link_state == 0).mean())))
    return out


def build_many(jobs: dict[str, list[tuple[float, float]]], config: RadioConfig = RadioConfig(),
               cache_dir: Path | None = None, processes: int = 2) -> list[BuildResult]:
    """Build (or find in the cache) the radio maps of ``{scene: [tx, ...]}``, with a progress bar."""
    total = sum(len(v) for v in jobs.values())
    threads = max(1, (os.cpu_count() or 1) // max(1, processes))
    results: list[BuildResult] = []
    with tqdm(total=total, unit="tx", desc="radio maps") as bar, \
            ProcessPoolExecutor(max_workers=processes) as pool:
        futures = {pool.submit(_build_plan, scene, txs, config, str(cache_dir) if cache_dir else None, threads):
                   scene for scene, txs in jobs.items()}
        for f in as_completed(futures):
            done = f.result()
            results += done
            bar.update(len(done))
            bar.set_postfix_str(f"{futures[f]} {sum(r.seconds for r in done if not r.cached):.0f} s")
    return results
