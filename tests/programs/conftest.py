"""A hand-made WIN state for the paper's programs."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG


def win_state(**changes) -> dict:
    state = dict(
        S=np.zeros(17), pose_estimate=np.array([1.0, 2.0, 30.0]), last_pose_estimate=np.array([0.0, 1.0, 30.0]),
        aoa=np.array([45.0, 100.0, 0.0, 0.0, 0.0]), aod=np.zeros(5), path_snr=np.array([30.0, 20.0, -250, -250, -250]),
        snr=30.4, last_snr=28.0, link_state_estimate=1, last_link_state_estimate=1, movement_angle=30.0,
        goal_reached=False, waypoint_reached=False, option_blocked=False, aoa_clearance=5.0, Pi=WAYPOINT_ANGLES_DEG,
        neural_policy=np.full(36, 1 / 36), fmm_controller=None, angle=20.0, cost=4.0, replaced=False,
        policy_draw=False,
    )
    state.update(changes)
    return state


@pytest.fixture
def state() -> dict:
    return win_state()
