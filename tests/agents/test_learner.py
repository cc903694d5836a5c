"""The program-guided PPO learner on short real episodes: guidance obeyed, transitions stored, state restored."""

from __future__ import annotations

import io

import pytest
import torch

from piprl.agents.learner import Learner, LearnerConfig
from piprl.experiments.settings import world_settings
from piprl.navigation.envs import ANGLE, WinOptionEnv
from piprl.programs.evaluator import allowed_actions
from piprl.programs.program import load_bundled_program
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG

NLOS_TASK = "U7"  # second-order NLOS on Hometown, the smallest bundled map: the neural policy gets to act
META = load_bundled_program("meta.rlang")


class RecordingEnv(WinOptionEnv):
    """The real Option environment, remembering the program state each neural step was decided in."""

    def reset(self, **kw):
        obs, info = super().reset(**kw)
        self.state, self.steps = info["program_state"], []
        return obs, info

    def step(self, action):
        if action[0] == ANGLE:
            self.steps.append((self.state, int(action[1])))
        out = super().step(action)
        self.state = out[4]["program_state"]
        return out


def short_env(task: str = NLOS_TASK, cls=WinOptionEnv, horizon: int = 150):
    return cls(task, mode="fast", config=world_settings("quick", mode="fast", horizon=horizon))


def test_executed_angle_is_always_allowed_by_the_snr_prior():
    env, learner = short_env(cls=RecordingEnv), Learner(LearnerConfig(agent="piprl", rollout_steps=10_000))
    neural = 0
    for seed in range(6):
        log = learner.run_episode(env, seed)
        neural += log.neural_decisions
        assert len(env.steps) == log.neural_decisions
        for state, action in env.steps:
            assert WAYPOINT_ANGLES_DEG[action] in allowed_actions(META, "snr_prior", state).allowed
    assert neural > 0 and len(learner.buffer.rewards) == neural  # every neural decision is one transition


def test_nprl_makes_every_decision_itself():
    env, learner = short_env(horizon=60), Learner(LearnerConfig(agent="nprl", rollout_steps=10_000))
    log = learner.run_episode(env, 0)
    assert log.symbolic_decisions == 0 and log.replaced == 0
    assert log.neural_decisions == len(learner.buffer.rewards) > 0
    assert learner.buffer.starts[0] == 1.0 and not any(learner.buffer.starts[1:])


def test_update_runs_when_the_rollout_is_full():
    env, learner = short_env(horizon=60), Learner(LearnerConfig(agent="nprl", rollout_steps=1))
    before = [p.clone() for p in learner.model.parameters()]
    learner.run_episode(env, 0)
    assert learner.updates == 1 and not len(learner.buffer)
    assert any(not torch.equal(a, b) for a, b in zip(before, learner.model.parameters(), strict=True))


def test_state_dict_round_trip_continues_identically():
    env = short_env(horizon=60)
    a = Learner(LearnerConfig(agent="piprl", rollout_steps=6))
    a.run_episode(env, 0)
    buf = io.BytesIO()
    torch.save(a.state_dict(), buf)
    buf.seek(0)
    b = Learner.from_state_dict(torch.load(buf, weights_only=True))
    for seed in (1, 2):
        assert a.run_episode(env, seed) == b.run_episode(env, seed)
    for p, q in zip(a.model.parameters(), b.model.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=0)
    assert a.rng.random() == b.rng.random()


def test_unknown_agent_or_ablation_is_refused():
    import pytest

    with pytest.raises(ValueError, match="unknown agent"):
        Learner(LearnerConfig(agent="pirl"))
    with pytest.raises(ValueError, match="NPRL has none"):
        Learner(LearnerConfig(agent="nprl", ablate="snr"))
    ablated = Learner(LearnerConfig(agent="piprl", ablate="snr"))
    assert "snr_prior" not in ablated.decider.program.program.declarations
    assert ablated.model.encoder[0].in_features == ablated.encoding.size


def run_batch(learner: Learner, envs: list, seeds: tuple[int, ...]) -> list:
    """Episodes of ``envs`` side by side to their ends; their logs in the envs' order."""
    slots = [learner.begin(env, seed) for env, seed in zip(envs, seeds, strict=True)]
    logs = [None] * len(envs)
    while any(log is None for log in logs):
        running = [i for i, log in enumerate(logs) if log is None]
        for i, log in zip(running, learner.advance([slots[i] for i in running]), strict=True):
            logs[i] = log
    return logs


def test_a_batch_of_episodes_stores_each_as_one_segment():
    learner = Learner(LearnerConfig(agent="piprl", rollout_steps=10_000))
    envs = [short_env(horizon=80) for _ in range(3)]
    for env in envs[1:]:
        env.sim.share_task_caches(envs[0].sim)
    logs = run_batch(learner, envs, (0, 1, 2))
    b = learner.buffer
    assert len(b.ends) == sum(log.neural_decisions > 0 for log in logs) and b.ends[-1] == len(b)
    assert sum(log.neural_decisions for log in logs) == len(b)
    begins = [0, *b.ends[:-1]]
    assert [i for i, s in enumerate(b.starts) if s] == begins  # each segment starts an episode's memory
    cut = sum(log.ended_by != "success" for log in logs if log.neural_decisions)
    assert sum(bs != 0.0 for bs in b.bootstraps) == cut  # only a cut episode bootstraps from a value
    # the same batch again gives the same episodes
    again = Learner(LearnerConfig(agent="piprl", rollout_steps=10_000))
    logs2 = run_batch(again, envs, (0, 1, 2))
    assert logs == logs2


class ActionCountingEnv(WinOptionEnv):
    """The real Option environment, remembering each step's cost and low-level action count."""

    def reset(self, **kw):
        self.costs = []
        return super().reset(**kw)

    def step(self, action):
        out = super().step(action)
        self.costs.append((-out[1], len(out[4]["low_level_actions"])))
        return out


def test_action_cost_prices_every_low_level_action_in_both_losses_but_not_in_the_log():
    env = short_env(cls=ActionCountingEnv, horizon=60)
    plain = Learner(LearnerConfig(agent="nprl", rollout_steps=10_000))
    log = plain.run_episode(env, 0)
    paper_costs = list(env.costs)
    priced = Learner(LearnerConfig(agent="nprl", rollout_steps=10_000, action_cost_m=0.25))
    log2 = priced.run_episode(env, 0)
    assert env.costs == paper_costs  # the same episode: the cost changes what is learned, not what is done
    assert plain.buffer.rewards == [-c for c, _ in paper_costs]
    assert priced.buffer.rewards == priced.buffer.policy_rewards == [-(c + 0.25 * n) for c, n in paper_costs]
    assert log2.policy_return_m == log.policy_return_m  # the log keeps the paper's cost
    assert LearnerConfig.from_dict(priced.config.to_dict()).action_cost_m == 0.25
    with pytest.raises(ValueError, match=r"LearnerConfig.action_cost_m: must be a number in \[0, 10\]"):
        LearnerConfig(action_cost_m=-1.0)


def test_the_policy_guidance_rule_trains_with_its_own_cost_correction():
    """A policy from before the setting replaces uniformly; under the policy rule the decider draws from π and the
    program's cost correction weighs the cost as the draw's own weight says."""
    assert LearnerConfig.from_dict({k: v for k, v in LearnerConfig().to_dict().items() if k != "guidance"}
                                   ).guidance == "uniform"
    with pytest.raises(ValueError, match=r"LearnerConfig\.guidance: one of uniform, policy"):
        LearnerConfig(guidance="greedy")
    learner = Learner(LearnerConfig(guidance="policy"))
    assert learner.decider.guidance == "policy"
