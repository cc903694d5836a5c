"""``piprl radio``: build and draw radio maps, train and report the link-state classifier."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from piprl.cli.args import (
    TASKS_HELP,
    add_settings_options,
    command_group,
    jobs,
    maps,
    minutes,
    seed,
    settings_command,
    settings_of,
    whole_number,
    xy,
)
from piprl.errors import BadValue
from piprl.jobs import BACKENDS


def _task_jobs(maps: str, tasks_file: str | None = None) -> dict[str, list[tuple[float, float]]]:
    from piprl.navigation.tasks import load_tasks, select_maps

    return {m.scene: [(t.x_m, t.y_m) for t in m.targets] for m in select_maps(maps, load_tasks(tasks_file))}


def _build(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from piprl.jobs import Backend
    from piprl.radio.batch import build_many, outage_by_scene
    from piprl.radio.cache import load_or_build, radio_map_path
    from piprl.radio.tracer import receiver_grid
    from piprl.world import load_scene

    config = settings_of(args)[0].radio
    cache = Path(args.cache_dir) if args.cache_dir else None
    if args.all_tasks:
        backend = Backend(args.backend, args.jobs, args.address)
        jobs = _task_jobs(args.maps, args.tasks)
        results = build_many(jobs, config, cache, backend, rebuild=args.rebuild,
                             max_seconds=args.max_minutes * 60 if args.max_minutes else None)
        left = sum(len(v) for v in jobs.values()) - len(results)
        if left:
            print(f"stopped after {args.max_minutes:g} minutes: {left} radio maps left to trace; the same command "
                  f"goes on where this one stopped (the maps made so far are cached)")
        if not results:
            return 0
        built = [r for r in results if not r.cached]
        if built:
            secs = sorted(r.seconds for r in built)
            print(f"built {len(built)} radio maps (median {secs[len(secs) // 2]:.1f} s each), "
                  f"{len(results) - len(built)} were cached")
        else:
            print(f"all {len(results)} radio maps were cached")
        per_map = outage_by_scene(results)
        worst = max(per_map, key=per_map.get)
        print(f"outage (receivers with no path above {config.outage_snr_db:g} dB), mean over each map's radio maps: "
              f"{100 * sum(per_map.values()) / len(per_map):.1f} % over {len(per_map)} maps, worst "
              f"{100 * per_map[worst]:.1f} % ({Path(worst).name})")
        return 0
    if not args.map or args.tx is None:
        raise BadValue("give MAP and --tx X,Y, or --all-tasks")
    plan = load_scene(args.map)
    with tqdm(total=len(receiver_grid(plan, config)), unit="rx", desc=plan.name) as bar:
        rm = load_or_build(plan, args.tx, config, cache, progress=bar.update, rebuild=args.rebuild)
    counts = [int((rm.link_state == c).sum()) for c in range(4)]
    print(f"{plan.name} tx ({args.tx[0]:.2f}, {args.tx[1]:.2f}): {len(rm.link_state)} receivers; "
          f"outage {counts[0]}, LOS {counts[1]}, 1-NLOS {counts[2]}, 2+-NLOS {counts[3]}")
    print(f"cached at {radio_map_path(plan, args.tx, config, cache)}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from piprl.radio.cache import load_or_build
    from piprl.radio.figures import save_radio_figure
    from piprl.world import load_scene

    plan = load_scene(args.map)
    rm = load_or_build(plan, args.tx, settings_of(args)[0].radio, Path(args.cache_dir) if args.cache_dir else None)
    out = save_radio_figure(plan, rm, args.out or f"{plan.slug}_radio.png")
    print(f"wrote {out}")
    return 0


def _classifier(args: argparse.Namespace) -> int:
    from piprl.radio.cache import load_or_build
    from piprl.radio.classifier import CLASS_NAMES, LinkStateClassifier, default_weights_path
    from piprl.radio.training import evaluate, fit, sample_estimates
    from piprl.world import load_scene

    sim = settings_of(args, classifier_exists=not args.train)[0]  # --train makes the classifier the settings name
    config = sim.radio
    cache = Path(args.cache_dir) if args.cache_dir else None

    def radio_maps(maps: str):
        return [load_or_build(load_scene(scene), tx, config, cache)
                for scene, txs in _task_jobs(maps, args.tasks).items() for tx in txs]

    # a bad file fails before any tracing; without --weights, the classifier the settings read link states with
    clf = None if args.train else LinkStateClassifier.load(args.weights or sim.classifier, config)
    test = sample_estimates(radio_maps(args.test_maps), args.per_map, seed=args.seed + 1, desc="test estimates")
    if args.train:
        train = sample_estimates(radio_maps(args.train_maps), args.per_map, seed=args.seed, desc="train estimates")
        tasks = f"--tasks {args.tasks} " if args.tasks else ""
        command = (f"piprl radio classifier --train {tasks}--train-maps {args.train_maps} --test-maps "
                   f"{args.test_maps} --per-map {args.per_map} --seed {args.seed} {settings_command(args)}")
        info = {"command": command.strip(),
                "radio_config": config.digest(), "seed": args.seed}
        clf = fit(train, test, args.seed, info)
        out = Path(args.out) if args.out else default_weights_path()
        out.parent.mkdir(parents=True, exist_ok=True)
        clf.save(out)
        print(f"wrote {out}")
    report = {**evaluate(clf, test, sim.link_state_bias), "link_state_bias": sim.link_state_bias}
    argmax = "" if sim.link_state_bias == 0 else \
        f" with link_state_bias {sim.link_state_bias:g} (the argmax: {evaluate(clf, test)['accuracy']:.3f})"
    print(f"link-state classifier on maps {args.test_maps}: accuracy {report['accuracy']:.3f}{argmax} "
          f"over {report['samples']} estimates (WAN: 0.896 on 20 unseen maps)")
    print("confusion (rows true, columns predicted):")
    print(f"{'':>9}" + "".join(f"{n:>9}" for n in CLASS_NAMES) + f"{'recall':>9}")
    for name, row in zip(CLASS_NAMES, report["confusion"], strict=True):
        r = report["recall"][name]
        print(f"{name:>9}" + "".join(f"{v:>9}" for v in row) + (f"{r:>9.2f}" if r is not None else f"{'-':>9}"))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


def _compare_wan(args: argparse.Namespace) -> int:
    from piprl.radio.wan_reference import bundled_wan_csv, compare_with_wan, report_markdown

    csv = Path(args.csv) if args.csv else bundled_wan_csv()
    cache = Path(args.cache_dir) if args.cache_dir else None
    result = compare_with_wan(csv, args.tx, cache, settings_of(args)[0].radio)
    print(report_markdown(result))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
        print(f"wrote {args.json}")
    return 0


def register(groups) -> None:
    radio = command_group(groups, "radio", "radio maps and the link-state classifier")
    b = radio.add_parser("build", help="ray-trace a radio map (cached on disk)")
    b.add_argument("map", nargs="?", help="bundled map label or name, or a floor-plan file")
    b.add_argument("--tx", type=xy, help="transmitter X,Y in metres")
    b.add_argument("--all-tasks", action="store_true", help="every target of the task file")
    b.add_argument("--maps", type=maps, default="all", help="with --all-tasks: which maps (A-O, P-U, all)")
    b.add_argument("--tasks", help=f"with --all-tasks: {TASKS_HELP}")
    b.add_argument("--jobs", type=jobs, default=2,
                   help="with --all-tasks: floor plans traced at once (processes, or Ray jobs)")
    b.add_argument("--backend", choices=BACKENDS, default="process",
                   help="with --all-tasks: local processes (default) or Ray (pip install -e '.[ray]')")
    b.add_argument("--address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    b.add_argument("--rebuild", action="store_true", help="trace again even if cached")
    b.add_argument("--max-minutes", type=minutes, help="with --all-tasks: begin no map after this long; the same "
                                                       "command later goes on (maps are cached as they finish)")
    b.set_defaults(func=_build)
    s = radio.add_parser("show", help="draw power, link state and AoA of a radio map")
    s.add_argument("map")
    s.add_argument("--tx", type=xy, required=True)
    s.add_argument("--out", help="PNG to write (default MAP_radio.png)")
    s.set_defaults(func=_show)
    c = radio.add_parser("classifier", help="report (or --train) the link-state classifier")
    c.add_argument("--report", action="store_true", help="print accuracy and confusion (the default)")
    c.add_argument("--train", action="store_true", help="retrain and write the weights first")
    c.add_argument("--train-maps", default="A-O", help="maps of the task file whose targets it trains on")
    c.add_argument("--test-maps", default="P-U", help="maps of the task file whose targets it is tested on")
    c.add_argument("--tasks", help=f"{TASKS_HELP}; or one made under other radio settings")
    c.add_argument("--per-map", type=whole_number(1, 100_000), default=500, help="estimates per radio map")
    c.add_argument("--seed", type=seed, default=0)
    c.add_argument("--weights", help="weights to report on (default: the settings' classifier, the shipped one of "
                                     "their radio world)")
    c.add_argument("--out", help="with --train: where to write (default: the package's weights)")
    c.add_argument("--json", help="also write the report as JSON")
    c.set_defaults(func=_classifier)
    w = radio.add_parser("compare-wan", help="our Bowlus radio map against WAN's reference CSV")
    w.add_argument("csv", nargs="?", help="WAN's Bowlus_Tx_3_beam_search.csv.gz (default: the copy piprl ships, "
                                          "piprl/radio/data/wan_bowlus/)")
    w.add_argument("--tx", type=xy, default=(7.3, -9.3), help="transmitter (WAN's Tx 3: 7.3,-9.3)")
    w.add_argument("--json", help="also write the figures as JSON")
    w.set_defaults(func=_compare_wan)
    for p in (b, s, c, w):
        p.add_argument("--cache-dir", help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
        add_settings_options(p)
