"""The 21 bundled Gibson scenes of the paper, registered by label (A–U) and scene name, and users' floor-plan files."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Literal

from piprl.errors import UnknownName
from piprl.world.floorplan import FloorPlan
from piprl.world.io import load_floorplan, load_gibson_grid

Split = Literal["train", "test"]


@dataclass(frozen=True)
class MapEntry:
    """One bundled scene: the paper's label, the Gibson scene name and its split."""

    label: str
    scene: str
    split: Split


# The paper's Table of map labels; it spells scene C "Andrian", the Gibson scene is "Adrian".
BUNDLED_MAPS: tuple[MapEntry, ...] = tuple(
    MapEntry(label, scene, "train" if label <= "O" else "test")
    for label, scene in zip(
        "ABCDEFGHIJKLMNOPQRSTU",
        ["Bowlus", "Arkansaw", "Adrian", "Anaheim", "Andover", "Annawan", "Azusa", "Ballou", "Capistrano",
         "Delton", "Bolton", "Goffs", "Hainesburg", "Kerrtown", "Micanopy",
         "Woonsocket", "Dryville", "Dunmor", "Hambleton", "Colebrook", "Hometown"],
        strict=True,
    )
)


def map_entry(name: str) -> MapEntry:
    """Look a bundled map up by label (``"A"``) or scene name (``"Bowlus"``, any case)."""
    for e in BUNDLED_MAPS:
        if name == e.label or name.lower() in (e.scene.lower(), "andrian" if e.scene == "Adrian" else ""):
            return e
    names = [e.scene for e in BUNDLED_MAPS]
    close = difflib.get_close_matches(name.capitalize(), names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise UnknownName(f"no bundled map {name!r}{hint} (labels A–U or scene names: {', '.join(names)})")


def parse_map_range(spec: str) -> list[MapEntry]:
    """Expand ``"A-O"``, ``"P,Q,Bowlus"`` or ``"all"`` into bundled map entries, in label order."""
    if spec.strip().lower() == "all":
        return list(BUNDLED_MAPS)
    out: list[MapEntry] = []
    for part in spec.split(","):
        part = part.strip()
        if len(part) == 3 and part[1] in "-–" and part[0].isupper() and part[2].isupper():
            lo, hi = map_entry(part[0]).label, map_entry(part[2]).label
            if lo > hi:
                raise UnknownName(f"empty map range {part!r}")
            out += [e for e in BUNDLED_MAPS if lo <= e.label <= hi]
        elif part:
            out.append(map_entry(part))
    if not out:
        raise UnknownName(f"{spec!r} names no map")
    return list(dict.fromkeys(out))


def load_bundled(name: str) -> FloorPlan:
    """Load a bundled scene by label or name. FloorPlans are immutable, so one copy is shared."""
    return _load_scene(map_entry(name).scene)


@lru_cache(maxsize=32)
def _load_scene(scene: str) -> FloorPlan:
    with resources.as_file(resources.files("piprl.world") / "data" / "gibson" / f"{scene}.out.gz") as p:
        return load_gibson_grid(p, name=scene)


def is_bundled(name: str) -> bool:
    """Whether ``name`` is a bundled map's label or scene name."""
    try:
        map_entry(name)
    except KeyError:
        return False
    return True


def load_scene(scene: str) -> FloorPlan:
    """A task's floor plan: a bundled scene (label or name), else a floor-plan file (any format of
    :func:`~piprl.world.io.load_floorplan`). A file is read once per path and modification time."""
    if is_bundled(scene):
        return load_bundled(scene)
    p = Path(scene)
    if not p.is_file():
        map_entry(scene)  # raises with the bundled names and a close match
    st = p.resolve().stat()
    return _load_file(str(p.resolve()), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=8)
def _load_file(path: str, mtime_ns: int, size: int) -> FloorPlan:
    return load_floorplan(path)
