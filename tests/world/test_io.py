"""Loaders and writers: each malformed input has its own clear error; ROS maps round-trip."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from PIL import Image

from piprl.world import (
    CellClass,
    MapFormatError,
    load_floorplan,
    load_gibson_grid,
    load_ros_map,
    load_wall_json,
    save_ros_map,
)
from tests.conftest import box_room


def write(path, text):
    path.write_text(text)
    return path


def test_gibson_grid_plain_and_gzip(tmp_path):
    text = "0,0,0,0\n0,2,1,0\n0,1,1,0\n0,0,0,0\n"
    plain = load_gibson_grid(write(tmp_path / "a.out", text))
    with gzip.open(tmp_path / "a.out.gz", "wt") as f:
        f.write(text)
    packed = load_floorplan(tmp_path / "a.out.gz")
    assert np.array_equal(plain.cells, packed.cells)
    assert plain.cells[1, 1] == CellClass.BORDER and plain.navigable.sum() == 3 and plain.free.sum() == 4
    assert plain.cell_to_world(2, 1) == pytest.approx((0.05, -0.10))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0,1,1\n0,1\n", r"a\.out:2: row has 2 cells, the first row has 3"),
        ("0,1,x\n", r"a\.out:1: 'x' is not an integer cell value"),
        ("0,1,1\n0,5,1\n", r"a\.out:2: unknown cell value 5 at column 2"),
        ("\n\n", r"the grid is empty"),
    ],
)
def test_gibson_grid_errors(tmp_path, text, message):
    with pytest.raises(MapFormatError, match=message):
        load_gibson_grid(write(tmp_path / "a.out", text))


def test_gibson_grid_unreadable(tmp_path):
    (tmp_path / "b.out.gz").write_bytes(b"not gzip at all")
    with pytest.raises(MapFormatError, match="cannot read the file"):
        load_gibson_grid(tmp_path / "b.out.gz")
    with pytest.raises(MapFormatError, match=r"missing\.out: no such file"):
        load_gibson_grid(tmp_path / "missing.out")


def test_ros_round_trip(tmp_path):
    cells = box_room(41, 31).cells.copy()
    cells[10:14, 10:14] = CellClass.FURNITURE
    cells[20:22, 5:9] = CellClass.UNKNOWN
    from piprl.world import FloorPlan

    plan = FloorPlan(cells, 0.05, (1.25, -2.5), "room")
    yaml_path = save_ros_map(plan, tmp_path / "room.yaml")
    back = load_ros_map(yaml_path)
    assert np.array_equal(back.cells, plan.cells)
    assert back.resolution_m == plan.resolution_m
    assert back.origin_m == pytest.approx(plan.origin_m)
    # a real bundled map keeps its free space and frame through ROS
    from piprl.world import load_bundled

    bowlus = load_bundled("Bowlus")
    again = load_ros_map(save_ros_map(bowlus, tmp_path / "bowlus.yaml"))
    assert np.array_equal(again.free, bowlus.free)
    assert again.origin_m == pytest.approx(bowlus.origin_m, abs=1e-9)


def test_ros_negate_and_thresholds(tmp_path):
    Image.fromarray(np.array([[0, 255, 128]], dtype=np.uint8)).save(tmp_path / "m.png")
    write(tmp_path / "m.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
          "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    plan = load_ros_map(tmp_path / "m.yaml")
    assert plan.cells[0].tolist() == [CellClass.NAVIGABLE, CellClass.WALL, CellClass.UNKNOWN]


def test_ros_map_with_grey_walls_says_which_threshold(tmp_path):
    pixels = np.full((20, 30), 254, dtype=np.uint8)
    pixels[[0, -1], :], pixels[:, [0, -1]] = 153, 153  # walls drawn grey: occupancy 0.40, "unknown" to ROS
    Image.fromarray(pixels).save(tmp_path / "m.png")
    write(tmp_path / "m.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
          "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(MapFormatError, match=r"no walls; 16% of the pixels are grey .* most often 0\.400"):
        load_ros_map(tmp_path / "m.yaml")
    write(tmp_path / "m.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
          "occupied_thresh: 0.35\nfree_thresh: 0.196\n")
    assert (load_ros_map(tmp_path / "m.yaml").cells == CellClass.WALL).sum() == 96


GOOD = {"image": "m.png", "resolution": 0.05, "origin": [0, 0, 0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"resolution": None}, "missing key"),
        ({"resolution": 0}, "resolution must be 0.001 to 10"),
        ({"resolution": -0.05}, "resolution must be 0.001 to 10"),
        ({"resolution": "fine"}, "resolution must be a finite number"),
        ({"origin": [0, 0]}, r"origin must be a list \[x, y, yaw\]"),
        ({"origin": [0, 0, 0.5]}, "rotated maps are not supported"),
        ({"negate": 2}, "negate must be 0 or 1"),
        ({"free_thresh": 0.9}, "need 0 <= free_thresh < occupied_thresh"),
        ({"mode": "raw"}, "mode 'raw' is not supported"),
        ({"image": "nope.png"}, "image 'nope.png' not found"),
        ({"image": "bad.png"}, "unreadable image"),
    ],
)
def test_ros_errors(tmp_path, change, message):
    import yaml

    Image.fromarray(np.zeros((4, 4), dtype=np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "bad.png").write_bytes(b"\x89PNG garbage")
    meta = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(MapFormatError, match=message):
        load_ros_map(tmp_path / "m.yaml")


def test_ros_bad_yaml(tmp_path):
    write(tmp_path / "m.yaml", "image: [unclosed\n")
    with pytest.raises(MapFormatError, match="not YAML piprl reads"):
        load_ros_map(tmp_path / "m.yaml")
    write(tmp_path / "m.yaml", "- just\n- a list\n")
    with pytest.raises(MapFormatError, match="expected a YAML mapping"):
        load_ros_map(tmp_path / "m.yaml")


def test_wall_json(tmp_path):
    doc = {"resolution_m": 0.05, "bounds_m": [0, 0, 4, 3],
           "walls": [[[0, 0], [4, 0], [4, 0.1], [0, 0.1]], [[2, 0], [2.1, 0], [2.1, 2], [2, 2]]],
           "furniture": [[[0.5, 1.0], [1.0, 1.0], [1.0, 1.5], [0.5, 1.5]]]}
    plan = load_wall_json(write(tmp_path / "p.json", json.dumps(doc)))
    assert plan.shape == (61, 81)
    assert plan.is_free(1.0, 2.5) and not plan.is_free(2.05, 1.0) and not plan.is_free(0.75, 1.25)
    r, c = plan.world_to_cell(0.75, 1.25)
    assert plan.cells[r, c] == CellClass.FURNITURE
    r, c = plan.world_to_cell(2.05, 1.0)
    assert plan.cells[r, c] == CellClass.WALL


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"walls": [', r"p\.json:1: not valid JSON"),
        ('{"rooms": []}', "expected a JSON object with a 'walls' list"),
        ('{"walls": [[[0, 0], [1, 1]]]}', r"walls\[0\] must be a list of at least 3"),
        ('{"walls": [[[0, 0], [1, "a"], [1, 1]]]}', r"walls\[0\] must be a list of at least 3"),
        ('{"walls": [], "resolution_m": 0}', "resolution_m must be a number from 0.001"),
        ('{"walls": []}', "the plan has no polygons"),
        ('{"walls": [[[0,0],[1,0],[1,1]]], "colour": 1}', "unknown key"),
        ('{"walls": [[[0,0],[1,0],[1,1]]], "bounds_m": [1, 0, 0, 1]}', "bounds_m must be"),
    ],
)
def test_wall_json_errors(tmp_path, text, message):
    with pytest.raises(MapFormatError, match=message):
        load_wall_json(write(tmp_path / "p.json", text))


def test_unknown_suffix(tmp_path):
    with pytest.raises(MapFormatError, match="unknown floor-plan format"):
        load_floorplan(write(tmp_path / "p.txt", ""))
