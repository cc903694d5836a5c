"""Program-guided PPO on the waypoint environment: PiPRL, its ablations and NPRL, one episode at a time.

One decision of PiPRL (paper, Sec. 4): the meta-program reads the environment's ``program_state``; in LOS and
first-order NLOS it runs reverse AoA (a waypoint for ``WinWaypointEnv.step_to``, not a PPO transition, and the
GRU memory does not advance), otherwise the neural policy samples an angle, the SNR prior's ActionRestriction
replaces it by a uniform draw from the allowed set if it is not compliant, and after the step the Effects
judge the transition: the cost correction gives the corrected cost ĉ that the policy loss sees, the
link-state prior ends the episode (the environment is reset). NPRL is the same PPO with every decision its
own and no program. From the PPO's side the symbolic steps are part of the environment: consecutive neural
decisions of one episode are consecutive transitions.

An episode cut by the horizon or by the link-state prior bootstraps its last transition from the value of
the state reached (partial-episode bootstrapping): only success is terminal. Updates happen at episode ends,
once ``rollout_steps`` transitions are stored, so a checkpoint taken between episodes holds the whole learner
state and a resumed run continues exactly.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from piprl.agents.guidance import Guided
from piprl.agents.ppo import PPOConfig, RecurrentActorCritic, Rollout, act, update
from piprl.agents.program_driver import ProgramDriver
from piprl.navigation.envs import WinWaypointEnv
from piprl.programs.program import load_bundled_program
from piprl.radio.features import NUM_FEATURES

AGENTS = ("piprl", "nprl")
ABLATIONS = {"snr": "meta_no_snr_prior.rlang", "link-state": "meta_no_link_state_prior.rlang"}
NUM_ANGLES = 36
# feature scales: angles in degrees, SNR in dB (-250 marks a missing path), the link state 0–3
OBS_SCALE = np.array([180.0] * 10 + [50.0] * 6 + [3.0], dtype=np.float32)


def meta_program_file(agent: str, ablate: str | None = None) -> str | None:
    """The meta-program an agent runs (``None`` for NPRL); ablations remove one program from PiPRL's."""
    if agent not in AGENTS:
        raise ValueError(f"unknown agent {agent!r}; choose one of {', '.join(AGENTS)}")
    if ablate is not None and ablate not in ABLATIONS:
        raise ValueError(f"unknown ablation {ablate!r}; choose one of {', '.join(ABLATIONS)}")
    if agent == "nprl":
        if ablate is not None:
            raise ValueError("ablations remove programs from PiPRL; NPRL has none")
        return None
    return ABLATIONS[ablate] if ablate else "meta.rlang"


@dataclass(frozen=True)
class LearnerConfig:
    """What the learner is and how it learns.

    Attributes:
        agent: ``"piprl"`` (meta-program over reverse AoA and the guided PPO) or ``"nprl"`` (PPO alone).
        ablate: ``None``, ``"snr"`` (no SNR prior and no cost correction) or ``"link-state"`` (no link-state
            prior); PiPRL only.
        ppo: the PPO hyperparameters; ``reward_scale`` 0.05 brings the costs (metres) to order one.
        rollout_steps: neural transitions stored before an update (checked at episode ends).
        seq_len: length of the GRU sequences the update trains on.
        seed: initialises the network (``torch.manual_seed``) and the learner's random stream.
    """

    agent: str = "piprl"
    ablate: str | None = None
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(reward_scale=0.05))
    rollout_steps: int = 128
    seq_len: int = 16
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LearnerConfig:
        return cls(**{**d, "ppo": PPOConfig(**d["ppo"])})


@dataclass(frozen=True)
class EpisodeLog:
    """One training episode.

    Attributes:
        success: the target was reached.
        ended_by: ``"success"``, ``"horizon"`` or ``"link-state prior"``.
        actions: low-level actions taken.
        npl: normalised path length (a failure counts the horizon).
        neural_decisions, symbolic_decisions: decisions made by the neural policy and by a symbolic Option.
        replaced: neural samples the SNR prior replaced.
        weights: the importance weights ``#allowed · π(Ω′)`` of the replaced samples.
        policy_return_m: sum of the neural transitions' true rewards (-cost, m).
    """

    success: bool
    ended_by: str
    actions: int
    npl: float
    neural_decisions: int
    symbolic_decisions: int
    replaced: int
    weights: tuple[float, ...]
    policy_return_m: float


def _empty_rollout() -> Rollout:
    return Rollout([], [], [], [], [], [], [])


class Learner:
    """The network, its optimiser, the program driver and the transitions waiting for an update."""

    def __init__(self, config: LearnerConfig = LearnerConfig()):
        self.config = config
        file = meta_program_file(config.agent, config.ablate)
        self.driver = ProgramDriver(load_bundled_program(file)) if file else None
        torch.manual_seed(config.seed)
        self.model = RecurrentActorCritic(NUM_FEATURES, NUM_ANGLES, config.ppo.hidden, OBS_SCALE)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config.ppo.learning_rate)
        self.rng = np.random.default_rng(config.seed)
        self.buffer = _empty_rollout()
        self.updates = 0
        self.last_stats: dict[str, float] = {}

    def run_episode(self, env: WinWaypointEnv, seed: int) -> EpisodeLog:
        """One episode from ``env.reset(seed=seed)``; stores its neural transitions and updates when due."""
        cfg = self.config.ppo
        obs, info = env.reset(seed=seed)
        state, start = self.model.initial_state(1), True
        neural = symbolic = 0
        weights: list[float] = []
        ret, ended_by = 0.0, "horizon"
        while True:
            a, _, v, probs, next_state = act(self.model, obs, start, state, cfg.epsilon, self.rng)
            decision = None
            guided = Guided(a, False, NUM_ANGLES, float(probs[a]))
            if self.driver is not None:
                decision = self.driver.decide(info["program_state"], probs, a, self.rng)
                if decision.waypoint_xy is not None:  # a symbolic Option drives: not a PPO transition
                    obs, _, terminated, truncated, info = env.step_to(decision.waypoint_xy)
                    symbolic += 1
                    if terminated or truncated:
                        ended_by = "success" if terminated else "horizon"
                        if truncated and neural:
                            self._bootstrap(obs, state)
                        break
                    continue
                guided = decision.guided
            state, neural = next_state, neural + 1
            before = obs
            obs, r, terminated, truncated, info = env.step(guided.action)
            cost, policy_cost, stop = -float(r), -float(r) * guided.weight, False
            if decision is not None:
                judged = self.driver.judge(decision, cost, int(obs[16]))
                policy_cost = cost if judged.cost is None else float(judged.cost)
                stop = bool(judged.terminate)
            if guided.replaced:
                weights.append(guided.weight)
            self._store(before, start, guided.action, float(np.log(max(probs[guided.action], 1e-12))), v, -cost,
                        -policy_cost)
            ret += -cost
            start = False
            if terminated or truncated or stop:
                ended_by = "success" if terminated else "horizon" if truncated else "link-state prior"
                if not terminated:
                    self._bootstrap(obs, state)
                break
        if len(self.buffer.rewards) >= self.config.rollout_steps:
            self.update()
        return EpisodeLog(bool(info["success"]), ended_by, int(info["actions"]), float(info.get("npl", np.nan)),
                          neural, symbolic, len(weights), tuple(weights), ret)

    def _store(self, obs, start, action, logprob, value, reward, policy_reward) -> None:
        b = self.buffer
        b.obs.append(np.asarray(obs, dtype=np.float32))
        b.starts.append(float(start))
        b.actions.append(int(action))
        b.logprobs.append(logprob)
        b.values.append(value)
        b.rewards.append(reward)
        b.policy_rewards.append(policy_reward)

    def _bootstrap(self, obs: np.ndarray, state: torch.Tensor) -> None:
        # A cut episode (horizon, or the link-state prior restarting the search) is not a terminal state: the
        # value of where the robot got to stays in the target, so ending early is never a way to dodge cost.
        with torch.no_grad():
            _, v, _ = self.model(torch.as_tensor(obs, dtype=torch.float32).view(1, 1, -1), torch.zeros(1, 1), state)
        tail = self.config.ppo.gamma * float(v[0, 0]) / self.config.ppo.reward_scale
        self.buffer.rewards[-1] += tail
        self.buffer.policy_rewards[-1] += tail

    def update(self) -> dict[str, float]:
        """PPO epochs over the stored transitions; every stored episode has ended, so nothing is bootstrapped."""
        if not self.buffer.rewards:
            return {}
        self.last_stats = update(self.model, self.optimizer, self.config.ppo, self.buffer, 0.0, True,
                                 self.model.initial_state(1), self.config.seq_len)
        self.buffer, self.updates = _empty_rollout(), self.updates + 1
        return self.last_stats

    # --- checkpoints: tensors and plain Python values only, so ``torch.load(weights_only=True)`` reads them
    def state_dict(self) -> dict:
        b = self.buffer
        return {"config": self.config.to_dict(), "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(), "rng": self.rng.bit_generator.state,
                "updates": self.updates,
                "buffer": {"obs": torch.as_tensor(np.array(b.obs, dtype=np.float32).reshape(-1, NUM_FEATURES)),
                           **{k: list(getattr(b, k)) for k in ("starts", "actions", "logprobs", "values", "rewards",
                                                              "policy_rewards")}}}

    @classmethod
    def from_state_dict(cls, state: dict) -> Learner:
        learner = cls(LearnerConfig.from_dict(state["config"]))
        learner.model.load_state_dict(state["model"])
        learner.optimizer.load_state_dict(state["optimizer"])
        learner.rng.bit_generator.state = state["rng"]
        learner.updates = int(state["updates"])
        buf = state["buffer"]
        learner.buffer = Rollout(list(buf["obs"].numpy()), *(list(buf[k]) for k in (
            "starts", "actions", "logprobs", "values", "rewards", "policy_rewards")))
        return learner
