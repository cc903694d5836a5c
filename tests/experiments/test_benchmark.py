"""``piprl benchmark`` on a tiny configuration: both sets evaluated, the report's sections, resuming, refusals."""

from __future__ import annotations

import dataclasses
import json

import pytest

from piprl.cli import main
from piprl.experiments.benchmark import BenchmarkConfig, run_benchmark
from piprl.experiments.evaluate import read_store
from tests.experiments.conftest import TINY_BENCHMARK


def test_a_tiny_benchmark_evaluates_both_sets_and_reports(tiny_benchmark):
    out, res = tiny_benchmark
    assert not res["missing"], res["missing"]
    assert res["sets"]["split"]["targets"] == 2 and res["sets"]["reference"]["targets"] == 1
    for name, tasks in (("split", {"U1", "U7"}), ("reference", {"U4"})):
        assert set(res["sets"][name]["evaluation"]) == {"oracle", "wan"}
        oracle = {(e.task, e.seed): e.actions for e in read_store(out / "eval" / name / "oracle" / "episodes.jsonl")}
        wan = read_store(out / "eval" / name / "wan" / "episodes.jsonl")
        assert {e.task for e in wan} == tasks
        assert all(e.oracle_actions == oracle[(e.task, e.seed)] for e in wan)  # over the oracle's, same seed
        assert {p.stem for p in (out / "replays" / name).glob("*.json")} == tasks
    building = res["sets"]["split"]["buildings"]["U"]
    assert building["scene"] == "Hometown" and building["targets"] == 2 and set(building["agents"]) == {"oracle", "wan"}
    report = (out / "report" / "report.md").read_text()
    for heading in ("NPL by link-state class", "NPL over the oracle's", "The orderings", "Per building: the split",
                    "Per building: the paper's test maps", "Every target: the split"):
        assert f"## {heading}" in report
    assert "[U7](targets/U7.html)" in report
    assert json.loads((out / "report" / "results.json").read_text())["config"]["maps"] == "U1,U7"


def test_a_second_run_changes_nothing_and_another_configuration_is_refused(tiny_benchmark):
    out, res = tiny_benchmark
    before = (out / "eval" / "split" / "wan" / "episodes.jsonl").read_text()
    again = run_benchmark(TINY_BENCHMARK, out, progress=False, log=lambda s: None)
    assert (out / "eval" / "split" / "wan" / "episodes.jsonl").read_text() == before
    assert again["sets"]["split"]["evaluation"]["wan"]["class_mean"] == res["sets"]["split"]["evaluation"]["wan"][
        "class_mean"]
    with pytest.raises(ValueError, match="another configuration"):
        run_benchmark(dataclasses.replace(TINY_BENCHMARK, repeats=2), out, progress=False, log=lambda s: None)


def test_a_benchmark_stopped_at_once_says_what_is_missing(tmp_path):
    res = run_benchmark(TINY_BENCHMARK, tmp_path / "run", max_minutes=1e-9, progress=False, log=lambda s: None)
    assert "eval/split/oracle" in res["missing"] and "replays/split" in res["missing"]
    assert "Not complete yet" in (tmp_path / "run" / "report" / "report.md").read_text()


@pytest.mark.parametrize("change, match", [
    ({"agents": ("wan", "oracle")}, "the oracle first"),
    ({"agents": ("oracle", "wan", "wan")}, "each agent once"),
    ({"agents": ("oracle", "pirpl")}, "unknown agents"),
    ({"replay_agent": "nprl", "agents": ("oracle", "wan")}, "not among the agents"),
    ({"repeats": 0}, "repeats"),
])
def test_a_benchmark_configuration_that_cannot_run_is_refused(change, match):
    with pytest.raises(ValueError, match=match):
        BenchmarkConfig(**change)


def test_the_command_line_refuses_a_split_that_names_no_map(tmp_path, capsys):
    assert main(["benchmark", "--tasks", "paper", "--maps", "Z9", "--out", str(tmp_path / "b")]) != 0
    assert "no tasks for map 'Z'" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_the_export_keeps_the_report_and_the_episodes_not_the_working_state(tiny_benchmark, tmp_path):
    from piprl.experiments.benchmark import export

    out, _ = tiny_benchmark
    written = {p.relative_to(tmp_path / "r").as_posix() for p in export(out, tmp_path / "r")}
    assert {"config.json", "log.jsonl", "eval/split/wan/episodes.csv", "eval/reference/oracle/npl.md",
            "report/report.md", "report/index.html", "report/player.js", "report/targets/U7.html",
            "report/targets/U7.png"} <= written
    assert not [w for w in written if w.endswith(("episodes.jsonl", ".lock")) or w.startswith("replays")]
