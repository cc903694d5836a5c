"""PiPRL's decision step: the meta-program picks reverse AoA or the neural policy, guided by its programs."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from piprl.agents.guidance import Guided, guide
from piprl.programs.program import Program, load_bundled_program
from piprl.programs.runtime import EffectResult, allowed_actions, apply_effects, evaluate_policy
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG


@dataclass(frozen=True)
class Decision:
    """What the meta-program decided for one step.

    ``waypoint_xy`` is set when a symbolic Option (reverse AoA) drives; ``angle_index`` (into ``Pi``) when the
    neural policy acts, with ``guided`` telling whether the program replaced its sample and ``effects`` the
    Effects that judge the outcome.
    """

    source: str
    state: Mapping[str, Any]
    waypoint_xy: tuple[float, float] | None = None
    angle_index: int | None = None
    guided: Guided | None = None
    effects: tuple[str, ...] = ()


class ProgramDriver:
    """Runs the meta-program (``meta.rlang`` by default) on the environment's ``program_state``."""

    def __init__(self, program: Program | None = None, policy: str = "main", neural_policy: str = "neural_policy"):
        self.program = program or load_bundled_program("meta.rlang")
        self.policy, self.neural_policy = policy, neural_policy

    def decide(self, state: Mapping[str, Any], probs: np.ndarray, sampled: int, rng: np.random.Generator
               ) -> Decision:
        """Decide given the neural policy's ``probs`` over ``Pi`` and its ``sampled`` index."""
        state = {**state, self.neural_policy: probs}
        outcome = evaluate_policy(self.program, self.policy, state).sample(rng)
        if outcome.kind == "option":
            w = np.asarray(outcome.bindings["waypoint"], dtype=float)
            return Decision(f"{outcome.name} (program)", state, waypoint_xy=(float(w[0]), float(w[1])))
        if outcome.kind == "external" and outcome.name == self.neural_policy:
            mask = np.ones(len(WAYPOINT_ANGLES_DEG), dtype=bool)
            if outcome.restriction is not None:
                mask = np.isin(WAYPOINT_ANGLES_DEG, allowed_actions(self.program, outcome.restriction, state).allowed)
            g = guide(sampled, probs, mask, rng)
            return Decision("neural policy", state, angle_index=g.action, guided=g, effects=outcome.effects)
        raise ValueError(f"the meta-program chose {outcome.kind} {outcome.name!r}, which the PiPRL agent cannot run")

    def judge(self, decision: Decision, cost: float, link_state_after: int) -> EffectResult:
        """Apply the decision's Effects to the transition it caused.

        The Effects see the state the decision was made in, so the cost correction counts the allowed set the
        guidance drew from and reads π there; the link-state pair is the transition's own (the estimate before
        the step as ``last_link_state_estimate``, ``link_state_after`` as ``link_state_estimate``), so the
        link-state prior judges what this decision did.
        """
        g = decision.guided
        angle = float(WAYPOINT_ANGLES_DEG[decision.angle_index]) if decision.angle_index is not None else None
        before = decision.state["link_state_estimate"]
        return apply_effects(self.program, decision.effects, {
            **decision.state, "cost": cost, "angle": angle, "replaced": bool(g and g.replaced),
            "last_link_state_estimate": before, "link_state_estimate": int(link_state_after)})
