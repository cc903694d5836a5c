"""The meta-program driving PiPRL's decisions, tied to the guidance function."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.agents.guidance import corrected_cost
from piprl.agents.program_driver import ProgramDriver
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from tests.programs.conftest import win_state

DRIVER = ProgramDriver()


def test_reverse_aoa_in_los():
    d = DRIVER.decide(win_state(link_state_estimate=1), np.full(36, 1 / 36), 0, np.random.default_rng(0))
    assert d.waypoint_xy == pytest.approx((1 + 2.5 * np.cos(np.pi / 4), 2 + 2.5 * np.sin(np.pi / 4)))
    assert d.angle_index is None and d.guided is None


def test_neural_policy_is_restricted_and_its_cost_corrected():
    probs = np.random.default_rng(1).dirichlet(np.ones(36))
    state = win_state(link_state_estimate=3, last_link_state_estimate=3, movement_angle=30.0, snr=31.0, last_snr=30.0)
    rng = np.random.default_rng(2)
    for sampled in range(36):
        d = DRIVER.decide(state, probs, sampled, rng)
        assert WAYPOINT_ANGLES_DEG[d.angle_index] in (20.0, 30.0, 40.0)  # the SNR prior's set
        assert d.guided.replaced == (WAYPOINT_ANGLES_DEG[sampled] not in (20.0, 30.0, 40.0))
        judged = DRIVER.judge(d, cost=4.0, link_state_after=3)
        # the .rlang Effect and the guidance function agree on ĉ = #allowed · π(Ω′) · c
        assert judged.cost == pytest.approx(corrected_cost(4.0, d.guided))
        assert judged.terminate == ()


def test_link_state_prior_judges_the_decisions_own_transition():
    # the state had just risen from 2 to 3 before the decision: not this decision's doing
    state = win_state(link_state_estimate=3, last_link_state_estimate=2)
    d = DRIVER.decide(state, np.full(36, 1 / 36), 20, np.random.default_rng(0))
    assert DRIVER.judge(d, cost=3.0, link_state_after=3).terminate == ()
    assert DRIVER.judge(d, cost=3.0, link_state_after=2).terminate == ()
    lost = DRIVER.judge(d, cost=3.0, link_state_after=0)  # every path lost
    assert lost.terminate == ("neural_policy",) and lost.reset
    from_outage = DRIVER.decide(win_state(link_state_estimate=0), np.full(36, 1 / 36), 20, np.random.default_rng(0))
    assert DRIVER.judge(from_outage, cost=3.0, link_state_after=3).terminate == ()
