"""Program guidance between the policy and the environment: replace non-compliant angles, weight their cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Guided:
    """What the guidance did to one sampled action.

    Attributes:
        action: the index executed (the sample if allowed, else a uniform draw Ω′ from the allowed set).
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
        """The importance weight ``#allowed · π(Ω′)`` on the cost of a replaced action (1 otherwise)."""
        return self.num_allowed * self.prob if self.replaced else 1.0


def guide(sampled: int, probs: np.ndarray, allowed: np.ndarray, rng: np.random.Generator) -> Guided:
    """Keep ``sampled`` if ``allowed[sampled]``, else draw uniformly among the allowed indices.

    ``probs`` is the policy's ``(A,)`` distribution and ``allowed`` an ``(A,)`` bool mask; an empty mask
    allows everything (a restriction that allows nothing cannot be obeyed). The uniform draw uses ``rng``
    only when a replacement happens, so with everything allowed the run consumes the same random numbers
    as an unguided one.
    """
    allowed = np.asarray(allowed, dtype=bool)
    if not allowed.any():
        allowed = np.ones_like(allowed)
    n = int(allowed.sum())
    if allowed[sampled]:
        return Guided(int(sampled), False, n, float(probs[sampled]))
    choice = int(rng.choice(np.flatnonzero(allowed)))
    return Guided(choice, True, n, float(probs[choice]))


def corrected_cost(cost: float, guided: Guided) -> float:
    """``ĉ = #allowed · π(Ω′) · c`` for a replaced action, ``c`` otherwise (the policy loss sees this)."""
    return guided.weight * cost
