"""Program guidance between the policy and the environment: replace non-compliant angles, weight their cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# how a sample the ActionRestriction refuses is replaced: "uniform", the paper's (a uniform draw among the allowed
# angles, whose cost the paper's cost_correction.rlang weighs by #allowed · π(Ω′)), or "policy" (a draw from π
# over the allowed angles, so the network's preferences among them decide)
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
    """

    action: int
    replaced: bool
    num_allowed: int
    prob: float

    @property
    def weight(self) -> float:
        """The importance weight ``#allowed · π(Ω′)`` on the cost of an action the paper's uniform rule replaced
        (1 otherwise); the ``policy`` rule, which training refuses, has none."""
        return self.num_allowed * self.prob if self.replaced else 1.0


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
    if allowed[sampled]:
        return Guided(int(sampled), False, n, float(probs[sampled]))
    indices = np.flatnonzero(allowed)
    mass = probs[indices].sum()
    if rule == "policy" and mass > 0:
        choice = int(rng.choice(indices, p=probs[indices] / mass))
    else:
        choice = int(rng.choice(indices))
    return Guided(choice, True, n, float(probs[choice]))


def corrected_cost(cost: float, guided: Guided) -> float:
    """``ĉ = #allowed · π(Ω′) · c`` for a replaced action, ``c`` otherwise (the policy loss sees this)."""
    return guided.weight * cost
