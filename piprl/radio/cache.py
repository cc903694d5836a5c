"""Radio maps on disk: one compressed file per (floor plan, transmitter, configuration), keyed by content."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from piprl.errors import BadValue
from piprl.radio.config import RadioConfig
from piprl.radio.radiomap import RadioMap
from piprl.radio.tracer import TracedPaths, receiver_grid, trace
from piprl.world.floorplan import FloorPlan

FORMAT_VERSION = 2  # 2: NLOS order, the objects each interaction met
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
    return (cache_dir or default_cache_dir()) / "radio" / f"{plan.slug}_tx{tx}_{key[:16]}.npz"


def _stored(paths: TracedPaths) -> dict[str, np.ndarray]:
    """The arrays as the cache stores them: float32 except the receiver positions."""
    arrays = {f.name: getattr(paths, f.name) for f in dataclasses.fields(TracedPaths)}
    return {k: v.astype(np.float32) if v.dtype == np.float64 and k != "rx_xy_m" else v for k, v in arrays.items()}


def _as_cached(radio_map: RadioMap) -> RadioMap:
    """The map with the cache's precision, so a run never depends on whether a map was cached."""
    paths = TracedPaths(**{k: v.astype(np.float64) if v.dtype == np.float32 else v
                           for k, v in _stored(radio_map.paths).items()})
    return dataclasses.replace(radio_map, paths=paths)


def write_atomically(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """``write(f)`` into a temporary file of its own beside ``path``, renamed into place when complete: an
    interrupted write leaves no file, and processes writing the same path at once never mix their bytes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_radio_map(radio_map: RadioMap, path: Path, key: str) -> None:
    """Write atomically (:func:`write_atomically`)."""
    arrays = _stored(radio_map.paths)
    meta = {"key": key, "format": FORMAT_VERSION, "plan": radio_map.plan_name,
            "tx_xy_m": list(radio_map.tx_xy_m), "config": dataclasses.asdict(radio_map.config)}
    write_atomically(path, lambda f: np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays))


_DTYPE_KINDS = {"rx_xy_m": "f", "power_dbm": "f", "phase_rad": "f", "delay_s": "f", "aoa_deg": "f", "aod_deg": "f",
                "nlos_order": "i", "interactions": "u", "objects": "u"}


def read_radio_map(path: Path, key: str, config: RadioConfig) -> RadioMap:
    """Read a cached radio map, refusing anything that is not exactly the one asked for.

    Any failure to read or to validate (bad zip, failed CRC, a damaged stream or array header, metadata of
    the wrong shape or type, missing or mistyped arrays, inconsistent shapes) means "corrupt"; a different key
    or format version means "stale". Either way the caller rebuilds; nothing in the file is trusted first.

    Raises:
        ValueError: the file is corrupt or stale.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"][()]))
            fields = {f.name: np.asarray(z[f.name]) for f in dataclasses.fields(TracedPaths)}
    except Exception as e:  # zlib, zip, npy-header and JSON errors alike: the file cannot be read
        raise ValueError(f"corrupt radio map {path}: {type(e).__name__}: {e}") from e
    if not isinstance(meta, dict):
        raise ValueError(f"corrupt radio map {path}: metadata is a {type(meta).__name__}, not an object")
    if meta.get("format") != FORMAT_VERSION or meta.get("key") != key:
        raise ValueError(f"stale radio map {path}: built for another plan, transmitter or configuration")
    tx = meta.get("tx_xy_m")
    if not (isinstance(meta.get("plan"), str) and isinstance(tx, list) and len(tx) == 2
            and all(isinstance(v, int | float) and np.isfinite(v) for v in tx)):
        raise ValueError(f"corrupt radio map {path}: metadata 'plan' or 'tx_xy_m' is missing or malformed")
    for name, arr in fields.items():
        if arr.dtype.kind != _DTYPE_KINDS[name]:
            raise ValueError(f"corrupt radio map {path}: {name} has dtype {arr.dtype}")
    if fields["power_dbm"].ndim != 2:
        raise ValueError(f"corrupt radio map {path}: power_dbm has shape {fields['power_dbm'].shape}")
    n, p = fields["power_dbm"].shape
    for name, arr in fields.items():
        ok = (arr.shape == (n, 2) if name == "rx_xy_m" else
              arr.ndim == 3 and arr.shape[:2] == (n, p) if name in ("interactions", "objects") else
              arr.shape == (n, p))
        if not ok:
            raise ValueError(f"corrupt radio map {path}: {name} has shape {arr.shape}")
    if not np.isfinite(fields["rx_xy_m"]).all():
        raise ValueError(f"corrupt radio map {path}: receiver positions are not finite")
    paths = TracedPaths(**{k: v.astype(np.float64) if v.dtype == np.float32 else v
                           for k, v in fields.items()})
    return RadioMap(meta["plan"], (float(tx[0]), float(tx[1])), config, paths)


def check_transmitter(plan: FloorPlan, tx_xy_m: tuple[float, float]) -> tuple[float, float]:
    """``tx_xy_m`` as floats, if it is a finite point on a free cell of ``plan``.

    Raises:
        ValueError: the point is not finite, lies outside the floor plan, or inside a wall or furniture.
    """
    try:
        x, y = (float(v) for v in tx_xy_m)
    except (TypeError, ValueError):
        raise BadValue(f"a transmitter position is two numbers (x, y) in metres, got {tx_xy_m!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise BadValue(f"transmitter ({x}, {y}) is not a finite position")
    x0, x1, y0, y1 = plan.extent_m
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise BadValue(f"transmitter ({x:.2f}, {y:.2f}) lies outside {plan.name or 'the floor plan'} "
                         f"(x {x0:.2f} to {x1:.2f}, y {y0:.2f} to {y1:.2f} m)")
    if not bool(plan.is_free(x, y)):
        raise BadValue(f"transmitter ({x:.2f}, {y:.2f}) lies inside a wall or furniture of "
                         f"{plan.name or 'the floor plan'}; put it on open floor")
    return x, y


def build_radio_map(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig = RadioConfig(),
                    progress: Callable[[int], None] | None = None, scene=None) -> RadioMap:
    """Trace a radio map (no cache); ``scene`` reuses a Sionna scene of this plan and config.

    Raises:
        ValueError: the transmitter is not on open floor of the plan (:func:`check_transmitter`).
    """
    tx = check_transmitter(plan, tx_xy_m)
    rx = receiver_grid(plan, config)
    return RadioMap(plan.name, tx, config, trace(plan, tx, rx, config, progress=progress, scene=scene))


def load_or_build(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig = RadioConfig(),
                  cache_dir: Path | None = None, progress: Callable[[int], None] | None = None,
                  rebuild: bool = False, scene=None) -> RadioMap:
    """The radio map from the cache, or traced and cached when missing, corrupt or stale."""
    tx_xy_m = check_transmitter(plan, tx_xy_m)
    key = radio_map_key(plan, tx_xy_m, config)
    path = radio_map_path(plan, tx_xy_m, config, cache_dir)
    if path.exists() and not rebuild:
        try:
            return read_radio_map(path, key, config)
        except ValueError as e:
            log.warning("%s; rebuilding it", e)
    # the first run of any command traces its radio maps: say so, rather than sit silent for seconds
    log.info("tracing the radio map of %s for a transmitter at (%.2f, %.2f) m with Sionna RT (seconds to a "
             "minute; cached at %s)", plan.name or "the floor plan", *tx_xy_m, path)
    radio_map = build_radio_map(plan, tx_xy_m, config, progress, scene)
    try:
        save_radio_map(radio_map, path, key)
    except OSError as e:  # a read-only or full cache: keep the traced map, just do not cache it
        log.warning("cannot cache the radio map at %s (%s); using it uncached", path, e)
        return _as_cached(radio_map)
    # the cache stores float32: hand back what a later load will see, so a run never depends on whether the
    # map was traced or read (a resumed training run found the difference)
    return read_radio_map(path, key, config)
