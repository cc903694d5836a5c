"""``piprl program``: check programs, explain their decisions on a state, copy the paper's out to edit."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from piprl.cli.args import command_group
from piprl.errors import BadValue
from piprl.files import read_json


def _check(args: argparse.Namespace) -> int:
    from piprl.programs.errors import ProgramError
    from piprl.programs.program import KIND_TITLES, load_program

    failed = 0
    for f in args.files:
        try:
            program = load_program(f)
        except ProgramError as e:
            print(e, file=sys.stderr)  # a compiler's errors: the report of what passed stays on stdout
            failed += 1
            continue
        counts = {}
        for d in program.declarations.values():
            counts[KIND_TITLES[d.kind]] = counts.get(KIND_TITLES[d.kind], 0) + 1
        summary = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
        print(f"{f}: ok ({summary}; {len(program.files)} file(s))")
    return 1 if failed else 0


def _explain(args: argparse.Namespace) -> int:
    from piprl.programs.evaluator import allowed_actions, apply_effects, evaluate_policy
    from piprl.programs.program import load_program
    from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG

    program = load_program(args.file)
    state = read_json(args.state, max_bytes=16 * 1024 * 1024)
    if not isinstance(state, dict):
        raise BadValue(f"{args.state}: the state must be a JSON object of name: value")
    state.setdefault("Pi", WAYPOINT_ANGLES_DEG)  # values are checked as the program reads them
    if not program.declarations:
        raise BadValue(f"{args.file} declares nothing to explain (it holds no declaration)")
    name = args.name or ("main" if "main" in program.declarations else next(iter(program.declarations)))
    decl = program.get(name)
    if decl.kind in ("policy", "option"):
        result = evaluate_policy(program, name, state)
        trace = result.trace
        outcome = ("no action" if result.no_action else "\n".join(
            f"  {o.probability:.3f}  {o.kind} {o.name}" + (f" = {o.value}" if o.value is not None else "")
            + "".join(f"  {k} = {np.round(v, 3).tolist() if isinstance(v, np.ndarray) else v}"
                      for k, v in o.bindings.items())
            + (f"  restricted by {o.restriction}" if o.restriction else "")
            + (f"  affected by {', '.join(o.effects)}" if o.effects else "") for o in result.outcomes))
    elif decl.kind == "restriction":
        result = allowed_actions(program, name, state)
        trace, outcome = result.trace, f"  allowed angles: {result.allowed.tolist()}"
    elif decl.kind == "effect":
        result = apply_effects(program, [name], state)
        trace = result.trace
        outcome = (f"  cost {result.cost}, reward {result.reward}, terminate {list(result.terminate)}, "
                   f"reset {result.reset}, predictions {result.predictions}")
    else:
        raise BadValue(f"{name} is a {decl.kind}; explain a Policy, Option, ActionRestriction or Effect")
    print(f"{decl.kind} {name} on {args.state}:")
    for entry in trace:
        print("  " + entry.render())
    print("result:")
    print(outcome)
    return 0


def _vocabulary(args: argparse.Namespace) -> int:
    from piprl.programs.builtins import BUILTIN_HELP
    from piprl.programs.vocabulary import WIN_VOCABULARY

    print("names the framework grounds:")
    for t in WIN_VOCABULARY.terms:
        print(f"  {t.name:<26}{'(policy) ' if t.kind == 'policy' else ''}{t.description}")
    print("functions:")
    for name, text in BUILTIN_HELP.items():
        print(f"  {name:<26}{text}")
    return 0


def _copy(args: argparse.Namespace) -> int:
    from importlib import resources
    from pathlib import Path

    folder = Path(args.folder)
    data = resources.files("piprl.programs") / "data"
    files = sorted((f for f in data.iterdir() if f.name.endswith(".rlang")), key=lambda f: f.name)
    taken = [f.name for f in files if (folder / f.name).exists()]
    if taken:  # a user's edits are never overwritten
        raise BadValue(f"{folder} already holds {', '.join(taken)}; copy into an empty or new folder")
    folder.mkdir(parents=True, exist_ok=True)
    for f in files:
        (folder / f.name).write_text(f.read_text(encoding="utf-8"), encoding="utf-8")
    print(f"copied the paper's {len(files)} programs to {folder}; edit them, check with `piprl program check "
          f"{folder / 'meta.rlang'}`, train with `piprl train --program {folder / 'meta.rlang'} --out …`")
    return 0


def register(groups) -> None:
    prog = command_group(groups, "program", "check and explain RLang programs")
    c = prog.add_parser("check", help="parse and ground programs; exit status 1 on any error")
    c.add_argument("files", nargs="+")
    c.set_defaults(func=_check)
    e = prog.add_parser("explain", help="evaluate a declaration on a state and print the trace")
    e.add_argument("file")
    e.add_argument("--state", required=True, help="JSON object of vocabulary names and values")
    e.add_argument("--name", help="declaration to evaluate (default: main)")
    e.set_defaults(func=_explain)
    prog.add_parser("vocabulary", help="list the names and functions programs can use").set_defaults(
        func=_vocabulary)
    k = prog.add_parser("copy", help="copy the paper's programs into a folder, to edit and train with")
    k.add_argument("folder")
    k.set_defaults(func=_copy)
