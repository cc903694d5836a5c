"""Can the recurrent actor-critic learn what the physics says? PPO on the LOS tasks of A–O alone, per encoding.

In line of sight the strongest path's angle of arrival is the way home, so a network trained by PPO (NPRL: no
program) on the LOS tasks of the training maps should learn to head along it. For every encoding named, this
trains NPRL in fast mode on the 45 LOS tasks of A–O, every task exactly ``--episodes`` episodes, then evaluates
the policy on the 18 LOS targets of P–U in full mode beside reverse AoA (PiPRL's meta-program, which hands LOS
to reverse AoA) and the known-target oracle, on the same seeds. The run folder keeps every training and
evaluation, so a stopped run continues. Prints a table and, last, a JSON line.

    python benchmarks/representation_check.py --encodings trig-world,deg-scaled --episodes 100 --repeats 3
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from piprl.experiments.stats import difference_interval, mean_interval, per_target_means
from piprl.jobs import Backend

TRAIN_MAPS, TEST_MAPS = "ABCDEFGHIJKLMNO", "PQRSTU"


def los_tasks(maps: str) -> str:
    """The LOS targets of every map (targets 1–3): ``"A1-A3,B1-B3,…"``."""
    return ",".join(f"{m}1-{m}3" for m in maps)


def train(encoding: str, episodes: int, seed: int, out: Path, reward_scale: float | None = None) -> Path:
    """NPRL on the LOS tasks of A–O, ``episodes`` per task (resumed if ``out`` holds the run); its policy.
    ``reward_scale`` replaces the learner's default."""
    from dataclasses import replace

    from piprl.agents.learner import LearnerConfig
    from piprl.experiments.train import TrainConfig, Trainer

    learner = LearnerConfig(agent="nprl", encoding=encoding, seed=seed)
    if reward_scale is not None:
        learner = replace(learner, ppo=replace(learner.ppo, reward_scale=reward_scale))
    config = TrainConfig(learner=learner,
                         tasks=los_tasks(TRAIN_MAPS), max_episodes=episodes, min_episodes=episodes,
                         rotation_tasks=0)
    done = out / "policy.json"
    if done.exists() and json.loads(done.read_text()).get("complete"):
        return out / "policy.pt"
    Trainer(config, out, command=f"representation check ({encoding})", resume=(out / "checkpoint.pt").exists()
            ).run(progress=True)
    return out / "policy.pt"


def evaluate_los(agent: str, checkpoint: Path | None, repeats: int, out: Path, jobs: int, oracle=None) -> list:
    from piprl.experiments.evaluate import evaluate, evaluation_folder

    store = evaluation_folder(out, agent, "full", checkpoint)
    return evaluate(agent, los_tasks(TEST_MAPS), repeats=repeats, mode="full", checkpoint=checkpoint, store=store,
                    oracle=oracle, backend=Backend(workers=jobs))


def npl_by_task(episodes: list) -> dict[str, float]:
    by_task: dict[str, list[float]] = {}
    for e in episodes:
        by_task.setdefault(e.task, []).append(e.npl)
    return per_target_means(by_task)


def summary(episodes: list, reference: list | None = None) -> dict:
    """Mean NPL over targets (each target's mean over its repeats) with its 95 % bootstrap interval over
    targets, the share of episodes that found the transmitter, and the paired difference from ``reference``."""
    means = npl_by_task(episodes)
    row = {"npl": str(mean_interval(means)), "found": round(float(np.mean([e.success for e in episodes])), 3),
           "episodes": len(episodes)}
    if reference is not None:
        row["minus_reverse_aoa"] = str(difference_interval(means, npl_by_task(reference)))
    return row


def run(encodings: list[str], episodes: int, repeats: int, out: Path, seed: int = 0, jobs: int = 2,
        reward_scales: list[float | None] = (None,)) -> dict:
    oracle = evaluate_los("oracle", None, repeats, out / "eval" / "oracle", jobs)
    reverse_aoa = evaluate_los("piprl", None, repeats, out / "eval" / "piprl", jobs, oracle)
    rows = {"oracle": summary(oracle), "reverse AoA (piprl)": summary(reverse_aoa)}
    for enc in encodings:
        for scale in reward_scales:
            name = enc + (f"-scale{scale:g}" if scale is not None else "")
            policy = train(enc, episodes, seed, out / "train" / name, scale)
            rows[f"nprl, {name}"] = summary(evaluate_los("nprl", policy, repeats, out / "eval" / f"nprl-{name}", jobs,
                                                         oracle), reverse_aoa)
    return {"train": f"NPRL on {los_tasks(TRAIN_MAPS)}, fast mode, {episodes} episodes per task, seed {seed}",
            "test": f"LOS targets of P-U, full mode, {repeats} repeats", "rows": rows}


def main() -> None:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--encodings", default="trig-world,deg-scaled")
    p.add_argument("--episodes", type=int, default=100, help="training episodes per LOS task")
    p.add_argument("--repeats", type=int, default=3, help="evaluation repeats per LOS test target")
    p.add_argument("--reward-scales", default="",
                   help="comma-separated reward scales to train each encoding with (default: the learner's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("runs/representation_check"))
    args = p.parse_args()
    scales = [float(v) for v in args.reward_scales.split(",") if v] or [None]
    result = run(args.encodings.split(","), args.episodes, args.repeats, args.out, args.seed, args.jobs, scales)
    print(f"{result['train']}; tested on {result['test']}")
    print(f"{'agent':<24} {'LOS NPL [95 %]':>20} {'found':>6}  minus reverse AoA")
    for name, r in result["rows"].items():
        print(f"{name:<24} {r['npl']:>20} {r['found']:>6.0%}  {r.get('minus_reverse_aoa', '')}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
