"""``piprl train``: the training protocol for PiPRL, its ablations and NPRL, resumable."""

from __future__ import annotations

import argparse
import shlex
import sys

from piprl.cli.args import (
    TASKS_HELP,
    add_settings_options,
    maps,
    minutes,
    positive_int,
    run_config_of,
    seed,
    whole_number,
)

# option -> (TrainConfig or LearnerConfig field); None means "not given", so --resume can keep the stored value
_OPTIONS = {"agent": "agent", "ablate": "ablate", "maps": "tasks", "tasks": "tasks_file",
            "max_episodes": "max_episodes", "min_episodes": "min_episodes", "rotation_tasks": "rotation_tasks",
            "rotation_max_episodes": "rotation_max_episodes", "mode": "mode", "horizon": "horizon", "seed": "seed",
            "num_envs": "num_envs", "encoding": "encoding"}


def _train(args: argparse.Namespace) -> int:
    from piprl.experiments.train import TrainConfig, Trainer, config_with, load_checkpoint
    from piprl.jobs import one_core

    one_core()
    if args.tasks is not None:
        from pathlib import Path

        args.tasks = str(Path(args.tasks).resolve())  # the run folder may be resumed from elsewhere
        if args.maps is None:
            from piprl.navigation.tasks import load_tasks

            args.maps = ",".join(load_tasks(args.tasks))
    given = {field: getattr(args, opt) for opt, field in _OPTIONS.items() if getattr(args, opt) is not None}
    if args.program is not None:  # read now: the run keeps the text, and a broken program stops it before it starts
        from piprl.agents.learner import read_program_files

        given["program"] = read_program_files(args.program)
    if args.config or args.settings:
        run, chosen = run_config_of(args)
        for key in ("mode", "horizon"):  # the file's, unless the flag gives it
            if key in chosen and key not in given:
                given[key] = getattr(run.sim, key)
        for section, values in (("train", run.train), ("learner", run.learner)):
            for key in chosen.get(section) or {}:  # what the file names, unless a flag gives it
                given.setdefault(key, getattr(values, key))
        given["sim"] = run.sim
    if args.resume:
        from pathlib import Path

        base = TrainConfig.from_dict(load_checkpoint(Path(args.out) / "checkpoint.pt")["train_config"])
    else:
        base = TrainConfig()
    config = config_with(base, **given)
    if config.mode == "full":
        from piprl.experiments.settings import check_classifier

        check_classifier(config.sim_config)
    command = "piprl train " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["train"] else ""
    trainer = Trainer(config, args.out, command=command, resume=args.resume)
    start = trainer.stage_index
    records = trainer.run(progress=not args.quiet, max_stages=args.max_tasks,
                          max_seconds=args.max_minutes * 60 if args.max_minutes else None)
    print(f"{'stage':>6} {'task':>5} {'kind':>8} {'episodes':>8} {'to solve':>8} {'seconds':>8}")
    for i, r in enumerate(records[start:], start):
        solved = str(r.criterion_episodes) if r.criterion_episodes is not None else "-"
        print(f"{i:>6} {r.task:>5} {r.kind:>8} {r.episodes:>8} {solved:>8} {r.seconds:>8.1f}")
    done = trainer.stage_index == len(trainer.stages)
    print(f"{trainer.stage_index}/{len(trainer.stages)} stages done; "
          + (f"policy in {trainer.out / 'policy.pt'}" if done else f"continue with: piprl train --out {args.out} "
             "--resume"))
    return 0


def _table(args: argparse.Namespace) -> int:
    from piprl.experiments.train import episodes_table

    print(episodes_table(args.runs))
    return 0


def register(groups) -> None:
    from piprl.agents.encoding import ENCODINGS
    from piprl.checks import MAX_ENVS, MAX_EPISODES, MAX_HORIZON

    r = groups.add_parser("train-table", help="episodes and seconds per task of training runs, side by side")
    r.add_argument("runs", nargs="+", help="run folders of `piprl train`")
    r.set_defaults(func=_table)
    t = groups.add_parser("train", help="train PiPRL (or an ablation, or NPRL) over the training tasks")
    t.add_argument("--agent", choices=["piprl", "nprl"], help="learner.agent: piprl (the default) or nprl")
    t.add_argument("--ablate", choices=["snr", "link-state"], help="PiPRL without one of its programs")
    t.add_argument("--program", metavar="FILE",
                   help="PiPRL guided by a meta-program of your own (a .rlang file declaring Policy main; its "
                        "imports beside it) instead of the paper's; the run keeps its text")
    t.add_argument("--maps", type=maps, help="maps, task ids and ranges of them (G5-G10) in training order (default "
                                             "A-O; with --tasks: all of its maps)")
    t.add_argument("--tasks", help=TASKS_HELP)
    t.add_argument("--out", required=True, help="run folder: checkpoint, policy, training.json, tensorboard/")
    t.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    t.add_argument("--max-episodes", type=whole_number(1, MAX_EPISODES),
                   help="most episodes per task (train.max_episodes)")
    t.add_argument("--min-episodes", type=whole_number(0, MAX_EPISODES),
                   help="no task ends before this many episodes, success criterion or not (train.min_episodes; 0: the "
                        "paper's protocol; equal to --max-episodes: every task trains exactly that long)")
    t.add_argument("--rotation-tasks", type=whole_number(0, 1000),
                   help="NPRL: earlier tasks revisited after each task (train.rotation_tasks)")
    t.add_argument("--rotation-max-episodes", type=whole_number(1, MAX_EPISODES),
                   help="NPRL: most episodes per revisit (train.rotation_max_episodes)")
    t.add_argument("--encoding", choices=list(ENCODINGS),
                   help="how the network reads the wireless features (learner.encoding; docs/api.md)")
    t.add_argument("--mode", choices=["fast", "full"],
                   help="environment fidelity (fast unless the settings name a mode)")
    t.add_argument("--horizon", type=whole_number(1, MAX_HORIZON),
                   help="most low-level actions per episode (the settings' horizon)")
    t.add_argument("--seed", type=seed, help="network and learner seed (learner.seed)")
    t.add_argument("--num-envs", type=whole_number(1, MAX_ENVS),
                   help="episodes run side by side, one batched forward per decision (train.num_envs)")
    t.add_argument("--max-tasks", type=positive_int, help="stop after this many stages (resume later)")
    t.add_argument("--max-minutes", type=minutes,
                   help="stop after this long, once the running episodes have ended (resume later)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    add_settings_options(t)
    t.set_defaults(func=_train)
