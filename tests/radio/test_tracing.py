"""Sionna RT ray tracing on small real plans: Friis, image-source reflection, link states, the cache."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import shapely

from piprl.radio.cache import load_or_build, radio_map_key, radio_map_path
from piprl.radio.config import FIXED_MATERIALS, ITU_MATERIALS, RadioConfig
from piprl.radio.radiomap import LinkState, true_link_state
from piprl.radio.tracer import NONE, REFRACTION, SPECULAR, path_order, receiver_grid, trace
from piprl.world import CellClass, FloorPlan
from tests.conftest import box_room, quick_radio

CONFIG = quick_radio()


def two_rooms() -> FloorPlan:
    """8 m × 4 m, a partition at x = 3.975-4.075 m with a 0.9 m door at y = -2.425 … -1.525 m."""
    plan = box_room(161, 81)
    cells = plan.cells.copy()
    cells[:, 80:82] = CellClass.WALL
    cells[31:49, 80:82] = CellClass.NAVIGABLE
    return FloorPlan(cells, 0.05, (0.0, 0.0), "two-rooms")


def test_los_matches_friis():
    plan = box_room(401, 401)  # 20 m × 20 m: walls far away
    tx = (10.0, -10.0)
    rx = np.array([[12.0, -10.0], [14.0, -10.0], [10.0, -4.0], [5.0, -13.0]])
    paths = trace(plan, tx, rx, CONFIG)
    dist = np.hypot(rx[:, 0] - tx[0], rx[:, 1] - tx[1])
    friis_db = 20 * np.log10(CONFIG.wavelength_m / (4 * np.pi * dist))
    los = paths.nlos_order == 0
    assert los.sum(axis=1).tolist() == [1, 1, 1, 1]
    gain_db = paths.power_dbm[los] - CONFIG.tx_power_dbm
    assert np.abs(gain_db - friis_db).max() < 0.5
    bearing = np.degrees(np.arctan2(tx[1] - rx[:, 1], tx[0] - rx[:, 0]))
    assert np.abs((paths.aoa_deg[los] - bearing + 180) % 360 - 180).max() < 0.1
    assert np.abs((paths.aod_deg[los] - bearing) % 360 - 180).max() < 0.1
    assert paths.delay_s[los] == pytest.approx(dist / 299_792_458.0, rel=1e-4)


def test_reflection_follows_the_image_source():
    plan = box_room(401, 401)  # inner face of the left wall at x = 0.075 m
    tx, rx = (1.0, -10.0), np.array([[1.5, -12.0]])
    paths = trace(plan, tx, rx, CONFIG)
    single = (paths.nlos_order[0] == 1) & (paths.interactions[0, :, 0] == SPECULAR)
    image = (2 * 0.075 - tx[0], tx[1])
    expected = np.degrees(np.arctan2(image[1] - rx[0, 1], image[0] - rx[0, 0]))
    err = np.abs((paths.aoa_deg[0, single] - expected + 180) % 360 - 180)
    assert err.min() < 1.0
    # it is the strongest single reflection: the other walls are 8 m or more away
    assert err[0] < 1.0


def test_two_rooms_los_and_first_order_nlos():
    plan = two_rooms()
    tx = (1.5, -1.0)
    rx = receiver_grid(plan, CONFIG)
    from piprl.radio.cache import build_radio_map

    radio_map = build_radio_map(plan, tx, CONFIG)
    state = radio_map.link_state
    def partition(door_margin_m: float):
        return shapely.union_all([shapely.box(3.975, 0.0, 4.075, -1.525 + door_margin_m),
                                  shapely.box(3.975, -2.425 - door_margin_m, 4.075, -4.1)])

    rays = shapely.linestrings([[tx, p] for p in rx])
    # judge only receivers whose sight line clears, or is blocked by, the door jambs by 5 cm or more
    hidden = shapely.intersects(rays, partition(0.05))
    seen = ~shapely.intersects(rays, partition(-0.05))
    left = rx[:, 0] < 3.9
    right_hidden = (rx[:, 0] > 4.2) & hidden
    assert right_hidden.sum() > 300
    assert (state[left] == LinkState.LOS).all()
    assert (state[(rx[:, 0] > 4.2) & seen & ~hidden] == LinkState.LOS).all()
    assert not (state[right_hidden] == LinkState.LOS).any()
    assert (state[right_hidden] == LinkState.NLOS1).mean() > 0.9


@pytest.mark.parametrize("rule, expected", [("one", [0, 1, 1, 3]), ("second", [0, 2, 2, 2]), ("none", [0, 0, 0, 1])])
def test_path_order_counts_a_crossing_as_the_radio_says(rule, expected):
    R, S, _ = REFRACTION, SPECULAR, NONE
    inter = np.array([[_, _, _, _], [R, R, _, _], [R, _, _, _], [S, R, R, R]], dtype=np.uint8)  # odd: one face
    assert path_order(inter, rule).tolist() == expected
    with pytest.raises(ValueError, match="crossing_order"):
        RadioConfig(crossing_order="twice")


def test_a_closed_wall_is_first_order_when_a_crossing_counts_one():
    plan = two_rooms()
    plan = FloorPlan(np.where(np.arange(plan.shape[1])[None, :] // 2 == 40, CellClass.WALL, plan.cells),
                     plan.resolution_m, plan.origin_m, "closed-rooms")  # the door bricked up
    tx = (1.5, -1.0)
    rx = np.array([[6.0, -1.0], [7.0, -3.0], [5.0, -2.0]])  # behind the wall, every path crosses it
    states = {}
    for rule in ("one", "second"):
        paths = trace(plan, tx, rx, quick_radio(crossing_order=rule))
        found = np.isfinite(paths.power_dbm)
        assert found.any(axis=1).all() and (paths.nlos_order[found] >= 1).all()
        states[rule] = np.where(found, paths.nlos_order, 99).min(axis=1)
    assert states["one"].tolist() == [1, 1, 1]  # the straight path through the wall
    assert states["second"].tolist() == [2, 2, 2]
    assert radio_map_key(plan, tx, quick_radio(crossing_order="one")) != radio_map_key(
        plan, tx, quick_radio(crossing_order="second"))  # the cache never mixes them up


def test_corrupt_and_stale_cache_files_are_rebuilt(tmp_path, caplog):
    plan = box_room(61, 41)
    first = load_or_build(plan, (1.0, -1.0), CONFIG, cache_dir=tmp_path)
    path = radio_map_path(plan, (1.0, -1.0), CONFIG, tmp_path)
    assert path.exists()
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # truncated write
    with caplog.at_level(logging.WARNING):
        again = load_or_build(plan, (1.0, -1.0), CONFIG, cache_dir=tmp_path)
    assert "corrupt radio map" in caplog.text
    np.testing.assert_array_equal(again.paths.nlos_order, first.paths.nlos_order)
    np.testing.assert_allclose(again.paths.power_dbm, first.paths.power_dbm, rtol=1e-5)
    # a file left by another transmitter under this name is stale, never trusted
    other = radio_map_path(plan, (2.0, -1.0), CONFIG, tmp_path)
    load_or_build(plan, (2.0, -1.0), CONFIG, cache_dir=tmp_path)
    other.replace(path)
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        rebuilt = load_or_build(plan, (1.0, -1.0), CONFIG, cache_dir=tmp_path)
    assert "stale radio map" in caplog.text and rebuilt.tx_xy_m == (1.0, -1.0)


def slab_transmission_db(permittivity: float, conductivity_s_m: float, thickness_m: float, config: RadioConfig
                         ) -> float:
    """|T|² of a lossy slab at normal incidence, multiple reflections inside included (ITU-R P.2040, eq. 37)."""
    eta = permittivity - 1j * conductivity_s_m / (2 * np.pi * config.frequency_hz * 8.854187817e-12)
    n = np.sqrt(eta)
    gamma = (1 - n) / (1 + n)
    q = 2 * np.pi * n * thickness_m / config.wavelength_m
    t = (1 - gamma**2) * np.exp(-1j * q) / (1 - gamma**2 * np.exp(-2j * q))
    return float(20 * np.log10(abs(t)))


def test_a_wall_of_fixed_material_passes_what_the_slab_formula_says():
    plan = two_rooms()
    plan = FloorPlan(np.where(np.arange(plan.shape[1])[None, :] // 2 == 40, CellClass.WALL, plan.cells),
                     plan.resolution_m, plan.origin_m, "closed-rooms")
    tx, rx = (1.5, -2.0), np.array([[6.5, -2.0]])  # 5 m apart, the wall square on the line between them
    config = quick_radio(wall_material="wan_drywall", wall_thickness_m=0.02, furniture=False)
    paths = trace(plan, tx, rx, config)
    straight = ((paths.interactions[0] == REFRACTION).sum(axis=1) == 2) & ((paths.interactions[0] != NONE).sum(
        axis=1) == 2)
    assert straight.sum() == 1
    friis_db = config.tx_power_dbm + 20 * np.log10(config.wavelength_m / (4 * np.pi * 5.0))
    permittivity, conductivity = FIXED_MATERIALS["wan_drywall"]
    two_faces_db = 2 * slab_transmission_db(permittivity, conductivity, 0.02, config)
    assert paths.power_dbm[0, straight][0] == pytest.approx(friis_db + two_faces_db, abs=0.05)


def test_materials_are_sionnas_itu_ones_or_fixed_ones():
    from sionna.rt.radio_materials.itu_material import ITU_MATERIALS_PROPERTIES

    assert set(ITU_MATERIALS) == set(ITU_MATERIALS_PROPERTIES)
    with pytest.raises(ValueError, match=r"wall_material: one of .*wan_drywall, got 'plasterbord'"):
        RadioConfig(wall_material="plasterbord")


def test_max_refractions_drops_the_paths_through_more_walls():
    plan = two_rooms()
    plan = FloorPlan(np.where(np.arange(plan.shape[1])[None, :] // 2 == 40, CellClass.WALL, plan.cells),
                     plan.resolution_m, plan.origin_m, "closed-rooms")
    tx, rx = (1.5, -2.0), np.array([[6.5, -2.0], [2.5, -2.0]])  # behind the closed wall, and in the same room
    every = trace(plan, tx, rx, quick_radio(furniture=False))
    none_through = trace(plan, tx, rx, quick_radio(furniture=False, max_refractions=0))
    crossings = (every.interactions == REFRACTION).sum(axis=2)
    assert (crossings[0][np.isfinite(every.power_dbm[0])] > 0).all()  # behind a closed wall every path crosses it
    assert not np.isfinite(none_through.power_dbm[0]).any()
    assert (none_through.interactions[1][np.isfinite(none_through.power_dbm[1])] != REFRACTION).all()
    assert np.isfinite(none_through.power_dbm[1]).sum() > 1  # line of sight and the box's reflections stay
    assert radio_map_key(plan, tx, quick_radio(max_refractions=0)) != radio_map_key(plan, tx, quick_radio())


def test_a_trace_the_machine_cannot_hold_is_refused_before_it_starts(caplog):
    from piprl.radio.cache import check_memory

    measured = [(quick_radio(), 5.4), (quick_radio(samples_per_src=25_000), 8.5), (quick_radio(samples_per_src=100_000),
                9.2), (quick_radio(samples_per_src=25_000, max_depth=6), 10.1)]  # peaks seen on a 24 GiB machine
    for config, peak_gb in measured:
        assert peak_gb <= config.peak_memory_gb() <= peak_gb + 1.5
    assert quick_radio(samples_per_src=100_000, rx_chunk=10_000).receivers_per_call == 150  # the cap holds it
    assert quick_radio(samples_per_src=100_000).trace_cpu_s(1939) == pytest.approx(126, rel=0.01)  # P7, measured
    assert quick_radio(samples_per_src=100_000, max_depth=6).trace_cpu_s(1939) == pytest.approx(1.4 * 126, rel=0.01)
    check_memory(quick_radio(samples_per_src=100_000), 1939, (24.0, 16.0))
    with pytest.raises(ValueError, match=r"takes about 9\.3 GB and this machine has 8\.0 GB: lower radio\.rx_chunk"):
        check_memory(quick_radio(samples_per_src=100_000), 1939, (8.0, 7.0))
    with caplog.at_level(logging.WARNING, logger="piprl"):
        check_memory(quick_radio(samples_per_src=100_000), 1939, (24.0, 6.0))  # others hold memory now: said
    assert "takes about 9.3 GB and 6.0 GB are free now" in caplog.text
    check_memory(quick_radio(), 10, (8.0, None))  # a few receivers take little; unknown free memory is no error


def test_rays_within_a_band_leave_within_it_and_the_solver_is_put_back():
    import drjit as dr
    import mitsuba as mi
    import sionna.rt.path_solvers.sb_deterministic as generator

    from piprl.radio.tracer import rays_within

    sphere = generator.fibonacci_lattice
    with rays_within(2.0):
        z = dr.ravel(mi.warp.square_to_uniform_sphere(generator.fibonacci_lattice(10_000)).z)
    assert generator.fibonacci_lattice is sphere
    z = np.asarray(z)
    assert np.abs(z).max() <= np.sin(np.radians(2.0)) + 1e-6 and z.min() < 0 < z.max()
    with pytest.raises(RuntimeError), rays_within(2.0):
        raise RuntimeError("a trace that fails")
    assert generator.fibonacci_lattice is sphere
    with rays_within(90.0):  # the whole sphere is Sionna RT's own lattice
        assert generator.fibonacci_lattice is sphere


def test_a_band_of_rays_finds_what_the_whole_sphere_finds_with_fewer_rays():
    """Between antennas at one height every path is horizontal: 1,000 rays within 2° of it find the two rooms'
    line of sight and the door's first-order paths, which 1,000 rays over the whole sphere partly miss."""
    plan = two_rooms()
    rx = receiver_grid(plan, CONFIG)
    reference = trace(plan, (1.5, -1.0), rx, quick_radio(samples_per_src=10_000))
    band = trace(plan, (1.5, -1.0), rx, quick_radio(samples_per_src=1_000, ray_elevation_deg=2.0))
    sphere = trace(plan, (1.5, -1.0), rx, quick_radio(samples_per_src=1_000))
    same = {name: (true_link_state(p, CONFIG) == true_link_state(reference, CONFIG)).mean()
            for name, p in (("band", band), ("sphere", sphere))}
    assert same["band"] > 0.99 and same["band"] > same["sphere"]


def test_a_band_of_rays_needs_horizontal_paths():
    assert quick_radio(ray_elevation_deg=2.0).digest() != quick_radio().digest()
    for bad in ({"tx_height_m": 2.0}, {"floor_and_ceiling": True}):
        with pytest.raises(ValueError, match="ray_elevation_deg 2: a band narrower than the whole sphere"):
            RadioConfig(ray_elevation_deg=2.0, **bad)
