"""Each construct of the language, its errors, and the sandbox."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.programs.errors import ProgramError
from piprl.programs.evaluator import (
    allowed_actions,
    apply_effects,
    evaluate_policy,
    option_initiates,
    option_terminates,
)
from piprl.programs.program import load_program, load_text
from piprl.programs.vocabulary import WIN_VOCABULARY, Term
from tests.programs.conftest import win_state


def policy(text: str, name: str = "main", **state):
    return evaluate_policy(load_text(text), name, win_state(**state))


def value(expr: str, **state):
    program = load_text(f"Constant x := 0\nFeature f := {expr}\nAction a := f\nPolicy main:\n    Execute a\n")
    return policy_outcome(program, **state)


def policy_outcome(program, **state):
    return evaluate_policy(program, "main", win_state(**state)).outcomes[0].value


@pytest.mark.parametrize(("expr", "expected"), [
    ("1 + 2 * 3", 7.0), ("(1 + 2) * 3", 9.0), ("-2 + 5", 3.0), ("7 % 4", 3.0), ("10 / 4", 2.5),
    ("aoa[1]", 100.0), ("len(aoa[1:3])", 2.0), ("sum(aoa[:2])", 145.0), ("len(aoa[3:])", 2.0),
    ("[1, 2] * 2 + [0, 1]", None), ("abs(-3)", 3.0), ("max(aoa)", 100.0), ("wrap(190)", -170.0),
    ("atan2d(1, 1)", 45.0), ("cosd(60)", 0.5), ("len(range(-170, 181, 10))", 36.0), ("norm([3, 4])", 5.0),
])
def test_arithmetic_indexing_slicing(expr, expected):
    got = value(expr)
    if expected is None:
        np.testing.assert_allclose(got, [2, 5])
    else:
        assert float(got) == pytest.approx(expected)


@pytest.mark.parametrize(("cond", "expected"), [
    ("snr > last_snr", True), ("1 < 2 <= 2 < 3", True), ("1 < 2 > 3", False), ("not goal_reached", True),
    ("goal_reached or snr > 0", True), ("goal_reached and snr > 0", False), ("30 in Pi", True), ("35 in Pi", False),
    ("[1.0, 2.0] == pose_estimate[0:2]", True), ("(not goal_reached) and True", True),
    ("not (goal_reached and True)", True), ("Any", True), ("False", False), ("link_state_estimate != 1", False),
])
def test_comparisons_and_logic(cond, expected):
    text = (f"Action yes := 1\nAction no := 0\nPolicy main:\n    if {cond}:\n        Execute yes\n"
            "    else:\n        Execute no\n")
    assert policy_outcome(load_text(text)) == float(expected)


def test_if_elif_else_and_nested_probabilities():
    text = """
Action a := 0
Action b := 1
Action c := 2
Policy main:
    if snr < 0:
        Execute a
    elif snr < 100:
        with P(0.5):
            Execute b with P(0.2)
            or Execute c with P(0.8)
        or with P(0.5):
            Execute a
    else:
        Execute c
"""
    result = policy(text)
    probs = {o.name: o.probability for o in result.outcomes}
    assert probs == pytest.approx({"b": 0.1, "c": 0.4, "a": 0.5})


def test_execute_policy_option_and_external():
    text = """
Action go := 0
Option reach:
    init not goal_reached
        Execute fmm_controller
    until waypoint_reached
Policy helper:
    Execute go
Policy main:
    if goal_reached:
        Execute helper
    else:
        waypoint := [1, 2]
        Execute reach
"""
    program = load_text(text)
    (o,) = evaluate_policy(program, "main", win_state()).outcomes
    assert o.kind == "option" and o.name == "reach" and o.bindings["waypoint"].tolist() == [1, 2]
    (o,) = evaluate_policy(program, "main", win_state(goal_reached=True)).outcomes
    assert o.kind == "action" and o.name == "go"
    assert option_initiates(program, "reach", win_state()) and not option_terminates(program, "reach", win_state())
    (o,) = evaluate_policy(program, "reach", win_state()).outcomes
    assert o.kind == "external" and o.name == "fmm_controller"


def test_effect_reward_predictions_terminate():
    text = """
Factor x := pose_estimate[0]
Effect e:
    Reward -0.1
    if snr > last_snr:
        Reward 1
        x' -> x + 0.25
    Terminate neural_policy
"""
    r = apply_effects(load_text(text), ["e"], win_state())
    assert r.reward == pytest.approx(0.9) and r.predictions["x"] == pytest.approx(1.25)
    assert r.terminate == ("neural_policy",) and not r.reset


def test_restrict_statement():
    text = "ActionRestriction r:\n    if True:\n        Restrict [180, -170]\n        Restrict 0\n"
    allowed = allowed_actions(load_text(text), "r", win_state()).allowed
    assert len(allowed) == 33 and 0 not in allowed and 180 not in allowed


def test_users_register_their_own_features():
    vocab = WIN_VOCABULARY.extend(Term("humidity", "relative humidity, %"))
    program = load_text("Action a := 1\nPolicy main:\n    if humidity > 50:\n        Execute a\n", vocabulary=vocab)
    assert evaluate_policy(program, "main", win_state(humidity=60.0)).outcomes[0].name == "a"
    assert evaluate_policy(program, "main", win_state(humidity=40.0)).no_action


def located(text: str) -> ProgramError:
    with pytest.raises(ProgramError) as info:
        load_text(text, "prog.rlang")
    return info.value


@pytest.mark.parametrize(("text", "line", "column", "message"), [
    ("Constant a := 1\nPolicy main:\n    Execute mvoe_forward\n", 3, 13, "unknown name 'mvoe_forward'"),
    ("Feature f := snrr + 1\n", 1, 14, "did you mean 'snr'?"),
    ("Feature f := cosdd(1)\n", 1, 14, "did you mean 'cosd'?"),
    ("Constant a := 1\nConstant a := 2\n", 2, 10, "declared twice"),
    ("Proposition p := not goal_reached and True\n", 1, 18, "ambiguous 'not … and'"),
    ("Policy main:\n    Reward 1\n", 2, 5, "Reward cannot appear in a Policy"),
    ("Effect e:\n    Execute neural_policy\n", 2, 5, "Execute cannot appear in a Effect"),
    ("Policy a:\n    Execute b\nPolicy b:\n    Execute a\n", 3, 1, "a -> b -> a: a declaration cannot depend"),
    ("Feature f := f + 1\n", 1, 1, "f -> f"),
    ("Constant a := 1\nPolicy main:\n    Execute neural_policy restricted by a\n", 3, 41, "needs a ActionRestriction"),
    ("Constant a := (1 + 2\n", 1, 20, "unexpected end of file"),
    ("Constant a := 1 +* 2\n", 1, 18, "unexpected '*'"),
    ("Constant snr := 3\n", 1, 10, "already a name the framework grounds"),
    ("Policy main:\n    Execute turn\n  Execute b\n", 3, 3, "indentation matches no enclosing block"),
    ("Constant a := 1\n#oops this is no comment\n", 2, 1, "unexpected"),
    ("not a program any more\n", 1, 1, "unexpected 'not'; expected"),  # a keyword, named as written
])
def test_errors_are_located(text, line, column, message):
    e = located(text)
    assert message in e.message
    assert (e.line, e.column) == (line, column)
    assert e.file == "prog.rlang"
    rendered = str(e)
    assert rendered.startswith(f"prog.rlang:{line}:{column}: error:") and rendered.rstrip().endswith("^")


def test_nothing_after_an_error_is_silently_dropped():
    # the reference RLang parser stops at the first bad declaration and keeps the rest quiet: piprl refuses
    e = located("Constant a := 1\nConstant b := (\nConstant c := 3\n")
    assert e.line == 3


@pytest.mark.parametrize("text", [
    'Feature f := __import__("os")\n',
    "Feature f := __import__(1)\n",
    "Feature f := abs.__class__\n",
    "Feature f := snr.real\n",
    'import "/etc/passwd"\n',
    'import "../secrets.rlang"\n',
    'import "data.json"\n',
    "Feature f := eval(1)\n",
    "Feature f := open(1)\n",
])
def test_programs_cannot_reach_python(text, tmp_path):
    path = tmp_path / "p.rlang"
    path.write_text(text)
    with pytest.raises(ProgramError):
        load_program(path)


def test_imports(tmp_path):
    (tmp_path / "lib.rlang").write_text("Constant k := 4\nAction a := k\n")
    (tmp_path / "main.rlang").write_text('import "lib.rlang"\nimport "lib.rlang"\nPolicy main:\n    Execute a\n')
    program = load_program(tmp_path / "main.rlang")
    assert evaluate_policy(program, "main", win_state()).outcomes[0].value == 4.0
    (tmp_path / "bad.rlang").write_text('import "missing.rlang"\n')
    with pytest.raises(ProgramError, match=r"cannot import 'missing\.rlang'"):
        load_program(tmp_path / "bad.rlang")


def test_runtime_errors_are_program_errors():
    program = load_text("Feature f := aoa[9]\nAction a := f\nPolicy main:\n    Execute a\n")
    with pytest.raises(ProgramError, match="cannot evaluate"):
        evaluate_policy(program, "main", win_state())
    program = load_text("Action a := 1\nPolicy main:\n    if aoa:\n        Execute a\n")
    with pytest.raises(ProgramError, match="not a truth value"):
        evaluate_policy(program, "main", win_state())
    state = win_state()
    del state["snr"]
    program = load_text("Action a := 1\nPolicy main:\n    if snr > 1:\n        Execute a\n")
    with pytest.raises(ProgramError, match="the state has no value for 'snr'"):
        evaluate_policy(program, "main", state)
    with pytest.raises(ProgramError, match="probability must lie in"):
        policy("Action a := 0\nPolicy main:\n    Execute a with P(1.5)\n")
