"""Radio maps on disk: one compressed file per (floor plan, transmitter, configuration), keyed by content."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from piprl.radio.config import RadioConfig
from piprl.radio.radiomap import RadioMap
from piprl.radio.tracer import TracedPaths, receiver_grid, trace
from piprl.world.floorplan import FloorPlan

FORMAT_VERSION = 1
log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$PIPRL_CACHE_DIR`` if set, else ``~/.cache/piprl``."""
    return Path(os.environ.get("PIPRL_CACHE_DIR") or Path.home() / ".cache" / "piprl")


def radio_map_key(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig) -> str:
    """Content hash of everything the traced paths depend on: grid, frame, transmitter, tracing settings."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(plan.cells).tobytes())
    h.update(json.dumps([plan.shape, plan.resolution_m, plan.origin_m, [round(float(v), 3) for v in tx_xy_m],
                         config.trace_fields(), FORMAT_VERSION]).encode())
    return h.hexdigest()


def radio_map_path(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig,
                   cache_dir: Path | None = None) -> Path:
    key = radio_map_key(plan, tx_xy_m, config)
    tx = f"{tx_xy_m[0]:.2f}_{tx_xy_m[1]:.2f}"
    return (cache_dir or default_cache_dir()) / "radio" / f"{plan.name or 'plan'}_tx{tx}_{key[:16]}.npz"


def save_radio_map(radio_map: RadioMap, path: Path, key: str) -> None:
    """Write atomically (a temporary file renamed into place), so an interrupted write leaves no file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f.name: getattr(radio_map.paths, f.name) for f in dataclasses.fields(TracedPaths)}
    arrays = {k: v.astype(np.float32) if v.dtype == np.float64 and k != "rx_xy_m" else v
              for k, v in arrays.items()}
    meta = {"key": key, "format": FORMAT_VERSION, "plan": radio_map.plan_name,
            "tx_xy_m": list(radio_map.tx_xy_m), "config": dataclasses.asdict(radio_map.config)}
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_radio_map(path: Path, key: str, config: RadioConfig) -> RadioMap:
    """Read a cached radio map, refusing anything that is not exactly the one asked for.

    Raises:
        ValueError: the file is corrupt (bad zip, failed CRC, missing arrays, inconsistent shapes) or
            stale (a different key or format version).
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            fields = {f.name: z[f.name] for f in dataclasses.fields(TracedPaths)}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as e:
        raise ValueError(f"corrupt radio map {path}: {e}") from e
    if meta.get("format") != FORMAT_VERSION or meta.get("key") != key:
        raise ValueError(f"stale radio map {path}: built for another plan, transmitter or configuration")
    n, p = fields["power_dbm"].shape
    for name, arr in fields.items():
        if arr.shape[:2] != ((n, 2) if name == "rx_xy_m" else (n, p)):
            raise ValueError(f"corrupt radio map {path}: {name} has shape {arr.shape}")
    paths = TracedPaths(**{k: v.astype(np.float64) if v.dtype == np.float32 else v
                           for k, v in fields.items()})
    return RadioMap(meta["plan"], tuple(meta["tx_xy_m"]), config, paths)


def build_radio_map(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig = RadioConfig(),
                    progress: Callable[[int], None] | None = None, scene=None) -> RadioMap:
    """Trace a radio map (no cache); ``scene`` reuses a Sionna scene of this plan and config."""
    rx = receiver_grid(plan, config)
    return RadioMap(plan.name, (float(tx_xy_m[0]), float(tx_xy_m[1])), config,
                    trace(plan, tx_xy_m, rx, config, progress=progress, scene=scene))


def load_or_build(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig = RadioConfig(),
                  cache_dir: Path | None = None, progress: Callable[[int], None] | None = None,
                  rebuild: bool = False, scene=None) -> RadioMap:
    """The radio map from the cache, or traced and cached when missing, corrupt or stale."""
    key = radio_map_key(plan, tx_xy_m, config)
    path = radio_map_path(plan, tx_xy_m, config, cache_dir)
    if path.exists() and not rebuild:
        try:
            return read_radio_map(path, key, config)
        except ValueError as e:
            log.warning("%s; rebuilding it", e)
    radio_map = build_radio_map(plan, tx_xy_m, config, progress, scene)
    save_radio_map(radio_map, path, key)
    # the cache stores float32: hand back what a later load will see, so a run never depends on whether the
    # map was traced or read (a resumed training run found the difference)
    return read_radio_map(path, key, config)
