"""The link-state classifier: inputs, training on real estimates, checkpoints, the shipped weights."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.radio.cache import build_radio_map
from piprl.radio.classifier import LinkStateClassifier, classifier_inputs, confusion, decide
from piprl.radio.features import MISSING_SNR_DB, wireless_features
from piprl.radio.measurement import PathEstimate
from piprl.radio.training import evaluate, fit, sample_estimates
from tests.conftest import quick_radio
from tests.radio.test_tracing import two_rooms


def test_inputs_follow_wan_normalisation_then_add_geometry():
    # path 1 arrives from 90° and left the transmitter at -90°: the LOS geometry; path 2 bounced
    x = classifier_inputs(np.array([90.0, -45.0, np.nan, np.nan, np.nan]), np.array([-90.0, 0.0, *[np.nan] * 3]),
                          np.array([40.0, 20.0, *[np.nan] * 3]))
    assert x.shape == (1, 43) and x.dtype == np.float32
    np.testing.assert_allclose(x[0, :2], [0.5, -0.25])
    np.testing.assert_allclose(x[0, 10:12], [1.0, 0.5])
    assert (x[0, [2, 3, 4, 7, 8, 9, 12, 13, 14]] == 0).all()
    np.testing.assert_allclose(x[0, 15:17], [1.0, np.cos(np.radians(-225))], atol=1e-6)  # cos(AoA − AoD − 180°)
    np.testing.assert_allclose(x[0, 20:22], [0.0, np.sin(np.radians(-225))], atol=1e-6)
    np.testing.assert_allclose(x[0, 25:27], [0.8, 0.4])  # SNR / 50 dB
    np.testing.assert_allclose(x[0, 30:35], [1, 1, 0, 0, 0])  # detected
    np.testing.assert_allclose(x[0, [35, 39]], [np.cos(np.radians(-135)), np.sin(np.radians(-135))], atol=1e-6)
    assert (x[0, [17, 18, 19, 22, 23, 24, 27, 28, 29, 36, 37, 38, 40, 41, 42]] == 0).all()


def test_weights_of_another_input_size_are_refused(tmp_path):
    import torch

    torch.save({"state": {f"layer{i}.{n}": torch.zeros(*s) for i, (a, b) in enumerate([(15, 10), (10, 6), (6, 4)])
                          for n, s in (("weight", (b, a)), ("bias", (b,)))}, "info": "{}"}, tmp_path / "old.pt")
    with pytest.raises(ValueError, match=r"15 inputs.*retrain"):
        LinkStateClassifier.load(tmp_path / "old.pt")


def test_features_mark_missing_paths():
    est = PathEstimate(np.array([10.0, -20.0, *[np.nan] * 3]), np.array([7.5, 15.0, *[np.nan] * 3]),
                       np.array([30.0, 30.0, *[np.nan] * 3]))
    f = wireless_features(est, 2)
    assert f.shape == (17,) and f.dtype == np.float32
    assert f[12] == MISSING_SNR_DB and f[2] == 0.0
    assert f[15] == pytest.approx(30.0 + 10 * np.log10(2), abs=1e-4)
    assert f[16] == 2.0


def test_trains_on_real_estimates_and_round_trips(tmp_path):
    rm = build_radio_map(two_rooms(), (1.5, -1.0), quick_radio())
    data = sample_estimates([rm], 600, seed=0)
    train_data = type(data)(data.x[:400], data.y[:400])
    test_data = type(data)(data.x[400:], data.y[400:])
    clf = fit(train_data, test_data, seed=0, info={"note": "test"})
    report = evaluate(clf, test_data)
    # a small map's classes are far from balanced, so it is the mean recall that must beat guessing
    recalls = [r for r in report["recall"].values() if r is not None]
    assert np.mean(recalls) > 1 / len(recalls) + 0.15
    clf.save(tmp_path / "c.pt")
    again = LinkStateClassifier.load(tmp_path / "c.pt")  # weights_only=True inside
    np.testing.assert_allclose(again.probabilities(data.x), clf.probabilities(data.x))
    assert again.info["note"] == "test" and "test" in again.info


def test_outage_when_nothing_is_heard():
    clf = LinkStateClassifier.load()
    nothing = PathEstimate(*(np.full(5, np.nan) for _ in range(3)))
    assert clf.predict(nothing) == 0


def test_confusion_counts():
    assert confusion([0, 1, 1, 3], [0, 1, 2, 3]).tolist() == [[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 0],
                                                               [0, 0, 0, 1]]


def test_the_bias_moves_only_the_boundary_to_higher_order_nlos():
    p = np.random.default_rng(0).dirichlet(np.ones(4), size=5000)
    argmax = np.argmax(p, axis=1)
    np.testing.assert_array_equal(decide(p, 0.0), argmax)
    last = argmax
    for bias in (0.5, 1.0, 2.0, 4.0):
        now = decide(p, bias)
        moved = now != argmax
        assert moved.any()
        assert np.isin(argmax[moved], (0, 3)).all() and np.isin(now[moved], (1, 2)).all()
        # LOS against first-order NLOS is still the argmax's
        np.testing.assert_array_equal(now[moved], np.where(p[moved, 1] >= p[moved, 2], 1, 2))
        assert (np.isin(now, (1, 2)) >= np.isin(last, (1, 2))).all()  # what was walked back along still is
        last = now
    assert not np.isin(decide(p, 50.0), (0, 3)).any()
    assert np.isin(decide(p, -50.0), (0, 3)).all()


def test_the_bias_reaches_the_reports_and_the_estimates():
    rm = build_radio_map(two_rooms(), (1.5, -1.0), quick_radio())
    data = sample_estimates([rm], 300, seed=0)
    clf = LinkStateClassifier.load("quick")  # the quick world's, for its radio map
    plain, biased = evaluate(clf, data), evaluate(clf, data, bias=50.0)
    m = np.array(biased["confusion"])
    assert plain["confusion"] != biased["confusion"] and m[:, 3].sum() == 0
    assert m[0, 0] == np.array(plain["confusion"])[0, 0]  # nothing heard stays outage
    est = PathEstimate(np.array([10.0, 80.0, *[np.nan] * 3]), np.array([150.0, -60.0, *[np.nan] * 3]),
                       np.array([12.0, 9.0, *[np.nan] * 3]))
    assert clf.predict(est, 50.0) in (1, 2) and clf.predict(est, -50.0) in (0, 3)


def test_a_classifier_left_unnamed_is_the_one_of_its_radio_world():
    """``classifier: null`` reads link states with the shipped classifier trained under the settings' radio (a
    run from before the wan world was the default ran in the quick world with the quick world's), and with the
    default radio's where none was."""
    from piprl.experiments.settings import world_settings
    from piprl.radio.classifier import shipped_for
    from piprl.radio.config import RadioConfig

    for world in ("quick", "physical", "wan"):
        radio = world_settings(world).radio
        assert shipped_for(radio) == world
        assert LinkStateClassifier.load(None, radio).info["radio_config"] == radio.digest()
    assert shipped_for(RadioConfig()) == shipped_for(quick_radio(max_depth=3)) == shipped_for() == "wan"
