"""Many radio maps at once (`piprl radio build --all-tasks`): what is traced, what is reused, what `--rebuild`
traces again, and a Ray worker's files landing in this machine's cache."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import logging
from pathlib import Path

import pytest

from piprl.jobs import Backend
from piprl.radio.batch import BuildResult, _keep, build_many, outage_by_scene
from piprl.radio.cache import load_or_build, radio_map_path
from piprl.world.maps import load_scene
from tests.conftest import quick_radio

QUICK_RADIO = quick_radio()

TXS = [(1.0, 1.5), (3.0, 1.5)]


@pytest.fixture(scope="module")
def room(tmp_path_factory) -> str:
    """A 4 m × 3 m room file with a wall half across it: one floor plan, two transmitters."""
    path = tmp_path_factory.mktemp("plan") / "room.json"
    path.write_text(json.dumps({"bounds_m": [0, 0, 4, 3], "walls": [
        [[0, 0], [4, 0], [4, 0.1], [0, 0.1]], [[0, 2.9], [4, 2.9], [4, 3], [0, 3]],
        [[1.95, 0.1], [2.05, 0.1], [2.05, 2.0], [1.95, 2.0]]]}))
    return str(path)


def _untimed(results: list[BuildResult]) -> list[BuildResult]:
    return sorted((dataclasses.replace(r, seconds=0.0) for r in results), key=lambda r: r.tx_xy_m)


def test_outage_is_averaged_per_floor_plan_in_first_seen_order():
    results = [BuildResult(scene, (0.0, 0.0), "", 0.0, True, share)
               for scene, share in [("Hometown", 0.1), ("Azusa", 0.3), ("Hometown", 0.2), ("Azusa", 0.1)]]
    assert outage_by_scene(results) == {"Hometown": pytest.approx(0.15), "Azusa": pytest.approx(0.2)}
    assert list(outage_by_scene(results)) == ["Hometown", "Azusa"]


def test_traced_once_then_reused_and_rebuild_traces_again(room, tmp_path):
    jobs = {room: TXS}
    first = build_many(jobs, QUICK_RADIO, cache_dir=tmp_path)
    assert [r.cached for r in first] == [False, False]
    stamps = {r.path: Path(r.path).stat().st_mtime_ns for r in first}
    again = build_many(jobs, QUICK_RADIO, cache_dir=tmp_path)
    assert [r.cached for r in again] == [True, True]
    assert _untimed([dataclasses.replace(r, cached=False) for r in again]) == _untimed(first)
    rebuilt = build_many(jobs, QUICK_RADIO, cache_dir=tmp_path, rebuild=True)
    assert [r.cached for r in rebuilt] == [False, False]
    assert all(stamps[r.path] != Path(r.path).stat().st_mtime_ns for r in rebuilt)


def test_a_build_out_of_time_begins_no_map_and_the_next_goes_on(room, tmp_path):
    jobs = {room: TXS}
    build_many({room: TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path)
    stopped = build_many(jobs, QUICK_RADIO, cache_dir=tmp_path, max_seconds=0.0)  # the deadline passed before map 1
    assert [(r.tx_xy_m, r.cached) for r in stopped] == [(TXS[0], True)]  # cached maps are still read
    assert not radio_map_path(load_scene(room), TXS[1], QUICK_RADIO, tmp_path).exists()
    resumed = build_many(jobs, QUICK_RADIO, cache_dir=tmp_path, max_seconds=3600.0)
    assert [(r.tx_xy_m, r.cached) for r in resumed] == [(TXS[0], True), (TXS[1], False)]


def test_short_memory_traces_fewer_plans_at_once(room, tmp_path, monkeypatch, caplog):
    import piprl.radio.batch as batch

    other = tmp_path / "other.json"
    other.write_text(Path(room).read_text())
    monkeypatch.setattr(batch, "memory_gb", lambda: (24.0, 6.0))  # what the OS says is free: room for one trace
    with caplog.at_level(logging.INFO, logger="piprl"):
        results = build_many({room: TXS[:1], str(other): TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path,
                             backend=Backend(workers=2))
    assert "tracing 1 floor plans at a time, not 2" in caplog.text and len(results) == 2


def test_a_corrupt_file_is_traced_again_and_not_reported_cached(room, tmp_path):
    (good,) = build_many({room: TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path)
    with open(good.path, "r+b") as f:
        f.write(b"not a radio map")
    (again,) = build_many({room: TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path)
    assert not again.cached and again.outage_share == good.outage_share


def test_a_workers_file_is_copied_into_this_machines_cache(room, tmp_path):
    # a Ray worker on another machine traced into its own disk: its bytes come back and land here
    (result,) = build_many({room: TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path / "worker")
    data = Path(result.path).read_bytes()
    kept = _keep(result, data, tmp_path / "driver")
    assert kept.path != result.path and Path(kept.path).read_bytes() == data
    plan = load_scene(room)
    assert kept.path == str(radio_map_path(plan, TXS[0], QUICK_RADIO, tmp_path / "driver"))
    assert _keep(result, data, tmp_path / "driver") == kept  # already there: left as it is
    assert _keep(result, None, tmp_path / "driver") == result  # nothing shipped (a local process)
    # the copy is a cache hit, not a trace
    (reused,) = build_many({room: TXS[:1]}, QUICK_RADIO, cache_dir=tmp_path / "driver")
    assert reused.cached
    assert load_or_build(plan, TXS[0], QUICK_RADIO, cache_dir=tmp_path / "driver").tx_xy_m == TXS[0]


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is an optional extra: pip install -e '.[ray]'")
def test_ray_builds_what_processes_build(room, tmp_path):
    local = build_many({room: TXS}, QUICK_RADIO, cache_dir=tmp_path / "local")
    on_ray = build_many({room: TXS}, QUICK_RADIO, cache_dir=tmp_path / "ray", backend=Backend("ray", workers=1))
    assert [r.cached for r in on_ray] == [False, False]
    for a, b in zip(sorted(local, key=lambda r: r.tx_xy_m), sorted(on_ray, key=lambda r: r.tx_xy_m), strict=True):
        assert a.outage_share == b.outage_share
        assert Path(a.path).read_bytes() == Path(b.path).read_bytes()
