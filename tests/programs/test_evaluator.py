"""One evaluator, traced or not: the same decisions on recorded episodes and hostile input, and the traces
`piprl program explain` prints for the paper's programs, line for line."""

from __future__ import annotations

import difflib
import os
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from piprl.navigation.envs import WinOptionEnv
from piprl.programs.errors import ProgramError
from piprl.programs.evaluator import Evaluator, allowed_actions, apply_effects, evaluate_policy
from piprl.programs.program import Program, load_text
from tests.conftest import QUICK
from tests.programs.conftest import win_state
from tests.programs.test_fuzz import FAST, HOSTILE_VALUES, STATE_KEYS, TOKENS

DATA = Path(str(resources.files("piprl.programs") / "data"))
SOURCES = {p.name: p.read_text() for p in sorted(DATA.glob("*.rlang"))}
PROGRAMS = {name: load_text(text, name, base_dir=DATA) for name, text in SOURCES.items()}


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, (np.ndarray, float, np.floating)) or isinstance(b, (np.ndarray, float, np.floating)):
        return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)
    return a == b


def _outcomes(outcomes) -> list:
    return [(o.probability, o.kind, o.name, o.value, o.bindings, o.restriction, o.effects) for o in outcomes]


def _effect(r) -> tuple:
    return r.cost, r.reward, r.predictions, r.terminate, r.reset


def _answer(fn):
    """What ``fn()`` gives: a value, or ``("error", message)``."""
    try:
        return fn()
    except ProgramError as e:
        return ("error", str(e))


def agree(program: Program, evaluator: Evaluator, state: dict) -> int:
    """Evaluate every declaration of ``program`` in ``state`` with and without a trace; the number compared.

    Tracing only adds notes: the decisions, and the errors with their lines, are the same either way."""
    n = 0
    for name, decl in program.declarations.items():
        if decl.kind in ("policy", "option"):
            a, b = (_answer(lambda n=name, t=t: _outcomes(evaluator.policy(n, state, trace=t).outcomes))
                    for t in (True, False))
        elif decl.kind == "restriction":
            a, b = (_answer(lambda n=name, t=t: evaluator.allowed(n, state, trace=t).allowed) for t in (True, False))
        elif decl.kind == "effect":
            a, b = (_answer(lambda n=name, t=t: _effect(evaluator.effects([n], state, trace=t))) for t in (True, False))
        else:
            continue
        assert _same(a, b), f"{program.files[0]}: {name} differs in\n{state}\ntraced   {a}\nuntraced {b}"
        n += 1
    return n


@pytest.fixture(scope="module")
def recorded_states() -> list[dict]:
    """The program states of real fast-mode episodes on the smallest map, with random actions and policies."""
    env = WinOptionEnv("U1", mode="fast", config=QUICK)
    rng = np.random.default_rng(0)
    states = []
    for seed in range(3):
        _, info = env.reset(seed=seed)
        for _ in range(40):
            states.append({**info["program_state"], "neural_policy": rng.dirichlet(np.ones(36)),
                           "cost": float(rng.uniform(0, 5)), "angle": float(rng.choice(np.arange(0, 360, 10))),
                           "replaced": bool(rng.random() < 0.5)})
            _, _, term, trunc, info = env.step((0, int(rng.integers(36))))
            if term or trunc:
                break
    return states


def test_tracing_changes_no_decision_on_recorded_episodes(recorded_states):
    link_states = {s["link_state_estimate"] for s in recorded_states}
    assert len(recorded_states) > 30 and len(link_states) >= 2  # the episodes visited more than one branch
    compared = 0
    for program in PROGRAMS.values():
        evaluator = Evaluator(program)
        compared += sum(agree(program, evaluator, s) for s in recorded_states)
    assert compared > 10 * len(recorded_states)


@FAST
@given(st.dictionaries(st.sampled_from(STATE_KEYS), HOSTILE_VALUES, min_size=1, max_size=4))
def test_tracing_changes_no_decision_on_hostile_states(changes):
    state = win_state(**changes)
    for program in PROGRAMS.values():
        agree(program, Evaluator(program), state)


@FAST
@given(st.sampled_from(sorted(SOURCES)), st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from([*TOKENS, ""])),
                                                  min_size=1, max_size=3))
def test_tracing_changes_no_decision_on_mutated_programs(name, edits):
    text = SOURCES[name]
    for pos, tok in edits:
        i = pos % (len(text) + 1)
        text = text[:i] + tok + text[min(len(text), i + pos % 3):]
    try:
        program = load_text(text, name, base_dir=DATA)
    except ProgramError:
        return
    agree(program, Evaluator(program), win_state())


# ------------------------------------------------------------------------------- the traces users read
GOLDEN = Path(__file__).parent / "data" / "explain_traces.txt"
EXPLAINED_STATES = {  # hand-made, so that no radio or map change moves them: one per branch of the meta-program
    "LOS": {},
    "1-NLOS, blocked ahead": dict(link_state_estimate=1, aoa_clearance=0.2),
    "2+-NLOS, the SNR rose": dict(link_state_estimate=2, last_link_state_estimate=2, snr=31.0, last_snr=28.0),
    "2+-NLOS, blocked, replaced": dict(link_state_estimate=2, option_blocked=True, replaced=True, angle=40.0),
    "replaced by a draw from the policy": dict(link_state_estimate=3, replaced=True, policy_draw=True, angle=30.0),
    "higher order than before": dict(link_state_estimate=3, last_link_state_estimate=2),
    "lasting outage": dict(link_state_estimate=0, last_link_state_estimate=0, snr=-250.0, last_snr=-250.0,
                           path_snr=np.full(5, -250.0)),
    "at the goal": dict(goal_reached=True, waypoint_reached=True),
}


def explained() -> str:
    """Every declaration of every bundled program explained on every state of ``EXPLAINED_STATES``."""
    probs = np.linspace(1, 2, 36) / np.linspace(1, 2, 36).sum()
    out = []
    for file, program in PROGRAMS.items():
        for title, changes in EXPLAINED_STATES.items():
            state = win_state(**{"neural_policy": probs, **changes})
            for name, decl in program.declarations.items():
                if decl.kind in ("policy", "option"):
                    result = _answer(lambda n=name, p=program, s=state: evaluate_policy(p, n, s))
                elif decl.kind == "restriction":
                    result = _answer(lambda n=name, p=program, s=state: allowed_actions(p, n, s))
                elif decl.kind == "effect":
                    result = _answer(lambda n=name, p=program, s=state: apply_effects(p, [n], s))
                else:
                    continue
                out.append(f"== {file} {name} in {title}")
                out += [f"error: {result[1]}"] if isinstance(result, tuple) else [t.render() for t in result.trace]
    return "\n".join(out) + "\n"


def test_the_paper_programs_explain_themselves_as_before():
    """``piprl program explain`` output, pinned: a change to the evaluator that changes a trace shows here.
    After a deliberate change, rewrite the file with ``PIPRL_WRITE_GOLDEN=1 pytest tests/programs``."""
    text = explained()
    if os.environ.get("PIPRL_WRITE_GOLDEN"):
        GOLDEN.write_text(text)
    expected = GOLDEN.read_text()
    diff = "\n".join(difflib.unified_diff(expected.splitlines(), text.splitlines(), "pinned", "now", lineterm=""))
    assert text == expected, diff[:4000]
    assert text.count("→") > 100 and "error" not in text  # it explains, and the paper's programs run everywhere
