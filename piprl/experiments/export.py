"""Copying what users need from a run folder (reports, ``episodes.csv``, ``training.json``, policies) to a folder to
commit: never checkpoints, TensorBoard logs, episode stores or locks."""

from __future__ import annotations

from pathlib import Path

from piprl.errors import BadValue


def export_results(out: Path, dest: Path, patterns: dict[str, tuple[str, ...]], kind: str) -> list[Path]:
    """Copy the files of run folder ``out`` that ``patterns`` names (glob of folders: file names or patterns) to
    ``dest``, keeping the layout; files of ``dest`` that the run no longer has are left alone. ``kind`` names the
    command whose folders these are, for the error when ``out`` is not one. Returns the files written."""
    import shutil
    from fnmatch import fnmatch

    out, dest = Path(out), Path(dest)
    if not (out / "config.json").exists():
        raise BadValue(f"{out} is not a {kind} folder (no config.json)")
    if dest.resolve() == out.resolve() or out.resolve() in dest.resolve().parents:
        raise BadValue(f"--export {dest} lies inside the run folder {out}; choose a folder outside it")
    written = []
    sources = [f for pattern, names in patterns.items() for f in sorted(out.glob(pattern))
               if any(fnmatch(f.name, n) for n in names)]
    for f in sources:
        target = dest / f.relative_to(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, target)
        written.append(target)
    return written
