"""Which piprl wrote a result: its version, and the git commit of its source tree when it runs from a checkout."""

from __future__ import annotations

import json
import time
from pathlib import Path

from piprl.errors import BadValue
from piprl.files import read_json


def code_version() -> str:
    """piprl's version, and the git commit of its source tree when it runs from a checkout (``+dirty`` when
    tracked files under ``piprl/`` differ from it)."""
    import subprocess

    import piprl

    root = Path(piprl.__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD", "--", "piprl"],
                               capture_output=True, timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return f"piprl {piprl.__version__}"
    return f"piprl {piprl.__version__} at {head}" + ("+dirty" if dirty else "")


def hold_configuration(out: Path, config, what: str) -> None:
    """Stamp run folder ``out`` with ``config`` (``config.json``), or refuse when it holds a run of another one:
    a run continues only with the configuration it started with. ``config`` has ``to_dict`` and ``from_dict``;
    ``what`` names the run in the message (``a benchmark``)."""
    stamp = out / "config.json"
    if stamp.exists():
        held = type(config).from_dict(read_json(stamp))
        if held != config:
            diff = [k for k, v in config.to_dict().items() if held.to_dict()[k] != v]
            raise BadValue(f"{out} holds {what} with another configuration ({', '.join(diff)}); run it with the "
                           "same options, or choose another --out")
        return
    out.mkdir(parents=True, exist_ok=True)
    stamp.write_text(json.dumps(config.to_dict(), indent=1) + "\n")


def log_start(out: Path, max_minutes: float | None, left: list[str]) -> None:
    """One line of ``out/log.jsonl`` per start: when, which code, its time limit and what was left to do (a run
    may span several commits, and its report names each)."""
    with open(out / "log.jsonl", "a") as f:
        f.write(json.dumps({"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "code": code_version(),
                            "max_minutes": max_minutes, "left": left}) + "\n")
