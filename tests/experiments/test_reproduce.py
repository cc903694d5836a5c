"""``piprl reproduce`` on a tiny configuration: trainings, evaluations, the report, resuming, refusing a mix."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from piprl.experiments.evaluate import read_episodes_csv, read_store
from piprl.experiments.reproduce import ReproduceConfig, _episodes_per_task, export, reproduce
from piprl.experiments.train import TrainConfig
from tests.conftest import QUICK

TINY = ReproduceConfig(train=TrainConfig(tasks="U1,U7", max_episodes=2, horizon=80, rotation_tasks=1,
                                          rotation_max_episodes=1, num_envs=2),
                       eval_maps="U", repeats=1, eval_mode="fast", variants=("piprl", "nprl"),
                       baselines=("oracle", "wan"), sim=QUICK)


def test_tiny_reproduction_runs_resumes_and_reports(tmp_path):
    out = tmp_path / "run"
    res = reproduce(TINY, out, progress=False, log=lambda s: None)
    assert not res["missing"], res["missing"]
    assert set(res["evaluation"]) == {"oracle", "wan", "piprl", "nprl"}
    assert all(d["episodes"] == 10 for d in res["evaluation"].values())
    # every normalised NPL divides by the oracle's actions on the same task and seed
    oracle = {(e.task, e.seed): e.actions for e in read_store(out / "eval" / "oracle" / "episodes.jsonl")}
    for e in read_store(out / "eval" / "wan" / "episodes.jsonl"):
        assert e.oracle_actions == oracle[(e.task, e.seed)]
    report = (out / "report" / "report.md").read_text()
    for heading in ("Table 1", "Table 2", "Table 3", "orderings"):
        assert heading in report
    assert (out / "report" / "training.png").stat().st_size > 0 and (out / "report" / "npl.png").stat().st_size > 0
    claims = {o["claim"] for o in res["orderings"]}
    assert any(c.startswith("PiPRL < WAN") for c in claims) and any("episodes per task" in c for c in claims)
    assert json.loads((out / "report" / "results.json").read_text())["config"]["train"]["tasks"] == "U1,U7"
    # the run log says which code ran what; the report names it
    (first,) = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert first["code"].startswith("piprl ") and "train/piprl" in first["left"] and "eval/oracle" in first["left"]
    assert f"Run by: {first['code']} from {first['started']} (stages left at that start: train/piprl, " in report
    # a second run finds everything done and changes nothing
    before = (out / "eval" / "wan" / "episodes.jsonl").read_text()
    again = reproduce(TINY, out, progress=False, log=lambda s: None)
    assert (out / "eval" / "wan" / "episodes.jsonl").read_text() == before
    assert again["orderings"] == res["orderings"]
    with pytest.raises(ValueError, match="another configuration"):
        reproduce(ReproduceConfig(**{**TINY.__dict__, "repeats": 2}), out, progress=False, log=lambda s: None)
    # each evaluation's table names the piprl evaluate command that runs it alone
    table = (out / "eval" / "piprl" / "npl.md").read_text()
    assert "NPL of piprl (fast mode, 1 repeats per target)" in table
    assert sorted(read_episodes_csv(out / "eval" / "piprl" / "episodes.csv"), key=lambda e: (e.task, e.seed)) == \
        sorted(read_store(out / "eval" / "piprl" / "episodes.jsonl"), key=lambda e: (e.task, e.seed))
    stamp = json.loads((out / "eval" / "piprl" / "npl.json").read_text())["config"]
    assert stamp["command"].startswith(f"piprl evaluate --agent piprl --checkpoint {out / 'train' / 'piprl'}")
    assert f"Run by `{stamp['command']}`." in table
    # the export: results only, the run folder's layout
    written = {p.relative_to(tmp_path / "results").as_posix() for p in export(out, tmp_path / "results")}
    (second,) = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()[1:2]]
    assert second["left"] == []  # the second run found everything done
    assert {"config.json", "log.jsonl", "train/nprl/training.json", "train/piprl/policy.pt", "eval/oracle/npl.md",
            "eval/wan/episodes.csv", "report/report.md", "report/npl.png"} <= written
    assert not [w for w in written if w.endswith(("checkpoint.pt", "episodes.jsonl", ".lock")) or "tensorboard" in w]
    with pytest.raises(ValueError, match="inside the run folder"):
        export(out, out / "results")
    with pytest.raises(ValueError, match="not a piprl reproduce folder"):
        export(tmp_path / "results" / "eval", tmp_path / "elsewhere")


def test_a_stopped_reproduction_says_what_is_missing(tmp_path):
    res = reproduce(TINY, tmp_path, max_minutes=1e-6, progress=False, log=lambda s: None)
    assert res["missing"] and "Not complete yet" in (tmp_path / "report" / "report.md").read_text()


def test_a_reproduction_on_another_task_file_trains_and_evaluates_its_tasks(tmp_path, capsys):
    from piprl.cli import main
    from piprl.experiments.reproduce import _protocol_tasks, train_command
    from piprl.navigation.tasks import load_tasks

    cfg = dataclasses.replace(TINY, train=dataclasses.replace(TINY.train, tasks_file="wan_relabelled"))
    assert _protocol_tasks(cfg) == load_tasks("wan_relabelled") != _protocol_tasks(TINY)
    assert ReproduceConfig.from_dict(cfg.to_dict()) == cfg
    assert " --tasks wan_relabelled " in train_command(cfg.train_config("piprl"), tmp_path)
    assert main(["reproduce", "--quick", "--tasks", "wan_relabelled", "--out", str(tmp_path / "run"),
                 "--max-minutes", "1e-6"]) == 0
    out = capsys.readouterr().out
    assert f"continue with: piprl reproduce --out {tmp_path / 'run'} --quick --tasks wan_relabelled" in out
    assert "tasks A1,A4,A7,A8 of wan_relabelled" in (tmp_path / "run" / "report" / "report.md").read_text()


def test_unknown_agents_are_refused():
    with pytest.raises(ValueError, match="unknown agents"):
        ReproduceConfig(variants=("pirl",))


def test_several_training_seeds_are_trained_evaluated_and_resampled(tmp_path):
    config = ReproduceConfig(**{**TINY.__dict__, "train": dataclasses.replace(TINY.train, tasks="U1"),
                                "eval_maps": "U1-U2,U7", "variants": ("piprl",), "baselines": ("oracle",), "seeds": 2})
    assert config.runs("piprl") == ["piprl", "piprl_seed1"]
    res = reproduce(config, tmp_path, progress=False, log=lambda s: None)
    assert not res["missing"], res["missing"]
    assert set(res["evaluation"]) == {"oracle", "piprl", "piprl_seed1"}
    seeds = [json.loads((tmp_path / "train" / n / "training.json").read_text())["config"]["learner"]["seed"]
             for n in ("piprl", "piprl_seed1")]
    assert seeds == [0, 1]
    # the claims rest on both runs: PiPRL's side is the mean of the two evaluations
    (claim,) = [o for o in res["orderings"] if o["claim"].startswith("PiPRL's LOS NPL ≤ 1.15")]
    per_run = [np.mean(list(res["evaluation"][n]["per_target"]["LOS"].values())) for n in ("piprl", "piprl_seed1")]
    assert claim["estimate"] == pytest.approx(np.mean(per_run) - 1.15) and claim["n"] == 2
    report = (tmp_path / "report" / "report.md").read_text()
    assert "Each trained agent is 2 training runs (seeds 0–1" in report and "### piprl_seed1:" in report
    # Table 1 gives the mean over both runs, and their range
    totals = [sum(_episodes_per_task(json.loads((tmp_path / "train" / n / "training.json").read_text())["records"],
                                     config.train.max_episodes).values()) for n in ("piprl", "piprl_seed1")]
    assert "mean over the variant's finished training runs" in report
    assert f"| all | {np.mean(totals):.0f} in all ({min(totals):.0f}–{max(totals):.0f}) |" in report
    with pytest.raises(ValueError, match="seeds"):
        ReproduceConfig(seeds=0)
    old = {k: v for k, v in TINY.to_dict().items() if k != "seeds"}  # a run folder from before --seeds
    assert ReproduceConfig.from_dict(old) == TINY


def test_evaluations_do_not_wait_for_every_training(tmp_path):
    from piprl.experiments.evaluate import _run_task
    from piprl.experiments.reproduce import Schedule
    from piprl.jobs import Backend

    with Schedule(TINY, tmp_path, Backend(workers=1), None, False, lambda s: None) as schedule:
        schedule._open_evaluations()
        # nothing is trained yet: the oracle's targets can run beside the trainings; WAN waits for the oracle's
        # episodes of each target (its normalised NPL divides by them), the trained agents for their training
        assert {name for name, _, _ in schedule.ready} == {"oracle"} and len(schedule.ready) == 10
        assert set(schedule.closed) == {"piprl", "nprl"} and len(schedule.blocked["wan"]) == 10
        _, task, seeds = schedule.ready.pop(0)
        schedule._store("oracle", _run_task("oracle", task, seeds, schedule.sim, None))
        schedule._open_evaluations()
        assert [(name, t.id) for name, t, _ in schedule.ready if name == "wan"] == [("wan", task.id)]
    # the stopped schedule left the oracle's partial evaluation in its folder, table included
    assert len(read_store(tmp_path / "eval" / "oracle" / "episodes.jsonl")) == 1
    assert "NPL of oracle" in (tmp_path / "eval" / "oracle" / "npl.md").read_text()


def test_a_reproduction_from_before_it_held_a_train_config_reads_as_it_ran():
    """config.json of a run folder with the protocol's fields flat: before encodings, deg-scaled features and
    rewards scaled by 0.05, so its trainings resume under the configuration they ran with."""
    flat = {k: v for k, v in ReproduceConfig().to_dict().items() if k != "train"}
    flat.update(train_tasks="A-O", max_episodes=1000, horizon=1000, rotation_tasks=2, rotation_max_episodes=100,
                num_envs=4)
    old = ReproduceConfig.from_dict(flat)
    assert old.train.learner.encoding == "deg-scaled" and old.train.learner.ppo.reward_scale == 0.05
    assert old.train_config("nprl").learner.agent == "nprl" and old.train.tasks == "A-O"
    with_encoding = ReproduceConfig.from_dict({**flat, "encoding": "trig-world"})
    assert with_encoding.train.learner.ppo.reward_scale == 0.005
    assert ReproduceConfig.from_dict(ReproduceConfig().to_dict()) == ReproduceConfig()
