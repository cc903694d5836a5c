"""How much of a trained policy's NPL is its sampling: the same policy on the same episodes, once sampling π as every
evaluation does, once taking its most likely heading (π sharpened by a factor, 1000 by default, so the mode wins).

A diagnostic, not an evaluation protocol: the paper's agents sample. If the greedy policy is far better, the network
has put its mode on the right heading and spread its probability around it; if not, its mode is off too. Prints a
table and, last, a JSON line.

    python benchmarks/greedy_policy.py --checkpoint runs/train/policy.pt --classes 1 --repeats 3
    python benchmarks/greedy_policy.py      # the shipped NPRL on the LOS targets of P–U
"""

from __future__ import annotations

import argparse
import json

import numpy as np


class Sharpened:
    """A recurrent actor-critic whose logits are multiplied by ``factor`` (its values and memory unchanged)."""

    def __init__(self, model, factor: float):
        self.model, self.factor = model, factor

    def __call__(self, x, starts, hidden):
        logits, values, new_hidden = self.model(x, starts, hidden)
        return logits * self.factor, values, new_hidden

    def initial_state(self, batch: int):
        return self.model.initial_state(batch)


def _episodes(task_id: str, checkpoint: str, factor: float, seeds: list[int]) -> list[dict]:
    from piprl.agents.policy_agent import PolicyAgent
    from piprl.experiments.evaluate import run_episode
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv
    from piprl.navigation.simulator import SimConfig
    from piprl.navigation.tasks import task_by_id

    one_core()
    env = WinOptionEnv(task_by_id(task_id), config=SimConfig(mode="full"))
    agent = PolicyAgent(checkpoint)
    if factor != 1.0:
        agent.decider.model = Sharpened(agent.model, factor)
    return [{"task": task_id, "seed": s, "npl": (e := run_episode(env, agent, s)).npl, "success": e.success}
            for s in seeds]


def main() -> None:
    from concurrent.futures import ProcessPoolExecutor

    from piprl.experiments.stats import difference_interval, mean_interval, per_target_means
    from piprl.navigation.tasks import load_tasks, select_map_tasks

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", help="a policy.pt of piprl train, NPRL's or PiPRL's (default: the shipped NPRL)")
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--classes", default="1", help="link-state classes of the targets: 1 LOS, 2 1-NLOS, 3 2+-NLOS")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--factor", type=float, default=1000.0, help="logits multiplied by this for the greedy policy")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    if args.checkpoint is None:
        from piprl.agents.policy_agent import shipped_policy

        args.checkpoint = str(shipped_policy("nprl"))
    classes = {int(c) for c in args.classes.split(",")}
    tasks = [t.id for t in select_map_tasks(args.maps, load_tasks()) if t.target.link_state in classes]
    seeds = list(range(args.repeats))
    rows, means = {}, {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for name, factor in (("sampling π", 1.0), (f"greedy (logits × {args.factor:g})", args.factor)):
            episodes = [e for batch in pool.map(_episodes, tasks, [args.checkpoint] * len(tasks),
                                                [factor] * len(tasks), [seeds] * len(tasks)) for e in batch]
            by_task: dict[str, list[float]] = {}
            for e in episodes:
                by_task.setdefault(e["task"], []).append(e["npl"])
            means[name] = per_target_means(by_task)
            rows[name] = {"npl": str(mean_interval(means[name])),
                          "found": round(float(np.mean([e["success"] for e in episodes])), 3),
                          "episodes": len(episodes)}
    (sampled, greedy) = list(means)
    rows[greedy]["minus_sampling"] = str(difference_interval(means[greedy], means[sampled]))
    print(f"{args.checkpoint}: {len(tasks)} targets of {args.maps} (classes {args.classes}), {args.repeats} repeats, "
          "full mode")
    for name, r in rows.items():
        print(f"{name:<28}{r['npl']:>22}  {r['found']:.0%}  {r.get('minus_sampling', '')}")
    print(json.dumps({"checkpoint": args.checkpoint, "maps": args.maps, "classes": args.classes,
                      "repeats": args.repeats, "rows": rows}))


if __name__ == "__main__":
    main()
