"""The network's input encodings: their layout and ranges, the linear "head along the AoA", and policies from
before encodings running as they ran."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from piprl.agents.encoding import DEG_SCALE, DEG_SCALED, ENCODINGS, TRIG_BODY, TRIG_WORLD, encoding
from piprl.agents.learner import LearnerConfig
from piprl.experiments.settings import world_settings
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.radio.features import AOA, AOD, LINK_STATE, MISSING_SNR_DB, NUM_FEATURES, PATH_SNR, TOTAL_SNR

DATA = Path(__file__).parent / "data"


def features(aoa_deg, snr_db, link_state=3, aod_deg=None) -> np.ndarray:
    f = np.zeros(NUM_FEATURES, dtype=np.float32)
    n = len(aoa_deg)
    f[AOA][:n], f[PATH_SNR] = aoa_deg, MISSING_SNR_DB
    f[PATH_SNR][:n] = snr_db
    f[AOD][:n] = aod_deg if aod_deg is not None else 0.0
    f[TOTAL_SNR] = 10 * np.log10(np.sum(10 ** (np.asarray(snr_db) / 10))) if n else MISSING_SNR_DB
    f[LINK_STATE] = link_state
    return f


def test_trig_world_layout_and_ranges():
    enc = encoding(TRIG_WORLD)
    x = enc(features([180.0, -90.0], [40.0, 10.0], link_state=1, aod_deg=[0.0, 90.0])[None], np.array([30.0]))
    assert x.shape == (1, enc.size) == (1, 35) and x.dtype == np.float32
    row = dict(zip(enc.input_names, x[0], strict=True))
    assert row["path_1_detected"] == 1 and row["aoa_1_cos_world"] == pytest.approx(-1) \
        and row["aoa_1_sin_world"] == pytest.approx(0, abs=1e-6)  # 180° and -180° read the same: no seam
    assert row["aoa_2_sin_world"] == pytest.approx(-1) and row["aod_2_sin"] == pytest.approx(1)
    assert row["snr_1_per_50db"] == pytest.approx(0.8) and row["total_snr_per_50db"] == pytest.approx(0.8, abs=0.01)
    # a missing path is a flag of 0 and zeros, not -250 dB
    assert [row[f"{n}_3{s}"] for n, s in (("path", "_detected"), ("aoa", "_cos_world"), ("snr", "_per_50db"))] \
        == [0, 0, 0]
    assert [row[f"link_state_is_{s}"] for s in ("outage", "los", "nlos1", "nlos2plus")] == [0, 1, 0, 0]
    assert np.abs(enc(np.tile(features([], []), (1, 1)), np.zeros(1))).max() <= 1  # nothing heard: all in range
    assert encoding(TRIG_WORLD)(features([10.0], [20.0])[None], np.array([0.0])).tolist() \
        == encoding(TRIG_WORLD)(features([10.0], [20.0])[None], np.array([123.0])).tolist()  # world frame


def test_trig_body_reads_the_aoa_relative_to_the_heading():
    enc = encoding(TRIG_BODY)
    x = dict(zip(enc.input_names, enc(features([100.0], [30.0])[None], np.array([10.0]))[0], strict=True))
    assert x["aoa_1_cos_body"] == pytest.approx(0, abs=1e-6) and x["aoa_1_sin_body"] == pytest.approx(1)
    assert x["heading_cos"] == pytest.approx(np.cos(np.radians(10))) and enc.size == 37


def test_heading_along_the_strongest_aoa_is_linear_in_trig_world_and_not_in_deg_scaled():
    """The logit of heading θₖ = cos θₖ·cos AoA + sin θₖ·sin AoA: one linear layer picks the heading nearest the
    AoA for every AoA. The best linear map of deg-scaled inputs misses many (the seam at ±180°, a bump)."""
    rng = np.random.default_rng(0)
    aoa = rng.uniform(-180, 180, 2000)
    f = np.stack([features([a, a + 70], [40.0, 20.0]) for a in aoa])
    target = np.argmin(np.abs((WAYPOINT_ANGLES_DEG[None] - aoa[:, None] + 180) % 360 - 180), axis=1)
    th = np.radians(WAYPOINT_ANGLES_DEG)
    world = encoding(TRIG_WORLD)(f, np.zeros(len(f)))
    names = encoding(TRIG_WORLD).input_names
    w = np.zeros((len(names), len(th)))
    w[names.index("aoa_1_cos_world")], w[names.index("aoa_1_sin_world")] = np.cos(th), np.sin(th)
    assert (np.argmax(world @ w, axis=1) == target).mean() > 0.99

    # the best a linear softmax layer does on deg-scaled inputs, fitted by gradient descent
    scaled = torch.as_tensor(encoding(DEG_SCALED)(f, np.zeros(len(f))))
    torch.manual_seed(0)
    layer = torch.nn.Linear(scaled.shape[1], len(th))
    opt = torch.optim.Adam(layer.parameters(), lr=0.05)
    for _ in range(400):
        opt.zero_grad()
        torch.nn.functional.cross_entropy(layer(scaled), torch.as_tensor(target)).backward()
        opt.step()
    assert (layer(scaled).argmax(1).numpy() == target).mean() < 0.6


def test_deg_scaled_is_the_features_divided_as_before():
    f = features([170.0, -20.0], [50.0, 5.0], link_state=2)
    np.testing.assert_array_equal(encoding(DEG_SCALED)(f[None], np.zeros(1))[0], f / DEG_SCALE)
    assert DEG_SCALE.tolist() == [180.0] * 10 + [50.0] * 6 + [3.0]


def test_unknown_encoding_is_refused_and_old_configs_read_deg_scaled():
    with pytest.raises(ValueError, match="unknown observation encoding 'trig'; piprl knows trig-world"):
        LearnerConfig(encoding="trig")
    d = LearnerConfig().to_dict()
    assert d["encoding"] == TRIG_WORLD and LearnerConfig.from_dict(d).encoding == TRIG_WORLD
    del d["encoding"]  # a policy trained before encodings
    assert LearnerConfig.from_dict(d).encoding == DEG_SCALED
    assert set(ENCODINGS) == {TRIG_WORLD, TRIG_BODY, DEG_SCALED}


def test_a_policy_and_a_checkpoint_from_before_encodings_run_as_they_ran(tmp_path):
    """A hidden-16 NPRL policy and its training checkpoint written by piprl before encodings (the format of
    piprl-policy/1): the same decisions on U1 as that piprl made, and a resumed run ends with the same weights."""
    from piprl.agents.policy_agent import PolicyAgent, load_policy
    from piprl.experiments.train import TrainConfig, Trainer, load_checkpoint
    from piprl.navigation.envs import WinOptionEnv
    _, config, meta = load_policy(DATA / "legacy_deg_scaled_policy.pt")
    assert meta["format"] == "piprl-policy/1" and config.encoding == DEG_SCALED
    agent = PolicyAgent(DATA / "legacy_deg_scaled_policy.pt")
    env = WinOptionEnv("U1", config=world_settings("quick", mode="fast", horizon=300))
    obs, info = env.reset(seed=5)
    agent.reset(np.random.default_rng(5))
    decisions, done = [], False
    while not done:
        action, _ = agent.act(obs, info)
        decisions.append(int(action[1]))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert decisions == [28, 29, 18, 10, 1, 13, 14, 1, 1, 35, 23, 8, 15, 35]  # recorded with that piprl

    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(DATA / "legacy_deg_scaled_checkpoint.pt", run / "checkpoint.pt")
    stored = TrainConfig.from_dict(load_checkpoint(run / "checkpoint.pt")["train_config"])
    trainer = Trainer(stored, run, resume=True)
    trainer.run(progress=False)
    weights = torch.cat([p.detach().flatten() for p in trainer.learner.model.parameters()])
    # to 1e-5: PyTorch's CPU kernels round differently by processor (an AMD EPYC with AVX-512 gives -1.4731341,
    # 9e-7 off); the sum is there to catch a resumed run that trains another network or on other inputs
    assert trainer.episode == 3 and float(weights.double().sum()) == pytest.approx(-1.4731328079, rel=1e-5)
    assert trainer.config.learner.encoding == DEG_SCALED
    new_policy = load_policy(run / "policy.pt")
    assert new_policy[2]["format"] == "piprl-policy/2" and new_policy[1].encoding == DEG_SCALED


def test_a_network_that_scales_its_inputs_some_other_way_is_refused(tmp_path):
    from piprl.agents.policy_agent import load_policy

    ck = torch.load(DATA / "legacy_deg_scaled_policy.pt", weights_only=True)
    ck["model"]["obs_scale"] = torch.ones(17)
    torch.save(ck, tmp_path / "p.pt")
    with pytest.raises(ValueError, match="scales its inputs in a way this piprl does not know"):
        load_policy(tmp_path / "p.pt")
