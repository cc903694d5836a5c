"""Recurrent PPO in the CleanRL manner: a GRU actor-critic, GAE, the clipped objective, one config dataclass.

The paper's hyperparameters (Table 3): γ 0.99, clip 0.2, value-loss weight 0.5, entropy weight 0.01,
learning rate 3e-4, batch 64, ε-greedy 0.1. How two of them apply here:

- value weight: ``loss = policy_loss - ent_coef * entropy + vf_coef * value_loss`` with
  ``value_loss = 0.5 * mean((V - R)^2)`` (CleanRL's form), so 0.5 multiplies the halved squared error;
- ε-greedy: when acting, with probability ε the action is drawn uniformly instead of from π; the
  log-probability stored for the update is still π's (the ε draw is exploration noise, as in the PIRL code).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn as nn
from torch.distributions import Categorical


@dataclass(frozen=True)
class PPOConfig:
    """Hyperparameters (paper, Table 3, plus CleanRL defaults for what the paper leaves open).

    Attributes:
        gamma: discount γ.
        gae_lambda: GAE λ (not in the paper; CleanRL's 0.95).
        clip_coef: PPO clip ε.
        vf_coef: value-loss weight.
        ent_coef: entropy bonus weight.
        learning_rate: Adam step size.
        minibatch_size: transitions per gradient step (the paper's batch 64).
        update_epochs: passes over each rollout.
        epsilon: ε-greedy exploration rate when acting.
        max_grad_norm: gradient clipping.
        hidden: width of the encoder, fully connected layer and GRU.
        reward_scale: rewards are multiplied by this before GAE. The trunk is shared, so with returns in the
            tens the value loss's gradient dominates the clipped gradient norm and the policy barely moves;
            scaling returns to order one fixes that (0.05 for CartPole's +1 per step and WIN's metres).
    """

    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_coef: float = 0.2
    vf_coef: float = 0.5
    ent_coef: float = 0.01
    learning_rate: float = 3e-4
    minibatch_size: int = 64
    update_epochs: int = 4
    epsilon: float = 0.1
    max_grad_norm: float = 0.5
    hidden: int = 64
    reward_scale: float = 1.0


class RecurrentActorCritic(nn.Module):
    """Two-layer encoder → fully connected layer → GRU → actor (logits) and critic (value) heads.

    Inputs are ``(T, B, obs_dim)`` sequences with ``(T, B)`` episode-start flags that reset the GRU state;
    outputs are ``(T, B, num_actions)`` logits, ``(T, B)`` values and the last ``(1, B, hidden)`` state.
    """

    def __init__(self, obs_dim: int, num_actions: int, hidden: int = 64, obs_scale: np.ndarray | None = None):
        super().__init__()
        scale = torch.ones(obs_dim) if obs_scale is None else torch.as_tensor(obs_scale, dtype=torch.float32)
        self.register_buffer("obs_scale", scale)
        self.encoder = nn.Sequential(nn.Linear(obs_dim, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh())
        self.fc = nn.Sequential(nn.Linear(hidden, hidden), nn.Tanh())
        self.gru = nn.GRU(hidden, hidden)
        self.actor = nn.Linear(hidden, num_actions)
        self.critic = nn.Linear(hidden, 1)
        nn.init.orthogonal_(self.actor.weight, 0.01)
        nn.init.zeros_(self.actor.bias)
        nn.init.orthogonal_(self.critic.weight, 1.0)
        nn.init.zeros_(self.critic.bias)

    def initial_state(self, batch: int) -> torch.Tensor:
        return torch.zeros(1, batch, self.gru.hidden_size)

    def forward(self, obs: torch.Tensor, starts: torch.Tensor, state: torch.Tensor):
        x = self.fc(self.encoder(obs / self.obs_scale))
        outs = []
        for t in range(x.shape[0]):  # reset the memory where an episode starts
            state = state * (1.0 - starts[t]).view(1, -1, 1)
            out, state = self.gru(x[t:t + 1], state)
            outs.append(out)
        h = torch.cat(outs)
        return self.actor(h), self.critic(h).squeeze(-1), state


def compute_gae(rewards: np.ndarray, values: np.ndarray, dones: np.ndarray, next_value: float, next_done: bool,
                gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates and returns for one ``(T,)`` rollout.

    ``dones[t]`` marks that step ``t`` *started* a new episode (CleanRL's convention), so the bootstrap is cut
    between the last step of an episode and the first of the next.
    """
    T = len(rewards)
    adv = np.zeros(T)
    last = 0.0
    for t in reversed(range(T)):
        if t == T - 1:
            nonterminal, nv = 1.0 - float(next_done), next_value
        else:
            nonterminal, nv = 1.0 - float(dones[t + 1]), values[t + 1]
        delta = rewards[t] + gamma * nv * nonterminal - values[t]
        last = delta + gamma * lam * nonterminal * last
        adv[t] = last
    return adv, adv + values


def ppo_loss(model: RecurrentActorCritic, cfg: PPOConfig, obs, starts, state0, actions, old_logprob, advantages,
             returns) -> tuple[torch.Tensor, dict[str, float]]:
    """The clipped PPO loss on whole sequences ``(T, B, …)`` (recurrent: minibatches are columns)."""
    logits, values, _ = model(obs, starts, state0)
    dist = Categorical(logits=logits)
    logprob = dist.log_prob(actions)
    ratio = (logprob - old_logprob).exp()
    adv = (advantages - advantages.mean()) / (advantages.std(unbiased=False) + 1e-8)  # a 1-step batch stays finite
    pg_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1 - cfg.clip_coef, 1 + cfg.clip_coef)).mean()
    v_loss = 0.5 * ((values - returns) ** 2).mean()
    entropy = dist.entropy().mean()
    loss = pg_loss - cfg.ent_coef * entropy + cfg.vf_coef * v_loss
    clip_frac = ((ratio - 1).abs() > cfg.clip_coef).float().mean()
    return loss, {"policy_loss": pg_loss.item(), "value_loss": v_loss.item(), "entropy": entropy.item(),
                  "clip_fraction": clip_frac.item()}


def act(model: RecurrentActorCritic, obs: np.ndarray, start: bool, state: torch.Tensor, epsilon: float,
        rng: np.random.Generator) -> tuple[int, float, float, np.ndarray, torch.Tensor]:
    """One action for one environment: ``(action, log π(action), value, π, next state)`` (ε-greedy)."""
    with torch.no_grad():
        logits, value, state = model(torch.as_tensor(obs, dtype=torch.float32).view(1, 1, -1),
                                     torch.tensor([[float(start)]]), state)
    probs = torch.softmax(logits[0, 0], -1).numpy().astype(np.float64)
    probs /= probs.sum()
    if rng.random() < epsilon:
        a = int(rng.integers(len(probs)))
    else:
        a = int(rng.choice(len(probs), p=probs))
    return a, float(np.log(max(probs[a], 1e-12))), float(value[0, 0]), probs, state


@dataclass
class Rollout:
    """One rollout of ``T`` steps from one environment."""

    obs: list
    starts: list
    actions: list
    logprobs: list
    values: list
    rewards: list  # what the value loss learns (the true reward, -cost)
    policy_rewards: list  # what the advantage of the policy loss sees (-corrected cost)


def collect(env, model: RecurrentActorCritic, cfg: PPOConfig, steps: int, carry: dict, rng: np.random.Generator,
            guide_fn=None, on_episode=None) -> Rollout:
    """Run ``steps`` decisions; ``carry`` keeps ``obs``, ``start``, ``state`` and ``info`` across rollouts.

    ``guide_fn(action, probs, info, rng) -> (executed_action, weight)`` sits between the policy and the
    environment (program guidance); the stored log-probability is that of the executed action.
    """
    ro = Rollout([], [], [], [], [], [], [])
    for _ in range(steps):
        a, logp, v, probs, carry["state"] = act(model, carry["obs"], carry["start"], carry["state"], cfg.epsilon, rng)
        weight = 1.0
        if guide_fn is not None:
            a, weight = guide_fn(a, probs, carry["info"], rng)
            logp = float(np.log(max(probs[a], 1e-12)))
        obs, r, terminated, truncated, info = env.step(a)
        ro.obs.append(carry["obs"])
        ro.starts.append(float(carry["start"]))
        ro.actions.append(a)
        ro.logprobs.append(logp)
        ro.values.append(v)
        ro.rewards.append(float(r))
        ro.policy_rewards.append(float(r) * weight)  # r = -c, so r·w = -ĉ
        done = terminated or truncated
        if on_episode is not None and done:
            on_episode(info)
        if done:
            obs, info = env.reset(seed=int(rng.integers(2**31)))
        carry.update(obs=obs, start=done, info=info)
    return ro


def targets(cfg: PPOConfig, ro: Rollout, next_value: float, next_start: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(advantages, returns)``: advantages from the corrected rewards (-ĉ), value targets from the true ones."""
    values, starts, k = np.array(ro.values), np.array(ro.starts), cfg.reward_scale
    _, returns = compute_gae(k * np.array(ro.rewards), values, starts, next_value, next_start, cfg.gamma,
                             cfg.gae_lambda)
    adv, _ = compute_gae(k * np.array(ro.policy_rewards), values, starts, next_value, next_start, cfg.gamma,
                         cfg.gae_lambda)
    return adv, returns


def update(model: RecurrentActorCritic, optimizer: torch.optim.Optimizer, cfg: PPOConfig, ro: Rollout,
           next_value: float, next_start: bool, state0: torch.Tensor, seq_len: int = 16) -> dict[str, float]:
    """PPO epochs over one rollout; minibatches are whole sequences of ``seq_len`` steps."""
    T = len(ro.rewards)
    values, starts = np.array(ro.values), np.array(ro.starts)
    adv, returns = targets(cfg, ro, next_value, next_start)
    obs = torch.as_tensor(np.array(ro.obs), dtype=torch.float32)
    # recompute the GRU state at each sequence start with the rollout's own parameters
    with torch.no_grad():
        seq_states, state = [], state0
        st = torch.as_tensor(starts, dtype=torch.float32)
        for s in range(0, T, seq_len):
            seq_states.append(state)
            _, _, state = model(obs[s:s + seq_len, None], st[s:s + seq_len, None], state)
    per_batch = max(1, cfg.minibatch_size // seq_len)
    tensors = {"actions": torch.as_tensor(ro.actions), "logp": torch.as_tensor(ro.logprobs, dtype=torch.float32),
               "adv": torch.as_tensor(adv, dtype=torch.float32), "ret": torch.as_tensor(returns, dtype=torch.float32)}
    stats: dict[str, float] = {}
    gen = torch.Generator().manual_seed(int(abs(hash(float(values.sum()))) % 2**31))
    n_full = T // seq_len  # whole sequences are batched together; a shorter last one trains on its own
    for _ in range(cfg.update_epochs):
        chunks = list(torch.randperm(n_full, generator=gen).split(per_batch)) if n_full else []
        if T % seq_len:
            chunks.append(torch.tensor([n_full]))
        for chunk in chunks:
            idx = torch.stack([torch.arange(int(i) * seq_len, min(T, (int(i) + 1) * seq_len)) for i in chunk], 1)
            loss, stats = ppo_loss(model, cfg, obs[idx], st[idx], torch.cat([seq_states[int(i)] for i in chunk], 1),
                                   tensors["actions"][idx], tensors["logp"][idx], tensors["adv"][idx],
                                   tensors["ret"][idx])
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
            optimizer.step()
    return stats


def train_on_gym(env, cfg: PPOConfig, total_steps: int, seed: int, rollout: int = 512,
                 seq_len: int = 16) -> list[tuple[int, float]]:
    """Unguided recurrent PPO on any discrete-action Gymnasium env; returns ``(step, episode return)`` pairs.

    A check of the PPO core (e.g. CartPole-v1), not the WIN training protocol.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = RecurrentActorCritic(int(np.prod(env.observation_space.shape)), int(env.action_space.n), cfg.hidden)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    obs, info = env.reset(seed=seed)
    carry = {"obs": obs, "start": True, "state": model.initial_state(1), "info": info}
    episodes: list[tuple[int, float]] = []
    running, steps = 0.0, 0
    while steps < total_steps:
        state0 = carry["state"]
        ro = collect(env, model, cfg, rollout, carry, rng)
        for r, start in zip(ro.rewards, ro.starts, strict=True):
            if start and steps > 0:
                episodes.append((steps, running))
                running = 0.0
            running += r
            steps += 1
        with torch.no_grad():
            _, v, _ = model(torch.as_tensor(carry["obs"], dtype=torch.float32).view(1, 1, -1),
                            torch.tensor([[float(carry["start"])]]), carry["state"])
        update(model, optimizer, cfg, ro, float(v[0, 0]), bool(carry["start"]), state0, seq_len)
    return episodes
