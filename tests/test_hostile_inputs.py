"""Hostile-but-fair inputs from outside: each gets one clear line naming the file, key or option, no traceback."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import torch
from PIL import Image

from piprl.cli import main
from piprl.files import InputFileError
from piprl.navigation.tasks import TASKS_VERSION, load_tasks
from piprl.world.io import MapFormatError, load_floorplan


@pytest.mark.parametrize("text, match", [
    ("0,1,99999999\n", "cell value 99999999"),
    ("1,1\n1,1,1\n", "row has 3 cells"),
    ("", "empty"),
])
def test_gibson_grids(tmp_path, text, match):
    f = tmp_path / "m.out"
    f.write_text(text)
    with pytest.raises(MapFormatError, match=match):
        load_floorplan(f)


def test_a_gzip_grid_cannot_inflate_past_the_cap(tmp_path):
    import gzip

    f = tmp_path / "bomb.out.gz"
    with gzip.open(f, "wb") as g:
        g.write(b"1," * (40 * 1024 * 1024) + b"1\n")  # 80 MiB of text from under 100 KiB
    with pytest.raises(MapFormatError, match="larger than 64 MiB"):
        load_floorplan(f)


def _ros(tmp_path, **meta):
    Image.new("L", (20, 10), 254).save(tmp_path / "m.pgm")
    doc = {"image": "m.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
           "free_thresh": 0.196, **meta}
    (tmp_path / "m.yaml").write_text(json.dumps(doc))  # JSON is YAML
    return tmp_path / "m.yaml"


@pytest.mark.parametrize("meta, match", [({"resolution": 1e300}, "resolution must be"),
                                         ({"origin": [1e300, 0, 0]}, "origin must be"),
                                         ({"origin": [float("nan"), 0, 0]}, "origin must be")])
def test_ros_values_out_of_range(tmp_path, meta, match):
    with pytest.raises(MapFormatError, match=match):
        load_floorplan(_ros(tmp_path, **meta))


def test_a_ros_image_too_large_is_refused_before_decoding(tmp_path):
    path = _ros(tmp_path)
    Image.new("1", (5000, 4000), 1).save(tmp_path / "m.pgm")  # 20 million pixels
    t0 = time.perf_counter()
    with pytest.raises(MapFormatError, match="16,000,000"):
        load_floorplan(path)
    assert time.perf_counter() - t0 < 5


@pytest.mark.parametrize("doc, match", [
    ('{"walls": [[[0,0],[1,0],[1,1]]], "bounds_m": [0, 0, Infinity, 1]}', "bounds_m"),
    ('{"walls": [[[0,0],[1,0],[1,1]]], "bounds_m": [0, 0, 10000, 10000]}', "16,000,000"),
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"walls": [[[0,0],[1,0],[1,1]]], "resolution_m": 1e-9}', "resolution_m"),
])
def test_wall_json(tmp_path, doc, match):
    f = tmp_path / "m.json"
    f.write_text(doc)
    with pytest.raises(MapFormatError, match=match):
        load_floorplan(f)


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    f = tmp_path / "m.json"
    f.write_bytes(b'{"walls": "\xff\xfe"}')
    with pytest.raises(MapFormatError, match=r"m\.json: not UTF-8"):
        load_floorplan(f)


def _task_doc(**change):
    target = {"id": "Z1", "x_m": 11.15, "y_m": -15.4, "link_state": 1, "geodesic_m": 4.0}
    doc = json.loads(json.dumps({"version": TASKS_VERSION, "maps": {"Z": {"scene": "Hometown",
                                                                          "start": [11.45, -11.2, -100.0],
                                                                          "targets": [target]}}}))
    for path, value in change.items():
        *keys, last = path.split(".")
        node = doc
        for k in keys:
            node = node[int(k)] if k.isdigit() else node[k]
        node[int(last) if last.isdigit() else last] = value
    return doc


@pytest.mark.parametrize("change, match", [
    ({"maps.Z.start": [1, 2]}, r"maps\.Z\.start must be"),
    ({"maps.Z.targets.0.x_m": "far"}, r"maps\.Z\.targets\[0\]\.x_m must be a finite number"),
    ({"maps.Z.targets.0.link_state": 7}, "link_state must be 0, 1, 2 or 3"),
    ({"maps.Z.targets": {}}, "targets must be a non-empty list"),
    ({"maps": []}, "'maps' must be an object"),
    ({"version": 99}, f"not a version-{TASKS_VERSION} task file"),
])
def test_task_files(tmp_path, change, match):
    f = tmp_path / "tasks.json"
    f.write_text(json.dumps(_task_doc(**change)))
    with pytest.raises(InputFileError, match=match):
        load_tasks(f)


def test_policies_of_another_shape(tmp_path):
    from piprl.agents.policy_agent import load_policy, shipped_policy

    good = torch.load(shipped_policy("piprl"), weights_only=True)
    cases = {"list": [1, 2, 3], "extra-key": {**good, "config": {**good["config"], "learner": {
        **good["config"]["learner"], "surprise": 1}}},
        "hidden": {**good, "config": {**good["config"], "learner": {**good["config"]["learner"], "ppo": {
            **good["config"]["learner"]["ppo"], "hidden": 7}}}}}
    learner = good["config"]["learner"]
    for name, files in (("escape", [["../../outside.rlang", "Constant X := 1\n"]]),
                        ("absolute", [["/tmp/outside.rlang", "Constant X := 1\n"]]),
                        ("not-rlang", [["meta.rlang", "Policy main:\n    Execute move_forward\n"], ["x.py", "1"]])):
        cases[name] = {**good, "config": {**good["config"], "learner": {**learner, "program": files}}}
    messages = {"list": "not a piprl policy", "extra-key": "not a piprl policy of this version",
                "hidden": "do not fit the network", "escape": "not a program file name",
                "absolute": "not a program file name", "not-rlang": "not a program file name"}
    for name, ck in cases.items():
        torch.save(ck, tmp_path / f"{name}.pt")
        with pytest.raises(ValueError, match=messages[name]):
            load_policy(tmp_path / f"{name}.pt")
    assert not (tmp_path.parent / "outside.rlang").exists() and not Path("/tmp/outside.rlang").exists()


@pytest.mark.parametrize("argv, option", [
    (["evaluate", "--repeats", "0"], "--repeats"),
    (["evaluate", "--jobs", "0"], "--jobs"),
    (["evaluate", "--maps", ","], "--maps"),
    (["train", "--out", "x", "--max-episodes", "-1"], "--max-episodes"),
    (["train", "--out", "x", "--horizon", "0"], "--horizon"),
    (["radio", "build", "Bowlus", "--tx", "nan,0"], "--tx"),
    (["demo", "--agent", "foo"], "--agent"),
])
def test_command_line_values_are_refused_where_they_enter(capsys, argv, option):
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and time.perf_counter() - t0 < 5
    assert option in capsys.readouterr().err


def test_evaluate_refuses_a_file_as_out_before_any_episode(tmp_path, capsys):
    f = tmp_path / "report"
    f.write_text("not a folder")
    t0 = time.perf_counter()
    assert main(["evaluate", "--agent", "oracle", "--maps", "U", "--repeats", "1", "--out", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err and time.perf_counter() - t0 < 5


def test_a_transmitter_inside_a_wall_is_refused(capsys):
    assert main(["radio", "build", "Bowlus", "--tx", "0,0"]) == 2
    assert "inside a wall" in capsys.readouterr().err
    assert main(["radio", "build", "Bowlus", "--tx", "1e308,0"]) == 2
    assert "outside" in capsys.readouterr().err


def test_program_explain_with_a_hostile_state(tmp_path, capsys):
    from importlib import resources

    meta = resources.files("piprl.programs") / "data" / "meta.rlang"
    for i, state in enumerate(['{"link_state_estimate": "three"}', "[" * 50_000, "\xff"]):
        f = tmp_path / f"s{i}.json"
        f.write_bytes(state.encode("latin-1"))
        assert main(["program", "explain", str(meta), "--state", str(f)]) in (1, 2)
        err = capsys.readouterr().err
        assert "Traceback" not in err and (f"s{i}.json" in err or "link_state_estimate" in err)
