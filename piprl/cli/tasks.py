"""``piprl tasks``: the WIN tasks of bundled maps or of a user's floor plans, listed or generated."""

from __future__ import annotations

import argparse
from pathlib import Path

from piprl.cli.args import TASKS_HELP, add_settings_options, command_group, jobs, pose, settings_of
from piprl.errors import BadValue


def _entries(specs: list[str], label: str | None):
    """Map entries from bundled labels/ranges and floor-plan files; a file's label is ``--label`` or its name."""
    from piprl.navigation.tasks import check_label, label_for
    from piprl.world import MapEntry, parse_map_range

    files = [s for s in specs if Path(s).is_file()]
    if label is not None and len(files) != 1:
        raise BadValue("--label names the tasks of one floor-plan file")
    out = []
    for s in specs:
        if Path(s).is_file():
            out.append(MapEntry(check_label(label or label_for(s)), str(Path(s).resolve()), "test"))
        else:
            out += parse_map_range(s)
    labels = [e.label for e in out]
    if len(set(labels)) != len(labels):
        raise BadValue(f"two maps share a label ({', '.join(labels)}); give one file with --label")
    return out


def _kept(out: Path, radio, gen) -> tuple[dict, dict[str, str]]:
    """What an earlier run of ``tasks generate`` saved in ``out`` (its maps by label, and the maps it left out with
    why), so the same command continues it; a file made with other settings is refused, never overwritten."""
    from dataclasses import asdict

    from piprl.files import read_json
    from piprl.navigation.tasks import load_tasks

    if not out.exists():
        return {}, {}
    doc = read_json(out)
    if (not isinstance(doc, dict) or "relabelled" in doc or doc.get("generator") != asdict(gen)
            or doc.get("radio_config") != radio.digest()):
        raise BadValue(f"{out} holds tasks made with other generator or radio settings (or relabelled ones), so "
                       "this run cannot continue it; give another --out, or delete the file to start over")
    return load_tasks(out), dict(doc.get("dropped") or {})


def _tasks_generate(args: argparse.Namespace) -> int:
    from piprl.navigation.task_generator import TaskGenerator, generate_tasks, save_tasks

    entries = _entries(args.maps or ["all"], args.label)
    radio, gen, out = settings_of(args)[0].radio, TaskGenerator(), Path(args.out)
    done, dropped = _kept(out, radio, gen)
    todo = [e for e in entries if e.label not in done and e.label not in dropped]
    if len(todo) < len(entries):
        print(f"{out}: {len(entries) - len(todo)} of these {len(entries)} maps are done from an earlier run; "
              f"generating the other {len(todo)} (delete the file to start over)")

    asked = [e.label for e in entries]

    def ordered() -> list:  # as one uninterrupted run would write them: the maps asked for, then the file's others
        labels = asked + [label for label in done if label not in asked]
        return [done[label] for label in labels if label in done]

    def save(label: str, m) -> None:  # after every map, so a stopped run loses only the maps in progress
        if not isinstance(m, str):
            done[label] = m
        if done:
            save_tasks(ordered(), out, radio, gen, dropped)

    generate_tasks(todo, radio, gen, Path(args.cache_dir) if args.cache_dir else None, processes=args.jobs,
                   start=args.start, dropped=dropped if args.keep_going else None, on_map=save)
    maps = ordered()
    if not maps:
        raise BadValue("no map holds a task set: " + "; ".join(f"{k}: {v}" for k, v in dropped.items()))
    save_tasks(maps, out, radio, gen, dropped)
    for m in maps:
        print(f"{m.label}: start ({m.start.x_m:.2f}, {m.start.y_m:.2f}) m, {len(m.targets)} targets "
              f"({', '.join(t.id for t in m.targets)})")
    for label, why in dropped.items():
        print(f"{label}: left out: {why}")
    print(f"wrote {out}; use it with --tasks {out} (piprl tasks list, demo, evaluate, train)")
    return 0


def _tasks_relabel(args: argparse.Namespace) -> int:
    from piprl.files import InputFileError, read_json
    from piprl.navigation.task_generator import TaskGenerator, relabel_tasks, save_tasks
    from piprl.navigation.tasks import load_tasks, select_maps, task_file
    from piprl.radio.classifier import CLASS_NAMES

    source = task_file(args.tasks)
    doc, radio = read_json(source), settings_of(args)[0].radio
    try:  # the settings the targets were chosen with, carried over as they are (checked before any tracing)
        gen = TaskGenerator(**doc.get("generator", {}))
    except TypeError as e:
        raise InputFileError(source, f"'generator' holds settings this piprl's task generator lacks ({e})") from None
    maps, changed = relabel_tasks(select_maps(args.maps, load_tasks(source)), radio,
                                  Path(args.cache_dir) if args.cache_dir else None)
    relabelled = {"from": source.name, "from_radio_config": doc.get("radio_config"), "changed": changed}
    save_tasks(maps, args.out, radio, gen, doc.get("dropped"), relabelled)
    for task_id, (before, after) in changed.items():
        print(f"{task_id}: {CLASS_NAMES[before]} -> {CLASS_NAMES[after]}"
              + (" (silent at the start: reports count it with the higher-order targets)" if after == 0 else ""))
    n = sum(len(m.targets) for m in maps)
    print(f"{len(changed)} of {n} targets changed class; wrote {args.out}; use it with --tasks {args.out}")
    return 0


def _tasks_list(args: argparse.Namespace) -> int:
    from piprl.navigation.tasks import load_tasks, select_maps
    from piprl.radio.classifier import CLASS_NAMES

    radio = settings_of(args)[0].radio if args.tasks is None else None  # no file given: the set of the radio's
    for m in select_maps(args.maps, load_tasks(args.tasks, radio)):
        s = m.start
        print(f"{m.label} {m.scene}: start ({s.x_m:.2f}, {s.y_m:.2f}) m, heading {s.heading_deg:.0f}°")
        print(f"  {'task':<12}{'x (m)':>8}{'y (m)':>8}  {'link state':<10}{'geodesic (m)':>13}")
        for t in m.targets:
            print(f"  {t.id:<12}{t.x_m:>8.2f}{t.y_m:>8.2f}  {CLASS_NAMES[t.link_state]:<10}{t.geodesic_m:>13.2f}")
    return 0


def register(groups) -> None:
    tasks = command_group(groups, "tasks", "the WIN tasks: start poses and targets")
    tl = tasks.add_parser("list", help="start pose and the 10 targets of maps of a task file")
    tl.add_argument("maps", nargs="?", default="all",
                    help="labels (or for bundled maps names and ranges: A, Bowlus, P-U), or all (default)")
    tl.add_argument("--tasks", "--file", dest="tasks", help=TASKS_HELP)
    add_settings_options(tl)
    tl.set_defaults(func=_tasks_list)
    tg = tasks.add_parser("generate", help="choose a start and 10 targets per map by ray tracing, into a task file")
    tg.add_argument("maps", nargs="*", help="floor-plan files (.out, .yaml, .json) or bundled maps (A-O, all)")
    tg.add_argument("--out", required=True, help="task file to write; saved after every map, and a run stopped "
                                                 "is continued by the same command (maps already in it are kept)")
    tg.add_argument("--label", help="the maps' label in task ids (one file; default: the file's name)")
    tg.add_argument("--start", type=pose, help="fix the start: X,Y in metres and a heading in degrees")
    tg.add_argument("--jobs", type=jobs, default=2, help="maps generated in parallel")
    tg.add_argument("--keep-going", action="store_true",
                    help="leave out a map that holds no task set (the file's 'dropped' says why) instead of stopping")
    tg.add_argument("--cache-dir", help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
    add_settings_options(tg)
    tg.set_defaults(func=_tasks_generate)
    tr = tasks.add_parser("relabel", help="the same starts and targets, each target's link state read again under "
                                         "other radio settings (another radio world), into a task file")
    tr.add_argument("maps", nargs="?", default="all", help="labels of the task file's maps, or all (default)")
    tr.add_argument("--tasks", "--file", dest="tasks", help=TASKS_HELP)
    tr.add_argument("--out", required=True, help="task file to write")
    tr.add_argument("--cache-dir", help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
    add_settings_options(tr)
    tr.set_defaults(func=_tasks_relabel)
