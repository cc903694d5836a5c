"""The radio-map cache against hostile files and places: corrupt bytes, crafted metadata, names that are paths,
a cache that cannot be written, transmitters that are not on open floor."""

from __future__ import annotations

import dataclasses
import json
import logging

import numpy as np
import pytest

from piprl.radio.cache import load_or_build, radio_map_key, radio_map_path, read_radio_map, save_radio_map
from piprl.radio.config import RadioConfig
from piprl.world import FloorPlan
from tests.conftest import box_room, quick_radio

CONFIG = quick_radio()


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    """A small traced map in its own cache: (plan, tx, cache dir, map, file path)."""
    cache = tmp_path_factory.mktemp("cache")
    plan = box_room(61, 41)
    rm = load_or_build(plan, (1.0, -1.0), CONFIG, cache_dir=cache)
    return plan, (1.0, -1.0), cache, rm, radio_map_path(plan, (1.0, -1.0), CONFIG, cache)


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a.paths, f.name), getattr(b.paths, f.name), equal_nan=True)
               for f in dataclasses.fields(a.paths))


def test_four_hundred_bit_flips_are_each_rebuilt_or_harmless(cached, tmp_path):
    plan, tx, _, rm, path = cached
    data, key = path.read_bytes(), radio_map_key(plan, tx, CONFIG)
    rng = np.random.default_rng(0)
    rejected = 0
    for i in range(400):
        flipped = bytearray(data)
        bit = int(rng.integers(len(data) * 8))
        flipped[bit // 8] ^= 1 << (bit % 8)
        f = tmp_path / f"flip{i}.npz"
        f.write_bytes(bytes(flipped))
        try:
            got = read_radio_map(f, key, CONFIG)
        except ValueError:  # corrupt or stale: the caller rebuilds
            rejected += 1
            continue
        assert _same(got, rm), f"bit {bit} changed the map without being noticed"
    assert rejected > 300  # nearly every flip lands in compressed, CRC-checked data


@pytest.mark.parametrize("meta", [[1, 2], 7, "text", {"key": "K", "format": 1}, {"key": "K", "format": 1, "plan": 3,
                                                                                    "tx_xy_m": [1.0, -1.0]}])
def test_crafted_metadata_is_corrupt_not_a_crash(cached, tmp_path, meta):
    plan, tx, _, _, path = cached
    key = radio_map_key(plan, tx, CONFIG)
    meta = {**meta, "key": key} if isinstance(meta, dict) else meta
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "meta"}
    f = tmp_path / "crafted.npz"
    np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(ValueError, match=r"corrupt|stale"):
        read_radio_map(f, key, CONFIG)


def test_string_arrays_are_corrupt(cached, tmp_path):
    plan, tx, _, _, path = cached
    key = radio_map_key(plan, tx, CONFIG)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["power_dbm"] = np.full(arrays["power_dbm"].shape, "x")
    np.savez(tmp_path / "s.npz", **arrays)
    with pytest.raises(ValueError, match=r"power_dbm has shape .* and dtype <U1"):
        read_radio_map(tmp_path / "s.npz", key, CONFIG)


def test_a_corrupt_file_is_rebuilt(cached, caplog):
    plan, tx, cache, rm, path = cached
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with caplog.at_level(logging.WARNING):
        again = load_or_build(plan, tx, CONFIG, cache_dir=cache)
    assert "corrupt radio map" in caplog.text and _same(again, rm)


@pytest.mark.parametrize("name", ["/some/dir/x", "../x", "a/b\\\\c:d", "", "..."])
def test_names_from_map_files_never_choose_the_path(tmp_path, name):
    plan = FloorPlan(box_room(61, 41).cells, 0.05, (0.0, 0.0), name)
    path = radio_map_path(plan, (1.0, -1.0), CONFIG, tmp_path)
    assert path.parent == tmp_path / "radio" and "/" not in path.name and not path.name.startswith(".")


def test_an_unwritable_cache_returns_the_map_uncached(cached, tmp_path, caplog):
    plan, tx, _, rm, _ = cached
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("a file where the cache folder should be")
    with caplog.at_level(logging.WARNING):
        got = load_or_build(plan, tx, CONFIG, cache_dir=blocker)
    assert "using it uncached" in caplog.text and _same(got, rm)


@pytest.mark.parametrize("tx, message", [((0.02, -1.0), "inside a wall"), ((40.0, -1.0), "outside"),
                                         ((float("nan"), -1.0), "not a finite"), ((1e308, 0.0), "outside")])
def test_transmitters_off_the_open_floor_are_refused_before_tracing(tmp_path, tx, message):
    with pytest.raises(ValueError, match=message):
        load_or_build(box_room(61, 41), tx, CONFIG, cache_dir=tmp_path)
    assert not (tmp_path / "radio").exists()


def test_save_then_read_round_trip(cached, tmp_path):
    plan, tx, _, rm, _ = cached
    key = radio_map_key(plan, tx, CONFIG)
    save_radio_map(rm, tmp_path / "m.npz", key)
    assert _same(read_radio_map(tmp_path / "m.npz", key, CONFIG), rm)


def _crafted(cached, tmp_path, name, **changes):
    """The cached map saved again with some arrays replaced, under the right key and format."""
    plan, tx, _, rm, _ = cached
    paths = dataclasses.replace(rm.paths, **changes)
    f = tmp_path / f"{name}.npz"
    save_radio_map(dataclasses.replace(rm, paths=paths), f, radio_map_key(plan, tx, CONFIG))
    return f


def test_a_small_file_that_would_inflate_to_gigabytes_is_refused_from_its_headers(cached, tmp_path):
    import resource
    import time
    import zipfile

    plan, tx, _, rm, path = cached
    f = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename == "power_dbm.npy":  # 4 GiB of zeros, a few MB compressed
                with dst.open("power_dbm.npy", "w", force_zip64=True) as out:
                    n = 1024 ** 3
                    np.lib.format.write_array_header_1_0(out, {"descr": "<f4", "fortran_order": False,
                                                               "shape": (n // 25, 25)})
                    block = bytes(64 * 1024 * 1024)
                    for _ in range(4 * n // len(block)):
                        out.write(block)
            else:
                dst.writestr(info, src.read(info))
    assert f.stat().st_size < 16 * 1024 * 1024
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"corrupt radio map .*power_dbm has shape"):
        read_radio_map(f, radio_map_key(plan, tx, CONFIG), CONFIG, rm.paths.rx_xy_m)
    assert time.perf_counter() - t0 < 5
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200 * 1024  # kB: nothing was inflated


@pytest.mark.parametrize("what, change, match", [
    ("one receiver far away", lambda p: {"rx_xy_m": np.where(np.arange(len(p.rx_xy_m))[:, None] == 0,
                                                            [1e6, -1e6], p.rx_xy_m)}, "receiver lattice"),
    ("500 dBm", lambda p: {"power_dbm": np.where(np.isfinite(p.power_dbm), 500.0, np.nan)}, "powers no path"),
    ("NaN angles where paths are", lambda p: {"aoa_deg": np.full_like(p.aoa_deg, np.nan)}, "aoa_deg is out of range"),
    ("an unknown interaction", lambda p: {"interactions": np.full_like(p.interactions, 77)}, "codes the tracer"),
])
def test_crafted_values_with_the_right_key_are_not_trusted(cached, tmp_path, what, change, match):
    """Right key, types and shapes, values no traced map has: the receivers are not this plan's lattice, or
    powers, angles or codes are out of range. The cache refuses them, and load_or_build traces the map again."""
    plan, tx, _, rm, _ = cached
    f = _crafted(cached, tmp_path, what.replace(" ", "_"), **change(rm.paths))
    with pytest.raises(ValueError, match=match):
        read_radio_map(f, radio_map_key(plan, tx, CONFIG), CONFIG, rm.paths.rx_xy_m)


def test_a_cache_file_that_is_a_fifo_is_rebuilt_without_blocking(tmp_path, caplog):
    import os

    plan = box_room(41, 31)
    path = radio_map_path(plan, (0.5, -0.5), CONFIG, tmp_path)
    path.parent.mkdir(parents=True)
    os.mkfifo(path)
    with caplog.at_level(logging.WARNING, logger="piprl"):
        rm = load_or_build(plan, (0.5, -0.5), CONFIG, cache_dir=tmp_path)
    assert "not a regular file" in caplog.text and path.is_file() and len(rm.paths.rx_xy_m)


def test_receivers_per_solver_call_are_chosen_from_the_rays():
    """The solver's memory grows with rays × receivers per call: at 3,000 rays a call takes the 1,000 of
    rx_chunk, at the default 25,000 rays 600, at 100,000 rays 150 (100,000 × 1,000 passed 18.8 GB on a 24 GiB
    machine)."""
    assert quick_radio().receivers_per_call == 1000
    assert RadioConfig().receivers_per_call == 600
    assert quick_radio(samples_per_src=100_000).receivers_per_call == 150
    assert quick_radio(samples_per_src=10_000_000).receivers_per_call == 1
    assert quick_radio(samples_per_src=100_000, rx_chunk=100).receivers_per_call == 100


def test_the_tracing_message_says_how_long_a_trace_takes():
    from piprl.radio.cache import _expected_time

    assert _expected_time(2302, quick_radio()) == "seconds"  # a test map in the quick world
    assert _expected_time(2302, RadioConfig()) == "about 52 CPU-seconds"  # the demo's map took 63 s of wall clock
    assert _expected_time(5061, RadioConfig(samples_per_src=100_000)) == "about 8 CPU-minutes"
