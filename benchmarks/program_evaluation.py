"""Program evaluation speed: the meta-program's decisions per second, untraced (training) and traced (explain).

One decision is what the decider asks of the meta-program at a waypoint: ``main``'s outcomes, the ``snr_prior``
restriction, and the two effects (``cost_correction`` and ``link_state_prior``). The states are those of random
fast-mode episodes on task U1 (``--states``). The last line is JSON.

    python benchmarks/side_by_side.py --against 5083be5 -- benchmarks/program_evaluation.py
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from piprl.jobs import one_core
from piprl.navigation.envs import WinOptionEnv
from piprl.programs.program import load_bundled_program

try:
    from piprl.programs.evaluator import Evaluator
except ImportError:  # commits before the one evaluator (5083be5 and older), so side_by_side can run against them
    from piprl.programs.compiled import CompiledProgram

    from piprl.programs import runtime

    class Evaluator:  # the old two evaluators behind today's calls
        def __init__(self, program):
            self.program, self.compiled = program, CompiledProgram(program)

        def policy(self, name, state, trace=False):
            return runtime.evaluate_policy(self.program, name, state) if trace else \
                runtime.PolicyResult(self.compiled.policy(name, state), ())

        def allowed(self, name, state, trace=False):
            return runtime.allowed_actions(self.program, name, state) if trace else \
                runtime.RestrictionResult(self.compiled.allowed(name, state), ())

        def effects(self, names, state, trace=False):
            return runtime.apply_effects(self.program, names, state) if trace else self.compiled.effects(names, state)


def recorded_states(count: int) -> list[dict]:
    """Program states of random fast-mode episodes on U1, with a neural policy's probabilities beside them."""
    env = WinOptionEnv("U1", mode="fast")
    rng = np.random.default_rng(0)
    states: list[dict] = []
    seed = 0
    while len(states) < count:
        _, info = env.reset(seed=seed)
        seed += 1
        for _ in range(40):
            states.append({**info["program_state"], "neural_policy": rng.dirichlet(np.ones(36)),
                           "cost": float(rng.uniform(0, 5)), "angle": float(rng.choice(np.arange(-170, 190, 10))),
                           "replaced": bool(rng.random() < 0.5)})
            _, _, term, trunc, info = env.step((0, int(rng.integers(36))))
            if term or trunc or len(states) == count:
                break
    return states


def decisions_per_s(evaluator, states: list[dict], trace: bool) -> float:
    t0 = time.perf_counter()
    for s in states:
        evaluator.policy("main", s, trace=trace)
        evaluator.allowed("snr_prior", s, trace=trace)
        evaluator.effects(["cost_correction", "link_state_prior"], s, trace=trace)
    return len(states) / (time.perf_counter() - t0)


def run(repeats: int, count: int) -> dict:
    one_core()
    states = recorded_states(count)
    evaluator = Evaluator(load_bundled_program("meta.rlang"))
    for trace in (False, True):  # warm-up: a first pass runs a third slower, whichever comes first
        decisions_per_s(evaluator, states, trace)
    rates: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(repeats):  # alternating, so that the machine's drift falls on both alike
        for trace in (False, True):
            rates[trace].append(decisions_per_s(evaluator, states, trace))
    out: dict = {"states": len(states), "repeats": repeats}
    for trace, runs in rates.items():
        key = "traced" if trace else "untraced"
        out[f"{key}_decisions_per_s"] = round(statistics.median(runs))
        print(f"{key}: {statistics.median(runs):,.0f} meta-program decisions/s (median of {repeats}, "
              f"{len(states)} states of U1)")
    out["traced_over_untraced"] = round(out["untraced_decisions_per_s"] / out["traced_decisions_per_s"], 2)
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--states", type=int, default=300)
    args = ap.parse_args()
    print(json.dumps(run(args.repeats, args.states)))
