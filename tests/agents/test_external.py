"""Outside agents in ``piprl evaluate --agent module:callable``: a policy function, an agent object, SB3."""

from __future__ import annotations

import json
import textwrap

import pytest

from piprl.agents.registry import make_agent
from piprl.cli import main
from tests.conftest import QUICK

AGENTS = textwrap.dedent('''
    import numpy as np

    def towards_strongest():
        """A policy function: the waypoint angle index nearest the strongest path's angle of arrival."""
        return lambda obs: int(np.rint((float(obs[0]) + 170.0) / 10.0)) % 36

    class Straight:
        name = "straight"

        def reset(self, rng):
            pass

        def act(self, obs, info):
            return (0, 17), "always 0 degrees"

    def not_an_agent():
        return 42
''')


@pytest.fixture
def agents_module(tmp_path, monkeypatch):
    """A folder with the agents and a task file of two shipped targets (U1 LOS, U7 higher-order NLOS)."""
    from dataclasses import replace

    from piprl.navigation.task_generator import TaskGenerator, save_tasks
    from piprl.navigation.tasks import load_tasks
    u = load_tasks("quick")["U"]
    save_tasks([replace(u, targets=(u.targets[0], u.targets[6]))], tmp_path / "tasks.json", QUICK.radio,
               TaskGenerator())
    (tmp_path / "my_agents.py").write_text(AGENTS)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_outside_agents_are_scored_like_ours(agents_module, capsys):
    assert make_agent("my_agents:Straight").name == "straight"
    assert main(["evaluate", "--agent", "my_agents:towards_strongest", "--tasks", "tasks.json", "--repeats", "2",
                 "--mode", "fast", "--jobs", "1", "--config", "quick", "--out", str(agents_module / "ev")]) == 0
    report = json.loads((agents_module / "ev" / "npl.json").read_text())
    assert [e["task"] for e in report["episodes"]] == ["U1", "U1", "U7", "U7"]
    assert report["episodes"][0]["success"]  # in line of sight the strongest path points at the transmitter
    for bad, message in (("my_agents:not_an_agent", "returned int, neither an agent"),
                         ("my_agents:missing", "has no callable 'missing'"), ("no_such_module:x", "cannot import")):
        with pytest.raises(ValueError, match=message):
            make_agent(bad)
    with pytest.raises(SystemExit):
        main(["evaluate", "--agent", "pirl"])
    assert "unknown agent 'pirl'" in capsys.readouterr().err


def test_a_stable_baselines3_policy_is_scored(agents_module):
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    env = gym.make("piprl/WinWaypoint-v0", task="U1", mode="fast", config=QUICK)
    model = sb3.PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    model.save(agents_module / "tiny_ppo")
    (agents_module / "sb3_agent.py").write_text(textwrap.dedent('''
        from stable_baselines3 import PPO

        def make():
            model = PPO.load("tiny_ppo", device="cpu")
            return lambda obs: int(model.predict(obs, deterministic=True)[0])
    '''))
    assert main(["evaluate", "--agent", "sb3_agent:make", "--tasks", "tasks.json", "--repeats", "1", "--mode",
                 "fast", "--jobs", "1", "--config", "quick", "--out", str(agents_module / "sb3")]) == 0
    assert len(json.loads((agents_module / "sb3" / "npl.json").read_text())["episodes"]) == 2
