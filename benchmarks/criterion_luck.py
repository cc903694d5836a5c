"""What the training protocol's success criterion lets through: the protocol run with a network that never learns.

The paper's protocol ends a task once more than 6 of its last 10 episodes succeed. If a policy no better than
its starting point reaches the transmitter within the 1,000-action horizon often enough, a task can end before
anything is learned. This runs the protocol's task stages (no rotation) for an agent whose network is never
updated (``update_epochs=0``: the weights stay as initialised), on the same tasks, seeds and settings as
training, and puts each map's episodes to the criterion beside those of a real training run's
``training.json``. The run folder keeps a checkpoint, so a stopped run continues. The last line is JSON.

    python benchmarks/criterion_luck.py --config quick --against results/reproduce_quick/train/nprl/training.json
    python benchmarks/criterion_luck.py --config wan --against results/reproduce/train/nprl/training.json \
        --out runs/criterion_luck_wan
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np


def untrained(agent: str, encoding: str, maps: str, max_episodes: int, seed: int, out: Path,
              max_minutes: float | None, settings: str | None = None, overrides: tuple[str, ...] = ()
              ) -> tuple[list[dict], bool]:
    """The protocol's task stages with a network that never changes: every stage's record, and whether the run
    is complete. ``settings`` and ``overrides`` (``--config``, ``--set``) give the radio world and the learner's
    other settings, the waypoint rule among them."""
    from dataclasses import asdict

    from piprl.experiments.run_config import load_run_config
    from piprl.experiments.train import TrainConfig, Trainer

    run, _ = load_run_config(settings, overrides)
    learner = replace(run.learner, agent=agent, encoding=encoding, seed=seed,
                      ppo=replace(run.learner.ppo, update_epochs=0))
    config = TrainConfig(learner=learner, tasks=maps, max_episodes=max_episodes, rotation_tasks=0, sim=run.sim)
    trainer = Trainer(config, out, command="criterion luck (untrained network)",
                      resume=(out / "checkpoint.pt").exists())
    trainer.run(progress=True, max_seconds=max_minutes * 60 if max_minutes else None)
    return [asdict(r) for r in trainer.records], trainer.stage_index == len(trainer.stages)


def per_map(records: list[dict], cap: int) -> dict[str, dict]:
    """Per map: mean episodes to the criterion (a task that never met it counts ``cap``) and tasks that met it
    within ``cap`` episodes."""
    out: dict[str, dict] = {}
    for r in records:
        if r["kind"] != "task":
            continue
        label = r["task"].rstrip("0123456789")
        n = r["criterion_episodes"]
        row = out.setdefault(label, {"tasks": 0, "met": 0, "episodes": []})
        row["tasks"] += 1
        row["met"] += int(n is not None and n <= cap)
        row["episodes"].append(min(n, cap) if n is not None else cap)
    return {m: {"tasks": v["tasks"], "met": v["met"], "mean_episodes": round(float(np.mean(v["episodes"])), 1)}
            for m, v in out.items()}


def main() -> None:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", default="nprl", choices=("nprl", "piprl"))
    p.add_argument("--encoding", default="trig-world")
    p.add_argument("--maps", default="A-O")
    p.add_argument("--max-episodes", type=int, default=100,
                   help="most episodes per task (the protocol's cap is 1,000; the comparison caps both runs here)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--against", type=Path, help="a training run's training.json to put beside it")
    p.add_argument("--out", type=Path, default=Path("runs/criterion_luck"))
    p.add_argument("--max-minutes", type=float)
    p.add_argument("--config", help="settings: a radio world's name (wan, physical) or a YAML file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="one setting, over --config")
    args = p.parse_args()
    records, complete = untrained(args.agent, args.encoding, args.maps, args.max_episodes, args.seed,
                                  args.out / f"{args.agent}-{args.encoding}", args.max_minutes, args.config,
                                  tuple(args.set))
    cap = args.max_episodes
    rows = {"untrained": per_map(records, cap)}
    if args.against:
        rows["trained"] = per_map(json.loads(args.against.read_text())["records"], cap)
    print(f"{args.agent} ({args.encoding}), tasks of {args.maps}, episodes to the criterion capped at {cap}"
          + ("" if complete else " (run not complete: continue it with the same command)"))
    print(f"{'map':<4} " + " ".join(f"{k + ' met':>14} {k + ' episodes':>18}" for k in rows))
    for m in rows["untrained"]:
        print(f"{m:<4} " + " ".join(f"{r[m]['met']:>9}/{r[m]['tasks']:<4} {r[m]['mean_episodes']:>18}"
                                    for r in rows.values() if m in r))
    totals = {k: {"met": sum(v["met"] for v in r.values()), "tasks": sum(v["tasks"] for v in r.values())}
              for k, r in rows.items()}
    print("all  " + " ".join(f"{t['met']:>9}/{t['tasks']:<4}" + " " * 19 for t in totals.values()))
    print(json.dumps({"agent": args.agent, "encoding": args.encoding, "cap": cap, "complete": complete,
                      "per_map": rows, "totals": totals}))


if __name__ == "__main__":
    main()
