"""Radio maps on disk: one compressed file per (floor plan, transmitter, configuration), keyed by content."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from piprl.errors import BadValue
from piprl.files import clip, write_atomically
from piprl.jobs import memory_gb, own_memory_gb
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


def save_radio_map(radio_map: RadioMap, path: Path, key: str) -> None:
    """Write atomically (:func:`piprl.files.write_atomically`)."""
    arrays = _stored(radio_map.paths)
    meta = {"key": key, "format": FORMAT_VERSION, "plan": radio_map.plan_name,
            "tx_xy_m": list(radio_map.tx_xy_m), "config": dataclasses.asdict(radio_map.config)}
    write_atomically(path, lambda f: np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays))


_DTYPE_KINDS = {"rx_xy_m": "f", "power_dbm": "f", "phase_rad": "f", "delay_s": "f", "aoa_deg": "f", "aod_deg": "f",
                "nlos_order": "i", "interactions": "u", "objects": "u"}


MAX_CACHE_BYTES = 4 * 1024 ** 3  # what one radio map may hold decompressed (a 200 m plan at 0.15 m and 25 paths: 2 GB)
_SIONNA_INTERACTIONS = (0, 1, 2, 4, 8)  # none, specular, diffuse, refraction, diffraction


def _headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array's shape and dtype from its ``.npy`` header alone: nothing is decompressed beyond the header, so
    a small file that would inflate to gigabytes is refused before it costs memory."""
    import zipfile

    out = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            if not info.filename.endswith(".npy") or info.filename.count("/"):
                raise ValueError(f"member {info.filename!r} is not an array")
            with zf.open(info) as member:
                version = np.lib.format.read_magic(member)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else \
                    np.lib.format.read_array_header_2_0
                shape, _, dtype = read(member)
            out[info.filename[:-4]] = (tuple(shape), dtype)
    return out


def _check_layout(headers: dict, config: RadioConfig, receivers: int | None) -> None:
    """The arrays a radio map of ``config`` holds, with their dtypes and shapes (``receivers`` of them when known),
    within :data:`MAX_CACHE_BYTES`."""
    names = {f.name for f in dataclasses.fields(TracedPaths)} | {"meta"}
    if set(headers) != names:
        raise ValueError(f"holds arrays {sorted(headers)}, not {sorted(names)}")
    shape, dtype = headers["meta"]
    if shape != () or dtype.kind != "U" or dtype.itemsize > 4 * 1024 * 1024:
        raise ValueError("its metadata is not one short text")
    n, p = headers["power_dbm"][0] if len(headers["power_dbm"][0]) == 2 else (-1, -1)
    if n < 0 or not 1 <= p <= config.max_paths or (receivers is not None and n != receivers):
        raise ValueError(f"power_dbm has shape {headers['power_dbm'][0]}, not ({receivers or 'N'}, "
                         f"up to {config.max_paths})")
    total = 0
    for name, (shape, dtype) in headers.items():
        if name == "meta":
            continue
        ok = (shape == (n, 2) if name == "rx_xy_m" else
              len(shape) == 3 and shape[:2] == (n, p) and shape[2] <= max(config.max_depth, 1)
              if name in ("interactions", "objects") else shape == (n, p))
        if not ok or dtype.kind != _DTYPE_KINDS[name] or dtype.itemsize > 8:
            raise ValueError(f"{name} has shape {shape} and dtype {dtype}")
        total += int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if total > MAX_CACHE_BYTES:
        raise ValueError(f"its arrays would take {total / 1024 ** 3:.1f} GiB")


def _check_values(fields: dict[str, np.ndarray], config: RadioConfig, receivers: np.ndarray | None) -> None:
    """Values a traced radio map of ``config`` can hold: the plan's own receiver lattice, powers below the
    transmitted power, angles, phases and delays in range where a path is, Sionna's interaction codes."""
    if receivers is not None and not np.array_equal(fields["rx_xy_m"], receivers):
        raise ValueError("its receivers are not this plan's receiver lattice")
    if not np.isfinite(fields["rx_xy_m"]).all():
        raise ValueError("receiver positions are not finite")
    power = fields["power_dbm"]
    path = np.isfinite(power)
    if np.isinf(power).any() or (power[path] > config.tx_power_dbm + 1e-3).any() or (power[path] < -1000).any():
        raise ValueError("it holds powers no path can have (above the transmitted power, or infinite)")
    for name, low, high in (("aoa_deg", -180, 180), ("aod_deg", -180, 180), ("phase_rad", -np.pi - 1e-3, np.pi + 1e-3),
                            ("delay_s", 0, 1e-3)):
        v = fields[name][path]
        if not (np.isfinite(v).all() and (v >= low).all() and (v <= high).all()):
            raise ValueError(f"{name} is out of range where a path is")
    order = fields["nlos_order"]
    if (order < -1).any() or (order > 2 * max(config.max_depth, 1)).any():
        raise ValueError("nlos_order is out of range")
    if not np.isin(fields["interactions"], _SIONNA_INTERACTIONS).all() or (fields["objects"] > 3).any():
        raise ValueError("interactions or objects hold codes the tracer never writes")


def read_radio_map(path: Path, key: str, config: RadioConfig, receivers: np.ndarray | None = None) -> RadioMap:
    """Read a cached radio map, refusing anything that is not exactly the one asked for.

    Nothing in the file is trusted first: it must be a regular file; every array's header is checked (names,
    dtypes, shapes against ``config`` and the ``(N, 2)`` ``receivers`` of the plan's lattice, the total size)
    before any array is decompressed; then the metadata (format version and content key) and every value
    (:func:`_check_values`). Any failure means "corrupt" (or "stale": another key or format version), and the
    caller rebuilds.

    Raises:
        ValueError: the file is corrupt or stale.
    """
    try:
        if not path.is_file():
            raise ValueError("not a regular file")
        _check_layout(_headers(path), config, None if receivers is None else len(receivers))
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"][()]))
            fields = {f.name: np.asarray(z[f.name]) for f in dataclasses.fields(TracedPaths)}
    except Exception as e:  # zlib, zip, npy-header and JSON errors alike: the file cannot be read
        raise ValueError(f"corrupt radio map {path}: {type(e).__name__}: {clip(str(e), 160)}") from e
    if not isinstance(meta, dict):
        raise ValueError(f"corrupt radio map {path}: metadata is a {type(meta).__name__}, not an object")
    if meta.get("format") != FORMAT_VERSION or meta.get("key") != key:
        raise ValueError(f"stale radio map {path}: built for another plan, transmitter or configuration")
    tx = meta.get("tx_xy_m")
    if not (isinstance(meta.get("plan"), str) and isinstance(tx, list) and len(tx) == 2
            and all(isinstance(v, int | float) and np.isfinite(v) for v in tx)):
        raise ValueError(f"corrupt radio map {path}: metadata 'plan' or 'tx_xy_m' is missing or malformed")
    try:
        _check_values(fields, config, receivers)
    except ValueError as e:
        raise ValueError(f"corrupt radio map {path}: {e}") from None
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
    check_memory(config, len(rx))
    return RadioMap(plan.name, tx, config, trace(plan, tx, rx, config, progress=progress, scene=scene))


def check_memory(config: RadioConfig, receivers: int, memory: tuple[float | None, float | None] | None = None
                 ) -> None:
    """Refuse a trace of ``receivers`` that needs more memory than the machine has at all, rather than let the
    system kill it part way; warn when it needs more than is free to it now. ``memory`` is ``(total, available)``
    in GB; by default this machine's (:func:`~piprl.jobs.memory_gb`), with what this process holds counted as
    available: a worker's earlier trace left memory it reuses, so only other processes' memory is in the way."""
    if memory is None:
        total_gb, free_gb = memory_gb()
        free_gb = None if free_gb is None else free_gb + own_memory_gb()
    else:
        total_gb, free_gb = memory
    need_gb = config.peak_memory_gb(receivers)
    what = f"tracing at {config.samples_per_src:,} rays, {min(receivers, config.receivers_per_call):,} receivers a call"
    if total_gb is not None and need_gb > total_gb:
        raise BadValue(f"{what}, takes about {need_gb:.1f} GB and this machine has {total_gb:.1f} GB: lower "
                       f"radio.rx_chunk (radio maps then differ slightly from those of the default chunk) or "
                       f"radio.samples_per_src")
    if free_gb is not None and need_gb > free_gb:
        log.warning("%s, takes about %.1f GB and %.1f GB are free now: other programs may be stopped for memory",
                    what, need_gb, free_gb)


def _expected_time(receivers: int, config: RadioConfig) -> str:
    """What a trace will take, roughly, in words (:meth:`RadioConfig.trace_cpu_s`)."""
    seconds = config.trace_cpu_s(receivers)
    if seconds < 10:
        return "seconds"
    return f"about {seconds:.0f} CPU-seconds" if seconds < 90 else f"about {seconds / 60:.0f} CPU-minutes"


def load_or_build(plan: FloorPlan, tx_xy_m: tuple[float, float], config: RadioConfig = RadioConfig(),
                  cache_dir: Path | None = None, progress: Callable[[int], None] | None = None,
                  rebuild: bool = False, scene=None) -> RadioMap:
    """The radio map from the cache, or traced and cached when missing, corrupt or stale."""
    tx_xy_m = check_transmitter(plan, tx_xy_m)
    key = radio_map_key(plan, tx_xy_m, config)
    path = radio_map_path(plan, tx_xy_m, config, cache_dir)
    receivers = receiver_grid(plan, config)
    if path.exists() and not rebuild:
        try:
            return read_radio_map(path, key, config, receivers)
        except ValueError as e:
            log.warning("%s; rebuilding it", e)
    # the first run of any command traces its radio maps: say so, rather than sit silent for seconds
    log.info("tracing the radio map of %s for a transmitter at (%.2f, %.2f) m with Sionna RT (%s receivers at "
             "%s rays: %s; cached at %s)", plan.name or "the floor plan", *tx_xy_m, f"{len(receivers):,}",
             f"{config.samples_per_src:,}", _expected_time(len(receivers), config), path)
    radio_map = build_radio_map(plan, tx_xy_m, config, progress, scene)
    try:
        save_radio_map(radio_map, path, key)
    except OSError as e:  # a read-only or full cache: keep the traced map, just do not cache it
        log.warning("cannot cache the radio map at %s (%s); using it uncached", path, e)
        return _as_cached(radio_map)
    # the cache stores float32: hand back what a later load will see, so a run never depends on whether the
    # map was traced or read (a resumed training run found the difference)
    return read_radio_map(path, key, config, receivers)
