"""``piprl evaluate`` and ``piprl demo``: NPL tables over the tasks, and the main job's picture."""

from __future__ import annotations

import argparse
from pathlib import Path

from piprl.cli.args import maps, positive_int

AGENT_NAMES = ("piprl", "nprl", "wan", "wan-arrival", "vslam", "oracle")


def _evaluate(args: argparse.Namespace) -> int:
    from piprl.experiments.evaluate import evaluate, write_reports

    out = Path(args.out or f"runs/eval_{args.agent}_{args.mode}_{args.maps.replace(',', '')}")
    if out.exists() and not out.is_dir():  # find out now, not after every episode has run
        raise ValueError(f"--out {out} is a file; give a folder for the reports")
    out.mkdir(parents=True, exist_ok=True)
    episodes = evaluate(args.agent, args.maps, args.repeats, args.mode, args.seed, args.jobs,
                        Path(args.cache_dir) if args.cache_dir else None, args.checkpoint)
    keys = ("agent", "checkpoint", "maps", "repeats", "mode", "seed")
    given = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    config = {**{k: getattr(args, k) for k in keys}, "seeds": list(range(args.seed, args.seed + args.repeats)),
              "command": "piprl evaluate " + " ".join(f"--{k} {v}" for k, v in given.items())}
    paths = write_reports(episodes, out, config)
    print(paths["md"].read_text())
    ok = sum(e.success for e in episodes)
    print(f"{ok}/{len(episodes)} episodes succeeded; wrote {paths['md']}, {paths['csv']}, {paths['json']}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from piprl.experiments.demo import run_demo
    from piprl.radio.classifier import CLASS_NAMES

    ep, out = run_demo(args.task, args.agent, args.mode, args.seed, args.out,
                       Path(args.cache_dir) if args.cache_dir else None, args.checkpoint)
    print(f"{ep.task} ({CLASS_NAMES[ep.link_state]} from the start): {'found' if ep.success else 'not found'} "
          f"after {ep.actions} actions; fewest possible {ep.fewest_actions}; NPL {ep.npl:.2f} "
          f"({ep.seconds:.0f} s)")
    print(f"wrote {out}")
    return 0


def register(groups) -> None:
    e = groups.add_parser("evaluate", help="NPL of an agent on every target of some maps")
    e.add_argument("--agent", default="piprl", choices=AGENT_NAMES,
                   help="piprl, nprl (shipped policies or --checkpoint), wan, vslam or oracle (knows the target)")
    e.add_argument("--checkpoint", help="a policy.pt or checkpoint.pt from `piprl train` (piprl, nprl)")
    e.add_argument("--maps", type=maps, default="P-U")
    e.add_argument("--repeats", type=positive_int, default=20)
    e.add_argument("--mode", choices=["full", "fast"], default="full")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--jobs", type=positive_int, default=None, help="parallel processes (default: all cores)")
    e.add_argument("--out", help="report folder (default runs/eval_AGENT_MODE_MAPS)")
    e.set_defaults(func=_evaluate)
    d = groups.add_parser("demo", help="the main job: find a transmitter on a test map and draw it")
    d.add_argument("--task", default="R4", help="task id, A1 … U10 (default R4, first-order NLOS on Dunmor)")
    d.add_argument("--agent", default=None, choices=AGENT_NAMES,
                   help="piprl (default: the shipped policy), nprl, wan, vslam or oracle")
    d.add_argument("--checkpoint", help="a policy.pt or checkpoint.pt from `piprl train` (piprl, nprl)")
    d.add_argument("--mode", choices=["full", "fast"], default="full")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", default="demo.png")
    d.set_defaults(func=_demo)
    for p in (e, d):
        p.add_argument("--cache-dir", help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
