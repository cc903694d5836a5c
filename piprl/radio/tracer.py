"""Ray-trace a transmitter over a receiver grid with Sionna RT and keep each receiver's strongest paths."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from piprl.radio.config import RadioConfig
from piprl.radio.llvm import import_sionna
from piprl.radio.scene import sionna_scene
from piprl.world.floorplan import FloorPlan

# Sionna's InteractionType bits
NONE, SPECULAR, DIFFUSE, REFRACTION, DIFFRACTION = 0, 1, 2, 4, 8


@dataclass(frozen=True, eq=False)
class TracedPaths:
    """Paths from one transmitter to ``N`` receivers, ``P`` slots each, strongest first.

    Empty slots hold NaN (floats) and -1 (interaction counts). Angles are azimuths in degrees in the world
    frame: ``aoa_deg`` points from the receiver towards where the path arrives from, ``aod_deg`` from the
    transmitter along the departing ray.

    Attributes:
        rx_xy_m: ``(N, 2)`` receiver positions.
        power_dbm: ``(N, P)`` received power with isotropic antennas.
        phase_rad: ``(N, P)`` phase of the complex path gain.
        delay_s: ``(N, P)`` propagation delay.
        aoa_deg, aod_deg: ``(N, P)`` arrival and departure azimuths.
        num_interactions: ``(N, P)`` int8, reflections plus diffractions (0 = line of sight).
        interactions: ``(N, P, D)`` uint8 Sionna interaction types along each path (0 = none).
    """

    rx_xy_m: np.ndarray
    power_dbm: np.ndarray
    phase_rad: np.ndarray
    delay_s: np.ndarray
    aoa_deg: np.ndarray
    aod_deg: np.ndarray
    num_interactions: np.ndarray
    interactions: np.ndarray


def receiver_grid(plan: FloorPlan, config: RadioConfig) -> np.ndarray:
    """``(N, 2)`` world positions of the free cells on the receiver lattice, row by row."""
    rows, cols = np.nonzero(plan.free)
    r0, c0 = config.rx_offset_cells
    n = config.rx_spacing_cells
    keep = ((rows - r0) % n == 0) & ((cols - c0) % n == 0)
    x, y = plan.cell_to_world(rows[keep], cols[keep])
    return np.c_[x, y]


def trace(plan: FloorPlan, tx_xy_m: tuple[float, float], rx_xy_m: np.ndarray, config: RadioConfig,
          progress: Callable[[int], None] | None = None, scene=None) -> TracedPaths:
    """Trace paths from a transmitter at ``tx_xy_m`` to every receiver in ``rx_xy_m`` (``(N, 2)`` metres).

    Specular reflection up to ``config.max_depth``, first-order diffraction if ``config.diffraction``,
    no refraction or diffuse scattering; deterministic. Receivers are solved ``config.rx_chunk`` at a time
    because a single large call loses paths. Paths with an interaction outside the floor-to-ceiling band
    (over the top or under the bottom of a wall prism) are dropped: real walls meet floor and ceiling.
    ``progress`` is called with the number of receivers finished after each chunk. ``scene`` may pass a
    Sionna scene made by :func:`~piprl.radio.scene.sionna_scene` for this plan and config, to reuse it.
    """
    mi, rt = import_sionna()
    scene = scene if scene is not None else sionna_scene(plan, config)
    for name in list(scene.transmitters):
        scene.remove(name)
    scene.add(rt.Transmitter("tx", position=mi.Point3f(float(tx_xy_m[0]), float(tx_xy_m[1]),
                                                        config.tx_height_m)))
    solver = rt.PathSolver(deterministic=True)
    rx_xy_m = np.asarray(rx_xy_m, dtype=float).reshape(-1, 2)
    parts = []
    for start in range(0, len(rx_xy_m), config.rx_chunk):
        chunk = rx_xy_m[start:start + config.rx_chunk]
        receivers = [rt.Receiver(f"rx{i}", position=mi.Point3f(float(x), float(y), config.rx_height_m))
                     for i, (x, y) in enumerate(chunk)]
        scene.add(receivers)
        paths = solver(scene, max_depth=config.max_depth, los=True, specular_reflection=True,
                       diffuse_reflection=False, refraction=False, diffraction=config.diffraction,
                       samples_per_src=config.samples_per_src, max_num_paths_per_src=10**7)
        parts.append(_strongest(paths, len(chunk), config))
        for r in receivers:
            scene.remove(r.name)
        if progress is not None:
            progress(len(chunk))
    if not parts:  # no receivers: empty arrays of the right shapes
        p, d = config.max_paths, config.max_depth
        nan = np.full((0, p), np.nan)
        return TracedPaths(rx_xy_m, nan, nan, nan, nan, nan, np.full((0, p), -1, np.int8),
                           np.zeros((0, p, d), np.uint8))
    fields = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return TracedPaths(rx_xy_m=rx_xy_m, **fields)


def _strongest(paths, n_rx: int, config: RadioConfig) -> dict[str, np.ndarray]:
    """Sionna ``Paths`` for one transmitter → fixed-size arrays of the ``config.max_paths`` strongest."""
    valid = np.asarray(paths.valid)
    n_paths = valid.shape[-1]
    flat = lambda t: np.asarray(t).reshape(n_rx, n_paths)  # noqa: E731  (single antennas, one transmitter)
    valid = flat(valid)
    a = flat(paths.a[0]) + 1j * flat(paths.a[1])
    tau, phi_r, phi_t = flat(paths.tau), np.degrees(flat(paths.phi_r)), np.degrees(flat(paths.phi_t))
    depth = config.max_depth
    inter = np.asarray(paths.interactions).reshape(depth, n_rx, n_paths).transpose(1, 2, 0)  # (N, L, D)
    z = np.asarray(paths.vertices)[..., 2].reshape(depth, n_rx, n_paths).transpose(1, 2, 0)
    outside = ((inter != NONE) & ((z < -1e-3) | (z > config.ceiling_height_m + 1e-3))).any(axis=2)
    keep = valid & ~outside & (np.abs(a) > 0)
    gain = np.abs(a.astype(np.complex128)) ** 2
    power = np.where(keep, 10 * np.log10(np.maximum(gain, 1e-300)) + config.tx_power_dbm, -np.inf)
    order = np.argsort(-power, axis=1, kind="stable")[:, : config.max_paths]
    take = lambda arr: np.take_along_axis(arr, order, axis=1)  # noqa: E731
    p = config.max_paths
    pad = max(0, p - order.shape[1])
    kept = np.pad(take(keep), ((0, 0), (0, pad)))

    def field(arr: np.ndarray, fill) -> np.ndarray:
        out = np.pad(take(arr).astype(float), ((0, 0), (0, pad)), constant_values=fill)
        return np.where(kept, out, fill)

    inter_sorted = np.pad(np.take_along_axis(inter, order[..., None], axis=1), ((0, 0), (0, pad), (0, 0)))
    inter_sorted[~kept] = NONE
    counts = np.where(kept, (inter_sorted != NONE).sum(axis=2), -1).astype(np.int8)
    return {
        "power_dbm": field(power, np.nan),
        "phase_rad": field(np.angle(a), np.nan),
        "delay_s": field(tau, np.nan),
        "aoa_deg": field(phi_r, np.nan),
        "aod_deg": field(phi_t, np.nan),
        "num_interactions": counts,
        "interactions": inter_sorted.astype(np.uint8),
    }
