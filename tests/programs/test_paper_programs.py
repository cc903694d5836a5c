"""The paper's programs on hand-made states."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.programs.evaluator import allowed_actions, apply_effects, evaluate_policy
from piprl.programs.program import load_bundled_program
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from tests.programs.conftest import win_state

META = load_bundled_program("meta.rlang")


@pytest.mark.parametrize(("moved", "rose", "expected"), [
    (30.0, True, [20, 30, 40]),
    (30.0, False, [-160, -150, -140]),
    (180.0, True, [-170, 170, 180]),
    (-175.0, True, [-170, 180]),
    (175.0, False, [-10, 0]),
    (-170.0, False, [0, 10, 20]),
])
def test_snr_prior(moved, rose, expected):
    st = win_state(movement_angle=moved, snr=30.0, last_snr=29.0 if rose else 31.0)
    assert allowed_actions(META, "snr_prior", st).allowed.tolist() == expected


def test_snr_prior_equal_snr_counts_as_not_rising():
    st = win_state(snr=30.0, last_snr=30.0)
    assert allowed_actions(META, "snr_prior", st).allowed.tolist() == [-160, -150, -140]


def test_snr_prior_allows_everything_without_a_movement():
    st = win_state(pose_estimate=np.array([1.0, 2.0, 30.0]), last_pose_estimate=np.array([1.0, 2.05, 30.0]))
    assert allowed_actions(META, "snr_prior", st).allowed.tolist() == WAYPOINT_ANGLES_DEG.tolist()


@pytest.mark.parametrize(("link_state", "picks"), [(1, "option"), (2, "option"), (3, "external"), (0, "external")])
def test_meta_program_switches_on_link_state(link_state, picks):
    result = evaluate_policy(META, "main", win_state(link_state_estimate=link_state))
    (outcome,) = result.outcomes
    assert outcome.kind == picks
    if picks == "option":
        assert outcome.name == "visual_control"
        expected = [1 + 2.5 * np.cos(np.pi / 4), 2 + 2.5 * np.sin(np.pi / 4)]
        np.testing.assert_allclose(outcome.bindings["waypoint"], expected)
    else:
        assert outcome.name == "neural_policy" and outcome.restriction == "snr_prior"
        assert outcome.effects == ("cost_correction", "link_state_prior")


def test_reverse_aoa_does_nothing_at_the_goal():
    result = evaluate_policy(META, "reverse_aoa", win_state(goal_reached=True))
    assert result.no_action
    with pytest.raises(Exception, match="no action"):
        result.sample(np.random.default_rng(0))


def test_random_move_is_normalised():
    program = load_bundled_program("random_move.rlang")
    result = evaluate_policy(program, "random_move", win_state())
    assert [o.name for o in result.outcomes] == ["move_forward", "turn_left", "turn_right"]
    assert [o.value for o in result.outcomes] == [0, 1, 2]
    assert sum(o.probability for o in result.outcomes) == pytest.approx(1.0)
    assert all(o.probability == pytest.approx(1 / 3) for o in result.outcomes)
    draws = [result.sample(np.random.default_rng(i)).name for i in range(300)]
    assert {d: draws.count(d) for d in set(draws)}.keys() == {"move_forward", "turn_left", "turn_right"}


def test_cost_correction_weight():
    probs = np.full(36, 0.01)
    probs[21] = 0.65  # angle 40°
    st = win_state(replaced=True, angle=40.0, cost=5.0, neural_policy=probs)
    e = apply_effects(META, ["cost_correction"], st)
    assert e.cost == pytest.approx(3 * 0.65 * 5.0)  # #allowed = |{20, 30, 40}| = 3
    unchanged = apply_effects(META, ["cost_correction"], win_state(replaced=False, cost=5.0))
    assert unchanged.cost == 5.0


def test_cost_correction_of_a_draw_from_the_policy_is_its_mass_on_the_allowed_set():
    """Drawn from π over the allowed set, Ω′ has q = π(Ω′) / π(allowed), so π / q = π(allowed) whatever the angle:
    ``P(neural_policy)(snr_prior)``."""
    probs = np.full(36, 0.01)
    probs[[19, 20, 21]] = [0.05, 0.3, 0.3]  # angles 20°, 30°, 40°: snr_prior's set in this state
    for angle in (20.0, 40.0):
        st = win_state(replaced=True, policy_draw=True, angle=angle, cost=5.0, neural_policy=probs)
        assert apply_effects(META, ["cost_correction"], st).cost == pytest.approx(0.65 * 5.0)
    assert apply_effects(META, ["cost_correction"], win_state(replaced=False, policy_draw=True, cost=5.0)
                         ).cost == 5.0


def test_the_policy_mass_on_a_restriction_is_refused_for_a_name_that_is_no_restriction(tmp_path):
    from piprl.programs.errors import ProgramError
    from piprl.programs.program import load_program

    f = tmp_path / "p.rlang"
    f.write_text('Constant half := 0.5\n\nEffect e:\n    Cost cost * P(neural_policy)(halve)\n')
    with pytest.raises(ProgramError, match=r"p\.rlang:4:.*unknown name 'halve'.*half"):
        load_program(f)


def test_link_state_prior():
    rose = apply_effects(META, ["link_state_prior"], win_state(link_state_estimate=3, last_link_state_estimate=2))
    assert rose.terminate == ("neural_policy",) and rose.reset
    fell = apply_effects(META, ["link_state_prior"], win_state(link_state_estimate=2, last_link_state_estimate=3))
    assert fell.terminate == () and not fell.reset
    # a step into or out of outage is no rise: outage is patchy where walls let 28 GHz through
    found = apply_effects(META, ["link_state_prior"], win_state(link_state_estimate=3, last_link_state_estimate=0))
    lost = apply_effects(META, ["link_state_prior"], win_state(link_state_estimate=0, last_link_state_estimate=3))
    assert found.terminate == () and lost.terminate == ()
    worse = apply_effects(META, ["link_state_prior"], win_state(link_state_estimate=2, last_link_state_estimate=1))
    assert worse.terminate == ("neural_policy",)


def test_snr_prior_allows_everything_in_lasting_outage():
    st = win_state(link_state_estimate=0, last_link_state_estimate=0, snr=-250.0, last_snr=-250.0)
    assert allowed_actions(META, "snr_prior", st).allowed.tolist() == WAYPOINT_ANGLES_DEG.tolist()
    lost = win_state(link_state_estimate=0, last_link_state_estimate=3, snr=-250.0, last_snr=10.0)
    assert len(allowed_actions(META, "snr_prior", lost).allowed) == 3  # the signal fell: turn back


def test_reverse_aoa_stops_where_the_map_is_blocked():
    (outcome,) = evaluate_policy(META, "main", win_state(link_state_estimate=1, aoa_clearance=1.0)).outcomes
    assert outcome.bindings["waypoint"] == pytest.approx([1 + np.cos(np.pi / 4), 2 + np.sin(np.pi / 4)])


def test_reverse_aoa_goes_round_an_obstacle_right_in_front():
    (outcome,) = evaluate_policy(META, "main", win_state(link_state_estimate=1, aoa_clearance=0.2)).outcomes
    assert outcome.bindings["waypoint"] == pytest.approx([1 + 2.5 * np.cos(np.pi / 4), 2 + 2.5 * np.sin(np.pi / 4)])


def test_blocked_reverse_aoa_hands_over_to_the_neural_policy():
    (outcome,) = evaluate_policy(META, "main", win_state(link_state_estimate=2, option_blocked=True)).outcomes
    assert outcome.kind == "external" and outcome.name == "neural_policy"


def test_trace_explains_the_decision():
    result = evaluate_policy(META, "main", win_state(link_state_estimate=3))
    text = "\n".join(t.render() for t in result.trace)
    assert "if 1 <= link_state_estimate <= 2 and not option_blocked → False" in text
    assert "link_state_estimate = 3" in text
    assert "Execute neural_policy restricted by snr_prior" in text
