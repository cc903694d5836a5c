"""One configuration tree: the learner, training and evaluation sections beside the simulator's settings reach
every command through --config and --set, are checked like the rest, and are stamped in a run's folder."""

from __future__ import annotations

import json

import pytest

from piprl.cli import main
from piprl.errors import BadValue
from piprl.experiments.run_config import RunConfig, load_run_config, run_config_from_dict


def test_config_show_prints_the_whole_tree(capsys):
    assert main(["config", "show", "--set", "learner.ppo.learning_rate=1e-4", "--set", "train.max_episodes=50"]) == 0
    out = capsys.readouterr().out
    for line in ("learner:  # the network and its PPO", "  ppo:  # the PPO hyperparameters",
                 "    learning_rate: 0.0001", "train:  # the training protocol", "  max_episodes: 50",
                 "evaluate:  # the evaluation protocol", "  repeats: 20", "radio:"):
        assert line in out, line
    assert "# differs from the defaults: learner.ppo.learning_rate=0.0001, train.max_episodes=50" in out


def test_a_partial_section_keeps_the_rest_of_its_defaults():
    run = run_config_from_dict({"learner": {"ppo": {"learning_rate": 1e-4}}})
    assert run.learner.ppo.reward_scale == RunConfig().learner.ppo.reward_scale == 0.005


def test_a_file_round_trips_and_names_its_keys(tmp_path):
    run = RunConfig()
    assert run_config_from_dict(run.to_dict()) == run
    (tmp_path / "run.yaml").write_text(run.yaml())
    assert load_run_config(tmp_path / "run.yaml")[0] == run


@pytest.mark.parametrize("data, message", [
    ({"learner": {"ppo": {"learing_rate": 1}}}, "unknown setting learner.ppo.learing_rate; did you mean "
                                                "learner.ppo.learning_rate?"),
    ({"learner": {"program": "x"}}, "unknown setting learner.program"),
    ({"train": {"tasks": "A"}}, "unknown setting train.tasks"),
    ({"train": {"max_episodes": 0}}, "train.max_episodes: must be a whole number in [1, 1,000,000], got 0"),
    ({"learner": {"ppo": {"hidden": 5000}}}, "learner.ppo.hidden: must be a whole number in [1, 1024], got 5000"),
    ({"learner": {"encoding": "trig"}}, "unknown observation encoding 'trig'"),
    ({"evaluate": {"repeats": 0}}, "repeats from 1 to 10,000"),
    ({"evaluate": 3}, "evaluate: expected a mapping of settings"),
])
def test_a_wrong_section_setting_is_refused_with_its_key(data, message):
    with pytest.raises(BadValue, match=r"^run\.yaml: ") as e:
        run_config_from_dict(data, "run.yaml")
    assert message in str(e.value)


def test_set_reaches_training_and_the_run_folder_stamps_it(tmp_path):
    out = tmp_path / "run"
    args = ["train", "--maps", "U1", "--max-episodes", "1", "--horizon", "30", "--rotation-tasks", "0", "--quiet",
            "--config", "quick", "--set", "learner.ppo.learning_rate=0.0001", "--set", "train.num_envs=2",
            "--out", str(out)]
    assert main(args) == 0
    doc = json.loads((out / "training.json").read_text())
    assert doc["config"]["learner"]["ppo"]["learning_rate"] == 0.0001 and doc["config"]["num_envs"] == 2
    stamped = load_run_config(out / "settings.yaml")[0]
    assert stamped.learner.ppo.learning_rate == 0.0001 and stamped.train.num_envs == 2 and stamped.sim.mode == "fast"
    # the folder's settings.yaml, taken back, continues the run; another learning rate is refused
    assert main(["train", "--out", str(out), "--resume", "--quiet", "--config", str(out / "settings.yaml")]) == 0
    assert main(["train", "--out", str(out), "--resume", "--quiet", "--set", "learner.ppo.learning_rate=0.001"]) == 2


def test_the_evaluate_section_sets_repeats_and_seed(tmp_path, capsys):
    out = tmp_path / "eval"
    assert main(["evaluate", "--agent", "oracle", "--maps", "U1", "--mode", "fast", "--set", "evaluate.repeats=2",
                 "--set", "evaluate.seed=5", "--config", "quick", "--out", str(out)]) == 0
    assert json.loads((out / "npl.json").read_text())["config"]["seeds"] == [5, 6]
    assert main(["evaluate", "--agent", "oracle", "--maps", "U1", "--mode", "fast", "--repeats", "1",
                 "--set", "evaluate.repeats=2", "--config", "quick",
                 "--out", str(tmp_path / "flag")]) == 0  # the option goes over it
    assert json.loads((tmp_path / "flag" / "npl.json").read_text())["config"]["seeds"] == [0]
