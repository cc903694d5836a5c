"""Recurrent PPO in the CleanRL manner: a GRU actor-critic, GAE, the clipped objective, one config dataclass.

The paper's hyperparameters (Table 3): γ 0.99, clip 0.2, value-loss weight 0.5, entropy weight 0.01,
learning rate 3e-4, batch 64, ε-greedy 0.1. How two of them apply here:

- value weight: ``loss = policy_loss - ent_coef * entropy + vf_coef * value_loss`` with
  ``value_loss = 0.5 * mean((V - R)^2)`` (CleanRL's form), so 0.5 multiplies the halved squared error;
- ε-greedy: when acting, with probability ε the action is drawn uniformly instead of from π; by default the
  log-probability stored for the update is still π's (the ε draw is exploration noise, as in the PIRL code).

Actions are sampled in one place, :class:`piprl.agents.decision.Decider`; :mod:`piprl.agents.gym_ppo` runs this
PPO on any discrete Gymnasium environment through it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch
import torch.nn as nn
from torch.distributions import Categorical

from piprl.checks import Range, check_ranges, positive, whole

MAX_HIDDEN = 1024  # units per layer: 1024 is about 8 million weights (the paper's network has 64)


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
        behaviour_logprob: an action drawn while exploring carries ``log((1 − ε) π(a) + ε / A)``, the probability
            under the ε-greedy policy that drew it, into the update's ratio, instead of ``log π(a)`` (the PIRL
            code's choice and the default). With ``log π``, once π is nearly deterministic an exploratory action has
            π(a) near 0 and its ratio is clipped at once, so exploration no longer moves π (docs/learning.md).
        reward_scale: rewards are multiplied by this before GAE. The trunk is shared, so with returns in the
            tens the value loss's gradient dominates the clipped gradient norm and the policy barely moves;
            scaling returns to order one fixes that (0.05 for CartPole's +1 per step; 0.005 for WIN's costs in
            metres, :class:`~piprl.agents.learner.LearnerConfig`).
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
    behaviour_logprob: bool = False

    RANGES: ClassVar[dict[str, Range]] = {
        "gamma": Range(0, 1), "gae_lambda": Range(0, 1), "clip_coef": positive(10), "vf_coef": Range(0, 1000),
        "ent_coef": Range(0, 1000), "learning_rate": Range(0, 10), "minibatch_size": whole(1, 1_000_000),
        "update_epochs": whole(0, 1000), "epsilon": Range(0, 1), "max_grad_norm": positive(1e6),
        "hidden": whole(1, MAX_HIDDEN, why="the network's weights grow with its square"),
        "reward_scale": positive(1e6)}

    def __post_init__(self):
        check_ranges(self, self.RANGES)


class RecurrentActorCritic(nn.Module):
    """Two-layer encoder → fully connected layer → GRU → actor (logits) and critic (value) heads.

    Inputs are ``(T, B, obs_dim)`` sequences with ``(T, B)`` episode-start flags that reset the GRU state;
    outputs are ``(T, B, num_actions)`` logits, ``(T, B)`` values and the last ``(1, B, hidden)`` state. The
    inputs are taken as they come: WIN's features reach it through an encoding (:mod:`piprl.agents.encoding`).
    """

    def __init__(self, obs_dim: int, num_actions: int, hidden: int = 64):
        super().__init__()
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
        x = self.fc(self.encoder(obs))
        outs = []
        for t in range(x.shape[0]):  # reset the memory where an episode starts
            state = state * (1.0 - starts[t]).view(1, -1, 1)
            out, state = self.gru(x[t:t + 1], state)
            outs.append(out)
        h = torch.cat(outs)
        return self.actor(h), self.critic(h).squeeze(-1), state


def compute_gae(rewards: np.ndarray, values: np.ndarray, bootstrap: float, gamma: float, lam: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates and returns for one segment: ``T`` consecutive transitions of one episode.

    ``bootstrap`` is the value of the state after the last transition: 0 when the episode terminated there,
    ``V(s_T)`` when it was cut (a horizon, an interruption, the end of a rollout), so a cut is never mistaken
    for an end.
    """
    next_values = np.append(values[1:], bootstrap)
    deltas = rewards + gamma * next_values - values
    adv = np.zeros(len(rewards))
    last = 0.0
    for t in reversed(range(len(rewards))):
        last = deltas[t] + gamma * lam * last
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


def value_of(model: RecurrentActorCritic, obs: np.ndarray, state: torch.Tensor) -> float:
    """``V(obs)`` continuing the memory ``state`` (the bootstrap of a cut segment)."""
    with torch.no_grad():
        _, v, _ = model(torch.as_tensor(obs, dtype=torch.float32).view(1, 1, -1), torch.zeros(1, 1), state)
    return float(v[0, 0])


@dataclass
class Rollout:
    """Transitions in segments: each segment is consecutive transitions of one episode, stored contiguously.

    Per transition: ``obs``, ``starts`` (1.0 where an episode begins: the GRU memory resets), ``actions``
    (executed), ``logprobs`` (log π of the executed action), ``values``, ``rewards`` (−c: what the value loss
    learns) and ``policy_rewards`` (−ĉ, the corrected cost: what the policy loss's advantage sees). Per
    segment: ``ends`` (one past its last transition) and ``bootstraps`` (0 if its episode terminated, else the
    value of the state it was cut in).
    """

    obs: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    logprobs: list = field(default_factory=list)
    values: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    policy_rewards: list = field(default_factory=list)
    ends: list = field(default_factory=list)
    bootstraps: list = field(default_factory=list)

    FIELDS = ("obs", "starts", "actions", "logprobs", "values", "rewards", "policy_rewards")

    def __len__(self) -> int:
        return len(self.rewards)

    def add(self, obs, start: bool, action: int, logprob: float, value: float, reward: float,
            policy_reward: float) -> None:
        for name, v in zip(self.FIELDS, (np.asarray(obs, dtype=np.float32), float(start), int(action),
                                         float(logprob), float(value), float(reward), float(policy_reward)),
                           strict=True):
            getattr(self, name).append(v)

    def end_segment(self, bootstrap: float) -> None:
        """Close the open segment: ``bootstrap`` 0 for a terminal state, else the value where it was cut."""
        if len(self) > (self.ends[-1] if self.ends else 0):
            self.ends.append(len(self))
            self.bootstraps.append(float(bootstrap))

    def extend(self, other: Rollout) -> None:
        """Append ``other``'s closed segments."""
        offset = len(self)
        for name in self.FIELDS:
            getattr(self, name).extend(getattr(other, name)[:other.ends[-1] if other.ends else 0])
        self.ends += [offset + e for e in other.ends]
        self.bootstraps += other.bootstraps


def targets(cfg: PPOConfig, ro: Rollout) -> tuple[np.ndarray, np.ndarray]:
    """``(advantages, returns)`` for every transition: advantages from the corrected rewards (−ĉ), value
    targets from the true ones (−c), both scaled by ``reward_scale``, segment by segment."""
    values, k = np.array(ro.values), cfg.reward_scale
    rewards, policy_rewards = k * np.array(ro.rewards), k * np.array(ro.policy_rewards)
    adv, returns = np.zeros(len(ro)), np.zeros(len(ro))
    begin = 0
    for end, bootstrap in zip(ro.ends, ro.bootstraps, strict=True):
        seg = slice(begin, end)
        _, returns[seg] = compute_gae(rewards[seg], values[seg], bootstrap, cfg.gamma, cfg.gae_lambda)
        adv[seg], _ = compute_gae(policy_rewards[seg], values[seg], bootstrap, cfg.gamma, cfg.gae_lambda)
        begin = end
    return adv, returns


def update(model: RecurrentActorCritic, optimizer: torch.optim.Optimizer, cfg: PPOConfig, ro: Rollout,
           state0: torch.Tensor, generator: torch.Generator, seq_len: int = 16) -> dict[str, float]:
    """PPO epochs over one rollout of closed segments; minibatches are whole sequences of ``seq_len`` steps, in
    an order drawn from ``generator``. Returns the losses averaged over every minibatch of every epoch."""
    T = len(ro)
    if not ro.ends or ro.ends[-1] != T:
        raise ValueError("every segment of a rollout must be closed (end_segment) before an update")
    adv, returns = targets(cfg, ro)
    obs = torch.as_tensor(np.array(ro.obs), dtype=torch.float32)
    st = torch.as_tensor(np.array(ro.starts), dtype=torch.float32)
    # the GRU state at each sequence start, recomputed with the rollout's own parameters
    with torch.no_grad():
        seq_states, state = [], state0
        for s in range(0, T, seq_len):
            seq_states.append(state)
            _, _, state = model(obs[s:s + seq_len, None], st[s:s + seq_len, None], state)
    per_batch = max(1, cfg.minibatch_size // seq_len)
    actions, old_logp = torch.as_tensor(ro.actions), torch.as_tensor(ro.logprobs, dtype=torch.float32)
    adv_t, ret_t = torch.as_tensor(adv, dtype=torch.float32), torch.as_tensor(returns, dtype=torch.float32)
    totals: dict[str, float] = {}
    n_minibatches = 0
    n_full = T // seq_len  # whole sequences are batched together; a shorter last one trains on its own
    for _ in range(cfg.update_epochs):
        chunks = list(torch.randperm(n_full, generator=generator).split(per_batch)) if n_full else []
        if T % seq_len:
            chunks.append(torch.tensor([n_full]))
        for chunk in chunks:
            idx = torch.stack([torch.arange(int(i) * seq_len, min(T, (int(i) + 1) * seq_len)) for i in chunk], 1)
            loss, stats = ppo_loss(model, cfg, obs[idx], st[idx], torch.cat([seq_states[int(i)] for i in chunk], 1),
                                   actions[idx], old_logp[idx], adv_t[idx], ret_t[idx])
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
            optimizer.step()
            for k, v in stats.items():
                totals[k] = totals.get(k, 0.0) + v
            n_minibatches += 1
    return {k: v / n_minibatches for k, v in totals.items()}
