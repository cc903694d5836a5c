"""The bundled scenes: all load, Bowlus matches the paper's numbers, WAN's positions fall on free cells."""

from __future__ import annotations

import csv
import gzip
from pathlib import Path

import numpy as np
import pytest

from piprl.world import BUNDLED_MAPS, load_bundled, map_entry, parse_map_range

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("entry", BUNDLED_MAPS, ids=lambda e: f"{e.label}-{e.scene}")
def test_every_bundled_map_loads(entry):
    plan = load_bundled(entry.scene)
    assert plan.shape == (480, 480) and plan.resolution_m == 0.05
    assert plan.navigable_area_m2 > 20
    assert plan is load_bundled(entry.label)


def test_labels_and_splits():
    assert [e.label for e in BUNDLED_MAPS] == list("ABCDEFGHIJKLMNOPQRSTU")
    assert map_entry("A").scene == "Bowlus" and map_entry("andrian").scene == "Adrian"
    assert {e.split for e in BUNDLED_MAPS if e.label <= "O"} == {"train"}
    assert [e.scene for e in parse_map_range("P-U")] == [
        "Woonsocket", "Dryville", "Dunmor", "Hambleton", "Colebrook", "Hometown"]
    assert [e.label for e in parse_map_range("A,C-D,Bowlus")] == ["A", "C", "D"]
    with pytest.raises(KeyError, match="did you mean 'Bowlus'"):
        map_entry("Bowlas")


def test_bowlus_navigable_area(bowlus):
    assert int(bowlus.navigable.sum()) == 43_593
    assert bowlus.navigable_area_m2 == pytest.approx(108.98, abs=0.005)


def test_wan_positions_fall_on_free_cells(bowlus):
    with open(DATA / "Bowlus_tx_pos.csv") as f:
        tx = np.array([[float(r["x"]), float(r["y"])] for r in csv.DictReader(f)])
    assert len(tx) == 10 and bowlus.is_free(tx[:, 0], tx[:, 1]).all()
    with gzip.open(DATA / "Bowlus_Tx_3_rx_pos.csv.gz", "rt") as f:
        rx = np.array([[float(r["x_m"]), float(r["y_m"])] for r in csv.DictReader(f)])
    assert len(rx) == 5071
    assert bowlus.is_free(rx[:, 0], rx[:, 1]).mean() >= 0.98


def test_the_unseen_split_never_collides_with_the_papers_maps():
    """Its labels are scene names: none is (in any case) a label or scene of A–U, none ends in a digit (task ids
    are label and number), and every map loads as a building of its own."""
    from piprl.navigation.tasks import check_label
    from piprl.world.maps import ALL_MAPS, UNSEEN_MAPS

    paper = {e.label.upper() for e in BUNDLED_MAPS} | {e.scene.upper() for e in BUNDLED_MAPS}
    assert UNSEEN_MAPS and all(e.split == "unseen" for e in UNSEEN_MAPS)
    assert not {e.label.upper() for e in UNSEEN_MAPS} & paper
    assert len({e.label.upper() for e in ALL_MAPS}) == len(ALL_MAPS)
    for e in UNSEEN_MAPS:
        check_label(e.label)
        assert map_entry(e.label) == e and load_bundled(e.label).navigable_area_m2 > 0
    assert parse_map_range("unseen") == list(UNSEEN_MAPS)
    assert map_entry("willow").scene == "willow_wing" and parse_map_range("test")[0].label == "P"
