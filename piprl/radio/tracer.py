"""Ray-trace a transmitter over a receiver grid with Sionna RT and keep each receiver's strongest paths."""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from piprl.errors import BadValue
from piprl.radio.config import CROSSING_ORDERS, RadioConfig
from piprl.radio.llvm import import_sionna
from piprl.radio.scene import sionna_scene
from piprl.world.floorplan import FloorPlan

# Sionna's InteractionType bits
NONE, SPECULAR, DIFFUSE, REFRACTION, DIFFRACTION = 0, 1, 2, 4, 8
# what an interaction met
NO_OBJECT, WALL, FURNITURE, OTHER = 0, 1, 2, 3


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
        nlos_order: ``(N, P)`` int8, each path's NLOS order (:func:`path_order`; 0 = line of sight, -1 = empty).
        interactions: ``(N, P, D)`` uint8 Sionna interaction types along each path (0 = none).
        objects: ``(N, P, D)`` uint8 what each interaction met: 0 none, 1 a wall, 2 furniture, 3 anything else.
    """

    rx_xy_m: np.ndarray
    power_dbm: np.ndarray
    phase_rad: np.ndarray
    delay_s: np.ndarray
    aoa_deg: np.ndarray
    aod_deg: np.ndarray
    nlos_order: np.ndarray
    interactions: np.ndarray
    objects: np.ndarray


def receiver_grid(plan: FloorPlan, config: RadioConfig) -> np.ndarray:
    """``(N, 2)`` world positions of the free cells on the receiver lattice, row by row."""
    rows, cols = np.nonzero(plan.free)
    r0, c0 = config.rx_offset_cells
    n = config.rx_spacing_cells
    keep = ((rows - r0) % n == 0) & ((cols - c0) % n == 0)
    x, y = plan.cell_to_world(rows[keep], cols[keep])
    return np.c_[x, y]


@contextmanager
def rays_within(elevation_deg: float):
    """While inside, Sionna RT's solver shoots its rays within ``elevation_deg`` of the horizontal
    (``RadioConfig.ray_elevation_deg``): its Fibonacci lattice on the unit square, whose second coordinate
    sets the height z = 1 - 2y of a direction on the sphere, squeezed to |z| <= sin(elevation). Sionna RT
    offers no option for the directions, so the deterministic candidate generator's lattice is swapped for the
    call and put back after it, also on an error. 90 leaves Sionna RT as it is."""
    if elevation_deg >= 90:
        yield
        return
    mi, _ = import_sionna()
    import sionna.rt.path_solvers.sb_deterministic as generator

    sphere = getattr(generator, "fibonacci_lattice", None)
    if sphere is None:
        raise BadValue("radio.ray_elevation_deg below 90 needs the ray lattice of sionna-rt 2.2 "
                       "(sionna.rt.path_solvers.sb_deterministic.fibonacci_lattice), which this sionna-rt lacks")
    band = math.sin(math.radians(elevation_deg))

    def lattice(num_points: int):
        p = sphere(num_points)
        return mi.Point2f(p.x, 0.5 + (p.y - 0.5) * band)

    generator.fibonacci_lattice = lattice
    try:
        yield
    finally:
        generator.fibonacci_lattice = sphere


def trace(plan: FloorPlan, tx_xy_m: tuple[float, float], rx_xy_m: np.ndarray, config: RadioConfig,
          progress: Callable[[int], None] | None = None, scene=None) -> TracedPaths:
    """Trace paths from a transmitter at ``tx_xy_m`` to every receiver in ``rx_xy_m`` (``(N, 2)`` metres).

    Specular reflection and refraction (transmission through walls and furniture, if ``config.refraction``) up
    to ``config.max_depth`` interactions, first-order diffraction if ``config.diffraction``, no diffuse
    scattering; deterministic. Receivers are solved ``config.receivers_per_call`` at a time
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
    per_call = config.receivers_per_call
    tx_xyz = (float(tx_xy_m[0]), float(tx_xy_m[1]), config.tx_height_m)
    with rays_within(config.ray_elevation_deg):  # once for every solver call of this trace
        for start in range(0, len(rx_xy_m), per_call):
            chunk = rx_xy_m[start:start + per_call]
            receivers = [rt.Receiver(f"rx{i}", position=mi.Point3f(float(x), float(y), config.rx_height_m))
                         for i, (x, y) in enumerate(chunk)]
            scene.add(receivers)
            paths = solver(scene, max_depth=config.max_depth, los=True, specular_reflection=True,
                           diffuse_reflection=False, refraction=config.refraction, diffraction=config.diffraction,
                           samples_per_src=config.samples_per_src, max_num_paths_per_src=10**7, seed=config.seed)
            ids = {name: o.object_id for name, o in scene.objects.items()}
            rx_xyz = np.c_[chunk, np.full(len(chunk), config.rx_height_m)]
            parts.append(_strongest(paths, len(chunk), config, tx_xyz, rx_xyz, ids.get("walls", -1),
                                    ids.get("furniture", -1)))
            for r in receivers:
                scene.remove(r.name)
            if progress is not None:
                progress(len(chunk))
    if not parts:  # no receivers: empty arrays of the right shapes
        p, d = config.max_paths, config.max_depth
        nan = np.full((0, p), np.nan)
        return TracedPaths(rx_xy_m, nan, nan, nan, nan, nan, np.full((0, p), -1, np.int8),
                           np.zeros((0, p, d), np.uint8), np.zeros((0, p, d), np.uint8))
    fields = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return TracedPaths(rx_xy_m=rx_xy_m, **fields)


def path_order(interactions: np.ndarray, crossing_order: str = "second") -> np.ndarray:
    """The NLOS order of paths from their ``(..., D)`` interaction types: the number of reflections and
    diffractions, plus what crossings of walls and furniture add (``RadioConfig.crossing_order``): ``"second"``
    makes a path with any refraction at least second order, ``"one"`` adds one per crossing (a refraction in and
    one out, so an odd count rounds up), ``"none"`` nothing."""
    bounces = ((interactions == SPECULAR) | (interactions == DIFFRACTION)).sum(axis=-1)
    refractions = (interactions == REFRACTION).sum(axis=-1)
    if crossing_order == "one":
        return bounces + (refractions + 1) // 2
    if crossing_order == "second":
        return np.where(refractions > 0, np.maximum(bounces, 2), bounces)
    if crossing_order == "none":
        return bounces
    raise BadValue(f"crossing_order: one of {', '.join(CROSSING_ORDERS)}, got {crossing_order!r}")


def inside_wall_m(inter: np.ndarray, objects: np.ndarray, vertices: np.ndarray, tx_xyz, rx_xyz: np.ndarray,
                  wall_id: int) -> np.ndarray:
    """``(N, L)`` how far, in metres, each path runs inside wall prisms.

    A path is inside a wall between a refraction into it and the refraction out (the parity of its
    refractions on the wall object); reflections inside leave it inside. ``inter`` and ``objects`` are
    ``(N, L, D)``, ``vertices`` ``(N, L, D, 3)``, ``rx_xyz`` ``(N, 3)``.
    """
    n, paths, depth = inter.shape
    start = np.broadcast_to(np.asarray(tx_xyz, dtype=float), (n, paths, 3))
    inside = np.zeros((n, paths), dtype=bool)
    total = np.zeros((n, paths))
    for d in range(depth + 1):
        has = inter[..., d] != NONE if d < depth else np.zeros((n, paths), dtype=bool)
        end = np.where(has[..., None], vertices[..., d, :], rx_xyz[:, None, :]) if d < depth else \
            np.broadcast_to(rx_xyz[:, None, :], (n, paths, 3))
        total = np.where(inside, total + np.linalg.norm(end - start, axis=-1), total)
        if d < depth:
            inside ^= has & (inter[..., d] == REFRACTION) & (objects[..., d] == wall_id)
        start = np.where(has[..., None], end, start)
        if not has.any():
            break
    return total


def _strongest(paths, n_rx: int, config: RadioConfig, tx_xyz, rx_xyz: np.ndarray, wall_id: int,
               furniture_id: int) -> dict[str, np.ndarray]:
    """Sionna ``Paths`` for one transmitter → fixed-size arrays of the ``config.max_paths`` strongest, always
    including each receiver's strongest line-of-sight and strongest first-order path (the link state is the
    lowest order any detectable path has, and a weak first-order path must not be crowded out)."""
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
    keep = valid & ~outside & (np.abs(a) > 0) & ((inter == REFRACTION).sum(axis=2) <= config.max_refractions)
    objects = np.asarray(paths.objects).reshape(depth, n_rx, n_paths).transpose(1, 2, 0)
    kinds = np.select([inter == NONE, objects == wall_id, objects == furniture_id], [NO_OBJECT, WALL, FURNITURE],
                      OTHER).astype(np.uint8)
    core_db = 0.0
    if config.refraction and config.wall_core_db_per_m:
        vertices = np.asarray(paths.vertices).reshape(depth, n_rx, n_paths, 3).transpose(1, 2, 0, 3)
        core_db = config.wall_core_db_per_m * inside_wall_m(inter, objects, vertices, tx_xyz, rx_xyz, wall_id)
    gain = np.abs(a.astype(np.complex128)) ** 2
    power = np.where(keep, 10 * np.log10(np.maximum(gain, 1e-300)) + config.tx_power_dbm - core_db, -np.inf)
    degree = path_order(inter, config.crossing_order)
    protected = np.zeros(power.shape, dtype=bool)
    rows = np.arange(n_rx)
    for o in (0, 1) if n_paths else ():
        candidate = np.where(keep & (degree == o), power, -np.inf)
        best = np.argmax(candidate, axis=1)
        has = np.isfinite(candidate[rows, best])
        protected[rows[has], best[has]] = True
    chosen = np.argsort(-np.where(protected, np.inf, power), axis=1, kind="stable")[:, : config.max_paths]
    order = np.take_along_axis(chosen, np.argsort(-np.take_along_axis(power, chosen, axis=1), axis=1,
                                                  kind="stable"), axis=1)
    take = lambda arr: np.take_along_axis(arr, order, axis=1)  # noqa: E731
    p = config.max_paths
    pad = max(0, p - order.shape[1])
    kept = np.pad(take(keep), ((0, 0), (0, pad)))

    def field(arr: np.ndarray, fill) -> np.ndarray:
        out = np.pad(take(arr).astype(float), ((0, 0), (0, pad)), constant_values=fill)
        return np.where(kept, out, fill)

    def per_interaction(arr: np.ndarray) -> np.ndarray:
        out = np.pad(np.take_along_axis(arr, order[..., None], axis=1), ((0, 0), (0, pad), (0, 0)))
        out[~kept] = 0
        return out.astype(np.uint8)

    inter_sorted, kinds_sorted = per_interaction(inter), per_interaction(kinds)
    return {
        "power_dbm": field(power, np.nan),
        "phase_rad": field(np.angle(a), np.nan),
        "delay_s": field(tau, np.nan),
        "aoa_deg": field(phi_r, np.nan),
        "aod_deg": field(phi_t, np.nan),
        "nlos_order": np.where(kept, np.pad(take(degree), ((0, 0), (0, pad))), -1).astype(np.int8),
        "interactions": inter_sorted,
        "objects": kinds_sorted,
    }
