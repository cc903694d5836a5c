"""Property-based: random and mutated programs only ever raise ProgramError, and never hang."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piprl.programs.errors import ProgramError
from piprl.programs.evaluator import allowed_actions, apply_effects, evaluate_policy
from piprl.programs.program import load_text
from tests.programs.conftest import win_state

DATA = Path(str(resources.files("piprl.programs") / "data"))
SOURCES = [p.read_text() for p in sorted(DATA.glob("*.rlang"))]
TOKENS = ["Policy", "Effect", "Option", "ActionRestriction", "Constant", "Feature", "Action", "Proposition", "Goal",
          "Factor", "Execute", "Return", "Restrict", "Reward", "Cost", "Terminate", "init", "until", "if", "elif",
          "else", "with", "w/", "P", "or", "and", "not", "in", "True", "False", "Any", "S", "S'", "->", ":=", ":",
          "(", ")", "[", "]", ",", "+", "-", "*", "/", "%", "<", "<=", "==", "!=", ">", "#", "#x", "'", "reset",
          "restricted", "by", "affected", "snr", "aoa", "angle", "Pi", "main", "x", "wrap", "range", "1", "0.5",
          "1e308", "-250", "\n", "\n    ", "\n        ", " ", "import", '"win.rlang"', "__import__", "."]


def exercise(text: str) -> None:
    """Load a program and evaluate everything it declares; only ProgramError may escape."""
    try:
        program = load_text(text, "fuzz.rlang", base_dir=DATA)
    except ProgramError:
        return
    state = win_state()
    for name, decl in program.declarations.items():
        try:
            if decl.kind in ("policy", "option"):
                evaluate_policy(program, name, state)
            elif decl.kind == "restriction":
                allowed_actions(program, name, state)
            elif decl.kind == "effect":
                apply_effects(program, [name], state)
        except ProgramError:
            pass


# CI runs the same 300 examples every time (derandomised, 2 s deadline); PIPRL_FUZZ_EXAMPLES=5000 runs a
# thorough random pass with a 1 s deadline: `PIPRL_FUZZ_EXAMPLES=5000 pytest tests/programs/test_fuzz.py`
_THOROUGH = int(os.environ.get("PIPRL_FUZZ_EXAMPLES", "0"))
FAST = (settings(max_examples=_THOROUGH, deadline=1000, derandomize=False, suppress_health_check=list(HealthCheck))
        if _THOROUGH else
        settings(max_examples=300, deadline=2000, derandomize=True, suppress_health_check=[HealthCheck.too_slow]))


@FAST
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map(" ".join))
def test_random_token_programs(text):
    exercise(text)


@FAST
@given(st.sampled_from(SOURCES), st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from([*TOKENS, "", "x"])),
                                            min_size=1, max_size=4))
def test_mutated_paper_programs(source, edits):
    text = source
    for pos, tok in edits:
        i = pos % (len(text) + 1)
        j = min(len(text), i + (pos % 3))
        text = text[:i] + tok + text[j:]
    exercise(text)


@FAST
@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=200))
def test_arbitrary_text(text):
    exercise(text)


def test_deep_nesting_is_refused_not_crashed():
    exercise("Constant a := " + "(" * 2000 + "1" + ")" * 2000 + "\n")
    exercise("Constant a := " + "-" * 5000 + "1\n")
    exercise("Constant a := " + " + ".join(["1"] * 3000) + "\n")


# hostile state values: text, mappings, complex numbers, NaN, infinities, null, huge and ragged vectors
HOSTILE_VALUES = st.one_of(
    st.text(max_size=8), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2), st.complex_numbers(),
    st.sampled_from([float("nan"), float("inf"), float("-inf"), None, 1e308, -1e308, [], [[1.0], [1.0, 2.0]],
                     ["a", 1.0], [float("nan")] * 5, list(range(20_000)), [[[1.0]]]]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(min_value=-10**30, max_value=10**30),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40))
STATE_KEYS = sorted(win_state())


def exercise_state(state: dict) -> None:
    """Every paper program on a state; only ProgramError may escape."""
    for source in SOURCES:
        try:
            program = load_text(source, "paper.rlang", base_dir=DATA)
        except ProgramError:
            continue
        for name, decl in program.declarations.items():
            try:
                if decl.kind in ("policy", "option"):
                    evaluate_policy(program, name, state)
                elif decl.kind == "restriction":
                    allowed_actions(program, name, state)
                elif decl.kind == "effect":
                    apply_effects(program, [name], state)
            except ProgramError:
                pass


@FAST
@given(st.dictionaries(st.sampled_from(STATE_KEYS), HOSTILE_VALUES, min_size=1, max_size=4))
def test_hostile_state_values(changes):
    exercise_state(win_state(**changes))
