"""How often the link-state prior would end an episode, and whether "outage ranks worst" serves.

Runs PiPRL's decisions with an untrained network (ε-greedy, as training starts) and *without* the link-state
prior, over the first episodes of every training task in fast mode, and records each neural transition's
link-state estimates before and after. For every rule it counts the transitions that rule would have ended:

- ``outage worst`` (piprl's first reading): the rank rises (LOS 1 … 2+-NLOS 3, outage 4);
- ``outage ignored`` (piprl's since this measurement): a step into or out of outage never fires; otherwise
  the state rises;
- ``outage best``: outage ranks 0, so only LOS → NLOS and 1-NLOS → 2+-NLOS fire.

For steps into outage it also reports how often the robot was back at its earlier state (or better) within
three decisions: a prior that ends those episodes throws away searches that would have recovered.
Prints a table and, last, a JSON line.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np
import torch

from piprl.jobs import one_core

RULES = {"outage worst": lambda a, b: (4 if b == 0 else b) > (4 if a == 0 else a),
         "outage ignored": lambda a, b: a != 0 and b != 0 and b > a,
         "outage best": lambda a, b: b > a}


def transitions(maps: str, episodes: int, horizon: int, seed: int) -> list[list[int]]:
    """Per episode, the link-state estimate at each neural decision and after the last one."""
    from piprl.agents.decision import Decider
    from piprl.agents.encoding import DEFAULT_ENCODING, encoding
    from piprl.agents.learner import NUM_ANGLES
    from piprl.agents.ppo import RecurrentActorCritic
    from piprl.experiments.train import select_tasks
    from piprl.navigation.envs import WinOptionEnv
    from piprl.navigation.simulator import SimConfig
    from piprl.programs.program import load_bundled_program
    from piprl.radio.features import LINK_STATE

    torch.manual_seed(seed)
    model = RecurrentActorCritic(encoding(DEFAULT_ENCODING).size, NUM_ANGLES, 64)
    decider = Decider(model, encoding(DEFAULT_ENCODING), load_bundled_program("meta_no_link_state_prior.rlang"),
                      epsilon=0.1)
    rng = np.random.default_rng(seed)
    out = []
    for task in select_tasks(maps):
        env = WinOptionEnv(task, mode="fast", config=SimConfig(mode="fast", horizon=horizon))
        for e in range(episodes):
            obs, info = env.reset(seed=1000 * seed + e)
            hidden, start, states, done = model.initial_state(1), True, [], False
            while not done:
                (d,), hidden = decider.decide(obs[None], [info], np.array([start], dtype=np.float32), hidden, rng,
                                              explore=True)
                before = int(obs[LINK_STATE])
                obs, _, term, trunc, info = env.step(d.action)
                done = term or trunc
                if not d.symbolic:
                    start = False
                    states.append((before, int(obs[LINK_STATE])))
            out.append(states)
    return out


def summarise(episodes: list[list[tuple[int, int]]]) -> dict:
    pairs = [p for ep in episodes for p in ep]
    fired = {name: sum(rule(a, b) for a, b in pairs) for name, rule in RULES.items()}
    episodes_ended = {name: sum(any(rule(a, b) for a, b in ep) for ep in episodes if ep)
                      for name, rule in RULES.items()}
    into_outage = recovered = 0
    for ep in episodes:
        for i, (a, b) in enumerate(ep):
            if a != 0 and b == 0:
                into_outage += 1
                later = [y for _, y in ep[i + 1:i + 4]]
                recovered += any(y != 0 and y <= a for y in later)
    return {"neural_transitions": len(pairs), "episodes_with_neural_decisions": sum(1 for ep in episodes if ep),
            "fired": fired, "episodes_ended": episodes_ended, "steps_into_outage": into_outage,
            "into_outage_recovered_within_3": recovered, "pairs": {f"{a}->{b}": n for (a, b), n in
                                                                    sorted(Counter(pairs).items())}}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--maps", default="A-O")
    p.add_argument("--episodes", type=int, default=2, help="episodes per task")
    p.add_argument("--horizon", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    one_core()
    s = summarise(transitions(a.maps, a.episodes, a.horizon, a.seed))
    n = max(s["neural_transitions"], 1)
    print(f"{s['neural_transitions']} neural transitions in {s['episodes_with_neural_decisions']} episodes "
          f"({a.maps}, {a.episodes} per task, untrained policy)")
    for name in RULES:
        print(f"  {name:>15}: fires on {s['fired'][name]:5d} transitions ({s['fired'][name] / n:.1%}), "
              f"would end {s['episodes_ended'][name]} episodes")
    print(f"  steps into outage: {s['steps_into_outage']}, back at the earlier state or better within 3 "
          f"decisions: {s['into_outage_recovered_within_3']}")
    print(json.dumps(s))
