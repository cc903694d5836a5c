"""The limits programs run within: every hostile program, import or state gets one located ProgramError, fast."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from piprl.programs.errors import ProgramError
from piprl.programs.evaluator import allowed_actions, apply_effects, evaluate_policy
from piprl.programs.program import MAX_PROGRAM_BYTES, load_bundled_program, load_program, load_text
from tests.programs.conftest import win_state

NEURAL = "Policy main:\n    if x > 0:\n        Execute neural_policy\n"


def refused(fn, match: str, seconds: float = 1.0) -> None:
    t0 = time.perf_counter()
    with pytest.raises(ProgramError, match=match):
        fn()
    assert time.perf_counter() - t0 < seconds


@pytest.mark.parametrize("value", ["high", {"a": 1}, 1j, None])
def test_a_state_value_of_the_wrong_kind_is_a_program_error(value):
    # before: IndexError from an empty declaration stack
    meta = load_bundled_program("meta.rlang")
    refused(lambda: allowed_actions(meta, "snr_prior", win_state(link_state_estimate=3, snr=value)), "snr")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_nan_and_infinity_never_enter_a_decision(value):
    meta = load_bundled_program("meta.rlang")
    refused(lambda: allowed_actions(meta, "snr_prior", win_state(link_state_estimate=3, movement_angle=value)),
            "movement_angle.*not a finite number")
    refused(lambda: apply_effects(meta, ["cost_correction"], win_state(cost=value, replaced=True)), "cost")


def test_division_by_zero_is_an_error_not_infinity():
    refused(lambda: evaluate_policy(load_text("Feature x := 1/0\n" + NEURAL), "main", win_state()), "division by zero")


def test_a_doubling_vector_is_refused_before_it_eats_memory():
    src = "Feature a0 := 1\n" + "".join(f"Feature a{i + 1} := [a{i}, a{i}]\n" for i in range(30))
    refused(lambda: evaluate_policy(load_text(src + NEURAL.replace("x > 0", "len(a30) > 0")), "main", win_state()),
            "more than 10000 elements")


def test_a_long_chain_of_features_is_refused_not_a_recursion_error():
    src = "".join(f"Feature a{i} := a{i + 1}\n" for i in range(1000)) + "Feature a1000 := 1\n"
    refused(lambda: load_text(src + NEURAL.replace("x > 0", "a0 > 0")), "more than 100 declarations")


def test_a_huge_action_set_is_refused():
    meta = load_bundled_program("meta.rlang")
    refused(lambda: allowed_actions(meta, "snr_prior", win_state(link_state_estimate=3, Pi=np.zeros(2_000_000))),
            "Pi")


def test_a_program_too_large_is_refused_unread(tmp_path):
    refused(lambda: load_text("Feature x := 1\n" * (MAX_PROGRAM_BYTES // 15 + 1)), "larger than 256 KiB")
    big = tmp_path / "big.rlang"
    big.write_bytes(b"#" * (MAX_PROGRAM_BYTES + 1))
    refused(lambda: load_program(big), "larger than 256 KiB")


def test_imports_must_be_regular_files_beside_the_program(tmp_path):
    (tmp_path / "main.rlang").write_text('import "x.rlang"\n' + NEURAL.replace("x > 0", "True"))
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "secret.rlang").write_text("Constant secret := 42\n")
    (tmp_path / "x.rlang").symlink_to(outside / "secret.rlang")  # a symlink that leads out of the folder
    refused(lambda: load_program(tmp_path / "main.rlang"), "a link leading outside the program's folder")
    with pytest.raises(ProgramError) as e:
        load_program(tmp_path / "main.rlang")
    assert "elsewhere" not in str(e.value) and "secret" not in str(e.value)  # the target is never shown
    (tmp_path / "x.rlang").unlink()
    (tmp_path / "x.rlang").symlink_to("/dev/zero")
    refused(lambda: load_program(tmp_path / "main.rlang"), "leading outside")
    (tmp_path / "x.rlang").unlink()
    os.mkfifo(tmp_path / "x.rlang")  # reading a FIFO would block for ever
    refused(lambda: load_program(tmp_path / "main.rlang"), "not a regular file")


def test_the_error_never_shows_what_it_refused_to_read(tmp_path):
    (tmp_path / "main.rlang").write_text('import "x.rlang"\n')
    (tmp_path / "x.rlang").symlink_to("/etc/passwd")
    with pytest.raises(ProgramError) as e:
        load_program(tmp_path / "main.rlang")
    assert "root:" not in str(e.value)
