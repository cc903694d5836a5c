"""A trained PiPRL or NPRL policy as an evaluation agent on the waypoint environment."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import torch

from piprl.agents.learner import NUM_ANGLES, OBS_SCALE, LearnerConfig, meta_program_file
from piprl.agents.ppo import RecurrentActorCritic
from piprl.agents.program_driver import Decision, ProgramDriver
from piprl.navigation.envs import WinWaypointEnv
from piprl.programs.program import load_bundled_program
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.radio.features import NUM_FEATURES

POLICY_FORMAT = "piprl-policy/1"  # policy.pt: the network and how it was trained
CHECKPOINT_FORMAT = "piprl-train/1"  # checkpoint.pt: the whole training state


def shipped_policy(agent: str) -> Path:
    """The policy shipped with piprl for ``agent`` (``piprl`` or ``nprl``), trained by ``piprl train``."""
    path = Path(str(resources.files("piprl.agents") / "data" / f"{agent}_policy.pt"))
    if not path.exists():
        raise FileNotFoundError(f"no shipped {agent} policy at {path}; train one with `piprl train --agent {agent}`")
    return path


def load_policy(path: str | Path) -> tuple[RecurrentActorCritic, LearnerConfig, dict]:
    """``(model, learner config, metadata)`` from a ``policy.pt`` or a training ``checkpoint.pt``."""
    path = Path(path)
    try:
        ck = torch.load(path, weights_only=True)
    except Exception as e:
        raise ValueError(f"{path} is not a readable piprl policy ({type(e).__name__}: {e})") from e
    fmt = ck.get("format") if isinstance(ck, dict) else None
    try:
        if fmt == POLICY_FORMAT:
            cfg, weights = ck["config"]["learner"], ck["model"]
        elif fmt == CHECKPOINT_FORMAT:
            cfg, weights = ck["train_config"]["learner"], ck["learner"]["model"]
        else:
            raise ValueError(f"{path} is not a piprl policy (format {fmt!r})")
        config = LearnerConfig.from_dict(cfg)
    except (KeyError, TypeError, AttributeError) as e:
        raise ValueError(f"{path}: not a piprl policy of this version ({type(e).__name__}: {e})") from None
    model = RecurrentActorCritic(NUM_FEATURES, NUM_ANGLES, config.ppo.hidden, OBS_SCALE)
    try:
        model.load_state_dict(weights)
    except (RuntimeError, TypeError, AttributeError) as e:
        first = str(e).strip().splitlines()[-1].strip() if str(e).strip() else type(e).__name__
        raise ValueError(f"{path}: the weights do not fit the network its configuration describes ({first})") from None
    model.eval()
    return model, config, {k: v for k, v in ck.items() if k not in ("model", "learner")}


class PolicyAgent:
    """Acts as in training, without learning: the meta-program (PiPRL) or the network alone (NPRL).

    Angles are sampled from π (no ε); the SNR prior still restricts them. The link-state prior cannot reset
    the environment here, so when it fires the policy's memory is reset instead, as a new training episode
    would start it.
    """

    def __init__(self, path: str | Path):
        self.model, self.config, self.meta = load_policy(path)
        self.name = self.config.agent + (f"-no-{self.config.ablate}" if self.config.ablate else "")
        file = meta_program_file(self.config.agent, self.config.ablate)
        self.driver = ProgramDriver(load_bundled_program(file)) if file else None

    def reset(self, env: WinWaypointEnv, rng: np.random.Generator) -> None:
        self.rng = rng
        self.state, self.start = self.model.initial_state(1), True
        self.pending: Decision | None = None

    def act(self, env: WinWaypointEnv, obs: np.ndarray, info: dict) -> tuple[tuple[float, float], str]:
        """The next waypoint and why."""
        if self.pending is not None and self.driver.judge(self.pending, 0.0, int(obs[16])).terminate:
            self.state, self.start = self.model.initial_state(1), True
        self.pending = None
        with torch.no_grad():
            logits, _, state = self.model(torch.as_tensor(obs, dtype=torch.float32).view(1, 1, -1),
                                          torch.tensor([[float(self.start)]]), self.state)
        probs = torch.softmax(logits[0, 0], -1).numpy().astype(np.float64)
        probs /= probs.sum()
        sampled = int(self.rng.choice(NUM_ANGLES, p=probs))
        if self.driver is None:
            index, why = sampled, "neural policy"
        else:
            d = self.driver.decide(info["program_state"], probs, sampled, self.rng)
            if d.waypoint_xy is not None:
                return d.waypoint_xy, "reverse AoA"
            index, why, self.pending = d.angle_index, "neural policy" + (" (guided)" if d.guided.replaced else ""), d
        self.state, self.start = state, False
        return env.waypoint(float(WAYPOINT_ANGLES_DEG[index])), why
