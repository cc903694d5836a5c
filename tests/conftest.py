"""Small real floor plans shared by the tests."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from piprl.experiments.settings import changed_settings, world_settings
from piprl.radio.config import RadioConfig
from piprl.world import CellClass, FloorPlan

# The radio world the tests trace in: the default (wan) world takes minutes and 10 GB a map, the quick world
# seconds (docs/radio.md, "Two radio worlds"). A test of behaviour passes it, or --config quick, explicitly.
QUICK = world_settings("quick")


# the quick world's radio as a settings file's section, for a test's own settings file to begin with
QUICK_RADIO_CHANGES = [c for c in changed_settings(QUICK) if c.startswith("radio.")]  # as runs stamp them
QUICK_RADIO_YAML = "radio:\n" + "".join(f"  {k.removeprefix('radio.')}: {v}\n" for k, v in (
    c.split("=", 1) for c in QUICK_RADIO_CHANGES))


def quick_radio(**changes) -> RadioConfig:
    """The quick world's radio with ``changes`` (:class:`RadioConfig` fields) over it."""
    return dataclasses.replace(QUICK.radio, **changes)


def box_room(width_cells: int = 81, height_cells: int = 61, wall_cells: int = 2) -> FloorPlan:
    """A rectangular room of 5 cm cells with walls on every side; cell (0, 0) centred at the origin."""
    cells = np.full((height_cells, width_cells), CellClass.NAVIGABLE, dtype=np.int8)
    cells[:wall_cells], cells[-wall_cells:] = CellClass.WALL, CellClass.WALL
    cells[:, :wall_cells], cells[:, -wall_cells:] = CellClass.WALL, CellClass.WALL
    return FloorPlan(cells, 0.05, (0.0, 0.0), "box")


@pytest.fixture
def box() -> FloorPlan:
    return box_room()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def bowlus() -> FloorPlan:
    from piprl.world import load_bundled

    return load_bundled("Bowlus")


@pytest.fixture(scope="session", autouse=True)
def radio_cache(tmp_path_factory):
    """Tests trace their own radio maps into a fresh cache, whatever the machine has cached."""
    import os

    path = tmp_path_factory.mktemp("radio-cache")
    old = os.environ.get("PIPRL_CACHE_DIR")
    os.environ["PIPRL_CACHE_DIR"] = str(path)
    yield path
    if old is None:
        os.environ.pop("PIPRL_CACHE_DIR", None)
    else:
        os.environ["PIPRL_CACHE_DIR"] = old
