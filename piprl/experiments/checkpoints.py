"""Files a run must not lose: atomic writes whose every crash point leaves something readable, and the reader."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import torch

from piprl.files import InputFileError, clip, load_weights, write_atomically


def _siblings(path: Path) -> tuple[Path, Path]:
    """The new file while it is written (``.tmp``), and the one it replaced (``.prev``)."""
    return path.with_name(path.name + ".tmp"), path.with_name(path.stem + ".prev" + path.suffix)


def saved_copies(path: Path) -> list[Path]:
    """The files of ``path`` that exist: itself, its ``.tmp`` and its ``.prev`` (what a crash may leave)."""
    return [p for p in (path, *_siblings(path)) if p.exists()]


def atomic_save(obj, path: Path) -> None:
    """``torch.save`` so that a crash at any point leaves a readable file for :func:`load_latest`
    (:func:`piprl.files.write_atomically` keeping the previous copy)."""
    write_atomically(path, lambda f: torch.save(obj, f), keep_previous=True)


def load_latest(path: Path, check: Callable[[dict], None] = lambda ck: None) -> dict:
    """The newest readable of ``path``, its ``.tmp`` (a save interrupted between its renames) and its ``.prev``.

    Files load with ``torch.load(weights_only=True)``: tensors and plain values only, never code. ``check``
    raises on content that loads but is not what the caller needs; such a file counts as unreadable. Falling
    back warns once, naming what was wrong with the newer file.

    Raises:
        InputFileError: none of the three is readable (each one's problem is in the message).
    """
    tmp, prev = _siblings(path)
    problems = []
    for p in (path, tmp, prev):
        if not p.exists():
            problems.append(f"{p.name}: missing")
            continue
        try:
            ck = load_weights(p, "training checkpoint")
            if not isinstance(ck, dict):
                raise ValueError(f"holds a {type(ck).__name__}, not a checkpoint")
            check(ck)
        except Exception as e:  # any unreadable or unusable file: the next older one may do
            problems.append(f"{p.name}: {clip(str(e).removeprefix(str(p) + ': '), 160)}")
            continue
        if p != path:
            warnings.warn(f"{path} is not readable ({'; '.join(problems)}); resuming from {p.name}", stacklevel=2)
        return ck
    raise InputFileError(path, f"no readable checkpoint ({'; '.join(problems)})")
