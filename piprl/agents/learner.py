"""Program-guided PPO on the Option environment: PiPRL, its ablations and NPRL, over a batch of episodes.

Each decision is :class:`~piprl.agents.decision.Decider`'s, the same as in evaluation: in LOS and first-order
NLOS PiPRL's meta-program runs reverse AoA (a waypoint action: not a PPO transition, and the GRU memory does
not advance); otherwise the neural policy samples an angle, the SNR prior's ActionRestriction replaces it by a
uniform draw from the allowed set if it is not compliant, and after the step the Effects judge the transition:
the cost correction gives the corrected cost ĉ that the policy loss sees, the link-state prior ends the
episode. NPRL is the same PPO with every decision its own. From the PPO's side the symbolic steps are part of
the environment: consecutive neural decisions of one episode are consecutive transitions of one segment.

``B`` episodes run side by side (:meth:`Learner.begin`, :meth:`Learner.advance`): one batched forward of
the network per decision step, each environment stepped in turn. An episode's transitions join the update
buffer when it ends; an episode cut by the horizon or by the link-state prior bootstraps from the value of the
state reached (only success is terminal). An update runs once ``rollout_steps`` transitions of ended episodes
are stored; episodes still running keep the log-probabilities they were sampled with, as PPO expects. With no
episode running (the trainer drains them before a checkpoint) the learner's state is all in
:meth:`Learner.state_dict`, so a resumed run continues exactly.
"""

from __future__ import annotations

import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from piprl.agents.decision import Decider
from piprl.agents.encoding import DEFAULT_ENCODING, DEG_SCALE, DEG_SCALED, Encoding, encoding
from piprl.agents.guidance import GUIDANCE_RULES
from piprl.agents.ppo import PPOConfig, RecurrentActorCritic, Rollout, update, value_of
from piprl.checks import SEED_RANGE, Range, check_ranges, whole
from piprl.errors import BadValue
from piprl.files import brief
from piprl.navigation.envs import WinOptionEnv
from piprl.programs.program import Program, load_bundled_program, load_program
from piprl.programs.vocabulary import NUM_WAYPOINT_ANGLES
from piprl.radio.features import LINK_STATE

AGENTS = ("piprl", "nprl")
ABLATIONS = {"snr": "meta_no_snr_prior.rlang", "link-state": "meta_no_link_state_prior.rlang"}
NUM_ANGLES = NUM_WAYPOINT_ANGLES  # the neural policy's actions
MAIN_POLICY = "main"  # the meta-program's Policy the agent runs at every decision


def meta_program_file(agent: str, ablate: str | None = None) -> str | None:
    """The bundled meta-program an agent runs (``None`` for NPRL); ablations remove one program from PiPRL's."""
    if agent not in AGENTS:
        raise BadValue(f"unknown agent {agent!r}; choose one of {', '.join(AGENTS)}")
    if ablate is not None and ablate not in ABLATIONS:
        raise BadValue(f"unknown ablation {ablate!r}; choose one of {', '.join(ABLATIONS)}")
    if agent == "nprl":
        if ablate is not None:
            raise BadValue("ablations remove programs from PiPRL; NPRL has none")
        return None
    return ABLATIONS[ablate] if ablate else "meta.rlang"


ProgramFiles = tuple[tuple[str, str], ...]  # (file name, text) of a meta-program and what it imports, main first


def read_program_files(path: str | Path) -> ProgramFiles:
    """A meta-program file and the files it imports, as ``(name, text)`` pairs with the program first, after
    checking that it loads and grounds and declares the ``Policy main`` the agent runs (``ProgramError``, with
    file, line and column, otherwise). Kept in the learner's configuration, the program travels with every
    checkpoint and policy, so evaluating a policy runs the program it was trained with, whatever became of
    the files since."""
    program = load_program(path)
    program.get(MAIN_POLICY, "policy")
    return tuple((Path(f).name, Path(f).read_text(encoding="utf-8")) for f in program.files)


def meta_program(config: LearnerConfig) -> Program | None:
    """The meta-program a learner's configuration names: its own files, or the bundled one of its agent and
    ablation (``None`` for NPRL)."""
    if config.program is None:
        file = meta_program_file(config.agent, config.ablate)
        return load_bundled_program(file) if file else None
    with tempfile.TemporaryDirectory(prefix="piprl-program-") as folder:
        for name, text in config.program:
            (Path(folder) / name).write_text(text, encoding="utf-8")
        return load_program(Path(folder) / config.program[0][0])


def reset_options(config: LearnerConfig) -> dict:
    """The environment's reset options a learner's episodes run with, in training and evaluation alike."""
    return {"waypoint_to_wall": True} if config.waypoint_to_wall else {}


def agent_name(config: LearnerConfig) -> str:
    """``piprl``, ``piprl-no-snr``, ``piprl-no-link-state``, ``nprl``, or ``piprl-`` and the stem of the
    learner's own meta-program file (``piprl-my_meta``)."""
    if config.program is not None:
        return f"{config.agent}-{Path(config.program[0][0]).stem}"
    return config.agent + (f"-no-{config.ablate}" if config.ablate else "")


@dataclass(frozen=True)
class LearnerConfig:
    """What the learner is and how it learns.

    Attributes:
        agent: ``"piprl"`` (meta-program over reverse AoA and the guided PPO) or ``"nprl"`` (PPO alone).
        ablate: ``None``, ``"snr"`` (no SNR prior and no cost correction) or ``"link-state"`` (no link-state
            prior); PiPRL only.
        ppo: the PPO hyperparameters. ``reward_scale`` 0.005: an episode's costs add up to about 200 m, and the
            value loss must stay small beside the policy's for the shared trunk to learn the policy. Measured
            on the LOS tasks of A–O (``benchmarks/representation_check.py``, docs/learning.md): at 0.05 and 0.02
            the value loss stays at 15 and 3.5 and the policy learns nothing; at 0.005 and 0.001 it learns to
            head along the strongest path. Policies from before this default keep the 0.05 they trained with.
        rollout_steps: neural transitions stored before an update (checked at episode ends).
        seq_len: length of the GRU sequences the update trains on.
        seed: initialises the network (``torch.manual_seed``) and the learner's random stream.
        program: PiPRL with a meta-program of one's own instead of the paper's: its files
            (:func:`read_program_files`), the program first. It must declare ``Policy main``, which the agent
            runs at every decision (``piprl train --program FILE``). ``None``: the bundled ``meta.rlang`` (or
            the ablation's).
        encoding: how the network reads the 17 features (:mod:`piprl.agents.encoding`): ``trig-world`` (the
            default), ``trig-body``, or ``deg-scaled``, what every policy from before encodings used and reads.
        turn_world: every training episode's world is turned by a random multiple of 10° for the network: its
            angle inputs and its 36 world-frame headings alike (:meth:`~piprl.agents.decision.Decider.decide`),
            as if each task came in 36 orientations. A heading that suits one task's start and target is then no
            policy; one read off the angles of arrival is. Evaluation never turns. The paper says nothing of it,
            so it is off by default.
        action_cost_m: metres added to a neural transition's cost for every low-level action its Option took
            (``info["low_level_actions"]``). The paper's cost c, the waypoint's floor distance to the
            transmitter, hardly tells a heading 20° off the AoA from the AoA (2.5 m at 20° comes 0.15 m less
            close), while NPL counts every action, the turns of a heading that swings among them. 0.25 prices an
            action as a forward step. Both losses see it; the episode logs' ``policy_return_m`` stays the
            paper's cost. The paper's cost is 0, the default.
        waypoint_to_wall: the neural policy's waypoint stops where the free run along its heading ends, as
            reverse AoA's does (``min(D, aoa_clearance)``), instead of 2.5 m along it whatever is in the way:
            every episode, in training and evaluation, resets its environment with the option
            ``waypoint_to_wall`` (:class:`~piprl.navigation.envs.WinWaypointEnv`). The paper makes the neural
            policy's output "an intermediate waypoint, consistent with the symbolic policy reverse AoA", so on by
            default. Measured on the LOS tasks (``benchmarks/representation_check.py``, docs/learning.md): PPO's
            LOS NPL on P–U 2.85 with it, 5.90 without. Policies from before this setting keep the 2.5 m
            waypoint they trained with.
        guidance: how the neural policy's sample is replaced when the SNR prior refuses it
            (:data:`~piprl.agents.guidance.GUIDANCE_RULES`): ``uniform``, the paper's, a uniform draw among the
            allowed angles; ``policy``, a draw from π over them. The cost correction (``cost_correction.rlang``)
            weighs a replaced action's cost by π/q of the rule's draw q: ``#allowed · π(Ω′)`` for the uniform one,
            ``π(allowed)`` for the policy's. Measured in ``results/network_swap``.
    """

    agent: str = "piprl"
    ablate: str | None = None
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(reward_scale=0.005))
    rollout_steps: int = 128
    seq_len: int = 16
    seed: int = 0
    program: ProgramFiles | None = None
    encoding: str = DEFAULT_ENCODING
    turn_world: bool = False
    action_cost_m: float = 0.0
    waypoint_to_wall: bool = True
    guidance: str = "uniform"

    RANGES: ClassVar[dict[str, Range]] = {"rollout_steps": whole(1, 1_000_000), "seq_len": whole(1, 10_000),
                                          "seed": SEED_RANGE, "action_cost_m": Range(0.0, 10.0)}

    def __post_init__(self):
        meta_program_file(self.agent, self.ablate)  # refuses unknown agents and ablations, and NPRL's ablations
        encoding(self.encoding)  # refuses an unknown one
        if self.guidance not in GUIDANCE_RULES:
            raise BadValue(f"LearnerConfig.guidance: one of {', '.join(GUIDANCE_RULES)}, got {brief(self.guidance)}")
        if not isinstance(self.ppo, PPOConfig):
            raise BadValue(f"LearnerConfig.ppo: must be PPO settings, got {brief(self.ppo)}")
        check_ranges(self, self.RANGES)
        for flag in ("turn_world", "waypoint_to_wall"):
            if not isinstance(getattr(self, flag), bool):
                raise BadValue(f"LearnerConfig.{flag}: true or false, got {brief(getattr(self, flag))}")
        if self.program is not None:
            if self.agent != "piprl":
                raise BadValue("LearnerConfig.program: a meta-program guides PiPRL; NPRL runs without one")
            if self.ablate is not None:
                raise BadValue("LearnerConfig.program: ablations remove programs from the paper's meta-program; "
                                 "with a program of your own, leave out what you want to ablate from it")
            if not self.program or not all(isinstance(f, tuple) and len(f) == 2 for f in self.program):
                raise BadValue("LearnerConfig.program: (file name, text) pairs, the meta-program first")
            for name, _ in self.program:  # names from a policy file: plain .rlang names, never paths
                if not isinstance(name, str) or Path(name).name != name or name.startswith(".") \
                        or not name.endswith(".rlang") or "\\" in name:
                    raise BadValue(f"LearnerConfig.program: {name!r} is not a program file name (NAME.rlang)")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LearnerConfig:
        program = d.get("program")  # runs from before programs of one's own hold none
        # before encodings the networks read deg-scaled features; before waypoint_to_wall, 2.5 m waypoints
        return cls(**{"encoding": DEG_SCALED, "waypoint_to_wall": False, **d, "ppo": PPOConfig(**d["ppo"]),
                      "program": tuple((str(n), str(t)) for n, t in program) if program is not None else None})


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


@dataclass(eq=False)
class Slot:
    """One running episode: its environment, what the agent last saw, its GRU memory and its transitions."""

    env: WinOptionEnv
    obs: np.ndarray
    info: dict
    hidden: torch.Tensor  # (1, 1, H)
    start: bool = True  # the next neural decision starts the GRU memory afresh
    transitions: Rollout = field(default_factory=Rollout)
    neural: int = 0
    symbolic: int = 0
    weights: list = field(default_factory=list)
    policy_return_m: float = 0.0
    turn: int = 0  # action steps the network's world is turned by this episode (LearnerConfig.turn_world)


class Learner:
    """The network, its optimiser, the decision step and the transitions waiting for an update."""

    def __init__(self, config: LearnerConfig = LearnerConfig()):
        self.config = config
        torch.manual_seed(config.seed)
        self.encoding: Encoding = encoding(config.encoding)
        self.model = RecurrentActorCritic(self.encoding.size, NUM_ANGLES, config.ppo.hidden)
        self.decider = Decider(self.model, self.encoding, meta_program(config), config.ppo.epsilon, MAIN_POLICY,
                               config.ppo.behaviour_logprob, config.guidance)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config.ppo.learning_rate)
        self.rng = np.random.default_rng(config.seed)
        self.generator = torch.Generator().manual_seed(config.seed)  # minibatch order
        self.buffer = Rollout()
        self.updates = 0
        self.last_stats: dict[str, float] = {}

    def begin(self, env: WinOptionEnv, seed: int) -> Slot:
        """Start an episode on ``env`` from ``env.reset(seed=seed)``."""
        obs, info = env.reset(seed=seed, options=reset_options(self.config))
        turn = int(self.rng.integers(NUM_ANGLES)) if self.config.turn_world else 0
        return Slot(env, obs, info, self.model.initial_state(1), turn=turn)

    def advance(self, slots: list[Slot]) -> list[EpisodeLog | None]:
        """One decision in every slot (one batched forward); the log of each episode that ended, else None.

        Ended episodes' transitions join the buffer, and an update runs when ``rollout_steps`` are stored.
        """
        obs = np.stack([s.obs for s in slots])
        hidden = torch.cat([s.hidden for s in slots], 1)
        starts = np.array([s.start for s in slots], dtype=np.float32)
        turns = np.array([s.turn for s in slots]) if self.config.turn_world else None
        decisions, hidden = self.decider.decide(obs, [s.info for s in slots], starts, hidden, self.rng, explore=True,
                                                turns=turns)
        logs: list[EpisodeLog | None] = []
        for b, (s, d) in enumerate(zip(slots, decisions, strict=True)):
            next_obs, r, terminated, truncated, info = s.env.step(d.action)
            stop = False
            s.hidden = hidden[:, b:b + 1]
            if d.symbolic:  # a symbolic Option drove: part of the environment for the PPO
                s.symbolic += 1
            else:
                cost = -float(r)
                learned = cost + self.config.action_cost_m * len(info["low_level_actions"])
                policy_cost, stop = self.decider.judge(d, learned, int(next_obs[LINK_STATE]))
                action = (d.executed + s.turn) % NUM_ANGLES  # in the frame the network read
                s.transitions.add(d.inputs, s.start, action, d.logprob, d.value, -learned, -policy_cost)
                s.neural, s.start, s.policy_return_m = s.neural + 1, False, s.policy_return_m - cost
                if d.guided is not None and d.guided.replaced:
                    s.weights.append(d.weight)
            s.obs, s.info = next_obs, info
            if terminated or truncated or stop:
                # A cut episode (horizon, or the link-state prior restarting the search) is not a terminal
                # state: the value of where the robot got to stays in the target, so ending early is never a
                # way to dodge cost.
                turn = np.array([s.turn]) if self.config.turn_world else None
                s.transitions.end_segment(0.0 if terminated else value_of(
                    self.model, self.decider.inputs(next_obs[None], [info], turn)[0], s.hidden))
                self.buffer.extend(s.transitions)
                ended_by = "success" if terminated else "horizon" if truncated else "link-state prior"
                logs.append(EpisodeLog(bool(info["success"]), ended_by, int(info["actions"]),
                                       float(info.get("npl", np.nan)), s.neural, s.symbolic, len(s.weights),
                                       tuple(s.weights), s.policy_return_m))
            else:
                logs.append(None)
        if len(self.buffer) >= self.config.rollout_steps:
            self.update()
        return logs

    def run_episode(self, env: WinOptionEnv, seed: int) -> EpisodeLog:
        """One whole episode on its own (``B = 1``)."""
        slot = self.begin(env, seed)
        while (log := self.advance([slot])[0]) is None:
            pass
        return log

    def update(self) -> dict[str, float]:
        """PPO epochs over the stored segments of ended episodes."""
        if not len(self.buffer):
            return {}
        self.last_stats = update(self.model, self.optimizer, self.config.ppo, self.buffer,
                                 self.model.initial_state(1), self.generator, self.config.seq_len)
        self.buffer, self.updates = Rollout(), self.updates + 1
        return self.last_stats

    # --- checkpoints: tensors and plain Python values only, so ``torch.load(weights_only=True)`` reads them
    def state_dict(self) -> dict:
        b = self.buffer
        return {"config": self.config.to_dict(), "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(), "rng": self.rng.bit_generator.state,
                "generator": self.generator.get_state(), "updates": self.updates,
                "buffer": {"obs": torch.as_tensor(np.array(b.obs, dtype=np.float32).reshape(-1, self.encoding.size)),
                           **{k: list(getattr(b, k)) for k in (*Rollout.FIELDS[1:], "ends", "bootstraps")}}}

    @classmethod
    def from_state_dict(cls, state: dict) -> Learner:
        learner = cls(LearnerConfig.from_dict(state["config"]))
        learner.model.load_state_dict(model_weights(state["model"], learner.config.encoding))
        learner.optimizer.load_state_dict(state["optimizer"])
        learner.rng.bit_generator.state = state["rng"]
        learner.generator.set_state(state["generator"])
        learner.updates = int(state["updates"])
        buf = state["buffer"]
        obs = buf["obs"].numpy()
        if "obs_scale" in state["model"]:  # from before encodings: the buffer holds the raw features
            obs = obs / DEG_SCALE
        learner.buffer = Rollout(list(obs), *(list(buf[k]) for k in (
            *Rollout.FIELDS[1:], "ends", "bootstraps")))
        return learner


def model_weights(weights: dict, encoding_name: str) -> dict:
    """A stored network's weights as :class:`RecurrentActorCritic` takes them. Networks from before encodings
    divided their input by a buffer ``obs_scale`` inside the network; under ``deg-scaled`` the encoding does
    that division now, so the buffer is dropped once it is checked to hold that encoding's scale."""
    if not isinstance(weights, dict) or "obs_scale" not in weights:
        return weights
    scale = weights["obs_scale"]
    if encoding_name != DEG_SCALED or not isinstance(scale, torch.Tensor) or scale.shape != DEG_SCALE.shape \
            or not torch.equal(scale.float(), torch.as_tensor(DEG_SCALE)):
        raise BadValue("the network scales its inputs in a way this piprl does not know (obs_scale)")
    return {k: v for k, v in weights.items() if k != "obs_scale"}
