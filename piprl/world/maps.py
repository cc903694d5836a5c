"""The bundled scenes by label and scene name: the paper's 21 Gibson scenes (A–U), the unseen benchmark split (more
Gibson scenes and a real SLAM office wing), and users' floor-plan files."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Literal

from piprl.errors import UnknownName
from piprl.world.floorplan import FloorPlan
from piprl.world.io import load_floorplan

Split = Literal["train", "test", "unseen"]


@dataclass(frozen=True)
class MapEntry:
    """One bundled scene: its label in task ids, the scene name and its split. ``file`` is the floor plan under
    ``piprl/world/data`` (default: the Gibson grid ``gibson/SCENE.out.gz``); a user's map entry (``piprl tasks
    generate FILE``) has the file's path as its scene and no ``file``."""

    label: str
    scene: str
    split: Split
    file: str = ""

    @property
    def data_file(self) -> str:
        return self.file or f"gibson/{self.scene}.out.gz"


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

# The unseen split (``piprl benchmark``): Gibson scenes of mmwRobotNav beyond the paper's 21 whose grid holds a task
# set of the generator (docs/benchmark.md says which were left out and why), labelled by their scene names so no
# task id can be read as one of A1 … U10, and the Willow Garage office wing, a real SLAM map.
UNSEEN_SCENES: tuple[str, ...] = (
    "Albertville",
    "Applewold",
    "Avonia",
    "Beach",
    "Brevort",
    "Cooperstown",
    "Eagerville",
    "Haxtun",
    "Hillsdale",
    "Hominy",
    "Mobridge",
    "Monson",
    "Mosinee",
    "Nicut",
    "Parole",
    "Placida",
    "Quantico",
    "Roane",
    "Rosser",
    "Roxboro",
    "Sasakwa",
    "Seward",
    "Shelbiana",
    "Sodaville",
    "Soldier",
    "Spencerville",
    "Stanleyville",
    "Stokes",
    "Sumas",
)
UNSEEN_MAPS: tuple[MapEntry, ...] = (
    *(MapEntry(scene, scene, "unseen", f"unseen/{scene}.out.gz") for scene in UNSEEN_SCENES),
    MapEntry("willow", "willow_wing", "unseen", "examples/willow_wing.yaml"),
)
ALL_MAPS: tuple[MapEntry, ...] = BUNDLED_MAPS + UNSEEN_MAPS
SPLITS: tuple[Split, ...] = ("train", "test", "unseen")


def map_entry(name: str) -> MapEntry:
    """Look a bundled map up by label (``"A"``, ``"willow"``) or scene name (``"Bowlus"``, any case)."""
    for e in ALL_MAPS:
        if name == e.label or name.lower() in (e.scene.lower(), "andrian" if e.scene == "Adrian" else ""):
            return e
    names = [e.scene for e in ALL_MAPS]
    close = difflib.get_close_matches(name.capitalize(), names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise UnknownName(f"no bundled map {name!r}{hint} (labels A–U, the unseen split's names, or scene names: "
                      f"{', '.join(names)})")


def parse_map_range(spec: str) -> list[MapEntry]:
    """Expand ``"A-O"``, ``"P,Q,Bowlus"``, ``"all"`` (the paper's 21) or a split's name (``"train"``, ``"test"``,
    ``"unseen"``) into bundled map entries, in the order given."""
    if spec.strip().lower() == "all":
        return list(BUNDLED_MAPS)
    out: list[MapEntry] = []
    for part in spec.split(","):
        part = part.strip()
        if part.lower() in SPLITS:
            out += [e for e in ALL_MAPS if e.split == part.lower()]
        elif len(part) == 3 and part[1] in "-–" and part[0].isupper() and part[2].isupper():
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
    return _load_scene(map_entry(name))


@lru_cache(maxsize=32)
def _load_scene(entry: MapEntry) -> FloorPlan:
    with resources.as_file(resources.files("piprl.world") / "data" / entry.data_file) as p:
        return load_floorplan(p, name=entry.scene)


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
