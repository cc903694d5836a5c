"""Evaluation reports: per map and class NPL, success, and every episode with its seed."""

from __future__ import annotations

import dataclasses
import json

from piprl.experiments.evaluate import Episode, read_episodes_csv, summarise, with_oracle, write_reports
from tests.conftest import QUICK


def episodes():
    return [Episode("P1", "P", 1, 0, True, 30, 30, 1.0, 1.0), Episode("P1", "P", 1, 1, True, 36, 30, 1.2, 1.0),
            Episode("P7", "P", 3, 0, False, 1000, 50, 20.0, 9.0), Episode("Q4", "Q", 2, 0, True, 60, 40, 1.5, 2.0)]


def test_summary_per_map_and_class():
    rows = summarise(episodes())
    p_los = next(r for r in rows if r["map"] == "P" and r["class"] == "LOS")
    assert p_los["npl_mean"] == 1.1 and p_los["npl_std"] == 0.1 and p_los["success_rate"] == 1.0
    p_far = next(r for r in rows if r["map"] == "P" and r["class"] == "2+-NLOS")
    assert p_far["success_rate"] == 0.0 and p_far["npl_mean"] == 20.0
    assert {(r["map"], r["class"]) for r in rows} == {("P", "LOS"), ("P", "2+-NLOS"), ("Q", "1-NLOS")}


def test_a_target_silent_at_its_start_counts_with_the_higher_order_ones():
    # a target carried into a radio world where its start hears nothing (``piprl tasks relabel``) is not dropped
    from piprl.experiments.summary import evaluation_figures

    silent = [*episodes(), Episode("P8", "P", 0, 0, True, 200, 50, 4.0, 1.0)]
    p_far = next(r for r in summarise(silent) if r["map"] == "P" and r["class"] == "2+-NLOS")
    assert p_far["episodes"] == 2 and p_far["npl_mean"] == 12.0
    figures = evaluation_figures(silent)
    assert figures["per_target"]["2+-NLOS"] == {"P7": 20.0, "P8": 4.0}
    assert sum(len(t) for t in figures["per_target"].values()) == 4  # every target, none lost


def test_reports(tmp_path):
    paths = write_reports(episodes(), tmp_path, {"agent": "wan", "mode": "full", "repeats": 2, "seeds": [0, 1]})
    md = paths["md"].read_text()
    assert "| P | 1.10 ± 0.10 | - | 20.00 ± 0.00 | 67% |" in md
    doc = json.loads(paths["json"].read_text())
    assert doc["config"]["seeds"] == [0, 1] and len(doc["episodes"]) == 4
    assert paths["csv"].read_text().splitlines()[0].startswith("task,map,link_state,seed,success")


def test_episodes_csv_reads_back_as_written(tmp_path):
    written = [*episodes()[:3], with_oracle(episodes()[3], 48)]  # with and without the oracle's columns
    paths = write_reports(written, tmp_path, {"agent": "wan", "mode": "full", "repeats": 2, "seeds": [0, 1]})
    assert read_episodes_csv(paths["csv"]) == written


def test_shipped_policies_drive_the_default_agents():
    import json

    from piprl.agents.policy_agent import PolicyAgent, shipped_policy
    from piprl.agents.registry import make_agent
    from piprl.experiments.demo import best_agent

    assert best_agent() == "piprl"
    for name in ("piprl", "nprl"):
        agent = make_agent(name)
        assert isinstance(agent, PolicyAgent) and agent.config.agent == name
        meta = json.loads(shipped_policy(name).with_suffix(".json").read_text())
        assert meta["command"].startswith(f"piprl train --agent {name}")  # how it was trained sits beside it


def test_a_stored_evaluation_continues_where_it_stopped(tmp_path):
    import pytest

    from piprl.experiments.evaluate import evaluate, evaluation_folder, read_store
    from piprl.files import InputFileError
    from piprl.jobs import Backend

    store = evaluation_folder(tmp_path, "wan", "fast", None)
    one = Backend(workers=1)
    first = evaluate("wan", "U", 1, "fast", backend=one, store=store, progress=False, config=QUICK)
    assert len(first) == 10 and len(read_store(store)) == 10
    lines = store.read_text().splitlines()
    store.write_text("\n".join(lines[:7]) + "\n" + lines[7][:20])  # a crash cut the last write short
    kept = read_store(store)
    assert len(kept) == 7
    again = evaluate("wan", "U", 1, "fast", backend=one, store=store, progress=False, config=QUICK)

    def untimed(eps):
        return [dataclasses.replace(e, seconds=0.0) for e in eps]

    assert untimed(again) == untimed(first)  # the same seeds give the same episodes; only the missing ones ran
    assert all(e in again for e in kept)  # the stored ones were read back, not run again (same timings)
    assert len(read_store(store)) == 10  # the cut line was cut off, not run into by the next write
    store.write_text("not json\n" + store.read_text())
    with pytest.raises(InputFileError, match="line 1"):
        read_store(store)
    with pytest.raises(ValueError, match="holds episodes of wan"):
        evaluation_folder(tmp_path, "vslam", "fast", None)


def test_a_store_has_one_writer_at_a_time(tmp_path):
    import os

    import pytest

    from piprl.experiments.evaluate import evaluate, sole_writer

    store = tmp_path / "eval" / "episodes.jsonl"
    with sole_writer(store):  # as a second `piprl evaluate --out` on the same folder would find it
        with pytest.raises(ValueError, match=rf"is being written by piprl \(pid {os.getpid()}\); wait for it"):
            evaluate("oracle", "U", repeats=1, mode="fast", store=store, progress=False)
    with sole_writer(store):  # released when the first writer ends
        pass
    assert not store.exists()  # nothing was run or written


def test_a_folder_from_before_a_setting_ran_under_its_old_value(tmp_path):
    import pytest

    from piprl.experiments.evaluate import evaluation_folder, read_evaluation_stamp
    from piprl.experiments.settings import load_settings, parse_overrides, settings_from_dict

    evaluation_folder(tmp_path, "wan", "full", None)
    assert read_evaluation_stamp(tmp_path)["settings"] == []
    # as piprl wrote it before the turn commitment existed: the key is missing from settings.yaml
    path = tmp_path / "settings.yaml"
    path.write_text("".join(line for line in path.read_text().splitlines(keepends=True)
                            if "turn_commit_deg" not in line))
    assert read_evaluation_stamp(tmp_path)["settings"] == ["planner.turn_commit_deg=0.0"]
    with pytest.raises(ValueError, match=r"settings planner.turn_commit_deg=0.0\); evaluate into another --out, "
                                         r"or continue it --set planner.turn_commit_deg=0.0$"):
        evaluation_folder(tmp_path, "wan", "full", None)  # today's default would mix two controllers' episodes
    old = settings_from_dict(parse_overrides(["planner.turn_commit_deg=0", "horizon=500"]))
    with pytest.raises(ValueError, match=r"settings planner.turn_commit_deg=0.0\)"):
        evaluation_folder(tmp_path, "wan", "full", None, old)  # the other settings must agree too
    old = settings_from_dict(parse_overrides(["planner.turn_commit_deg=0"]))
    evaluation_folder(tmp_path, "wan", "full", None, old)  # its own settings continue it
    assert json.loads((tmp_path / "run.json").read_text())["settings"] == ["planner.turn_commit_deg=0.0"]
    assert load_settings(path)[0].planner.turn_commit_deg == 0.0  # and the folder now says so itself
    assert read_evaluation_stamp(tmp_path)["settings"] == ["planner.turn_commit_deg=0.0"]
    # a default changed since a folder was written shows too: its settings.yaml holds every setting
    path.write_text(path.read_text().replace("turn_commit_deg: 0.0", "turn_commit_deg: 90.0"))
    assert read_evaluation_stamp(tmp_path)["settings"] == ["planner.turn_commit_deg=90.0"]


def test_a_folder_refuses_episodes_of_other_targets_under_the_same_ids(tmp_path):
    """A run folder keeps each task's fingerprint: continuing it on another task set (the same ids, targets
    elsewhere) is refused, and so is a folder from before fingerprints whose episodes' classes disagree."""
    import pytest

    from piprl.experiments.evaluate import append_episodes, evaluation_folder, read_evaluation_stamp
    from piprl.navigation.tasks import load_tasks

    tasks = load_tasks("quick")["U"].tasks()
    evaluation_folder(tmp_path / "a", "wan", "fast", None, QUICK, tasks[:4])
    evaluation_folder(tmp_path / "a", "wan", "fast", None, QUICK, tasks[2:])  # more of the same set: kept
    assert read_evaluation_stamp(tmp_path / "a")["tasks"] == {t.id: t.fingerprint for t in tasks}
    moved = dataclasses.replace(tasks[2], target=dataclasses.replace(tasks[2].target, x_m=tasks[2].target.x_m + 0.1))
    assert moved.id == tasks[2].id and moved.fingerprint != tasks[2].fingerprint
    with pytest.raises(ValueError, match=r"holds episodes of other targets under the ids U3: it was evaluated on "
                                         r"another task set"):
        evaluation_folder(tmp_path / "a", "wan", "fast", None, QUICK, [moved])
    # a run.json from before fingerprints: its episodes' classes are all it can say
    legacy = tmp_path / "legacy"
    evaluation_folder(legacy, "wan", "fast", None, QUICK)
    append_episodes(legacy / "episodes.jsonl", [Episode("U4", "U", 1, 0, True, 30, 30, 1.0, 1.0)])
    with pytest.raises(ValueError, match="other targets under the ids U4"):  # U4 is first-order in this set
        evaluation_folder(legacy, "wan", "fast", None, QUICK, tasks)
    (legacy / "episodes.jsonl").write_text("")
    append_episodes(legacy / "episodes.jsonl", [Episode("U1", "U", 1, 0, True, 30, 30, 1.0, 1.0)])
    evaluation_folder(legacy, "wan", "fast", None, QUICK, tasks)
    assert read_evaluation_stamp(legacy)["tasks"]["U1"] == tasks[0].fingerprint


def test_compare_refuses_folders_of_different_task_sets(tmp_path):
    import pytest

    from piprl.experiments.compare import compare
    from piprl.experiments.evaluate import evaluation_folder
    from piprl.navigation.tasks import load_tasks

    quick = load_tasks("quick")["U"].tasks()
    elsewhere = [dataclasses.replace(t, target=dataclasses.replace(t.target, y_m=t.target.y_m + 0.1)) for t in quick]
    for name, tasks in (("a", quick), ("b", quick), ("c", elsewhere)):
        evaluation_folder(tmp_path / name, "wan", "fast", None, QUICK, tasks)
        write_reports([Episode(t.id, "U", t.target.link_state, s, True, 30 + s, 30, 1.0 + s / 30, 1.0)
                       for t in tasks for s in range(2)], tmp_path / name,
                      {"agent": "wan", "mode": "fast", "repeats": 2, "seeds": [0, 1]})
    assert compare([tmp_path / "a"], [tmp_path / "b"])["classes"]
    with pytest.raises(ValueError, match=r"a and .*c hold episodes of different targets under the ids U"):
        compare([tmp_path / "a"], [tmp_path / "c"])
