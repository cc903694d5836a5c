"""Which piprl wrote a result: its version, and the git commit of its source tree when it runs from a checkout."""

from __future__ import annotations

from pathlib import Path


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
