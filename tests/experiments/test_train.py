"""The training protocol: task selection, NPRL's rotation, checkpoints that resume the same run, the policy file."""

from __future__ import annotations

import json

import pytest
import torch

from piprl.agents.learner import LearnerConfig
from piprl.agents.policy_agent import PolicyAgent, load_policy
from piprl.errors import InputError
from piprl.experiments.evaluate import run_episode
from piprl.experiments.settings import world_settings
from piprl.experiments.train import Stage, TrainConfig, Trainer, episodes_table, plan_stages, select_tasks
from piprl.navigation.envs import WinOptionEnv
from tests.conftest import QUICK

SMALL = TrainConfig(learner=LearnerConfig(agent="nprl", rollout_steps=8), tasks="U1,U7", max_episodes=3,
                    rotation_tasks=1, rotation_max_episodes=2, horizon=60, checkpoint_every=1, sim=QUICK)


def test_select_tasks():
    assert select_tasks("A")[:3] == ["A1", "A2", "A3"] and len(select_tasks("A-O")) == 150
    assert select_tasks("B3, u1") == ["B3", "U1"]
    with pytest.raises(KeyError, match="no task"):
        select_tasks("A11")


def test_rotation_only_for_nprl_and_only_earlier_tasks():
    nprl = TrainConfig(learner=LearnerConfig(agent="nprl"), tasks="A", rotation_tasks=2)
    stages = plan_stages(nprl)
    assert stages == plan_stages(nprl)  # fixed by the configuration
    seen = []
    for s in stages:
        if s.kind == "task":
            seen.append(s.task)
        else:
            assert s.task in seen[:-1]
    assert sum(s.kind == "rotation" for s in stages) == 1 + 2 * 8
    assert all(s.kind == "task" for s in plan_stages(TrainConfig(tasks="A")))


def _weights(trainer: Trainer) -> list[torch.Tensor]:
    return [p.detach().clone() for p in trainer.learner.model.parameters()]


def _without_time(records):
    return [{k: v for k, v in r.__dict__.items() if k != "seconds"} for r in records]


def test_resuming_continues_the_same_run(tmp_path):
    straight = Trainer(SMALL, tmp_path / "straight")
    straight.run(progress=False)
    assert [s for s in straight.stages] == [Stage("U1", "task"), Stage("U7", "task"), Stage("U1", "rotation")]

    first = Trainer(SMALL, tmp_path / "split")
    first.run(progress=False, max_episodes=4)  # stops inside the second task
    assert first.stage_index == 1 and first.episode == 4
    resumed = Trainer(SMALL, tmp_path / "split", resume=True)
    assert resumed.episode == 4 and resumed.records[1].episodes == 1
    resumed.run(progress=False)

    for a, b in zip(_weights(straight), _weights(resumed), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert _without_time(straight.records) == _without_time(resumed.records)
    doc = json.loads((tmp_path / "split" / "training.json").read_text())
    assert doc["stages_done"] == 3 and [r["episodes"] for r in doc["records"]] == [3, 3, 2]
    assert (tmp_path / "split" / "tensorboard").is_dir()
    table = episodes_table([tmp_path / "straight", tmp_path / "split"]).splitlines()
    assert table[2].startswith("| U1 | 3") and table[-1].startswith("| rotation | 2 |")


def test_policy_file_loads_safely_and_drives(tmp_path):
    cfg = TrainConfig(learner=LearnerConfig(agent="piprl"), tasks="U7", max_episodes=2, horizon=60, sim=QUICK)
    Trainer(cfg, tmp_path, command="piprl train (test)").run(progress=False)
    torch.load(tmp_path / "policy.pt", weights_only=True)
    _, config, meta = load_policy(tmp_path / "policy.pt")
    assert config.agent == "piprl" and meta["command"] == "piprl train (test)"
    assert json.loads((tmp_path / "policy.json").read_text())["config"]["tasks"] == "U7"
    env = WinOptionEnv("U7", mode="fast", config=world_settings("quick", mode="fast", horizon=60))
    ep = run_episode(env, PolicyAgent(tmp_path / "policy.pt"), seed=0)
    assert (ep.actions <= 60 and ep.npl >= 1.0) or not ep.success


def test_a_policy_trained_with_its_waypoints_at_the_wall_evaluates_with_them_there(tmp_path):
    learner = LearnerConfig(agent="nprl", waypoint_to_wall=True)
    Trainer(TrainConfig(learner=learner, tasks="U7", max_episodes=1, horizon=40, rotation_tasks=0, sim=QUICK), tmp_path
            ).run(progress=False)
    agent = PolicyAgent(tmp_path / "policy.pt")
    assert agent.config.waypoint_to_wall and agent.reset_options == {"waypoint_to_wall": True}
    env = WinOptionEnv("U7", mode="fast", config=world_settings("quick", mode="fast", horizon=40))
    run_episode(env, agent, seed=0)
    assert env._to_wall  # evaluate's episode reset the environment with the policy's waypoint rule
    assert LearnerConfig().waypoint_to_wall  # the default: consistent with reverse AoA's waypoint
    stored = LearnerConfig().to_dict()
    del stored["waypoint_to_wall"]  # a policy from before the setting ran 2.5 m waypoints, and still does
    assert not LearnerConfig.from_dict(stored).waypoint_to_wall
    with pytest.raises(ValueError, match="waypoint_to_wall: true or false"):
        LearnerConfig(waypoint_to_wall="yes")


def test_nothing_is_overwritten_and_a_different_config_does_not_resume(tmp_path):
    Trainer(SMALL, tmp_path).run(progress=False, max_episodes=1)
    with pytest.raises(InputError, match="--resume"):
        Trainer(SMALL, tmp_path)
    with pytest.raises(ValueError, match="max_episodes"):
        Trainer(TrainConfig(**{**SMALL.__dict__, "max_episodes": 5}), tmp_path, resume=True)


def test_a_run_does_not_resume_on_other_tasks_under_the_same_ids(tmp_path, caplog):
    """A task file that changed under a run (or a default task set that did) is refused by fingerprint."""
    from piprl.navigation.tasks import task_file

    tasks = tmp_path / "tasks.json"
    doc = json.loads(task_file("quick").read_text())
    doc["maps"] = {"U": doc["maps"]["U"]}
    tasks.write_text(json.dumps(doc))
    cfg = TrainConfig(**{**SMALL.__dict__, "tasks_file": str(tasks)})
    Trainer(cfg, tmp_path / "run").run(progress=False, max_episodes=1)
    held = json.loads((tmp_path / "run" / "training.json").read_text())["tasks"]
    assert sorted(held) == ["U1", "U7"]
    Trainer(cfg, tmp_path / "run", resume=True)  # the same tasks: resumes
    doc["maps"]["U"]["targets"][0]["x_m"] += 0.5  # U1 moves
    tasks.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="other tasks under the ids U1 than"):
        Trainer(cfg, tmp_path / "run", resume=True)
    ck = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=True)
    del ck["tasks"]  # a checkpoint from before fingerprints resumes, with a warning that it cannot be checked
    torch.save(ck, tmp_path / "run" / "checkpoint.pt")
    with caplog.at_level("WARNING", logger="piprl"):
        Trainer(cfg, tmp_path / "run", resume=True)
    assert "predates task fingerprints" in caplog.text


def test_a_corrupt_checkpoint_falls_back_to_the_previous_one(tmp_path):
    Trainer(SMALL, tmp_path).run(progress=False, max_episodes=2)  # saves after episode 1, then 2
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.warns(UserWarning, match="not readable"):
        t = Trainer(SMALL, tmp_path, resume=True)
    assert t.episode == 1
    (tmp_path / "checkpoint.prev.pt").write_bytes(b"")
    with pytest.raises(InputError, match="no readable checkpoint"):
        Trainer(SMALL, tmp_path, resume=True)


def test_min_episodes_keeps_a_solved_task_training(tmp_path):
    # one success in a window of one: the criterion holds after every successful episode
    base = TrainConfig(learner=LearnerConfig(agent="piprl"), tasks="U1", max_episodes=6, window=1, min_successes=1,
                       horizon=60, num_envs=1, sim=QUICK)
    quick = Trainer(base, tmp_path / "quick")
    quick.run(progress=False)
    assert quick.records[0].successes == quick.records[0].episodes == quick.records[0].criterion_episodes == 1
    longer = Trainer(TrainConfig(**{**base.__dict__, "min_episodes": 4}), tmp_path / "longer")
    longer.run(progress=False)
    assert longer.records[0].episodes == longer.records[0].criterion_episodes == 4 and longer.records[0].solved
    with pytest.raises(ValueError, match="min_episodes"):
        TrainConfig(max_episodes=6, min_episodes=7)
