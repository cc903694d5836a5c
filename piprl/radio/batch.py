"""Build many radio maps at once: one job per floor plan, on local processes or on Ray."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from piprl.files import write_atomically
from piprl.jobs import Backend, memory_gb, run_jobs
from piprl.radio.cache import default_cache_dir, load_or_build, radio_map_path
from piprl.radio.config import RadioConfig

log = logging.getLogger("piprl")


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


def _stamp(path: Path) -> tuple[int, int] | None:
    """The file's inode and mtime: a map written again is renamed into place, so its inode changes even where
    the file system keeps mtimes to the second."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


def _build_plan(scene: str, txs: Sequence[tuple[float, float]], config: RadioConfig, cache_dir: str | None,
                threads: int, rebuild: bool, ship: bool, stop_at_unix_s: float | None = None
                ) -> list[tuple[BuildResult, bytes | None]]:
    """Worker: every transmitter of one plan (bundled, or a floor-plan file), reusing one Sionna scene. With
    ``ship`` (a Ray cluster), each cached file's bytes come back too, for a driver that may not share its disk.
    After ``stop_at_unix_s`` no map is traced any more (cached ones are still read): the ones left out are not
    in the result."""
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
        before = _stamp(path)
        if stop_at_unix_s is not None and time.time() >= stop_at_unix_s and (rebuild or before is None):
            continue
        t0 = time.perf_counter()
        if (rebuild or before is None) and scene_obj is None:
            scene_obj = sionna_scene(plan, config)
        rm = load_or_build(plan, tx, config, cdir, rebuild=rebuild, scene=scene_obj)
        after = _stamp(path)
        cached = before is not None and after == before  # a corrupt or stale file was traced again
        data = path.read_bytes() if ship and after is not None else None
        out.append((BuildResult(scene, tuple(tx), str(path), time.perf_counter() - t0, cached,
                                float((rm.link_state == 0).mean())), data))
    return out


def _keep(result: BuildResult, data: bytes | None, cache_dir: Path | None) -> BuildResult:
    """The result with its file in this machine's cache: written from ``data`` unless it is there already (a
    local Ray, or a cluster on a shared disk), atomically."""
    if data is None:
        return result
    path = (cache_dir or default_cache_dir()) / "radio" / Path(result.path).name
    if path.exists() and path.stat().st_size == len(data) and path.read_bytes() == data:
        return replace(result, path=str(path))
    write_atomically(path, lambda f: f.write(data))
    return replace(result, path=str(path))


def build_many(jobs: dict[str, list[tuple[float, float]]], config: RadioConfig = RadioConfig(),
               cache_dir: Path | None = None, backend: Backend = Backend(workers=2), rebuild: bool = False,
               max_seconds: float | None = None) -> list[BuildResult]:
    """Build (or find in the cache) the radio maps of ``{scene: [tx, ...]}``, with a progress bar.

    With ``max_seconds``, no map is begun after that long (a map under way is finished and cached): the result
    then holds fewer maps than asked for, and the same call later goes on where this one stopped.

    One job per floor plan on ``backend``. Ray jobs get one Dr.Jit thread each (Ray counts one CPU per job);
    local processes share the machine's cores. On a Ray cluster (``backend.address``) a worker's file is copied
    into this machine's cache, so a cluster without a shared disk still leaves every map where later commands
    look for it; a local Ray writes this machine's cache itself. ``rebuild`` traces every map again.
    """
    total = sum(len(v) for v in jobs.values())
    if backend.kind == "ray":
        threads = 1
    else:
        workers = min(len(jobs), backend.workers or os.cpu_count() or 1) if jobs else 1
        free_gb = memory_gb()[1]
        fit = max(1, int(free_gb // config.peak_memory_gb())) if free_gb is not None else workers
        if fit < workers:  # each worker traces with its own Sionna RT: more than fit would be killed for memory
            log.info("tracing %d floor plans at a time, not %d: each needs about %.1f GB and %.1f GB are free", fit,
                     workers, config.peak_memory_gb(), free_gb)
            workers = fit
            backend = replace(backend, workers=fit)
        threads = max(1, (os.cpu_count() or 1) // workers)
    scenes = list(jobs)
    stop_at = time.time() + max_seconds if max_seconds is not None else None
    args = [(scene, jobs[scene], config, str(cache_dir) if cache_dir else None, threads, rebuild,
             backend.kind == "ray" and backend.address is not None, stop_at) for scene in scenes]
    results: list[BuildResult] = []
    with tqdm(total=total, unit="tx", desc="radio maps") as bar:
        for i, done in run_jobs(_build_plan, args, backend, fresh_process=True):  # a trace's memory goes with it
            results += [_keep(r, data, cache_dir) for r, data in done]
            bar.update(len(jobs[scenes[i]]))
            bar.set_postfix_str(f"{scenes[i]} {sum(r.seconds for r, _ in done if not r.cached):.0f} s")
    return results
