"""Files in and out: reading what comes from outside (a size cap, regular files only, UTF-8, bounded JSON and YAML,
weights that run no code, the file named in every error) and writing so that no crash leaves half a file."""

from __future__ import annotations

import json
import os
import stat
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

from piprl.errors import BadValue

MAX_TEXT_BYTES = 64 * 1024 * 1024  # a map, task or state file larger than this is refused unread


class InputFileError(BadValue):
    """A file that cannot be read as what it claims to be; the message names the file (and line)."""

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        where = f"{path}:{line}" if line is not None else str(path)
        super().__init__(f"{where}: {message}")
        self.path, self.line, self.detail = str(path), line, message


MAX_WEIGHTS_BYTES = 256 * 1024 * 1024  # policies are 150 kB, checkpoints a few MB; PyTorch files are not compressed


def regular_file(path: str | Path) -> Path:
    """``path`` if it names a regular file (or a link to one); a FIFO, a device or a folder would block a reader
    or never end, so anything else is an :class:`InputFileError`, found without opening it."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such file" if not path.exists() else "not a regular file")
    return path


def load_weights(path: str | Path, what: str, max_bytes: int = MAX_WEIGHTS_BYTES) -> Any:
    """A PyTorch file of tensors and plain values (``torch.load(weights_only=True)``: nothing in it runs), at most
    ``max_bytes`` (its tensors are stored uncompressed, so that bounds what loading it allocates). A file that is
    not one gets one :class:`InputFileError` naming it as not ``what``, never PyTorch's own message."""
    import torch

    path = regular_file(path)
    size = path.stat().st_size
    if size > max_bytes:
        raise InputFileError(path, f"{size:,} bytes; a {what} is at most {max_bytes // (1024 * 1024)} MiB")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # a pickle of code, a truncated zip, text: each refused alike, with its kind
        raise InputFileError(path, f"not a {what} (not a PyTorch weights file piprl can read: "
                                   f"{type(e).__name__})") from None


def read_text(path: str | Path, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """A regular file's UTF-8 text, at most ``max_bytes``."""
    path = regular_file(path)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise InputFileError(path, f"cannot read the file ({e.strerror or e})") from None
    if len(data) > max_bytes:
        size = f"{max_bytes // (1024 * 1024)} MiB" if max_bytes >= 1024 * 1024 else f"{max_bytes // 1024} KiB"
        raise InputFileError(path, f"larger than {size}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(path, f"not UTF-8 text (byte {e.start})") from None


def parse_json(text: str, path: str | Path) -> Any:
    """JSON from text read from ``path``: syntax errors with their line, nesting too deep refused."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputFileError(path, f"not valid JSON: {e.msg} at column {e.colno}", line=e.lineno) from None
    except RecursionError:
        raise InputFileError(path, "JSON nested too deeply") from None


MAX_YAML_BYTES = 1024 * 1024  # settings and ROS map files are a few kB; a larger one is refused unread
MAX_YAML_DEPTH = 50  # settings nest three deep


def _yaml_loader():
    import yaml

    class Loader(yaml.SafeLoader):
        """YAML without aliases (one alias can stand for a whole tree, and nine levels of ten for a billion
        nodes), nested at most :data:`MAX_YAML_DEPTH` deep, and without a key given twice in one mapping."""

        depth = 0

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(None, None, "aliases (*name) are not accepted", mark)
            self.depth += 1
            if self.depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(None, None, f"nested more than {MAX_YAML_DEPTH} deep",
                                                  self.peek_event().start_mark)
            try:
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                if not _hashable(key):
                    continue  # the base class refuses an unhashable key, naming it
                if key in seen:
                    raise yaml.constructor.ConstructorError(None, None, f"the key {brief(key)} is given twice",
                                                            key_node.start_mark)
                seen.add(key)
            return super().construct_mapping(node, deep)

    return Loader


def _hashable(value) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def parse_yaml(text: str, where: str | Path) -> Any:
    """YAML from text (read from the file ``where``, or given as an option): safe tags only, no aliases, nesting
    and keys bounded (see :func:`_yaml_loader`). Errors are :class:`InputFileError` with the line and column."""
    import yaml

    try:
        return yaml.load(text, Loader=_yaml_loader())
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        column = f" (column {mark.column + 1})" if mark else ""
        raise InputFileError(where, f"not YAML piprl reads: {e.problem or e.context}{column}",
                             line=mark.line + 1 if mark else None) from None
    except yaml.YAMLError as e:
        raise InputFileError(where, f"not YAML piprl reads: {brief(str(e), 200)}") from None
    except RecursionError:
        raise InputFileError(where, "YAML nested too deeply") from None


def read_yaml(path: str | Path, max_bytes: int = MAX_YAML_BYTES) -> Any:
    """A YAML file of at most ``max_bytes`` (see :func:`read_text` and :func:`parse_yaml`)."""
    return parse_yaml(read_text(path, max_bytes), path)


def brief(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to about ``limit`` characters: what a one-line message shows of a value it refuses."""
    return clip(repr(value), limit)


def clip(text: str, limit: int = 120) -> str:
    """``text`` on one line, cut to about ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text):,} characters)"


def write_atomically(path: str | Path, write: Callable[[BinaryIO], None], keep_previous: bool = False) -> None:
    """``write(f)`` into a temporary file beside ``path``, synced, then renamed over it: a crash at any point
    leaves the old file or the new one whole, never a part of one.

    By default the temporary file has a name of its own, so processes writing one path at once never mix their
    bytes, and it is removed if writing fails. With ``keep_previous`` (checkpoints) it is ``NAME.tmp``, and the
    old file is renamed ``NAME.prev.SUFFIX`` before the new one takes its name; a crash between those two
    renames leaves ``.tmp`` complete and ``.prev`` the old file, which
    :func:`piprl.experiments.checkpoints.load_latest` reads back.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if keep_previous:
        tmp, flags = path.with_name(path.name + ".tmp"), os.O_TRUNC
    else:
        tmp, flags = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp"), os.O_EXCL
    # 0o666 less the umask, as open() gives a new file (mkstemp's would be the owner's alone); an old file's mode
    # is kept
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | flags, 0o666)
    if path.exists():
        os.fchmod(fd, stat.S_IMODE(path.stat().st_mode))
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        if keep_previous and path.exists():
            os.replace(path, path.with_name(path.stem + ".prev" + path.suffix))
        os.replace(tmp, path)
    except BaseException:
        if not keep_previous:
            tmp.unlink(missing_ok=True)
        raise


def remove_stale_temporaries(path: str | Path) -> None:
    """Delete the temporary files an interrupted :func:`write_atomically` of ``path`` left (not the ``.tmp`` of a
    ``keep_previous`` write, which may hold the newest checkpoint). Only for a file no other process is writing."""
    path = Path(path)
    for p in (path.with_name(path.name + ".tmp"), *path.parent.glob(f".{path.name}.*.tmp")):
        p.unlink(missing_ok=True)


def write_text_atomically(path: str | Path, text: str) -> None:
    """A UTF-8 text file written by :func:`write_atomically`."""
    write_atomically(path, lambda f: f.write(text.encode("utf-8")))


def read_json(path: str | Path, max_bytes: int = MAX_TEXT_BYTES) -> Any:
    """A JSON file (see :func:`read_text` and :func:`parse_json`)."""
    return parse_json(read_text(path, max_bytes), path)
