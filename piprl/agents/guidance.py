"""Program guidance between the policy and the environment: replace non-compliant angles, weight their cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# how a sample the ActionRestriction refuses is replaced: "uniform", the paper's (a uniform draw among the allowed
# angles, whose cost cost_correction.rlang weighs by #allowed · π(Ω′)), or "policy" (a draw from π over the
# allowed angles, so the network's preferences among them decide; its cost weighed by π(allowed))
GUIDANCE_RULES = ("uniform", "policy")


@dataclass(frozen=True)
class Guided:
    """What the guidance did to one sampled action.

    Attributes:
        action: the index executed (the sample if allowed, else a draw Ω′ from the allowed set: uniform, or from
            π over it under the ``policy`` rule).
        replaced: whether the sample was outside the allowed set.
        num_allowed: ``#allowed``, the size of the ActionRestriction's set.
        prob: ``π(action)``, the policy's probability of the executed action.
        allowed_mass: ``π(allowed)``, the policy's probability of the allowed set.
        rule: the rule a replacement was drawn by (:data:`GUIDANCE_RULES`).
    """

    action: int
    replaced: bool
    num_allowed: int
    prob: float
    allowed_mass: float = 1.0
    rule: str = "uniform"

    @property
    def weight(self) -> float:
        """The importance weight ``π(Ω′) / q(Ω′)`` on the cost of a replaced action, ``q`` the rule's draw (1 when
        nothing was replaced): ``#allowed · π(Ω′)`` for the paper's uniform draw, ``π(allowed)`` for a draw from π
        over the allowed set, as ``cost_correction.rlang`` computes it."""
        if not self.replaced:
            return 1.0
        return self.allowed_mass if self.rule == "policy" else self.num_allowed * self.prob


def guide(sampled: int, probs: np.ndarray, allowed: np.ndarray, rng: np.random.Generator,
          rule: str = "uniform") -> Guided:
    """Keep ``sampled`` if ``allowed[sampled]``, else draw among the allowed indices: uniformly (``rule``
    ``"uniform"``, the paper's), or from ``probs`` renormalised over them (``"policy"``; uniformly where π puts
    no mass there).

    ``probs`` is the policy's ``(A,)`` distribution and ``allowed`` an ``(A,)`` bool mask; an empty mask
    allows everything (a restriction that allows nothing cannot be obeyed). The draw uses ``rng`` only when a
    replacement happens, so with everything allowed the run consumes the same random numbers as an unguided one.
    """
    allowed = np.asarray(allowed, dtype=bool)
    if not allowed.any():
        allowed = np.ones_like(allowed)
    n = int(allowed.sum())
    indices = np.flatnonzero(allowed)
    mass = float(probs[indices].sum())
    if allowed[sampled]:
        return Guided(int(sampled), False, n, float(probs[sampled]), mass, rule)
    if rule == "policy" and mass > 0:
        choice = int(rng.choice(indices, p=probs[indices] / mass))
    else:
        rule = "uniform"  # no mass to draw by: the uniform draw, weighed as such
        choice = int(rng.choice(indices))
    return Guided(choice, True, n, float(probs[choice]), mass, rule)


def corrected_cost(cost: float, guided: Guided) -> float:
    """``ĉ = weight · c`` for a replaced action (:attr:`Guided.weight`), ``c`` otherwise (the policy loss sees
    this)."""
    return guided.weight * cost
