"""Agents from outside piprl: ``--agent module:callable`` imports a user's agent or policy and scores it."""

from __future__ import annotations

import importlib
import os
import sys

import numpy as np

from piprl.errors import BadValue
from piprl.navigation.envs import ANGLE
from piprl.programs.vocabulary import NUM_WAYPOINT_ANGLES


class PolicyFunctionAgent:
    """A plain policy ``f(obs) -> k`` of :class:`~piprl.navigation.envs.WinWaypointEnv` (a waypoint angle index
    0…35, as any library trained on ``piprl/WinWaypoint-v0`` predicts it) as an evaluation agent."""

    def __init__(self, policy, name: str):
        self.policy, self.name = policy, name

    def reset(self, rng: np.random.Generator) -> None:
        if hasattr(self.policy, "reset"):
            self.policy.reset()

    def act(self, obs: np.ndarray, info: dict) -> tuple[tuple, str]:
        out = np.asarray(self.policy(obs)).reshape(-1)
        try:
            value = float(out[0]) if out.size == 1 else None
        except (TypeError, ValueError):
            value = None
        if value is None or not value.is_integer() or not 0 <= value < NUM_WAYPOINT_ANGLES:
            raise BadValue(f"{self.name} returned {out!r}; a policy returns one waypoint angle index, 0 to 35")
        return (ANGLE, int(value)), self.name


def load_external_agent(spec: str):
    """The agent named ``module:attribute``: ``attribute`` is called without arguments and returns either an
    :class:`~piprl.agents.Agent` (``reset(rng)`` and ``act(obs, info)``) or a policy ``f(obs) -> k``.

    The module is imported from the working directory or the Python path; this runs its code, as any import
    does (unlike programs, which are data).
    """
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise BadValue(f"--agent {spec!r}: an outside agent is given as module:callable (e.g. my_agents:make)")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())  # `piprl` runs from .venv/bin; users expect their folder importable
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise BadValue(f"--agent {spec!r}: cannot import {module_name} ({e})") from None
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise BadValue(f"--agent {spec!r}: {module_name} has no callable {attr!r}")
    made = factory()
    if hasattr(made, "act") and hasattr(made, "reset"):
        if not hasattr(made, "name"):
            made.name = spec
        return made
    if callable(made):
        return PolicyFunctionAgent(made, spec)
    raise BadValue(f"--agent {spec!r}: {attr}() returned {type(made).__name__}, neither an agent (reset, act) "
                     "nor a policy function obs -> angle index")
