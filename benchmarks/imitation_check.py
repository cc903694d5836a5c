"""Can the network represent what the physics says, whatever PPO makes of it? Behaviour cloning of reverse AoA.

The representation check (``benchmarks/representation_check.py``) trains the recurrent actor-critic by PPO on the
LOS tasks of A–O and finds it short of reverse AoA on P–U. That mixes two questions: whether the network, reading
the features through its encoding, can hold the mapping "head along the strongest path's angle of arrival", and
whether PPO finds it. This benchmark asks the first alone. On the same 45 LOS tasks, in fast mode, a teacher walks
the robot: at each decision the heading among the 36 nearest the strongest AoA, or with probability ``--epsilon``
a random one (so the states are not only the teacher's own). The same network, with the same encoding and
initialisation, is then fitted to the teacher's headings by cross-entropy over whole episodes (the GRU sees them
as PPO's does), saved as an NPRL policy and evaluated as the representation check evaluates, on the 18 LOS targets
of P–U in full mode beside reverse AoA and the oracle. Prints a table and, last, a JSON line.

    python benchmarks/imitation_check.py --repeats 3
    python benchmarks/imitation_check.py --encodings trig-world deg-scaled --repeats 3 --jobs 1
    python benchmarks/imitation_check.py --waypoint-to-wall
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from representation_check import TEST_MAPS, TRAIN_MAPS, evaluate_los, los_tasks, summary


def teacher_heading(obs: np.ndarray) -> int | None:
    """The index of the heading nearest the strongest path's AoA (world frame), None when no path is heard."""
    from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
    from piprl.radio.features import AOA, MISSING_SNR_DB, PATH_SNR

    if obs[PATH_SNR][0] <= MISSING_SNR_DB:
        return None
    off = (WAYPOINT_ANGLES_DEG - obs[AOA][0] + 180.0) % 360.0 - 180.0
    return int(np.argmin(np.abs(off)))


def collect(encoding_name: str, episodes: int, epsilon: float, seed: int, to_wall: bool = False) -> list[dict]:
    """``episodes`` teacher-walked episodes per LOS task of A–O in fast mode: per episode the network's inputs
    ``(T, size)`` and the teacher's headings ``(T,)`` (-1 where no path was heard: no label there). ``to_wall``:
    every waypoint stops at the wall (``LearnerConfig.waypoint_to_wall``), as the cloned network's will."""
    from tqdm import tqdm

    from piprl.agents.encoding import encoding, headings_deg
    from piprl.experiments.train import select_tasks
    from piprl.navigation.envs import ANGLE, WinOptionEnv
    from piprl.navigation.simulator import SimConfig

    encode = encoding(encoding_name)
    rng, out = np.random.default_rng([seed, 5]), []
    tasks = select_tasks(los_tasks(TRAIN_MAPS))
    with tqdm(total=len(tasks) * episodes, unit="episode", desc=f"teacher ({encoding_name})") as bar:
        for task in tasks:
            env = WinOptionEnv(task, config=SimConfig(mode="fast"))
            for _ in range(episodes):
                obs, info = env.reset(seed=int(rng.integers(2**31)), options={"waypoint_to_wall": to_wall})
                inputs, labels, done = [], [], False
                while not done:
                    label = teacher_heading(obs)
                    inputs.append(encode(obs[None], headings_deg([info]))[0])
                    labels.append(-1 if label is None else label)
                    act = int(rng.integers(36)) if label is None or rng.random() < epsilon else label
                    obs, _, terminated, truncated, info = env.step((ANGLE, act))
                    done = terminated or truncated
                out.append({"inputs": np.array(inputs, dtype=np.float32), "labels": np.array(labels)})
                bar.update(1)
    return out


def fit(encoding_name: str, data: list[dict], epochs: int, seed: int, out: Path, to_wall: bool = False) -> Path:
    """NPRL's recurrent actor-critic (the learner's own, same size and initialisation as PPO's) fitted to the
    teacher's headings by cross-entropy, whole episodes 32 at a time; saved as a policy, whose path it returns."""
    import torch
    from tqdm import tqdm

    from piprl.agents.learner import Learner, LearnerConfig
    from piprl.agents.policy_agent import POLICY_FORMAT
    from piprl.experiments.checkpoints import atomic_save
    from piprl.experiments.train import TrainConfig

    config = TrainConfig(learner=LearnerConfig(agent="nprl", encoding=encoding_name, seed=seed,
                                               waypoint_to_wall=to_wall),
                         tasks=los_tasks(TRAIN_MAPS), rotation_tasks=0)
    model = Learner(config.learner).model
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    rng, losses = np.random.default_rng([seed, 6]), []
    for _ in tqdm(range(epochs), unit="epoch", desc=f"fit ({encoding_name})"):
        total = 0.0
        for batch in np.array_split(rng.permutation(len(data)), max(1, len(data) // 32)):
            eps = [data[i] for i in batch]
            steps = max(len(e["labels"]) for e in eps)
            x = torch.zeros(steps, len(eps), eps[0]["inputs"].shape[1])
            y = torch.full((steps, len(eps)), -1, dtype=torch.long)
            for b, e in enumerate(eps):
                x[:len(e["labels"]), b] = torch.as_tensor(e["inputs"])
                y[:len(e["labels"]), b] = torch.as_tensor(e["labels"])
            starts = torch.zeros(steps, len(eps))
            starts[0] = 1.0
            logits, _, _ = model(x, starts, model.initial_state(len(eps)))
            loss = torch.nn.functional.cross_entropy(logits.reshape(-1, logits.shape[-1]), y.reshape(-1),
                                                     ignore_index=-1)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(eps)
        losses.append(total / len(data))
    with torch.no_grad():  # how often the fitted network's mode is the teacher's heading, on its own data
        hits = labelled = 0
        for e in data:
            logits, _, _ = model(torch.as_tensor(e["inputs"])[:, None], torch.eye(len(e["labels"]), 1),
                                 model.initial_state(1))
            keep = e["labels"] >= 0
            hits += int((logits[:, 0].argmax(-1).numpy()[keep] == e["labels"][keep]).sum())
            labelled += int(keep.sum())
    out.mkdir(parents=True, exist_ok=True)
    meta = {"format": POLICY_FORMAT, "command": f"imitation check ({encoding_name})", "config": config.to_dict(),
            "episodes": len(data), "stages_done": 1, "stages": 1, "complete": True,
            "fit": {"epochs": epochs, "first_loss": losses[0], "last_loss": losses[-1],
                    "train_mode_agreement": hits / max(labelled, 1), "labelled_decisions": labelled}}
    atomic_save({**meta, "model": model.state_dict()}, out / "policy.pt")
    (out / "policy.json").write_text(json.dumps(meta, indent=1))
    return out / "policy.pt"


def run(encodings: list[str], episodes: int, epsilon: float, epochs: int, repeats: int, out: Path, seed: int,
        jobs: int, to_wall: bool = False) -> dict:
    oracle = evaluate_los("oracle", None, repeats, out / "eval" / "oracle", jobs)
    reverse_aoa = evaluate_los("piprl", None, repeats, out / "eval" / "piprl", jobs, oracle)
    rows = {"oracle": summary(oracle), "reverse AoA (piprl)": summary(reverse_aoa)}
    for name in encodings:
        label = name + ("-to-wall" if to_wall else "")
        folder = out / "train" / label
        if not (folder / "policy.pt").exists():
            fit(name, collect(name, episodes, epsilon, seed, to_wall), epochs, seed, folder, to_wall)
        fitted = json.loads((folder / "policy.json").read_text())["fit"]
        rows[f"nprl cloned, {label}"] = {
            **summary(evaluate_los("nprl", folder / "policy.pt", repeats, out / "eval" / f"nprl-{label}", jobs,
                                   oracle), reverse_aoa),
            "train_mode_agreement": round(fitted["train_mode_agreement"], 3)}
    return {"train": f"reverse AoA's headings on {los_tasks(TRAIN_MAPS)}, fast mode, {episodes} episodes per task, "
                     f"epsilon {epsilon}, {epochs} epochs, seed {seed}",
            "test": f"LOS targets of {'-'.join((TEST_MAPS[0], TEST_MAPS[-1]))}, full mode, {repeats} repeats",
            "rows": rows}


def main() -> None:
    import torch

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--encodings", nargs="+", default=["trig-world"], help="input encodings to clone with")
    p.add_argument("--episodes", type=int, default=40, help="teacher-walked episodes per LOS training task")
    p.add_argument("--epsilon", type=float, default=0.3, help="share of the teacher's decisions taken at random")
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--repeats", type=int, default=3, help="evaluation repeats per LOS test target")
    p.add_argument("--waypoint-to-wall", action="store_true",
                   help="teacher and network put their waypoints at the wall (LearnerConfig.waypoint_to_wall)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("runs/imitation_check"))
    args = p.parse_args()
    result = run(args.encodings, args.episodes, args.epsilon, args.epochs, args.repeats, args.out, args.seed,
                 args.jobs, args.waypoint_to_wall)
    print(f"{result['train']}; tested on {result['test']}")
    print(f"{'agent':<32} {'LOS NPL [95 %]':>20} {'found':>6}  {'minus reverse AoA':<22} mode = teacher's (train)")
    for name, r in result["rows"].items():
        agree = f"{r['train_mode_agreement']:.0%}" if "train_mode_agreement" in r else ""
        print(f"{name:<32} {r['npl']:>20} {r['found']:>6.0%}  {r.get('minus_reverse_aoa', ''):<22} {agree}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
