"""Can the recurrent actor-critic learn what the physics says? PPO on the LOS tasks of A–O alone, per encoding.

In line of sight the strongest path's angle of arrival is the way home, so a network trained by PPO (NPRL: no
program) on the LOS tasks of the training maps should learn to head along it. For every variant named (an
encoding, a reward scale, the order of the tasks, which log-probability exploring samples carry), this trains
NPRL in fast mode on the 45 LOS tasks of A–O (``--episodes`` per task, in the protocol's order or drawn at
random), then evaluates
the policy on the 18 LOS targets of P–U in full mode beside reverse AoA (PiPRL's meta-program, which hands LOS
to reverse AoA) and the known-target oracle, on the same seeds. The run folder keeps every training and
evaluation, so a stopped run continues. Prints a table and, last, a JSON line. ``--config`` names the settings
(a file, or a radio world: ``results/representation_check`` ran in the quick world, the default radio then).

    python benchmarks/representation_check.py --config quick --variants trig-world deg-scaled:scale=0.05 --repeats 3
    python benchmarks/representation_check.py --variants trig-world:order=interleaved:behaviour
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


def learner_config(variant: str, seed: int):
    """A variant ``ENCODING[:scale=S][:order=interleaved][:behaviour][:turn][:actions=M][:to-wall|:fixed-waypoint]
    [:init=POLICY]`` as its learner configuration, order and starting weights (``turn``:
    ``LearnerConfig.turn_world``; ``actions``: ``LearnerConfig.action_cost_m``, metres of cost per low-level action;
    ``to-wall`` and ``fixed-waypoint``: ``LearnerConfig.waypoint_to_wall`` on, the default, or off, the 2.5 m
    waypoint of the learner before it; ``init``: PPO starts from that policy's network, for example one
    ``benchmarks/imitation_check.py`` cloned from reverse AoA, instead of a fresh one)."""
    from dataclasses import replace

    from piprl.agents.learner import LearnerConfig

    encoding, *options = variant.split(":")
    learner, order, init = LearnerConfig(agent="nprl", encoding=encoding, seed=seed), "protocol", None
    for option in options:
        key, _, value = option.partition("=")
        if key == "scale":
            learner = replace(learner, ppo=replace(learner.ppo, reward_scale=float(value)))
        elif key == "behaviour":
            learner = replace(learner, ppo=replace(learner.ppo, behaviour_logprob=True))
        elif key == "turn":
            learner = replace(learner, turn_world=True)
        elif key == "actions":
            learner = replace(learner, action_cost_m=float(value))
        elif key in ("to-wall", "fixed-waypoint") and not value:
            learner = replace(learner, waypoint_to_wall=key == "to-wall")
        elif key == "init" and value:
            init = Path(value)
        elif key == "order" and value in ("protocol", "interleaved"):
            order = value
        else:
            raise SystemExit(f"variant {variant!r}: unknown option {option!r}")
    return learner, order, init


def _start_from(learner, init: Path | None) -> None:
    """Put a policy's network into a fresh learner (same encoding and size, or the policy is refused)."""
    if init is None:
        return
    from piprl.agents.policy_agent import load_policy

    model, config, _ = load_policy(init)
    if config.encoding != learner.config.encoding:
        raise SystemExit(f"{init} reads {config.encoding}, the variant {learner.config.encoding}")
    learner.model.load_state_dict(model.state_dict())


def train(variant: str, episodes: int, seed: int, out: Path, sim=None) -> Path:
    """NPRL on the LOS tasks of A–O; its policy. In the protocol's order every task gets ``episodes`` episodes in
    turn (resumed if ``out`` holds the run); interleaved, each of ``episodes × 45`` episodes draws a task at
    random (seeded), four side by side."""
    from piprl.experiments.train import TrainConfig, Trainer

    learner, order, init = learner_config(variant, seed)
    config = TrainConfig(learner=learner, tasks=los_tasks(TRAIN_MAPS), max_episodes=episodes,
                         min_episodes=episodes, rotation_tasks=0, sim=sim)
    done = out / "policy.json"
    if done.exists() and json.loads(done.read_text()).get("complete"):
        return out / "policy.pt"
    if order == "protocol":
        resume = (out / "checkpoint.pt").exists()
        trainer = Trainer(config, out, command=f"representation check ({variant})", resume=resume)
        if not resume:  # a resumed run holds its own weights
            _start_from(trainer.learner, init)
        trainer.run(progress=True)
    else:
        from piprl.experiments.train import select_tasks

        _train_interleaved(config, episodes * len(select_tasks(config.tasks)), seed, out, variant, init)
    return out / "policy.pt"


def _train_interleaved(config, total: int, seed: int, out: Path, variant: str, init: Path | None) -> None:
    from tqdm import tqdm

    from piprl.agents.learner import Learner
    from piprl.agents.policy_agent import POLICY_FORMAT
    from piprl.experiments.checkpoints import atomic_save
    from piprl.experiments.train import select_tasks
    from piprl.files import write_text_atomically
    from piprl.navigation.envs import WinOptionEnv

    tasks, rng = select_tasks(config.tasks), np.random.default_rng([seed, 3])
    learner = Learner(config.learner)
    _start_from(learner, init)
    envs: list[dict] = [{} for _ in range(config.num_envs)]

    def begin(i: int):
        task = tasks[int(rng.integers(len(tasks)))]
        if task not in envs[i]:
            envs[i][task] = WinOptionEnv(task, config=config.sim_config)
        return learner.begin(envs[i][task], int(rng.integers(2**31)))

    slots, ended = [begin(i) for i in range(config.num_envs)], 0
    with tqdm(total=total, unit="episode", desc=f"train {variant}") as bar:
        while ended < total:
            for i, log in enumerate(learner.advance(slots)):
                if log is not None:
                    ended += 1
                    bar.update(1)
                    slots[i] = begin(i)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"format": POLICY_FORMAT, "command": f"representation check ({variant})", "config": config.to_dict(),
            "episodes": ended, "stages_done": 1, "stages": 1, "complete": True}
    atomic_save({**meta, "model": learner.model.state_dict()}, out / "policy.pt")
    write_text_atomically(out / "policy.json", json.dumps(meta, indent=1))


def evaluate_los(agent: str, checkpoint: Path | None, repeats: int, out: Path, jobs: int, oracle=None,
                 sim=None) -> list:
    from piprl.experiments.evaluate import evaluate, evaluation_folder

    store = evaluation_folder(out, agent, "full", checkpoint, sim)
    return evaluate(agent, los_tasks(TEST_MAPS), repeats=repeats, mode="full", checkpoint=checkpoint, store=store,
                    oracle=oracle, backend=Backend(workers=jobs), config=sim)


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


def run(variants: list[str], episodes: int, repeats: int, out: Path, seed: int = 0, jobs: int = 2, sim=None) -> dict:
    """Every variant trained and evaluated under ``sim`` (a ``SimConfig``; None: the defaults)."""
    oracle = evaluate_los("oracle", None, repeats, out / "eval" / "oracle", jobs, sim=sim)
    reverse_aoa = evaluate_los("piprl", None, repeats, out / "eval" / "piprl", jobs, oracle, sim)
    rows = {"oracle": summary(oracle), "reverse AoA (piprl)": summary(reverse_aoa)}
    for variant in variants:
        name = variant.replace(":", "_").replace("=", "").replace("/", "-")
        policy = train(variant, episodes, seed, out / "train" / name, sim)
        rows[f"nprl, {variant}"] = summary(evaluate_los("nprl", policy, repeats, out / "eval" / f"nprl-{name}", jobs,
                                                        oracle, sim), reverse_aoa)
    return {"train": f"NPRL on {los_tasks(TRAIN_MAPS)}, fast mode, {episodes} episodes per task, seed {seed}",
            "test": f"LOS targets of P-U, full mode, {repeats} repeats", "rows": rows}


def main() -> None:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--variants", nargs="+", default=["trig-world", "deg-scaled"],
                   help="ENCODING[:scale=S][:order=interleaved][:behaviour][:turn][:actions=M]"
                        "[:to-wall|:fixed-waypoint][:init=POLICY] "
                        "(the learner's defaults otherwise)")
    p.add_argument("--episodes", type=int, default=100, help="training episodes per LOS task")
    p.add_argument("--repeats", type=int, default=3, help="evaluation repeats per LOS test target")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("runs/representation_check"))
    p.add_argument("--config", help="settings: a file or a radio world (quick, physical, wan; default: the defaults)")
    args = p.parse_args()
    from piprl.experiments.settings import load_settings

    sim = load_settings(args.config)[0] if args.config else None
    result = run(args.variants, args.episodes, args.repeats, args.out, args.seed, args.jobs, sim)
    print(f"{result['train']}; tested on {result['test']}")
    print(f"{'agent':<44} {'LOS NPL [95 %]':>20} {'found':>6}  minus reverse AoA")
    for name, r in result["rows"].items():
        print(f"{name:<44} {r['npl']:>20} {r['found']:>6.0%}  {r.get('minus_reverse_aoa', '')}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
