"""The vocabulary: names the framework grounds for programs (features, action sets, external policies)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

TermKind = Literal["value", "policy"]


@dataclass(frozen=True)
class Term:
    """One grounded name.

    Attributes:
        name: the identifier programs use.
        description: what it means, with its unit.
        kind: ``"value"`` (a number, vector or truth value read from the state) or ``"policy"`` (an
            external policy the framework runs, such as the neural policy; its action probabilities are
            read from the state as a vector aligned with ``Pi``).
    """

    name: str
    description: str
    kind: TermKind = "value"


@dataclass(frozen=True)
class Vocabulary:
    """An immutable set of terms; :meth:`extend` returns a new vocabulary with more."""

    terms: tuple[Term, ...]

    def __post_init__(self) -> None:
        names = [t.name for t in self.terms]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"vocabulary names registered twice: {', '.join(sorted(dup))}")

    def extend(self, *terms: Term) -> Vocabulary:
        return Vocabulary(self.terms + tuple(terms))

    def __contains__(self, name: str) -> bool:
        return any(t.name == name for t in self.terms)

    def get(self, name: str) -> Term | None:
        return next((t for t in self.terms if t.name == name), None)

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.terms]


#: The 36 waypoint angles of the neural policy, degrees: -170, -160, …, 180.
WAYPOINT_ANGLES_DEG = np.arange(-170.0, 181.0, 10.0)
NUM_WAYPOINT_ANGLES = len(WAYPOINT_ANGLES_DEG)

WIN_VOCABULARY = Vocabulary((
    Term("S", "the 17 wireless features as one vector (5 AoA, 5 AoD, 5 SNR, total SNR, link state)"),
    Term("pose_estimate", "the SLAM pose estimate [x_m, y_m, heading_deg]"),
    Term("last_pose_estimate", "the pose estimate at the previous decision [x_m, y_m, heading_deg]"),
    Term("aoa", "angles of arrival of the 5 estimated paths, strongest first, world frame, deg (0 if missing)"),
    Term("aod", "angles of departure of the 5 estimated paths, deg (0 if missing)"),
    Term("path_snr", "SNR of the 5 estimated paths, dB (-250 if missing)"),
    Term("snr", "total SNR of the estimated paths, dB"),
    Term("last_snr", "total SNR at the previous decision, dB"),
    Term("link_state_estimate", "the classifier's link state: 0 outage, 1 LOS, 2 first-order NLOS, 3 higher"),
    Term("last_link_state_estimate", "the link-state estimate at the previous decision"),
    Term("movement_angle", "direction of the last move between pose estimates, deg in (-180, 180]"),
    Term("goal_reached", "the target is within the success radius"),
    Term("waypoint_reached", "the current waypoint is reached"),
    Term("option_blocked", "the last decision's Option moved the robot less than 0.1 m without reaching the target"),
    Term("aoa_clearance", "free distance along the strongest path's AoA on the planner's map (as far as the robot's "
         "disc fits), m (0 if no path)"),
    Term("Pi", "the action set: waypoint angles -170, -160, …, 180 deg"),
    Term("angle", "the angle being judged: each candidate in an ActionRestriction, the executed one in an Effect"),
    Term("cost", "the cost of the last decision (geodesic distance from the waypoint to the target, m)"),
    Term("replaced", "the guidance replaced the policy's sampled angle by an allowed one"),
    Term("policy_draw", "the guidance draws a replacement from the policy over the allowed angles (learner.guidance "
         "policy), not uniformly"),
    Term("neural_policy", "the recurrent PPO policy over Pi", kind="policy"),
    Term("fmm_controller", "the Fast-Marching planner and local controller driving to `waypoint`", kind="policy"),
))
