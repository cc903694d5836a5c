"""A trained PiPRL or NPRL policy as an evaluation agent on the Option environment."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from piprl.agents.decision import Decider, Decision
from piprl.agents.encoding import encoding
from piprl.agents.learner import (
    MAIN_POLICY,
    NUM_ANGLES,
    LearnerConfig,
    agent_name,
    meta_program,
    model_weights,
    reset_options,
)
from piprl.agents.ppo import RecurrentActorCritic
from piprl.errors import BadValue
from piprl.files import InputFileError, brief, clip, load_weights
from piprl.radio.features import LINK_STATE

# policy.pt (the network and how it was trained) and checkpoint.pt (the whole training state). Version 2 records
# the input encoding; version 1 files, from before encodings, read the features deg-scaled and still load.
POLICY_FORMAT = "piprl-policy/2"
CHECKPOINT_FORMAT = "piprl-train/2"
POLICY_FORMATS = ("piprl-policy/1", POLICY_FORMAT)
CHECKPOINT_FORMATS = ("piprl-train/1", CHECKPOINT_FORMAT)


def shipped_policy(agent: str) -> Path:
    """The policy shipped with piprl for ``agent`` (``piprl`` or ``nprl``), trained by ``piprl train``."""
    path = Path(str(resources.files("piprl.agents") / "data" / f"{agent}_policy.pt"))
    if not path.exists():
        raise BadValue(f"no shipped {agent} policy at {path}; train one with `piprl train --agent {agent}`")
    return path


def load_policy(path: str | Path) -> tuple[RecurrentActorCritic, LearnerConfig, dict]:
    """``(model, learner config, metadata)`` from a ``policy.pt`` or a training ``checkpoint.pt``."""
    path = Path(path)
    ck = load_weights(path, "piprl policy")
    fmt = ck.get("format") if isinstance(ck, dict) else None
    try:
        if fmt in POLICY_FORMATS:
            cfg, weights = ck["config"]["learner"], ck["model"]
        elif fmt in CHECKPOINT_FORMATS:
            cfg, weights = ck["train_config"]["learner"], ck["learner"]["model"]
        else:
            raise InputFileError(path, f"not a piprl policy (format {brief(fmt)})")
        config = LearnerConfig.from_dict(cfg)  # checks every value, the network's size among them, before any
    except (KeyError, TypeError, AttributeError) as e:
        raise InputFileError(path, f"not a piprl policy of this version ({type(e).__name__}: "
                                   f"{clip(str(e), 80)})") from None
    except ValueError as e:
        if isinstance(e, InputFileError):
            raise
        raise InputFileError(path, f"not a piprl policy this piprl can run ({clip(str(e))})") from None
    model = RecurrentActorCritic(encoding(config.encoding).size, NUM_ANGLES, config.ppo.hidden)
    try:
        model.load_state_dict(model_weights(weights, config.encoding))
    except (RuntimeError, TypeError, AttributeError, ValueError) as e:
        first = str(e).strip().splitlines()[-1].strip() if str(e).strip() else type(e).__name__
        raise InputFileError(path, f"the weights do not fit the network its configuration describes "
                                   f"({clip(first)})") from None
    model.eval()
    return model, config, {k: v for k, v in ck.items() if k not in ("model", "learner")}


class PolicyAgent:
    """Acts as in training, without learning: the same :class:`~piprl.agents.decision.Decider`, π sampled
    without ε; the SNR prior still restricts. The link-state prior cannot restart the search here, so when it
    fires the policy's memory is reset instead, as a new training episode would start it.
    """

    def __init__(self, path: str | Path):
        self.model, self.config, self.meta = load_policy(path)
        self.name = agent_name(self.config)
        self.reset_options = reset_options(self.config)  # the waypoint rule it was trained with
        self.decider = Decider(self.model, encoding(self.config.encoding), meta_program(self.config), 0.0,
                               MAIN_POLICY, guidance=self.config.guidance)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.hidden, self.start = self.model.initial_state(1), True
        self.pending: Decision | None = None

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]:
        """The next :class:`~piprl.navigation.envs.WinOptionEnv` action and why."""
        if self.pending is not None and self.decider.judge(self.pending, 0.0, int(obs[LINK_STATE]))[1]:
            self.hidden, self.start = self.model.initial_state(1), True
        (d,), hidden = self.decider.decide(obs[None], [info], np.array([self.start], dtype=np.float32), self.hidden,
                                           self.rng, explore=False)
        self.hidden, self.pending = hidden, None if d.symbolic else d
        self.start = self.start and d.symbolic
        return d.action, d.why
