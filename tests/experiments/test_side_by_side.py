"""Reproductions side by side: a column per run, named by its radio world, and each agent's change by target."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from piprl.cli import main
from piprl.errors import BadValue
from piprl.experiments.settings import load_settings, settings_to_dict
from piprl.experiments.side_by_side import read_reproduction, write_side_by_side
from piprl.files import InputFileError

SHIPPED = Path(__file__).resolve().parents[2] / "results" / "reproduce"  # the default (wan) world's


def _physical_copy(tmp_path: Path, piprl_shift: float) -> Path:
    """The shipped reproduction as if run in the physical world, with PiPRL ``piprl_shift`` worse on every target."""
    res = copy.deepcopy(read_reproduction(SHIPPED))
    res["config"]["sim"] = settings_to_dict(load_settings("physical")[0])
    for per in res["evaluation"]["piprl"]["per_target"].values():
        for t in per:
            per[t] += piprl_shift
    run = tmp_path / "reproduce_physical"
    (run / "report").mkdir(parents=True)
    (run / "report" / "results.json").write_text(json.dumps(res))
    return run


def test_two_worlds_side_by_side(tmp_path):
    physical = _physical_copy(tmp_path, 0.5)
    report = write_side_by_side([SHIPPED, physical], tmp_path / "out")
    text = report.read_text()
    assert "| claim | wan | physical |" in text and (tmp_path / "out" / "index.html").is_file()
    assert (tmp_path / "out" / "style.css").is_file() and not (tmp_path / "out" / "player.js").exists()
    claim = "PiPRL < WAN in 2+-NLOS (NPL difference)"
    row = next(r for r in (SHIPPED / "report" / "report.md").read_text().splitlines() if r.startswith(f"| {claim} |"))
    estimate, _, verdict = row.strip("| ").split(" | ")[1:4]
    assert f"| {claim} | {estimate}: {verdict} | {estimate}: {verdict} |" in text  # as each run wrote them
    assert "the radio world `physical` (`--config physical`)" in text
    change = text.split("## What the radio changes")[1]
    assert "| piprl | 0.50 [0.50, 0.50] (60): higher |" in change
    assert "| wan | 0.00 [0.00, 0.00] (60): not told apart |" in change


def test_the_command_and_its_errors(tmp_path, capsys):
    physical = _physical_copy(tmp_path, 0.0)
    assert main(["side-by-side", str(SHIPPED), str(physical), "--out", str(tmp_path / "o"), "--label", "paper's",
                 "--label", "drywall"]) == 0
    assert "| claim | paper's | drywall |" in (tmp_path / "o" / "report.md").read_text()
    with pytest.raises(BadValue, match="--label was given 1 times for 2"):
        write_side_by_side([SHIPPED, physical], tmp_path / "o", ["one"])
    with pytest.raises(BadValue, match=r"no report/results\.json"):
        write_side_by_side([tmp_path], tmp_path / "o")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "results.json").write_text("[1, 2]")
    with pytest.raises(InputFileError, match="not the results of `piprl reproduce`"):
        read_reproduction(tmp_path / "bad")
    assert main(["side-by-side", str(tmp_path / "bad"), "--out", str(tmp_path / "o")]) != 0
    assert "not the results" in capsys.readouterr().err


def test_only_the_same_tasks_pair_where_the_runs_keep_fingerprints(tmp_path):
    """Each world's own task set gives its ids to other targets: with the evaluations' fingerprints beside the
    reports, a target pairs only where both runs ran the same task; without them, by id as before."""
    physical = _physical_copy(tmp_path, 0.5)
    stamp = json.loads((SHIPPED / "eval" / "piprl" / "run.json").read_text())
    moved = sorted(stamp["tasks"])[:10]
    for t in moved:
        stamp["tasks"][t] = "0" * 12  # another target under the same id
    (physical / "eval" / "piprl").mkdir(parents=True)
    (physical / "eval" / "piprl" / "run.json").write_text(json.dumps(stamp))
    change = write_side_by_side([SHIPPED, physical], tmp_path / "out").read_text().split("## What the radio")[1]
    assert "| piprl | 0.50 [0.50, 0.50] (50): higher |" in change
    assert "| wan | 0.00 [0.00, 0.00] (60): not told apart |" in change  # no fingerprints on that side: by id
    assert "the same start, target and class" in change
    report_folder = write_side_by_side([SHIPPED / "report", physical / "report"], tmp_path / "o").read_text()
    assert "| piprl | 0.50 [0.50, 0.50] (50): higher |" in report_folder
