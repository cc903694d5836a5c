"""``piprl tasks``: the WIN tasks, listed or generated."""

from __future__ import annotations

import argparse

from piprl.cli.args import maps, positive_int


def _tasks_generate(args: argparse.Namespace) -> int:
    from piprl.navigation.tasks import TaskGenerator, generate_tasks, save_tasks
    from piprl.radio.config import RadioConfig
    from piprl.world import parse_map_range

    radio, gen = RadioConfig(), TaskGenerator()
    maps = generate_tasks(parse_map_range(args.maps), radio, gen, processes=args.jobs)
    save_tasks(maps, args.out, radio, gen)
    print(f"wrote {args.out}")
    return 0


def _tasks_list(args: argparse.Namespace) -> int:
    from piprl.navigation.tasks import load_tasks
    from piprl.radio.classifier import CLASS_NAMES
    from piprl.world import parse_map_range

    maps = load_tasks(args.file)
    for e in parse_map_range(args.maps):
        m = maps[e.label]
        s = m.start
        print(f"{e.label} {e.scene}: start ({s.x_m:.2f}, {s.y_m:.2f}) m, heading {s.heading_deg:.0f}°")
        print(f"  {'task':<5}{'x (m)':>8}{'y (m)':>8}  {'link state':<10}{'geodesic (m)':>13}")
        for t in m.targets:
            print(f"  {t.id:<5}{t.x_m:>8.2f}{t.y_m:>8.2f}  {CLASS_NAMES[t.link_state]:<10}{t.geodesic_m:>13.2f}")
    return 0


def register(groups) -> None:
    tasks = groups.add_parser("tasks", help="the WIN tasks: start poses and targets").add_subparsers(
        dest="cmd", required=True)
    tl = tasks.add_parser("list", help="start pose and the 10 targets of bundled maps")
    tl.add_argument("maps", nargs="?", default="all", help="labels or names: A, Bowlus, P-U, all (default)")
    tl.add_argument("--file", help="task file (default: the shipped one)")
    tl.set_defaults(func=_tasks_list)
    tg = tasks.add_parser("generate", help="choose starts and targets by ray tracing (developers)")
    tg.add_argument("--maps", type=maps, default="all")
    tg.add_argument("--jobs", type=positive_int, default=2, help="maps generated in parallel")
    tg.add_argument("--out", required=True, help="task file to write")
    tg.set_defaults(func=_tasks_generate)
