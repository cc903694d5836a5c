"""The recurrent PPO core on any discrete-action Gymnasium environment, sampling through the decision step.

A check of the PPO core (``train_on_gym(gym.make("CartPole-v1"), …)``), not the WIN training protocol: the same
:class:`~piprl.agents.decision.Decider` samples here as in training and evaluation, with no program and the
observation as the network's input.
"""

from __future__ import annotations

import numpy as np
import torch

from piprl.agents.decision import Decider
from piprl.agents.ppo import PPOConfig, RecurrentActorCritic, Rollout, update, value_of


def collect(env, decider: Decider, steps: int, carry: dict, rng: np.random.Generator, guide_fn=None,
            on_episode=None) -> Rollout:
    """Run ``steps`` actions; ``carry`` keeps ``obs``, ``start``, ``state`` and ``info`` across rollouts. A
    terminated episode's segment bootstraps 0; a truncated one, and the segment still open at the end of the
    rollout, bootstrap the value of the state reached.

    ``guide_fn(action, probs, info, rng) -> (executed_action, weight)`` sits between the policy and the
    environment (program guidance); the stored log-probability is that of the executed action.
    """
    model = decider.model
    ro = Rollout()
    for _ in range(steps):
        obs = np.asarray(carry["obs"], dtype=np.float32)
        (d,), carry["state"] = decider.decide(obs[None], [carry["info"]], np.array([carry["start"]], np.float32),
                                              carry["state"], rng, explore=True)
        a, logp, weight = d.executed, d.logprob, 1.0
        if guide_fn is not None:
            a, weight = guide_fn(a, d.probs, carry["info"], rng)
            logp = float(np.log(max(d.probs[a], 1e-12)))
        next_obs, r, terminated, truncated, info = env.step(a)
        ro.add(obs, carry["start"], a, logp, d.value, float(r), float(r) * weight)  # r = -c, so r·w = -ĉ
        if terminated or truncated:
            ro.end_segment(0.0 if terminated else value_of(model, next_obs, carry["state"]))
            if on_episode is not None:
                on_episode(info)
            next_obs, info = env.reset(seed=int(rng.integers(2**31)))
        carry.update(obs=next_obs, start=terminated or truncated, info=info)
    ro.end_segment(value_of(model, carry["obs"], carry["state"]) if not carry["start"] else 0.0)
    return ro


def train_on_gym(env, cfg: PPOConfig, total_steps: int, seed: int, rollout: int = 512,
                 seq_len: int = 16) -> list[tuple[int, float]]:
    """Unguided recurrent PPO on any discrete-action Gymnasium env; returns ``(step, episode return)`` pairs."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = RecurrentActorCritic(int(np.prod(env.observation_space.shape)), int(env.action_space.n), cfg.hidden)
    decider = Decider(model, None, None, cfg.epsilon, behaviour_logprob=cfg.behaviour_logprob)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    obs, info = env.reset(seed=seed)
    carry = {"obs": obs, "start": True, "state": model.initial_state(1), "info": info}
    episodes: list[tuple[int, float]] = []
    running, steps = 0.0, 0
    generator = torch.Generator().manual_seed(seed)
    while steps < total_steps:
        state0 = carry["state"]
        ro = collect(env, decider, rollout, carry, rng)
        for r, start in zip(ro.rewards, ro.starts, strict=True):
            if start and steps > 0:
                episodes.append((steps, running))
                running = 0.0
            running += r
            steps += 1
        update(model, optimizer, cfg, ro, state0, generator, seq_len)
    return episodes
