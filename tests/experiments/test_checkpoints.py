"""Crash-safe run files: a real `piprl train` killed at each point of a checkpoint write resumes bit for bit."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
import torch

from piprl.errors import InputError
from piprl.experiments.checkpoints import atomic_save, load_latest

TRAIN = ["train", "--agent", "nprl", "--maps", "U1,U7", "--max-episodes", "2", "--horizon", "30",
         "--rotation-tasks", "0", "--config", "quick", "--quiet"]

# runs the CLI in this process, with os.replace dying (os._exit: no cleanup, like kill -9) at one point of
# the
# N-th checkpoint.pt save: "write" after the new file is complete but before anything moves, "between" the
# two renames, "after" both (the first save has nothing to rename: it is the second that can die)
CRASHER = textwrap.dedent("""
    import os, sys
    import piprl.files as ck
    point, nth, argv = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    real, saves = os.replace, [0]
    def replace(src, dst):
        dst = str(dst)
        if dst.endswith("checkpoint.prev.pt"):
            saves[0] += 1
            if saves[0] == nth and point == "write":
                os._exit(137)
            real(src, dst)
            if saves[0] == nth and point == "between":
                os._exit(137)
            return
        real(src, dst)
        if dst.endswith("checkpoint.pt") and saves[0] == nth and point == "after":
            os._exit(137)
    ck.os.replace = replace
    from piprl.cli import main
    sys.argv = ["piprl", *argv]
    sys.exit(main())
""")


def _piprl(*args: str, crash: tuple[str, int] | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    cmd = [sys.executable, "-c", "import sys; from piprl.cli import main; sys.exit(main())", *args] if crash is None \
        else [sys.executable, "-c", CRASHER, crash[0], str(crash[1]), *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)


def _weights(path) -> dict:
    return torch.load(path, weights_only=True)["model"]


def test_a_kill_at_every_point_of_a_save_resumes_bit_for_bit(tmp_path):
    straight = tmp_path / "straight"
    assert _piprl(*TRAIN, "--out", str(straight)).returncode == 0
    for point in ("write", "between", "after"):
        out = tmp_path / point
        crashed = _piprl(*TRAIN, "--out", str(out), crash=(point, 1))
        assert crashed.returncode == 137, crashed.stderr
        if point == "between":
            assert not (out / "checkpoint.pt").exists() and (out / "checkpoint.pt.tmp").exists()
        resumed = _piprl("train", "--out", str(out), "--resume", "--quiet")
        assert resumed.returncode == 0, resumed.stderr
        a, b = _weights(straight / "policy.pt"), _weights(out / "policy.pt")
        assert a.keys() == b.keys()
        for k in a:
            torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, msg=f"{point}: {k}")


def test_only_a_previous_copy_is_enough(tmp_path):
    atomic_save({"format": "x", "n": 1}, tmp_path / "c.pt")
    atomic_save({"format": "x", "n": 2}, tmp_path / "c.pt")
    (tmp_path / "c.pt").unlink()
    with pytest.warns(UserWarning, match="c.pt: missing"):
        assert load_latest(tmp_path / "c.pt")["n"] == 1
    (tmp_path / "c.prev.pt").write_bytes(b"\x00" * 10)
    with pytest.raises(InputError, match=r"c\.pt: missing; c\.pt\.tmp: missing; c\.prev\.pt: "):
        load_latest(tmp_path / "c.pt")


def test_a_checkpoint_that_is_not_a_dict_is_unreadable(tmp_path):
    torch.save([1, 2, 3], tmp_path / "c.pt")
    with pytest.raises(InputError, match="holds a list"):
        load_latest(tmp_path / "c.pt")


def test_a_kill_after_the_last_checkpoint_and_before_training_json_leaves_it_right_on_resume(tmp_path):
    """``kill -9`` between the final checkpoint and the rename of ``training.json``: the checkpoint is complete, but
    ``training.json`` still says one stage less and its ``.tmp`` lies beside it. Resuming writes it from the
    checkpoint, and the ``.tmp`` is gone."""
    out = tmp_path / "run"
    assert _piprl(*TRAIN, "--out", str(out), "--max-tasks", "1").returncode == 0
    stale = (out / "training.json").read_text()
    assert _piprl("train", "--out", str(out), "--resume", "--quiet").returncode == 0
    (out / "training.json").write_text(stale)  # what the kill left
    (out / "training.json.tmp").write_text(stale[: len(stale) // 2])  # as piprl before one writer named it
    (out / ".training.json.x1y2.tmp").write_text(stale[: len(stale) // 3])  # as it names it now
    resumed = _piprl("train", "--out", str(out), "--resume", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    import json

    doc = json.loads((out / "training.json").read_text())
    assert doc["stages_done"] == doc["stages"] == 2 and sum(r["episodes"] for r in doc["records"]) == 4
    assert not (out / "training.json.tmp").exists() and not list(out.glob(".training.json.*.tmp"))
