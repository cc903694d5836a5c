"""``piprl config``: every setting (simulator, radio, learner, training, evaluation), with its default or as a file
resolves it."""

from __future__ import annotations

import argparse

from piprl.cli.args import add_settings_options, command_group, run_config_of


def _show(args: argparse.Namespace) -> int:
    from piprl.experiments.run_config import RunConfig
    from piprl.experiments.settings import leaves

    run = run_config_of(args)[0]
    print(run.yaml(comments=not args.plain), end="")
    if args.config or args.settings:
        held = dict(leaves(RunConfig().to_dict()))
        changed = [f"{k}={v}" for k, v in leaves(run.to_dict()) if held.get(k, object()) != v]
        print(f"# differs from the defaults: {', '.join(changed) if changed else 'nothing'}")
    return 0


def register(groups) -> None:
    c = command_group(groups, "config", "every setting: simulator, radio, learner, training, evaluation (for --config "
                                        "FILE)")
    s = c.add_parser("show", help="every setting with its default (or as --config/--set make it), as YAML; "
                                  "save it, edit it, pass it with --config")
    s.add_argument("--plain", action="store_true", help="no comments")
    add_settings_options(s)
    s.set_defaults(func=_show)
