"""Hostile inputs against the command line, one case per kind: each ends with exit code 1 or 2 and one line on stderr
naming the file, key or option (a program's error also shows its line and a caret), never a traceback, within 3
GiB of address space and 30 s, and writes nothing outside its output folder (``docs/limits.md``)."""

from __future__ import annotations

import gzip
import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from tests.hostile import Server

ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
    for i in range(8))  # nine levels of ten: a billion nodes from 800 bytes
DEEP = "[" * 10_000 + "]" * 10_000
FLOW_BOMB = "[&a [x, x, x, x, x, x, x, x, x, x], " + ", ".join(
    f"&{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]" for i in range(8)) + "]"  # the same, in one line


@pytest.fixture(scope="module")
def server():
    s = Server()
    yield s
    s.close()


def _text(name: str, text: str) -> Callable[[Path], None]:
    return lambda d: (d / name).write_text(text)


def _fifo(name: str) -> Callable[[Path], None]:
    return lambda d: os.mkfifo(d / name)


def _pickle(name: str) -> Callable[[Path], None]:
    """A PyTorch file whose unpickling would call a function (``os.getcwd`` here; a real attack calls worse)."""

    class Runs:
        def __reduce__(self):
            return os.getcwd, ()

    return lambda d: torch.save({"format": "piprl-policy/2", "state": Runs()}, d / name)


def _policy(name: str, hidden) -> Callable[[Path], None]:
    """The shipped PiPRL policy with its declared network size replaced."""

    def make(d: Path) -> None:
        from piprl.agents.policy_agent import shipped_policy

        ck = torch.load(shipped_policy("piprl"), weights_only=True)
        ck["config"]["learner"]["ppo"]["hidden"] = hidden
        torch.save(ck, d / name)
    return make


def _grid(name: str, rows: list[str]) -> Callable[[Path], None]:
    return lambda d: (d / name).write_text("\n".join(rows) + "\n")


def _tasks_file(ids: list[str]) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        from piprl.navigation.tasks import TASKS_VERSION
        targets = [{"id": i, "x_m": 20.0, "y_m": -10.0, "link_state": 1, "geodesic_m": 5.0} for i in ids]
        (d / "tasks.json").write_text(json.dumps({"version": TASKS_VERSION, "maps": {
            "A": {"scene": "Bowlus", "start": [9.0, -7.0, 0.0], "targets": targets}}}))
    return make


def _eval_folder(files: dict[str, str]) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        from piprl.experiments.settings import settings_yaml
        from piprl.navigation.simulator import SimConfig

        (d / "F").mkdir()
        if "run.json" in files:  # a folder of this piprl: its settings.yaml says it ran under the defaults
            (d / "F" / "settings.yaml").write_text(settings_yaml(SimConfig()))
        for name, text in files.items():
            (d / "F" / name).write_text(text)
    return make


def _training_json(doc) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        (d / "R").mkdir()
        (d / "R" / "training.json").write_text(json.dumps(doc))
    return make


def _crashed_run(files: tuple[str, ...]) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        (d / "R").mkdir()
        for f in files:
            (d / "R" / f).write_bytes(b"a crashed run's checkpoint")
    return make


def _episodes_csv(folder: Path) -> None:
    """An evaluation folder as committed results keep it: episodes.csv of two targets in each class."""
    import csv

    folder.mkdir()
    with open(folder / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(EPISODE))
        w.writeheader()
        for state, tasks in ((1, ("U1", "U2")), (2, ("U4", "U5")), (3, ("U7", "U8"))):
            for t in tasks:
                w.writerow({**EPISODE, "task": t, "link_state": state})


EPISODE = {"task": "U1", "map": "U", "link_state": 1, "seed": 0, "success": True, "actions": 20, "fewest_actions": 18,
           "npl": 1.11, "seconds": 1.0, "oracle_actions": 19, "oracle_npl": 1.05}
RUN_JSON = json.dumps({"agent": "oracle", "mode": "full", "checkpoint": None, "settings": []})
EVAL = ["evaluate", "--agent", "oracle", "--maps", "U1", "--repeats", "1"]

# (case, files to make in the sandbox, argv, what stderr must say, the output folder it may write)
CASES = [
    # settings
    ("config alias bomb", _text("run.yaml", ALIAS_BOMB), ["config", "show", "--config", "run.yaml"], "aliases", None),
    ("--set alias bomb", None, ["config", "show", "--set", "mode=" + FLOW_BOMB], "aliases", None),
    ("config of 2 MB", _text("run.yaml", "radio: {max_paths: [" + "1, " * 700_000 + "1]}\n"),
     ["config", "show", "--config", "run.yaml"], "larger than 1 MiB", None),
    ("config nested 10,000 deep", _text("run.yaml", "mode: " + DEEP + "\n"), ["config", "show", "--config", "run.yaml"],
     "nested more than 50", None),
    ("--set nested 10,000 deep", None, ["config", "show", "--set", "mode=" + DEEP], "--set mode", None),
    ("--set value of 20 MB", None, ["config", "show", "--set", "mode=" + "x" * 20_000_000], "20,000,000 characters",
     None),
    ("duplicate keys", _text("run.yaml", "mode: fast\nmode: full\n"), ["config", "show", "--config", "run.yaml"],
     "given twice", None),
    *[(f"--set {kv}", None, ["config", "show", "--set", kv], kv.split("=")[0].split(".")[-1], None) for kv in (
        "depth.step_fraction=0", "slam.step_xy_m=0", "depth.step_fraction=1e-9", "radio.max_paths=1000000000",
        "depth.num_rays=100000000", "planner.radius_m=-1", "planner.forward_m=-1", "planner.stg_cells=-3",
        "planner.lookahead_cells=0", "detector.miss_probability=5", "detector.range_m=-1", "radio.rx_chunk=1e12",
        "radio.max_depth=1000000")],
    ("--set classifier=pickle", _pickle("c.pt"), ["evaluate", "--agent", "wan", "--maps", "U1", "--set",
                                                   "classifier=c.pt"], "not a link-state classifier", None),
    ("--set classifier=/etc/passwd", lambda d: (d / "passwd").write_text("root:x:0:0:root:/root:/bin/bash\n"),
     ["evaluate", "--agent", "wan", "--maps", "U1", "--set", "classifier=passwd"], "not a link-state classifier", None),
    ("radio classifier --weights pickle", _pickle("c.pt"), ["radio", "classifier", "--report", "--weights", "c.pt"],
     "not a link-state classifier", None),
    # floor plans
    *[(f"ROS yaml alias bomb in {key}", lambda d, key=key: (d / "m.yaml").write_text(
        ALIAS_BOMB + "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
        f"free_thresh: 0.2\n{key}: *i\n" if key != "image" else ALIAS_BOMB + "image: *i\n"),
       ["maps", "show", "m.yaml"], "aliases", None) for key in ("image", "origin", "mode")],
    ("floor plan FIFO", _fifo("m.out"), ["maps", "show", "m.out"], "not a regular file", None),
    ("ROS yaml FIFO", _fifo("m.yaml"), ["maps", "show", "m.yaml"], "not a regular file", None),
    ("ROS image FIFO", lambda d: ((d / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"),
        os.mkfifo(d / "m.pgm")), ["maps", "show", "m.yaml"], "not a regular file", None),
    ("JSON plan whose name is a list", _text("m.json", '{"name": [1], "walls": [[[0,0],[1,0],[1,1]]]}'),
     ["maps", "show", "m.json"], "name must be a text", None),
    ("JSON plan whose name is an int", _text("m.json", '{"name": 7, "walls": [[[0,0],[1,0],[1,1]]]}'),
     ["maps", "show", "m.json"], "name must be a text", None),
    ("grid holding --1", _grid("m.out", ["1,1,1", "1,--1,1"]), ["maps", "show", "m.out"], "'--1' is not an integer",
     None),
    ("grid of 20 million rows", lambda d: (d / "m.out.gz").write_bytes(gzip.compress(b"1\n" * 20_000_000)),
     ["maps", "show", "m.out.gz"], "16,000,000", None),
    ("tasks generate without open floor", _grid("m.out", ["0,0,0,0", "0,0,0,0", "0,0,0,0"]),
     ["tasks", "generate", "m.out", "--out", "t/tasks.json"], "m.out", "t"),
    # task files
    ("task ids given twice", _tasks_file([f"A{i}" for i in (1, 2, 2)]), ["tasks", "list", "A", "--tasks", "tasks.json"],
     "given twice", None),
    ("task ids of another label", _tasks_file(["A1", "foo2"]), ["tasks", "list", "A", "--tasks", "tasks.json"],
     "not its map's label", None),
    # programs
    ("explain an empty program", lambda d: ((d / "p.rlang").write_text(""), (d / "s.json").write_text("{}")),
     ["program", "explain", "p.rlang", "--state", "s.json"], "declares nothing", None),
    ("explain a comment", lambda d: ((d / "p.rlang").write_text("# only a comment\n"), (d / "s.json").write_text("{}")),
     ["program", "explain", "p.rlang", "--state", "s.json"], "declares nothing", None),
    ("literal 1e999999999", _text("p.rlang", "Constant X := 1e999999999\n"), ["program", "check", "p.rlang"],
     "not a finite number", None),
    ("401-digit literal", _text("p.rlang", "Constant X := " + "9" * 401 + "\n"), ["program", "check", "p.rlang"],
     "not a finite number", None),
    # checkpoints
    ("checkpoint that is a pickle", _pickle("p.pt"), [*EVAL[:2], "piprl", "--maps", "U1", "--checkpoint", "p.pt"],
     "not a piprl policy", None),
    ("checkpoint FIFO", _fifo("p.pt"), [*EVAL[:2], "piprl", "--maps", "U1", "--checkpoint", "p.pt"],
     "not a regular file", None),
    *[(f"checkpoint of hidden {h!r}", _policy("p.pt", h), [*EVAL[:2], "piprl", "--maps", "U1", "--checkpoint", "p.pt"],
       "hidden", None) for h in (10 ** 9, -5, "64", 64.5)],
    ("checkpoint of 300 MB", lambda d: (d / "p.pt").write_bytes(b"\0" * (300 * 1024 * 1024)),
     [*EVAL[:2], "piprl", "--maps", "U1", "--checkpoint", "p.pt"], "at most 256 MiB", None),
    # run folders and their files
    ("train over a crashed run (.prev)", _crashed_run(("checkpoint.prev.pt",)),
     ["train", "--maps", "U1", "--seed", "1", "--out", "R"], "pass --resume", None),
    ("train over a crashed run (.tmp, .prev)", _crashed_run(("checkpoint.pt.tmp", "checkpoint.prev.pt")),
     ["train", "--maps", "U1", "--seed", "1", "--out", "R"], "pass --resume", None),
    ("evaluate into episodes without run.json", _eval_folder({"episodes.jsonl": json.dumps(EPISODE) + "\n"}),
     [*EVAL, "--out", "F"], "no run.json", None),
    *[(f"run.json that is {kind}", _eval_folder({"run.json": text}), [*EVAL, "--out", "F"], "run.json", None)
      for kind, text in (("a list", "[1, 2]"), ("a string", '"oracle"'), ("a number", "3"))],
    ("episodes.jsonl of wrong types", _eval_folder({"run.json": RUN_JSON, "episodes.jsonl": json.dumps(
        {**EPISODE, "actions": "many"}) + "\n" + json.dumps(EPISODE) + "\n"}), [*EVAL, "--out", "F"],
     "episodes.jsonl", None),
    ("settings.yaml alias bomb", _eval_folder({"run.json": RUN_JSON, "settings.yaml": ALIAS_BOMB}),
     [*EVAL, "--out", "F", "--set", "link_state_bias=1"], "F", None),
    ("settings.yaml nested 10,000 deep", _eval_folder({"run.json": RUN_JSON, "settings.yaml": "mode: " + DEEP}),
     [*EVAL, "--out", "F", "--set", "link_state_bias=1"], "F", None),
    ("train-table of wrong types", _training_json({"stages_done": "x", "stages": 1, "records": [1]}),
     ["train-table", "R"], "training.json", None),
    ("compare --json a folder", lambda d: (_episodes_csv(d / "A"), _episodes_csv(d / "B"), (d / "J").mkdir()),
     ["compare", "A", "--reference", "B", "--json", "J"], "J", None),
    # command-line numbers
    ("--repeats 300000000", None, [*EVAL[:5], "--repeats", "300000000"], "--repeats", None),
    ("--repeats 10^30", None, [*EVAL[:5], "--repeats", "1" + "0" * 30], "--repeats", None),
    ("--num-envs 1000000", None, ["train", "--maps", "U1", "--num-envs", "1000000", "--out", "R"], "--num-envs", None),
    ("--seed -1", None, [*EVAL, "--seed", "-1"], "--seed", None),
    ("--seed at the top with repeats", None, [*EVAL[:5], "--repeats", "3", "--seed", str(2**31 - 2)], "seeds", None),
    ("--out under a regular file", _text("f", "x"), [*EVAL, "--out", "f/out"], "f", None),
]


@pytest.mark.parametrize("case, make, argv, says, out", CASES, ids=[c[0] for c in CASES])
def test_hostile_input(server, tmp_path, case, make, argv, says, out):
    sandbox = tmp_path / "sandbox"
    sandbox.mkdir()
    if make is not None:
        make(sandbox)
    got = server.run(argv, sandbox, sandbox / out if out else None)
    assert got.code in (1, 2), f"exit {got.code}: {got.stderr[-2000:]}"
    assert "Traceback" not in got.stderr and "internal error" not in got.stderr, got.stderr[-2000:]
    lines = [line for line in got.lines if "%|" not in line]  # a progress bar may run before the error
    program_error = got.code == 1 and len(lines) == 3 and lines[2].strip() == "^"
    assert len(lines) == 1 or program_error, got.stderr[-2000:]
    assert len(lines[0]) <= 400, lines[0][:500]
    assert says in lines[0], lines[0]
    assert not got.written_outside, got.written_outside


def test_a_bug_keeps_its_traceback_and_says_so(server, tmp_path, monkeypatch):
    """An error that no input causes is piprl's own: its traceback stays, then a line saying it is a bug."""
    sandbox = tmp_path / "sandbox"
    sandbox.mkdir()
    (sandbox / "bug.py").write_text("def make():\n    return {}['no such key']\n")
    got = server.run(["evaluate", "--agent", "bug:make", "--maps", "U1", "--repeats", "1"], sandbox)
    assert got.code == 70 and "Traceback" in got.stderr and "is a bug in piprl" in got.lines[-1], got.stderr
