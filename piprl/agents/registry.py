"""The agents piprl evaluates, by name: trained policies, the baselines, the oracle, and a user's own."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from piprl.errors import BadValue, UnknownName


def make_agent(name: str, checkpoint: str | Path | None = None):
    """An agent by name: ``piprl`` or ``nprl`` (the shipped policy, or ``checkpoint``), ``wan`` (as its code
    runs it), ``wan-arrival`` (goals re-set at each Option's end), ``vslam``, ``oracle``, or ``module:callable``
    for an agent or policy of the user's (:func:`~piprl.agents.external.load_external_agent`)."""
    from piprl.agents.baselines import OracleAgent, VSlamAgent, WanAgent, WanConfig
    from piprl.agents.policy_agent import PolicyAgent, shipped_policy

    agents: dict[str, Callable] = {"wan": WanAgent, "wan-arrival": lambda: WanAgent(WanConfig(replan_actions=None)),
                                   "vslam": VSlamAgent, "oracle": OracleAgent,
                                   "piprl": lambda: PolicyAgent(checkpoint or shipped_policy("piprl")),
                                   "nprl": lambda: PolicyAgent(checkpoint or shipped_policy("nprl"))}
    if ":" in name:
        from piprl.agents.external import load_external_agent

        if checkpoint is not None:
            raise BadValue("--checkpoint is for trained piprl and nprl policies; an outside agent loads its own")
        return load_external_agent(name)
    if name not in agents:
        raise UnknownName(f"unknown agent {name!r}; choose one of {', '.join(agents)}, or module:callable")
    if checkpoint is not None and name not in ("piprl", "nprl"):
        raise BadValue(f"--checkpoint is for trained agents (piprl, nprl), not {name}")
    return agents[name]()
