"""The beam-sweep measurement and WAN's low-rank estimator on synthetic paths."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.radio.arrays import ArrayConfig
from piprl.radio.measurement import BeamSweep, ChannelPaths


def single_path(aoa_deg: float, aod_deg: float, power_dbm: float = -55.0) -> ChannelPaths:
    return ChannelPaths(np.array([power_dbm]), np.array([0.7]), np.array([23e-9]), np.array([aoa_deg]),
                        np.array([aod_deg]))


@pytest.mark.parametrize(("aoa", "aod", "heading"), [(37.0, -112.5, 10.0), (-150.0, 60.0, -90.0),
                                                      (179.0, 0.0, 45.0), (5.0, 172.5, 0.0)])
def test_single_path_is_recovered(aoa, aod, heading):
    sweep, rng = BeamSweep(), np.random.default_rng(1)
    path = single_path(aoa, aod)
    est = sweep.estimate(sweep.measure(path, heading, rng), heading)
    assert est.num_detected == 1
    assert abs((est.aoa_deg[0] - aoa + 180) % 360 - 180) <= 1.0
    assert est.aod_deg[0] == aod  # aod lies on the 7.5° beam grid
    true_snr = sweep.path_snr_db(path, heading)[0]
    assert true_snr > 30
    assert est.snr_db[0] == pytest.approx(true_snr, abs=1.0)


def test_heading_error_moves_the_world_aoa():
    sweep = BeamSweep()
    path = single_path(60.0, 30.0)
    window = sweep.measure(path, 20.0, np.random.default_rng(2))
    est = sweep.estimate(window, 25.0)  # the heading estimate is 5° off
    assert est.aoa_deg[0] == pytest.approx(65.0, abs=1.0)


def test_fresh_noise_and_weak_paths():
    sweep, rng = BeamSweep(), np.random.default_rng(3)
    path = single_path(10.0, 0.0)
    a, b = sweep.measure(path, 0.0, rng), sweep.measure(path, 0.0, rng)
    assert not np.allclose(a, b)
    nothing = sweep.estimate(sweep.measure(single_path(10.0, 0.0, power_dbm=-140.0), 0.0, rng), 0.0)
    assert nothing.num_detected == 0 and np.isnan(nothing.snr_db).all()


def test_two_paths_in_one_window_are_both_found():
    sweep, rng = BeamSweep(), np.random.default_rng(4)
    paths = ChannelPaths(np.array([-55.0, -62.0]), np.array([0.0, 2.0]), np.array([20e-9, 24e-9]),
                         np.array([30.0, -100.0]), np.array([-150.0, 45.0]))
    est = sweep.estimate(sweep.measure(paths, 0.0, rng), 0.0)
    assert est.num_detected >= 2
    assert abs(est.aoa_deg[0] - 30.0) <= 1.0 and abs(est.aoa_deg[1] + 100.0) <= 1.0
    assert est.snr_db[0] > est.snr_db[1]


def test_array_gains():
    arr = ArrayConfig()
    assert np.abs(arr.tx_beam_gain(np.array(0.0))).max() ** 2 == pytest.approx(16.0)
    assert (np.abs(arr.rx_response(np.array(0.0))) ** 2).sum() == pytest.approx(8.0)
    assert len(arr.beam_azimuths_deg) == 48 and arr.beam_azimuths_deg[1] - arr.beam_azimuths_deg[0] == 7.5
