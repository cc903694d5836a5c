"""One decision of a PiPRL or NPRL agent, the same in training and in evaluation.

For ``B`` environments at once: one batched forward of the recurrent actor-critic, a sample per environment
(ε-greedy when exploring), then the meta-program (compiled once) picks a symbolic Option (reverse AoA: a
waypoint, not a PPO transition, and the GRU memory does not advance) or the neural policy, whose sample the SNR
prior's ActionRestriction may replace by a uniform draw from the allowed set. After the environment's step,
:meth:`Decider.judge` applies the decision's Effects to the transition: the cost the policy loss sees
(ĉ = #allowed · π(Ω′) · c when replaced) and whether the link-state prior ends the episode. NPRL has no program:
every decision is neural and unguided. The network reads the features through the policy's encoding
(:mod:`piprl.agents.encoding`), which needs the heading estimate of each environment's ``info``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from piprl.agents.encoding import Encoding, headings_deg, turned_features
from piprl.agents.guidance import Guided, guide
from piprl.agents.ppo import RecurrentActorCritic
from piprl.errors import BadValue
from piprl.navigation.envs import ANGLE, WAYPOINT
from piprl.programs.evaluator import Evaluator
from piprl.programs.program import Program
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG

NEURAL_POLICY = "neural_policy"


@dataclass(frozen=True)
class Decision:
    """What the agent decided for one environment.

    Attributes:
        action: the :class:`~piprl.navigation.envs.WinOptionEnv` action: ``(0, k)`` the angle index ``k``,
            ``(1, [x, y])`` a waypoint in world metres.
        symbolic: a symbolic Option drives (reverse AoA): not a PPO transition; the GRU state stays.
        why: a short reason for records and figures.
        probs: ``(36,)`` the policy's distribution at this decision.
        value: the critic's value of the decision's state.
        sampled: the index π (ε-greedy) sampled; ``executed`` the one the environment runs (guided).
        logprob: ``log π(executed)``.
        guided: what the guidance did (None for symbolic decisions).
        effects: the Effects that judge the transition (PiPRL's neural decisions).
        state: the program state the decision was made in.
        inputs: the network's encoded input at this decision (what a PPO transition stores).
    """

    action: tuple[int, Any]
    symbolic: bool
    why: str
    probs: np.ndarray
    value: float
    sampled: int
    executed: int
    logprob: float
    guided: Guided | None
    effects: tuple[str, ...]
    state: Mapping[str, Any]
    inputs: np.ndarray

    @property
    def weight(self) -> float:
        """The importance weight on the policy loss's cost (1 unless the guidance replaced the sample)."""
        return self.guided.weight if self.guided is not None else 1.0


def draw(probs: np.ndarray, rng: np.random.Generator, epsilon: float, explore: bool) -> int:
    """The one place an action is sampled: from ``probs``, or, exploring, uniformly with probability ``epsilon``
    (ε-greedy). Exploring draws one number for the ε test first, whatever ε is."""
    if explore and rng.random() < epsilon:
        return int(rng.integers(len(probs)))
    return int(rng.choice(len(probs), p=probs))


def log_prob(probs: np.ndarray, action: int) -> float:
    """``log π(action)``, clamped so that an action π never takes stays finite."""
    return float(np.log(max(probs[action], 1e-12)))


class Decider:
    """The decision step: the network and its input encoding, the compiled meta-program (``None`` for NPRL),
    ε, which log-probability a sampled action carries into the update, and the guidance rule (how a refused
    sample is replaced, :func:`~piprl.agents.guidance.guide`).

    ``encoding`` None feeds the observation to the network as it is (a generic Gymnasium environment, the
    CartPole check). ``behaviour_logprob``: an action sampled while exploring carries the log-probability of the
    ε-greedy policy that drew it, ``log((1 − ε) π(a) + ε / A)``, instead of ``log π(a)``
    (:class:`~piprl.agents.ppo.PPOConfig`).
    """

    def __init__(self, model: RecurrentActorCritic, encoding: Encoding | None, program: Program | None,
                 epsilon: float, policy: str = "main", behaviour_logprob: bool = False, guidance: str = "uniform"):
        self.model, self.encoding, self.epsilon, self.policy = model, encoding, epsilon, policy
        self.behaviour_logprob, self.guidance = behaviour_logprob, guidance
        self.program = Evaluator(program) if program is not None else None

    def inputs(self, obs: np.ndarray, infos: Sequence[Mapping], turns: np.ndarray | None = None) -> np.ndarray:
        """``(B, encoding.size)`` network inputs for ``(B, 17)`` features and their environments' ``info``; with
        ``turns`` ``(B,)``, each environment's world as if turned by that many action steps (10° each)."""
        if self.encoding is None:
            return np.asarray(obs, dtype=np.float32).reshape(len(infos), -1)
        headings = headings_deg(infos)
        if turns is not None:
            obs, headings = turned_features(obs, headings, turns * (360.0 / len(WAYPOINT_ANGLES_DEG)))
        return self.encoding(obs, headings)

    def decide(self, obs: np.ndarray, infos: Sequence[Mapping], starts: np.ndarray, hidden: torch.Tensor,
               rng: np.random.Generator, explore: bool, turns: np.ndarray | None = None
               ) -> tuple[list[Decision], torch.Tensor]:
        """Decisions for ``B`` environments and the GRU state after them.

        ``obs`` is ``(B, 17)``, ``starts`` ``(B,)`` (a new episode of neural decisions), ``hidden``
        ``(1, B, H)``. Exploring draws ε-greedy samples; evaluating samples π. Random numbers come from ``rng``
        in environment order: the sample (and the ε draw when exploring), then the program's choices.

        ``turns`` ``(B,)`` (training with ``LearnerConfig.turn_world``): the network reads environment ``b``'s
        world turned by ``turns[b]`` action steps and answers in that frame; its distribution is turned back
        before the program and the environment see it, so a decision's ``probs``, ``sampled`` and ``executed``
        are in the true frame and only ``inputs`` (what a transition stores) in the turned one.
        """
        inputs = self.inputs(obs, infos, turns)
        with torch.no_grad():
            logits, values, new_hidden = self.model(torch.as_tensor(inputs)[None],
                                                     torch.as_tensor(starts, dtype=torch.float32)[None], hidden)
        probs = torch.softmax(logits[0].double(), -1).numpy()
        probs /= probs.sum(axis=1, keepdims=True)
        if turns is not None:  # the turned frame's action k + turn is the true frame's k
            probs = np.stack([np.roll(p, -int(t)) for p, t in zip(probs, turns, strict=True)])
        decisions = []
        for b, info in enumerate(infos):
            p = probs[b]
            sampled = draw(p, rng, self.epsilon, explore)
            d = self._decide_one(p, float(values[0, b]), sampled, info.get("program_state", {}), rng, inputs[b])
            if explore and self.behaviour_logprob and not d.symbolic and not (d.guided and d.guided.replaced):
                d = replace(d, logprob=float(np.log((1 - self.epsilon) * p[d.executed] + self.epsilon / len(p))))
            decisions.append(d)
        keep = torch.as_tensor([d.symbolic for d in decisions]).view(1, -1, 1)
        return decisions, torch.where(keep, hidden, new_hidden)

    def _decide_one(self, probs: np.ndarray, value: float, sampled: int, state: Mapping, rng: np.random.Generator,
                    inputs: np.ndarray) -> Decision:
        if self.program is None:  # NPRL: the network alone
            return Decision((ANGLE, sampled), False, "neural policy", probs, value, sampled, sampled,
                            log_prob(probs, sampled), None, (), state, inputs)
        state = {**state, NEURAL_POLICY: probs}
        outcomes = self.program.policy(self.policy, state).outcomes
        if not outcomes:
            raise BadValue("the meta-program chose no action in this state")
        weights = np.array([o.probability for o in outcomes])
        outcome = outcomes[int(rng.choice(len(outcomes), p=weights / weights.sum()))] if len(outcomes) > 1 \
            else outcomes[0]
        if outcome.kind == "option":
            w = np.asarray(outcome.bindings["waypoint"], dtype=float)
            return Decision((WAYPOINT, w), True, f"{outcome.name} (program)", probs, value, sampled, sampled, 0.0, None,
                            (), state, inputs)
        if outcome.kind == "external" and outcome.name == NEURAL_POLICY:
            mask = np.ones(len(WAYPOINT_ANGLES_DEG), dtype=bool)
            if outcome.restriction is not None:
                mask = np.isin(WAYPOINT_ANGLES_DEG, self.program.allowed(outcome.restriction, state).allowed)
            g = guide(sampled, probs, mask, rng, self.guidance)
            why = "neural policy" + (" (guided)" if g.replaced else "")
            return Decision((ANGLE, g.action), False, why, probs, value, sampled, g.action,
                            log_prob(probs, g.action), g, outcome.effects, state, inputs)
        raise BadValue(f"the meta-program chose {outcome.kind} {outcome.name!r}, which the agent cannot run")

    def judge(self, decision: Decision, cost: float, link_state_after: int) -> tuple[float, bool]:
        """``(cost for the policy loss, whether the link-state prior ends the episode)`` for the transition a
        neural decision caused.

        The Effects see the state the decision was made in (the cost correction counts the allowed set the
        guidance drew from and reads π there) and the transition's own link states: the estimate before the
        step as ``last_link_state_estimate``, ``link_state_after`` as ``link_state_estimate``.
        """
        if self.program is None or not decision.effects:
            return cost * decision.weight, False
        angle = float(WAYPOINT_ANGLES_DEG[decision.executed])
        before = decision.state["link_state_estimate"]
        replaced = bool(decision.guided and decision.guided.replaced)
        policy_draw = bool(replaced and decision.guided.rule == "policy")
        result = self.program.effects(decision.effects, {
            **decision.state, "cost": cost, "angle": angle, "replaced": replaced, "policy_draw": policy_draw,
            "last_link_state_estimate": before, "link_state_estimate": int(link_state_after)})
        return (cost if result.cost is None else float(result.cost)), bool(result.terminate)
