"""The compiled programs decide exactly as the tracing interpreter: on recorded episodes and on hostile input."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from piprl.navigation.envs import WinOptionEnv
from piprl.programs.compiled import CompiledProgram
from piprl.programs.errors import ProgramError
from piprl.programs.program import Program, load_text
from piprl.programs.runtime import allowed_actions, apply_effects, evaluate_policy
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


def _both(interpreted, compiled):
    """``(interpreter's answer, compiled answer)``: a value, or ``("error", message)``."""
    answers = []
    for fn in (interpreted, compiled):
        try:
            answers.append(fn())
        except ProgramError as e:
            answers.append(("error", str(e)))
    return answers


def agree(program: Program, compiled: CompiledProgram, state: dict) -> int:
    """Check every declaration of ``program`` in ``state``; the number of declarations compared."""
    n = 0
    for name, decl in program.declarations.items():
        if decl.kind in ("policy", "option"):
            a, b = _both(lambda n=name: _outcomes(evaluate_policy(program, n, state).outcomes),
                         lambda n=name: _outcomes(compiled.policy(n, state)))
        elif decl.kind == "restriction":
            a, b = _both(lambda n=name: allowed_actions(program, n, state).allowed,
                         lambda n=name: compiled.allowed(n, state))
        elif decl.kind == "effect":
            a, b = _both(lambda n=name: _effect(apply_effects(program, [n], state)),
                         lambda n=name: _effect(compiled.effects([n], state)))
        else:
            continue
        assert _same(a, b), f"{program.files[0]}: {name} differs in\n{state}\ninterpreter {a}\ncompiled    {b}"
        n += 1
    return n


@pytest.fixture(scope="module")
def recorded_states() -> list[dict]:
    """The program states of real fast-mode episodes on the smallest map, with random actions and policies."""
    env = WinOptionEnv("U1", mode="fast")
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


def test_compiled_programs_agree_on_recorded_episodes(recorded_states):
    link_states = {s["link_state_estimate"] for s in recorded_states}
    assert len(recorded_states) > 30 and len(link_states) >= 2  # the episodes visited more than one branch
    compared = 0
    for program in PROGRAMS.values():
        compiled = CompiledProgram(program)
        compared += sum(agree(program, compiled, s) for s in recorded_states)
    assert compared > 10 * len(recorded_states)


@FAST
@given(st.dictionaries(st.sampled_from(STATE_KEYS), HOSTILE_VALUES, min_size=1, max_size=4))
def test_compiled_programs_agree_on_hostile_states(changes):
    state = win_state(**changes)
    for program in PROGRAMS.values():
        agree(program, CompiledProgram(program), state)


@FAST
@given(st.sampled_from(sorted(SOURCES)), st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from([*TOKENS, ""])),
                                                  min_size=1, max_size=3))
def test_compiled_programs_agree_on_mutated_programs(name, edits):
    text = SOURCES[name]
    for pos, tok in edits:
        i = pos % (len(text) + 1)
        text = text[:i] + tok + text[min(len(text), i + pos % 3):]
    try:
        program = load_text(text, name, base_dir=DATA)
    except ProgramError:
        return
    agree(program, CompiledProgram(program), win_state())
