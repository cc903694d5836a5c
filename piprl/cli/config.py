"""``piprl config``: the simulator and radio settings, printed with their defaults or as a file resolves them."""

from __future__ import annotations

import argparse

from piprl.cli.args import add_settings_options, settings_of


def _show(args: argparse.Namespace) -> int:
    from piprl.experiments.settings import changed_settings, settings_yaml

    config = settings_of(args)[0]
    print(settings_yaml(config, comments=not args.plain), end="")
    if args.config or args.settings:
        changed = changed_settings(config)
        print(f"# differs from the defaults: {', '.join(changed) if changed else 'nothing'}")
    return 0


def register(groups) -> None:
    c = groups.add_parser("config", help="the simulator and radio settings (for --config FILE)").add_subparsers(
        dest="cmd", required=True)
    s = c.add_parser("show", help="every setting with its default (or as --config/--set make it), as YAML; "
                                  "save it, edit it, pass it with --config")
    s.add_argument("--plain", action="store_true", help="no comments")
    add_settings_options(s)
    s.set_defaults(func=_show)
