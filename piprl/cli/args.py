"""Argument types for the command line: every value from outside is checked where it enters, with its option named."""

from __future__ import annotations

import argparse
import math

from piprl.checks import SEED_RANGE
from piprl.files import brief


def command_group(groups, name: str, help: str):
    """The subcommands of ``piprl NAME`` (``piprl radio build``, ``piprl tasks list``): one is required."""
    return groups.add_parser(name, help=help).add_subparsers(dest="cmd", required=True)


def whole_number(low: int, high: int):
    """An argument type: a whole number from ``low`` to ``high`` (each option's cap is in docs/limits.md)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {brief(text)}") from None
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"must be a whole number from {low:,} to {high:,}, got {brief(text)}")
        return v

    parse.__name__ = "whole number"
    return parse


def real_number(high: float):
    """An argument type: a finite number above 0 and at most ``high``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {brief(text)}") from None
        if not math.isfinite(v) or not 0 < v <= high:
            raise argparse.ArgumentTypeError(f"must be a number above 0 and at most {high:g}, got {brief(text)}")
        return v

    parse.__name__ = "number"
    return parse


positive_int = whole_number(1, 10_000_000)
nonnegative_int = whole_number(0, 10_000_000)
positive_float = real_number(1e9)
seed = whole_number(SEED_RANGE.low, SEED_RANGE.high)  # one rule for every seed: see docs/limits.md
repeats = whole_number(1, 10_000)  # episodes per target
jobs = whole_number(1, 256)  # worker processes
minutes = real_number(10_000_000)  # --max-minutes


def xy(text: str) -> tuple[float, float]:
    """``X,Y`` in metres, both finite."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X and Y must be finite numbers, got {text!r}")
    return x, y


TASKS_HELP = ("a task file of your own maps (piprl tasks generate), or a shipped task set by name: paper (A–U as the "
              "generator chose them under the default radio; under --config physical or quick, the set made in that "
              "world), wan (the same as paper), physical, quick, wan_relabelled and physical_relabelled (the quick "
              "world's A–U targets as the wan or physical world classes them) or unseen (the benchmark split)")


def maps(text: str) -> str:
    """A map list (``A-O``, ``P,Q``, ``all``) that names at least one map (checked against the maps later)."""
    if not any(part.strip() for part in text.split(",")):
        raise argparse.ArgumentTypeError(f"names no map: {brief(text)}")
    if len(text) > 10_000:
        raise argparse.ArgumentTypeError(f"a list of {len(text):,} characters; at most 10,000")
    return text


def pose(text: str):
    """``X,Y,HEADING``: metres and degrees, all finite."""
    from piprl.world.robot import Pose

    try:
        x, y, h = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,HEADING (metres, degrees), got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, h)):
        raise argparse.ArgumentTypeError(f"X, Y and HEADING must be finite numbers, got {text!r}")
    return Pose(x, y, h)


def box(text: str) -> tuple[float, float, float, float]:
    """``X0,Y0,X1,Y1`` in metres, all finite, a box of some area."""
    try:
        x0, y0, x1, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X0,Y0,X1,Y1 in metres, got {text!r}") from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x0 == x1 or y0 == y1:
        raise argparse.ArgumentTypeError(f"X0,Y0,X1,Y1 must be finite and span an area, got {text!r}")
    return x0, y0, x1, y1


def add_settings_options(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``: the simulator and radio settings (``piprl config show`` lists
    every one with its default)."""
    parser.add_argument("--config", metavar="FILE", help="settings: simulator, radio, learner, training, "
                                                         "evaluation (YAML; `piprl config show` prints them all)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="settings",
                        help="one setting, over --config: radio.max_depth=3, learner.ppo.learning_rate=1e-4, … "
                             "(repeatable)")


def settings_of(args: argparse.Namespace, classifier_exists: bool = True):
    """The simulator and radio settings ``--config`` and ``--set`` give (defaults for the rest), and the nested
    data given; the whole file is checked, its learner, training and evaluation sections too
    (``classifier_exists``: :func:`~piprl.experiments.settings.load_settings`)."""
    run, given = run_config_of(args, classifier_exists)
    return run.sim, given


def run_config_of(args: argparse.Namespace, classifier_exists: bool = True):
    """Every setting ``--config`` and ``--set`` give (:class:`~piprl.experiments.run_config.RunConfig`), and the
    nested data given."""
    from piprl.experiments.run_config import load_run_config

    return load_run_config(getattr(args, "config", None), getattr(args, "settings", []), classifier_exists)


def settings_command(args: argparse.Namespace) -> str:
    """``--config F --set K=V …`` as given, for the command line a report records."""
    import shlex

    parts = [f"--config {shlex.quote(str(args.config))}"] if args.config else []
    return " ".join(parts + [f"--set {shlex.quote(s)}" for s in args.settings])
