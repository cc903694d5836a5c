"""The decision step shared by training and evaluation: reverse AoA, the guided neural policy, its Effects."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from piprl.agents.decision import Decider
from piprl.agents.encoding import encoding
from piprl.agents.guidance import corrected_cost
from piprl.agents.learner import NUM_ANGLES
from piprl.agents.ppo import RecurrentActorCritic
from piprl.navigation.envs import ANGLE, WAYPOINT
from piprl.programs.program import load_bundled_program
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from tests.programs.conftest import win_state

torch.manual_seed(0)
ENCODING = encoding("trig-world")
MODEL = RecurrentActorCritic(ENCODING.size, NUM_ANGLES, 16)
PIPRL = Decider(MODEL, ENCODING, load_bundled_program("meta.rlang"), epsilon=0.1)


def decide(decider, states, seed=0, explore=True, hidden=None):
    b = len(states)
    hidden = MODEL.initial_state(b) if hidden is None else hidden
    return decider.decide(np.zeros((b, 17), dtype=np.float32), [{"program_state": s} for s in states],
                          np.ones(b, dtype=np.float32), hidden, np.random.default_rng(seed), explore)


def test_reverse_aoa_in_los_is_a_waypoint_and_keeps_the_memory():
    hidden = torch.randn(1, 1, 16)
    (d,), after = decide(PIPRL, [win_state(link_state_estimate=1)], hidden=hidden)
    assert d.symbolic and d.action[0] == WAYPOINT
    assert d.action[1] == pytest.approx((1 + 2.5 * np.cos(np.pi / 4), 2 + 2.5 * np.sin(np.pi / 4)))
    torch.testing.assert_close(after, hidden)  # not a PPO transition: the GRU does not advance


def test_neural_policy_is_restricted_and_its_cost_corrected():
    state = win_state(link_state_estimate=3, last_link_state_estimate=3, movement_angle=30.0, snr=31.0, last_snr=30.0)
    decisions, after = decide(PIPRL, [state] * 64, seed=2)
    assert not torch.equal(after, MODEL.initial_state(64))  # neural decisions advance the memory
    for d in decisions:
        assert not d.symbolic and d.action == (ANGLE, d.executed)
        assert WAYPOINT_ANGLES_DEG[d.executed] in (20.0, 30.0, 40.0)  # the SNR prior's set
        assert d.guided.replaced == (WAYPOINT_ANGLES_DEG[d.sampled] not in (20.0, 30.0, 40.0))
        assert d.logprob == pytest.approx(np.log(d.probs[d.executed]))
        cost, stop = PIPRL.judge(d, cost=4.0, link_state_after=3)
        # the .rlang Effect and the guidance function agree on ĉ = #allowed · π(Ω′) · c
        assert cost == pytest.approx(corrected_cost(4.0, d.guided)) and not stop
    assert any(d.guided.replaced for d in decisions)


def test_under_the_policy_rule_the_program_weighs_a_replaced_cost_by_the_allowed_mass():
    policy_rule = Decider(MODEL, ENCODING, load_bundled_program("meta.rlang"), epsilon=0.1, guidance="policy")
    state = win_state(link_state_estimate=3, last_link_state_estimate=3, movement_angle=30.0, snr=31.0, last_snr=30.0)
    decisions, _ = decide(policy_rule, [state] * 64, seed=2)
    replaced = [d for d in decisions if d.guided.replaced]
    assert replaced and all(WAYPOINT_ANGLES_DEG[d.executed] in (20.0, 30.0, 40.0) for d in decisions)
    for d in replaced:
        mass = d.probs[np.isin(WAYPOINT_ANGLES_DEG, (20.0, 30.0, 40.0))].sum()
        cost, _ = policy_rule.judge(d, cost=4.0, link_state_after=3)
        assert cost == pytest.approx(4.0 * mass) == pytest.approx(corrected_cost(4.0, d.guided))


def test_link_state_prior_judges_the_decisions_own_transition():
    # the state had just risen from 2 to 3 before the decision: not this decision's doing
    (d,), _ = decide(PIPRL, [win_state(link_state_estimate=3, last_link_state_estimate=2)])
    assert not PIPRL.judge(d, cost=3.0, link_state_after=3)[1]
    assert not PIPRL.judge(d, cost=3.0, link_state_after=2)[1]
    assert not PIPRL.judge(d, cost=3.0, link_state_after=0)[1]  # into outage: patchy, no rise
    (blocked,), _ = decide(PIPRL, [win_state(link_state_estimate=2, last_link_state_estimate=2, option_blocked=True)])
    assert not blocked.symbolic and PIPRL.judge(blocked, cost=3.0, link_state_after=3)[1]  # 1-NLOS → 2+-NLOS
    (from_outage,), _ = decide(PIPRL, [win_state(link_state_estimate=0)])
    assert not PIPRL.judge(from_outage, cost=3.0, link_state_after=3)[1]


def test_nprl_decides_every_step_itself_unguided():
    nprl = Decider(MODEL, ENCODING, None, epsilon=0.0)
    decisions, _ = decide(nprl, [win_state(link_state_estimate=1)] * 8, explore=False)
    assert all(not d.symbolic and d.guided is None and d.action == (ANGLE, d.sampled) for d in decisions)
    assert nprl.judge(decisions[0], cost=2.5, link_state_after=0) == (2.5, False)


def test_a_batch_decides_as_its_members_alone():
    # one batched forward gives each environment what a forward of its own would: same probabilities
    states = [win_state(link_state_estimate=s) for s in (1, 3, 3, 2)]
    batch, _ = decide(PIPRL, states, explore=False)
    for s, d in zip(states, batch, strict=True):
        (alone,), _ = decide(PIPRL, [s], explore=False)
        np.testing.assert_allclose(alone.probs, d.probs, rtol=1e-6)
        assert alone.value == pytest.approx(d.value, rel=1e-5)


def test_an_exploring_sample_can_carry_the_behaviour_policys_probability():
    """By default a sampled angle carries log π(a); with ``behaviour_logprob`` the ε-greedy policy's
    log((1 − ε) π(a) + ε / 36) while exploring, and π's when evaluating. A replaced (guided) angle keeps π's."""
    states = [win_state(link_state_estimate=3, last_link_state_estimate=3)] * 16
    plain, _ = decide(Decider(MODEL, ENCODING, None, epsilon=0.3), states, seed=4)
    mixed, _ = decide(Decider(MODEL, ENCODING, None, epsilon=0.3, behaviour_logprob=True), states, seed=4)
    for p, m in zip(plain, mixed, strict=True):
        assert p.executed == m.executed and p.logprob == pytest.approx(np.log(p.probs[p.executed]))
        assert m.logprob == pytest.approx(np.log(0.7 * m.probs[m.executed] + 0.3 / 36))
    evaluated, _ = decide(Decider(MODEL, ENCODING, None, epsilon=0.3, behaviour_logprob=True), states, seed=4,
                          explore=False)
    assert all(d.logprob == pytest.approx(np.log(d.probs[d.executed])) for d in evaluated)


def test_a_turned_world_is_read_turned_and_answered_in_the_true_frame():
    """``turns``: the network reads AoA and AoD turned by 10° a step and its distribution is turned back, so the
    probability it gives the true heading k is the one it gives heading k + turn in the world it read."""
    from piprl.agents.encoding import turned_features
    from piprl.radio.features import AOA, AOD, PATH_SNR

    rng = np.random.default_rng(3)
    obs = np.zeros((4, 17), dtype=np.float32)
    n = len(obs[0, AOA])
    obs[:, AOA], obs[:, AOD], obs[:, PATH_SNR] = rng.uniform(-180, 180, (4, n)), rng.uniform(-180, 180, (4, n)), 30.0
    infos = [{"program_state": win_state(link_state_estimate=3)} for _ in range(4)]
    turns = np.array([0, 1, 9, 35])
    nprl = Decider(MODEL, ENCODING, None, epsilon=0.0)
    turned, _ = turned_features(obs, np.zeros(4), turns * 10.0)
    assert np.all((turned[:, AOA] > -180) & (turned[:, AOA] <= 180))
    np.testing.assert_allclose(nprl.inputs(obs, infos, turns), ENCODING(turned, np.zeros(4)), atol=1e-6)
    np.testing.assert_allclose(nprl.inputs(obs, infos, np.full(4, 36)), nprl.inputs(obs, infos), atol=1e-5)
    start, hidden = np.ones(4, dtype=np.float32), MODEL.initial_state(4)
    plain, _ = nprl.decide(turned, infos, start, hidden, np.random.default_rng(0), explore=False)
    true, _ = nprl.decide(obs, infos, start, hidden, np.random.default_rng(0), explore=False, turns=turns)
    for p, t, k in zip(plain, true, turns, strict=True):
        np.testing.assert_allclose(t.probs, np.roll(p.probs, -k), rtol=1e-6)
        np.testing.assert_allclose(t.inputs, p.inputs, atol=1e-6)  # a transition stores what the network read
