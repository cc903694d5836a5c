"""The PPO core learns: unguided recurrent PPO on CartPole-v1 (paper's hyperparameters, ε = 0, rewards × 0.05)."""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch

from piprl.agents.gym_ppo import train_on_gym
from piprl.agents.ppo import PPOConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=100_000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = PPOConfig(epsilon=0.0, reward_scale=0.05)
    for seed in args.seeds:
        t0 = time.perf_counter()
        eps = train_on_gym(gym.make("CartPole-v1"), cfg, args.steps, seed)
        means = [(s, np.mean([r for _, r in eps[max(0, i - 19):i + 1]])) for i, (s, _) in enumerate(eps)]
        first = next((s for s, m in means if m >= 475), None)
        print(f"seed {seed}: mean return of the last 20 episodes reached 475 at step {first}; final "
              f"{means[-1][1]:.0f}; {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
