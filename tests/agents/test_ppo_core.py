"""PPO pieces: GAE against its closed form, the guidance function, the network."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from piprl.agents.decision import Decider
from piprl.agents.guidance import corrected_cost, guide
from piprl.agents.ppo import PPOConfig, RecurrentActorCritic, compute_gae


def test_gae_matches_closed_form_and_bootstraps_explicitly():
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=4), rng.normal(size=4)
    gamma, lam = 0.9, 0.8
    for bootstrap in (0.0, 0.7):  # a terminal end, then a cut one
        adv, ret = compute_gae(r, v, bootstrap, gamma, lam)
        # closed form: A_t = sum_k (γλ)^k δ_{t+k}, δ_t = r_t + γ V_{t+1} - V_t with V_4 the bootstrap
        delta = r + gamma * np.append(v[1:], bootstrap) - v
        expected = [sum((gamma * lam) ** (k - t) * delta[k] for k in range(t, 4)) for t in range(4)]
        np.testing.assert_allclose(adv, expected)
        np.testing.assert_allclose(ret, adv + v)


def test_targets_cut_between_segments():
    from piprl.agents.ppo import Rollout, targets

    rng = np.random.default_rng(1)
    ro = Rollout()
    for t in range(7):
        ro.add(np.zeros(3), t in (0, 3), 0, 0.0, rng.normal(), rng.normal(), rng.normal())
        if t in (2, 6):
            ro.end_segment(0.0 if t == 2 else 1.5)
    cfg = PPOConfig(reward_scale=0.5)
    adv, ret = targets(cfg, ro)
    v, k = np.array(ro.values), 0.5
    for seg, boot in ((slice(0, 3), 0.0), (slice(3, 7), 1.5)):
        a, _ = compute_gae(k * np.array(ro.policy_rewards)[seg], v[seg], boot, cfg.gamma, cfg.gae_lambda)
        _, rt = compute_gae(k * np.array(ro.rewards)[seg], v[seg], boot, cfg.gamma, cfg.gae_lambda)
        np.testing.assert_allclose(adv[seg], a)
        np.testing.assert_allclose(ret[seg], rt)


def test_guidance_keeps_allowed_and_replaces_uniformly():
    probs = np.full(36, 1 / 36)
    allowed = np.zeros(36, dtype=bool)
    allowed[[19, 20, 21]] = True
    rng = np.random.default_rng(1)
    assert guide(20, probs, allowed, rng).action == 20 and not guide(20, probs, allowed, rng).replaced
    draws = [guide(0, probs, allowed, rng) for _ in range(3000)]
    assert all(allowed[d.action] and d.replaced and d.num_allowed == 3 for d in draws)
    counts = np.bincount([d.action for d in draws], minlength=36)[[19, 20, 21]]
    assert counts.min() > 900  # uniform: about 1000 each


def test_the_policy_rule_draws_a_refused_sample_from_the_policy_over_the_allowed_angles():
    probs = np.full(36, 0.01)
    probs[[19, 20, 21]] = [0.05, 0.45, 0.15]
    probs /= probs.sum()
    allowed = np.zeros(36, dtype=bool)
    allowed[[19, 20, 21]] = True
    rng = np.random.default_rng(1)
    kept = guide(21, probs, allowed, rng, "policy")
    assert kept.action == 21 and not kept.replaced  # an allowed sample stays, as under the paper's rule
    counts = np.bincount([guide(0, probs, allowed, rng, "policy").action for _ in range(3000)], minlength=36)
    assert counts.sum() == counts[[19, 20, 21]].sum()  # only allowed angles
    np.testing.assert_allclose(counts[[19, 20, 21]] / 3000, [0.05 / 0.65, 0.45 / 0.65, 0.15 / 0.65], atol=0.03)
    none_there = np.where(allowed, 0.0, 1 / 33)  # π puts nothing on the allowed set: uniform among it
    assert {guide(0, none_there, allowed, rng, "policy").action for _ in range(200)} == {19, 20, 21}


def test_weight_formula():
    probs = np.full(36, 0.01)
    probs[21] = 0.65
    allowed = np.zeros(36, dtype=bool)
    allowed[21] = True
    g = guide(3, probs, allowed, np.random.default_rng(0))
    assert g.action == 21 and g.weight == pytest.approx(1 * 0.65)
    assert corrected_cost(4.0, g) == pytest.approx(4.0 * 0.65)
    kept = guide(21, probs, allowed, np.random.default_rng(0))
    assert corrected_cost(4.0, kept) == 4.0
    allowed[20] = True  # a draw from π over {20, 21}: π / q = π(allowed), whichever was drawn
    for seed in range(5):
        g = guide(3, probs, allowed, np.random.default_rng(seed), "policy")
        assert g.replaced and g.rule == "policy" and g.weight == pytest.approx(0.66)
    kept = guide(21, probs, allowed, np.random.default_rng(0), "policy")
    assert not kept.replaced and kept.weight == 1.0


def test_everything_allowed_consumes_no_randomness():
    probs = np.random.default_rng(2).dirichlet(np.ones(36))
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for s in range(36):
        guide(s, probs, np.ones(36, dtype=bool), a)
    assert a.random() == b.random()


def test_network_shapes_and_memory_reset():
    torch.manual_seed(0)
    net = RecurrentActorCritic(17, 36, PPOConfig().hidden)
    obs = torch.randn(5, 3, 17)
    starts = torch.zeros(5, 3)
    logits, values, state = net(obs, starts, net.initial_state(3))
    assert logits.shape == (5, 3, 36) and values.shape == (5, 3) and state.shape == (1, 3, 64)
    # a start flag makes the output independent of what came before
    starts[2] = 1
    l1, _, _ = net(obs, starts, net.initial_state(3))
    l2, _, _ = net(obs[2:], torch.ones(3, 3) * torch.tensor([[1.0], [0.0], [0.0]]), torch.randn(1, 3, 64))
    torch.testing.assert_close(l1[2:], l2)
    (d,), _ = Decider(net, None, None, 0.1).decide(np.zeros((1, 17)), [{}], np.ones(1), net.initial_state(1),
                                                    np.random.default_rng(0), explore=True)
    assert 0 <= d.executed < 36 and d.probs.sum() == pytest.approx(1.0) and np.isfinite(d.logprob) \
        and np.isfinite(d.value)


@pytest.mark.slow
def test_ppo_learns_cartpole():
    """Unguided recurrent PPO reaches a mean return of 475 on CartPole-v1 within 100k steps (seed 0)."""
    import gymnasium as gym

    from piprl.agents.gym_ppo import train_on_gym

    torch.set_num_threads(1)
    eps = train_on_gym(gym.make("CartPole-v1"), PPOConfig(epsilon=0.0, reward_scale=0.05), 100_000, seed=0)
    means = [np.mean([r for _, r in eps[max(0, i - 19):i + 1]]) for i in range(len(eps))]
    assert max(means) >= 475


def _cartpole_rollout(guide_fn, seed=3, steps=200):
    import gymnasium as gym

    from piprl.agents.gym_ppo import collect

    torch.manual_seed(seed)
    env = gym.make("CartPole-v1")
    model = RecurrentActorCritic(4, 2, 16)
    obs, info = env.reset(seed=seed)
    carry = {"obs": obs, "start": True, "state": model.initial_state(1), "info": info}
    return collect(env, Decider(model, None, None, PPOConfig().epsilon), steps, carry, np.random.default_rng(seed),
                   guide_fn=guide_fn)


def test_everything_allowed_is_bit_for_bit_unguided():
    def allow_all(a, probs, info, rng):
        g = guide(a, probs, np.ones(len(probs), dtype=bool), rng)
        return g.action, g.weight

    plain, guided = _cartpole_rollout(None), _cartpole_rollout(allow_all)
    assert plain.actions == guided.actions and plain.logprobs == guided.logprobs
    assert plain.rewards == guided.rewards == guided.policy_rewards and plain.values == guided.values


def test_value_target_ignores_the_weights():
    import dataclasses

    from piprl.agents.ppo import targets

    def only_left(a, probs, info, rng):
        g = guide(a, probs, np.array([True, False]), rng)
        return g.action, g.weight

    ro = _cartpole_rollout(only_left)
    assert all(a == 0 for a in ro.actions) and ro.policy_rewards != ro.rewards  # weights were applied
    unweighted = dataclasses.replace(ro, policy_rewards=list(ro.rewards))
    cfg = PPOConfig()
    adv_w, ret_w = targets(cfg, ro)
    adv_u, ret_u = targets(cfg, unweighted)
    np.testing.assert_array_equal(ret_w, ret_u)  # the value target does not see the weights
    assert not np.allclose(adv_w, adv_u)  # the policy's advantage does


def test_update_trains_on_a_short_last_sequence_too():
    from piprl.agents.ppo import Rollout, update

    rng = np.random.default_rng(0)
    T = 17  # one whole 16-step sequence and a 1-step tail, which once normalised to NaN
    ro = Rollout()
    for t in range(T):
        ro.add(rng.normal(size=4), t == 0, int(rng.integers(0, 3)), float(np.log(1 / 3)), rng.normal(), rng.normal(),
               rng.normal())
    ro.end_segment(0.0)
    torch.manual_seed(0)
    model = RecurrentActorCritic(4, 3, 8)
    before = model.actor.weight.detach().clone()
    stats = update(model, torch.optim.Adam(model.parameters(), lr=1e-2), PPOConfig(), ro, model.initial_state(1),
                   torch.Generator().manual_seed(0))
    assert all(torch.isfinite(p).all() for p in model.parameters())
    assert not torch.equal(before, model.actor.weight)
    assert set(stats) == {"policy_loss", "value_loss", "entropy", "clip_fraction"}


def test_update_refuses_an_open_segment():
    from piprl.agents.ppo import Rollout, update

    ro = Rollout()
    ro.add(np.zeros(4), True, 0, 0.0, 0.0, 0.0, 0.0)
    model = RecurrentActorCritic(4, 3, 8)
    with pytest.raises(ValueError, match="closed"):
        update(model, torch.optim.Adam(model.parameters()), PPOConfig(), ro, model.initial_state(1),
               torch.Generator())


def test_minibatch_order_comes_from_the_generator():
    from piprl.agents.ppo import Rollout, update

    def run(seed):
        rng = np.random.default_rng(0)
        ro = Rollout()
        for t in range(64):
            ro.add(rng.normal(size=4), t == 0, int(rng.integers(0, 3)), float(np.log(1 / 3)), rng.normal(),
                   rng.normal(), rng.normal())
        ro.end_segment(0.3)
        torch.manual_seed(0)
        model = RecurrentActorCritic(4, 3, 8)
        update(model, torch.optim.Adam(model.parameters(), lr=1e-2), PPOConfig(minibatch_size=16), ro,
               model.initial_state(1), torch.Generator().manual_seed(seed))
        return model.actor.weight.detach()

    torch.testing.assert_close(run(1), run(1), rtol=0, atol=0)
    assert not torch.equal(run(1), run(2))
