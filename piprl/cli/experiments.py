"""``piprl evaluate``, ``compare``, ``demo`` and ``reproduce``: NPL tables and their differences, the main job's
picture, the whole experiment."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from piprl.cli.args import (
    TASKS_HELP,
    add_settings_options,
    jobs,
    maps,
    minutes,
    pose,
    repeats,
    run_config_of,
    seed,
    settings_command,
    settings_of,
    whole_number,
    xy,
)
from piprl.errors import BadValue
from piprl.jobs import BACKENDS

AGENT_NAMES = ("piprl", "nprl", "wan", "wan-arrival", "vslam", "oracle")


def agent_name(text: str) -> str:
    """One of :data:`AGENT_NAMES`, or ``module:callable`` (imported when the agent is made)."""
    if text in AGENT_NAMES or (":" in text and all(text.partition(":")[::2])):
        return text
    raise argparse.ArgumentTypeError(f"unknown agent {text!r}; choose one of {', '.join(AGENT_NAMES)}, or give "
                                     "module:callable for your own")


def _settings(args: argparse.Namespace):
    """``--config``/``--set`` with ``--mode`` over them: the one simulator configuration of the command."""
    from piprl.experiments.settings import check_classifier

    config = settings_of(args)[0]
    config = dataclasses.replace(config, mode=args.mode) if args.mode else config
    if config.mode == "full":
        check_classifier(config)
    return config


def _evaluate(args: argparse.Namespace) -> int:
    from piprl.agents.registry import make_agent
    from piprl.experiments.evaluate import (
        check_seeds,
        evaluate,
        evaluation_folder,
        evaluation_stamp,
        write_reports,
    )
    from piprl.jobs import Backend
    from piprl.navigation.tasks import load_tasks, select_map_tasks

    protocol = run_config_of(args)[0].evaluate  # the file's evaluate section, unless an option gives it
    args.repeats = protocol.repeats if args.repeats is None else args.repeats
    args.seed = protocol.seed if args.seed is None else args.seed
    check_seeds(args.seed, args.repeats)
    make_agent(args.agent, args.checkpoint)  # a command that cannot run leaves no folder stamped as its own
    config = _settings(args)
    args.mode = config.mode
    args.maps = args.maps or ("all" if args.tasks else "P-U")
    # a --maps naming no task fails before any folder is stamped
    tasks = select_map_tasks(args.maps, load_tasks(args.tasks, config.radio))
    out = Path(args.out or f"runs/eval_{args.agent}_{args.mode}_{args.maps.replace(',', '')}")
    settings = evaluation_stamp(args.agent, args.mode, args.checkpoint, config)["settings"]
    backend = Backend(args.backend, args.jobs, args.address)
    oracle = None
    if args.oracle_from:
        from piprl.agents.baselines import OracleAgent
        from piprl.experiments.evaluate import read_episodes_csv, read_evaluation_stamp, read_store, task_fingerprints

        held = read_evaluation_stamp(Path(args.oracle_from))
        if held.get("agent") != "oracle" or held.get("mode") != args.mode:
            raise BadValue(f"--oracle-from {args.oracle_from} holds {held.get('agent')} episodes in "
                             f"{held.get('mode')} mode, not the oracle's in {args.mode} mode")
        held_read, read = ([c for c in changes if c.split("=", 1)[0] not in OracleAgent.ignores_settings]
                           for changes in (held["settings"], settings))
        if held_read != read:
            raise BadValue(f"--oracle-from {args.oracle_from} ran under other settings "
                             f"({', '.join(held['settings']) or 'the defaults'}; these: "
                             f"{', '.join(settings) or 'the defaults'})")
        held_dir = Path(args.oracle_from)
        # a committed results folder keeps only episodes.csv; a run folder has the episode store as well
        oracle = read_store(held_dir / "episodes.jsonl") if (held_dir / "episodes.jsonl").exists() \
            else read_episodes_csv(held_dir / "episodes.csv")
        task_fingerprints(held_dir, held, tasks, oracle)  # the oracle's episodes are of these targets
    store = evaluation_folder(out, args.agent, args.mode, args.checkpoint, config, tasks)  # refuses another's folder
    episodes = evaluate(args.agent, args.maps, args.repeats, None, args.seed, backend,
                        Path(args.cache_dir) if args.cache_dir else None, args.checkpoint, store=store,
                        oracle=oracle, tasks_file=args.tasks, config=config)
    keys = ("agent", "checkpoint", "tasks", "maps", "repeats", "mode", "seed")
    given = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    command = "piprl evaluate " + " ".join(f"--{k} {v}" for k, v in given.items())
    report = {**{k: getattr(args, k) for k in keys}, "seeds": list(range(args.seed, args.seed + args.repeats)),
              "settings": settings,
              "command": f"{command} {settings_command(args)}".strip()}
    paths = write_reports(episodes, out, report)
    print(paths["md"].read_text())
    ok = sum(e.success for e in episodes)
    print(f"{ok}/{len(episodes)} episodes succeeded; wrote {paths['md']}, {paths['csv']}, {paths['json']}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from piprl.experiments.demo import one_off_task, run_demo
    from piprl.radio.classifier import CLASS_NAMES

    cache = Path(args.cache_dir) if args.cache_dir else None
    task = None
    if args.map is not None or args.tx is not None or args.start is not None:
        if args.map is None or args.tx is None:
            raise BadValue("a one-off transmitter needs both --map FILE and --tx X,Y (--start is optional)")
        if args.task is not None or args.tasks is not None:
            raise BadValue("--map/--tx make their own task; leave out --task and --tasks")
        task = one_off_task(args.map, args.tx, args.start, args.seed, cache, settings_of(args)[0].radio)
    config = _settings(args)
    ep, out = run_demo(args.task or "R4", args.agent, None, args.seed, args.out, cache, args.checkpoint,
                       args.tasks, args.animate, task, config=config)
    print(f"{ep.task} ({CLASS_NAMES[ep.link_state]} from the start): {'found' if ep.success else 'not found'} "
          f"after {ep.actions} actions; fewest possible {ep.fewest_actions}; NPL {ep.npl:.2f} "
          f"({ep.seconds:.0f} s)")
    print(f"wrote {out}" + (f" and {args.animate}" if args.animate else ""))
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from piprl.experiments.reproduce import ReproduceConfig, export, reproduce
    from piprl.experiments.settings import SECTION_NAMES
    from piprl.jobs import Backend, one_core

    one_core()
    config = ReproduceConfig.quick() if args.quick else ReproduceConfig()
    config = dataclasses.replace(config, seeds=args.seeds)
    if args.config or args.settings:
        run, chosen = run_config_of(args)
        if "mode" in chosen or "horizon" in chosen:
            raise BadValue("piprl reproduce sets mode and horizon by its protocol; leave them out of --config "
                           "and --set")
        # what the file names of the learner, the training protocol and the evaluation goes into the reproduction
        train = dataclasses.replace(config.train, **{k: getattr(run.train, k) for k in chosen.get("train") or {}})
        learner = dataclasses.replace(train.learner, **{k: getattr(run.learner, k) for k in chosen.get("learner") or {}
                                                        if k not in ("agent", "ablate", "seed")})
        evaluate = {k: getattr(run.evaluate, k) for k in chosen.get("evaluate") or {}}
        sim = run.sim if any(k not in SECTION_NAMES for k in chosen) else config.sim  # sections alone: no settings
        config = dataclasses.replace(config, sim=sim, train=dataclasses.replace(train, learner=learner),
                                     **{"repeats": evaluate["repeats"]} if "repeats" in evaluate else {},
                                     **{"seed": evaluate["seed"]} if "seed" in evaluate else {})
    if args.tasks:
        config = dataclasses.replace(config, train=dataclasses.replace(config.train, tasks_file=args.tasks))
    out = Path(args.out or ("runs/reproduce_quick" if args.quick else "runs/reproduce"))
    t0 = time.monotonic()
    res = reproduce(config, out, Backend(args.backend, args.jobs, args.address), args.max_minutes)
    for o in res["orderings"]:
        print(f"{o['verdict']:>15}: {o['claim']}: {o['estimate']:.2f} [{o['low']:.2f}, {o['high']:.2f}]")
    if res["missing"]:
        print("not complete: " + "; ".join(res["missing"]))
        print(f"continue with: piprl reproduce --out {out}" + (" --quick" if args.quick else "")
              + (f" --seeds {args.seeds}" if args.seeds > 1 else "") + (f" --tasks {args.tasks}" if args.tasks else "")
              + (f" {settings_command(args)}" if args.config or args.settings else ""))
    print(f"wrote {out / 'report' / 'report.md'} ({(time.monotonic() - t0) / 60:.1f} min)")
    if args.export:
        written = export(out, Path(args.export))
        print(f"exported {len(written)} files to {args.export}" + (" (a partial run)" if res["missing"] else ""))
    return 0


def _benchmark(args: argparse.Namespace) -> int:
    from piprl.experiments.benchmark import AGENTS, BenchmarkConfig, export, run_benchmark
    from piprl.jobs import Backend, one_core

    one_core()
    sim = settings_of(args)[0] if args.config or args.settings else None
    if sim is not None and (sim.mode, sim.horizon) != (type(sim).mode, type(sim).horizon):
        raise BadValue("piprl benchmark sets the mode with --mode; leave mode and horizon out of --config and --set")
    agents = tuple(a.strip() for a in args.agents.split(",")) if args.agents else AGENTS
    config = BenchmarkConfig(tasks=args.tasks, maps=args.maps, reference_maps=args.reference_maps, agents=agents,
                             repeats=args.repeats, mode=args.mode, seed=args.seed,
                             replay_agent=args.replay_agent if args.replay_agent is not None else
                             ("piprl" if "piprl" in agents else agents[-1]), sim=sim)
    out = Path(args.out or f"runs/benchmark_{Path(args.tasks).name.split('.')[0]}")
    t0 = time.monotonic()
    res = run_benchmark(config, out, Backend(args.backend, args.jobs, args.address), args.max_minutes)
    for name, d in res["sets"].items():
        for o in d["orderings"]:
            print(f"{name:>9} {o['verdict']:>15}: {o['claim']}: {o['estimate']:.2f} [{o['low']:.2f}, "
                  f"{o['high']:.2f}], {o['n']} targets")
    if res["missing"]:
        print("not complete: " + ", ".join(res["missing"]))
        print("continue with the same command")
    print(f"wrote {out / 'report' / 'report.md'} and {out / 'report' / 'index.html'} "
          f"({(time.monotonic() - t0) / 60:.1f} min)")
    if args.export:
        written = export(out, Path(args.export))
        print(f"exported {len(written)} files to {args.export}" + (" (a partial run)" if res["missing"] else ""))
    return 0


def _compare(args: argparse.Namespace) -> int:
    import json

    from piprl.experiments.compare import compare, compare_lines

    result = compare(args.runs, args.reference, "oracle_npl" if args.over_oracle else "npl",
                     resamples=args.resamples)
    print("\n".join(compare_lines(result)))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


def _side_by_side(args: argparse.Namespace) -> int:
    from piprl.experiments.side_by_side import write_side_by_side

    path = write_side_by_side(args.runs, args.out, args.label)
    print(f"wrote {path} and {path.parent / 'index.html'}")
    return 0


def register(groups) -> None:
    from piprl.experiments.protocol import EvaluateConfig

    e = groups.add_parser("evaluate", help="NPL of an agent on every target of some maps")
    e.add_argument("--agent", default="piprl", type=agent_name,
                   help="piprl, nprl (shipped policies or --checkpoint), wan (as its code runs it), wan-arrival, "
                        "vslam, oracle (knows the target), or module:callable for your own agent or policy")
    e.add_argument("--checkpoint", help="a policy.pt or checkpoint.pt from `piprl train` (piprl, nprl)")
    e.add_argument("--maps", type=maps, help="maps, task ids or ranges of them in the task file (default P-U; with "
                                             "--tasks: all of its maps; G5-G7,U: tasks G5 to G7 and map U)")
    e.add_argument("--tasks", help=TASKS_HELP)
    e.add_argument("--repeats", type=repeats, help=f"episodes per target (default {EvaluateConfig.repeats})")
    e.add_argument("--mode", choices=["full", "fast"], help="simulator fidelity (default: the settings', full)")
    e.add_argument("--seed", type=seed, help=f"the first episode seed (default {EvaluateConfig.seed})")
    e.add_argument("--jobs", type=jobs, default=None, help="parallel processes (default: all cores)")
    e.add_argument("--backend", choices=BACKENDS, default="process",
                   help="where tasks run: local processes (default) or Ray (pip install -e '.[ray]')")
    e.add_argument("--address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    e.add_argument("--oracle-from", help="an evaluation folder of the oracle (same mode): reuse its episodes for "
                                         "the oracle-normalised NPL instead of running it again (its episodes.jsonl, "
                                         "or the episodes.csv of a committed one: results/reproduce/eval/oracle)")
    e.add_argument("--out", help="report folder (default runs/eval_AGENT_MODE_MAPS); episodes already in its "
                                 "episodes.jsonl are kept, so a stopped evaluation continues where it was")
    e.set_defaults(func=_evaluate)
    c = groups.add_parser("compare", help="an agent's evaluations, one per training run, against a reference's",
                          description="Per link-state class: each evaluation folder's mean NPL over the targets all "
                                      "of them hold, and agent - reference with a 95 % interval that resamples "
                                      "training runs, then targets (paired). 'lower' / 'higher' when the interval "
                                      "lies wholly below / above 0, 'not told apart' otherwise. Give the agent's "
                                      "folders first, then --reference and the reference's.")
    c.add_argument("runs", nargs="+", help="the agent's evaluation folders (piprl evaluate --out), one per training "
                                           "run")
    c.add_argument("--reference", nargs="+", required=True,
                   help="the reference's evaluation folders, one per training run (one for WAN, which trains nothing)")
    c.add_argument("--over-oracle", action="store_true",
                   help="compare the NPL over the known-target oracle's actions on the same target and seed")
    c.add_argument("--resamples", type=whole_number(1, 1_000_000), default=9999,
                   help="bootstrap resamples (default 9999)")
    c.add_argument("--json", metavar="FILE", help="also write the figures to FILE as JSON")
    c.set_defaults(func=_compare)

    d = groups.add_parser("demo", help="the main job: find a transmitter on a test map and draw it")
    d.add_argument("--task", help="task id, A1 … U10 (default R4, first-order NLOS on Dunmor); with --tasks one "
                                  "of that file's")
    d.add_argument("--tasks", help=TASKS_HELP)
    d.add_argument("--agent", default=None, type=agent_name,
                   help="piprl (default: the shipped policy), nprl, wan, vslam or oracle")
    d.add_argument("--checkpoint", help="a policy.pt or checkpoint.pt from `piprl train` (piprl, nprl)")
    d.add_argument("--mode", choices=["full", "fast"], help="simulator fidelity (default: the settings', full)")
    d.add_argument("--seed", type=seed, default=0)
    d.add_argument("--out", default="demo.png", help="PNG to write (default demo.png; .png is added when missing)")
    d.add_argument("--animate", metavar="GIF", help="also play the episode decision by decision into a GIF")
    d.add_argument("--map", help="a one-off transmitter instead of a task: a floor-plan file (or bundled map)")
    d.add_argument("--tx", type=xy, help="with --map: the transmitter X,Y in metres")
    d.add_argument("--start", type=pose, help="with --map: the robot's start X,Y,HEADING (default: drawn with "
                                              "--seed, 3 m or more along the floor from the transmitter)")
    d.set_defaults(func=_demo)
    for p in (e, d):
        p.add_argument("--cache-dir", help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
        add_settings_options(p)
    r = groups.add_parser("reproduce", help="the paper's experiment end to end: trainings, evaluations, report")
    r.add_argument("--out", help="run folder (default runs/reproduce, or runs/reproduce_quick); run the same "
                                 "command again to continue a stopped run")
    r.add_argument("--quick", action="store_true", help="a small subset end to end, in minutes (in the quick radio "
                                                        "world unless --config or --set give settings)")
    r.add_argument("--seeds", type=whole_number(1, 100), default=1,
                   help="training runs of each trained agent (seeds 0, 1, …; default 1): the orderings then resample "
                        "runs as well as targets")
    r.add_argument("--tasks", help=TASKS_HELP + "; its maps A–O train, P–U are evaluated")
    r.add_argument("--max-minutes", type=minutes, help="stop after this long (resume later)")
    r.add_argument("--jobs", type=jobs, default=None,
                   help="parallel processes, shared by the trainings and the evaluations (an agent's evaluation "
                        "starts once its training is done; default: all cores)")
    r.add_argument("--backend", choices=BACKENDS, default="process", help="local processes (default) or Ray")
    r.add_argument("--address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    r.add_argument("--export", metavar="DIR", help="then copy the results users need (training.json, policies, "
                                                   "npl.md, episodes.csv, the report; no checkpoints, logs or "
                                                   "episode stores) to DIR, e.g. results/reproduce")
    add_settings_options(r)
    r.set_defaults(func=_reproduce)
    s = groups.add_parser("side-by-side", help="reproductions side by side, one column each (e.g. one per radio "
                                               "world): orderings, NPL by class, and what the radio changes",
                          description="Reads each reproduction's report/results.json and writes report.md and "
                                      "index.html with a column per reproduction, named by its radio world. The "
                                      "last table pairs every agent's NPL by target against the first column.")
    s.add_argument("runs", nargs="+", help="run folders of `piprl reproduce --out`, or their --export folders")
    s.add_argument("--out", required=True, help="folder to write report.md and index.html into")
    s.add_argument("--label", action="append", help="a column's name, once per run in order (default: the run's "
                                                    "radio world, or default)")
    s.set_defaults(func=_side_by_side)
    b = groups.add_parser("benchmark", help="the shipped agents, zero-shot, on the unseen buildings, with P-U beside",
                          description="Evaluates the oracle, WAN, V-SLAM, PiPRL and NPRL (shipped policies) on a split "
                                      "of buildings none was trained or tested on, and on the paper's test maps the "
                                      "same way, then writes report/report.md and a browsable report/index.html "
                                      "with a page per target that plays an episode. Stop it at any time and run "
                                      "the same command again to continue.")
    b.add_argument("--tasks", default="unseen", help="the split: a shipped task set (unseen, the default) or a task "
                                                     "file of your own maps")
    b.add_argument("--maps", type=maps, default="all", help="which of the split's maps (default all)")
    b.add_argument("--reference-maps", default="P-U",
                   help="maps of the paper's task set evaluated beside it (default P-U; '' for none)")
    b.add_argument("--agents", help="comma-separated, the oracle first (default oracle,wan,vslam,piprl,nprl)")
    b.add_argument("--replay-agent", help="whose episode each target's page plays (default piprl; '' for none)")
    b.add_argument("--repeats", type=repeats, default=3, help="episodes per target (default 3)")
    b.add_argument("--mode", choices=["full", "fast"], default="full", help="simulator fidelity (default full)")
    b.add_argument("--seed", type=seed, default=0, help="the first episode seed (default 0)")
    b.add_argument("--out", help="run folder (default runs/benchmark_TASKS); run the same command again to continue")
    b.add_argument("--max-minutes", type=minutes, help="stop after this long (resume later)")
    b.add_argument("--export", metavar="DIR", help="then copy the results users need (the report, npl.md, "
                                                   "episodes.csv; no episode stores or replays) to DIR")
    b.add_argument("--jobs", type=jobs, default=None, help="parallel processes (default: all cores)")
    b.add_argument("--backend", choices=BACKENDS, default="process", help="local processes (default) or Ray")
    b.add_argument("--address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    add_settings_options(b)
    b.set_defaults(func=_benchmark)
