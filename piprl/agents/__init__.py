"""Agents: PiPRL and NPRL (the program-guided PPO and its decision step), the WAN and V-SLAM baselines, the oracle.

An evaluation agent is anything with this shape (:class:`Agent`): it sees only the environment's observation
and ``info`` and answers with a :class:`~piprl.navigation.envs.WinOptionEnv` action.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Agent(Protocol):
    """What :func:`piprl.experiments.evaluate.run_episode` drives.

    ``name`` labels results. ``reset(rng)`` starts an episode (``rng`` is the agent's own random stream);
    ``act(obs, info)`` returns ``(action, why)``. An optional ``reset_options`` mapping is passed to
    ``env.reset(options=...)`` (``reveal_target``, ``option_actions``).
    """

    name: str

    def reset(self, rng: np.random.Generator) -> None: ...

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]: ...
