"""A user's own building: a ROS map that is not bundled, its task file, and every command taking it."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import yaml

from piprl.cli import main
from piprl.files import InputFileError
from piprl.navigation.task_generator import TaskGenerator, save_tasks
from piprl.navigation.tasks import (
    MapTasks,
    Target,
    check_label,
    label_for,
    load_tasks,
    select_maps,
    split_task_id,
    task_by_id,
)
from piprl.world import CellClass, FloorPlan, Pose, save_ros_map
from tests.conftest import QUICK, QUICK_RADIO_CHANGES, QUICK_RADIO_YAML, quick_radio


def offices() -> FloorPlan:
    """12 m × 7 m: three 4 m rooms above a 2 m corridor, each with a 1 m door; walls 10 cm."""
    c = np.full((141, 241), CellClass.NAVIGABLE, dtype=np.int8)
    c[:2], c[-2:], c[:, :2], c[:, -2:] = CellClass.WALL, CellClass.WALL, CellClass.WALL, CellClass.WALL
    c[98:100, :] = CellClass.WALL
    for x in (80, 160):
        c[:100, x:x + 2] = CellClass.WALL
    for x0 in (20, 100, 180):
        c[98:100, x0:x0 + 20] = CellClass.NAVIGABLE
    return FloorPlan(c, 0.05, (0.0, 0.0), "offices")


# two of the ten targets `piprl tasks generate offices.yaml` chose (the whole run traces for minutes)
START = Pose(6.65, -2.35, 50.0)
TARGETS = (Target("offices1", 5.3, -5.2, 1, 3.151), Target("offices7", 1.25, -4.6, 3, 7.159))


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    folder = tmp_path_factory.mktemp("building")
    yaml = save_ros_map(offices(), folder / "offices.yaml")
    save_tasks([MapTasks("offices", str(yaml), START, TARGETS)], folder / "tasks.json", QUICK.radio,
               TaskGenerator())
    return folder


def test_a_task_file_names_its_floor_plan_relative_to_itself(building, tmp_path):
    assert json.loads((building / "tasks.json").read_text())["maps"]["offices"]["scene"] == "offices.yaml"
    moved = tmp_path / "moved"
    shutil.copytree(building, moved)
    maps = load_tasks(moved / "tasks.json")
    assert maps["offices"].scene == str(moved / "offices.yaml")
    assert select_maps("all", maps) == select_maps("OFFICES", maps) == [maps["offices"]]
    task = task_by_id("Offices7", moved / "tasks.json")
    assert task.id == "offices7" and task.target.link_state == 3
    (moved / "offices.yaml").unlink()
    with pytest.raises(InputFileError, match=r"maps\.offices\.scene 'offices\.yaml' is neither"):
        load_tasks(moved / "tasks.json")


def test_task_ids_and_labels_of_any_length():
    assert split_task_id("willow10", ["A", "willow"]) == ("willow", 10)
    assert split_task_id("p7", ["P"]) == ("P", 7)
    with pytest.raises(KeyError, match="no tasks for map 'Crandon' in this task file \\(maps: A, willow\\)"):
        split_task_id("Crandon1", ["A", "willow"])
    with pytest.raises(KeyError, match="is a file name, not a task id"):
        task_by_id("/data/lab.out")
    assert label_for("/data/lab2.yaml") == "lab2_" and label_for("my lab.out.gz") == "my_lab"
    assert check_label("wing-B") == "wing-B"
    for bad in ("lab2", "", "a/b", "x" * 41):
        with pytest.raises(ValueError, match="map label"):
            check_label(bad)


def test_a_label_that_ends_in_a_digit_is_refused_in_a_file(building, tmp_path):
    doc = json.loads((building / "tasks.json").read_text())
    doc["maps"] = {"lab2": doc["maps"]["offices"]}
    (tmp_path / "t.json").write_text(json.dumps(doc))
    with pytest.raises(InputFileError, match="map label 'lab2'"):
        load_tasks(tmp_path / "t.json")


def test_every_command_takes_the_task_file(building, tmp_path, capsys):
    tasks = str(building / "tasks.json")
    assert main(["tasks", "list", "--tasks", tasks]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("offices ") and out[2].split()[0] == "offices1" and len(out) == 4
    assert main(["tasks", "list", "offices", "--file", tasks]) == 0  # the old spelling, a label of the file
    capsys.readouterr()
    png = tmp_path / "demo.png"
    gif = tmp_path / "demo.gif"
    assert main(["demo", "--tasks", tasks, "--task", "offices1", "--agent", "oracle", "--mode", "fast",
                 "--config", "quick", "--out", str(png), "--animate", str(gif)]) == 0
    out = capsys.readouterr()
    assert "offices1 (LOS from the start): found" in out.out and png.stat().st_size > 10_000
    assert "piprl: tracing the radio map of offices for a transmitter at (5.30, -5.20) m" in out.err  # said once
    from PIL import Image

    with Image.open(gif) as im:  # the start and one frame per decision
        assert im.n_frames >= 2 and im.size == (640, 520)
    assert main(["evaluate", "--tasks", tasks, "--agent", "oracle", "--mode", "fast", "--repeats", "1",
                 "--jobs", "1", "--config", "quick", "--out", str(tmp_path / "eval")]) == 0
    report = json.loads((tmp_path / "eval" / "npl.json").read_text())
    assert [e["task"] for e in report["episodes"]] == ["offices1", "offices7"]
    assert all(e["success"] for e in report["episodes"])
    # another agent normalised by those oracle episodes, not by a second oracle run
    assert main(["evaluate", "--tasks", tasks, "--agent", "wan", "--mode", "fast", "--repeats", "1", "--jobs", "1",
                 "--config", "quick", "--oracle-from", str(tmp_path / "eval"), "--out", str(tmp_path / "wan")]) == 0
    wan = json.loads((tmp_path / "wan" / "npl.json").read_text())["episodes"]
    assert [e["oracle_actions"] for e in wan] == [e["actions"] for e in report["episodes"]]
    # the oracle folder as a commit keeps it (episodes.csv, no episode store) serves the same
    kept = tmp_path / "kept"
    kept.mkdir()
    for name in ("episodes.csv", "run.json", "settings.yaml", "npl.md"):
        shutil.copy(tmp_path / "eval" / name, kept / name)
    assert main(["evaluate", "--tasks", tasks, "--agent", "wan", "--mode", "fast", "--repeats", "1", "--jobs", "1",
                 "--config", "quick", "--oracle-from", str(kept), "--out", str(tmp_path / "wan_kept")]) == 0
    again = json.loads((tmp_path / "wan_kept" / "npl.json").read_text())["episodes"]
    assert [{**e, "seconds": 0} for e in again] == [{**e, "seconds": 0} for e in wan]
    assert main(["evaluate", "--tasks", tasks, "--agent", "wan", "--mode", "fast", "--repeats", "1",
                 "--config", "quick", "--oracle-from", str(tmp_path / "wan"), "--out", str(tmp_path / "wan2")]) == 2
    assert "holds wan episodes in fast mode, not the oracle's" in capsys.readouterr().err
    assert main(["train", "--tasks", tasks, "--maps", "offices7", "--max-episodes", "1", "--horizon", "40",
                 "--num-envs", "1", "--config", "quick", "--out", str(tmp_path / "train"), "--quiet"]) == 0
    doc = json.loads((tmp_path / "train" / "training.json").read_text())
    assert doc["config"]["tasks_file"] == str(building / "tasks.json") and doc["records"][0]["task"] == "offices7"


def test_evaluate_and_train_run_with_the_settings_and_store_them(building, tmp_path, capsys):
    """After the test above, whose first tracing of the radio maps says so: these reuse them."""
    from piprl.experiments.settings import load_settings, settings_from_dict

    tasks, run = str(building / "tasks.json"), tmp_path / "run.yaml"
    run.write_text(QUICK_RADIO_YAML + "mode: fast\nsuccess_radius_m: 0.6\nplanner:\n  radius_m: 0.12\n")
    ev = tmp_path / "eval"
    assert main(["evaluate", "--tasks", tasks, "--agent", "oracle", "--repeats", "1", "--jobs", "1",
                 "--config", str(run), "--out", str(ev)]) == 0
    capsys.readouterr()
    stamp = json.loads((ev / "run.json").read_text())
    assert stamp["mode"] == "fast" and stamp["settings"] == [
        "success_radius_m=0.6", *QUICK_RADIO_CHANGES, "planner.radius_m=0.12"]
    report = json.loads((ev / "npl.json").read_text())["config"]
    assert report["settings"] == stamp["settings"] and f"--config {run}" in report["command"]
    assert load_settings(ev / "settings.yaml")[0] == settings_from_dict(
        {**yaml.safe_load(QUICK_RADIO_YAML), "mode": "fast", "success_radius_m": 0.6, "planner": {"radius_m": 0.12}})
    # the same folder under other settings is refused, and so is an oracle of other settings
    assert main(["evaluate", "--tasks", tasks, "--agent", "oracle", "--repeats", "1", "--mode", "fast",
                 "--out", str(ev)]) == 2
    held = ["success_radius_m=0.6", *QUICK_RADIO_CHANGES, "planner.radius_m=0.12"]
    assert (f"settings {', '.join(held)}); evaluate into another --out, or continue it "
            + " ".join(f"--set {c}" for c in held)) in capsys.readouterr().err
    assert main(["evaluate", "--tasks", tasks, "--agent", "wan", "--repeats", "1", "--mode", "fast",
                 "--oracle-from", str(ev), "--out", str(tmp_path / "wan")]) == 2
    assert "ran under other settings" in capsys.readouterr().err
    # but not under settings the oracle never reads (the link-state estimate's)
    assert main(["evaluate", "--tasks", tasks, "--agent", "wan", "--repeats", "1", "--jobs", "1", "--config", str(run),
                 "--set", "link_state_bias=0", "--oracle-from", str(ev), "--out", str(tmp_path / "wan_bias")]) == 0
    wan = json.loads((tmp_path / "wan_bias" / "npl.json").read_text())
    assert wan["config"]["settings"][-1] == "link_state_bias=0.0"
    assert [e["oracle_actions"] for e in wan["episodes"]] == [
        e["actions"] for e in json.loads((ev / "npl.json").read_text())["episodes"]]
    # train: the file's mode and horizon are the protocol's unless a flag gives them
    tr = tmp_path / "train"
    assert main(["train", "--tasks", tasks, "--maps", "offices7", "--max-episodes", "1", "--num-envs", "1",
                 "--config", str(run), "--set", "horizon=40", "--out", str(tr), "--quiet"]) == 0
    cfg = json.loads((tr / "training.json").read_text())["config"]
    assert (cfg["mode"], cfg["horizon"]) == ("fast", 40) and cfg["sim"]["planner"]["radius_m"] == 0.12
    assert load_settings(tr / "settings.yaml")[0].horizon == 40
    assert main(["train", "--out", str(tr), "--resume", "--quiet"]) == 0  # the settings come from the checkpoint
    assert main(["train", "--out", str(tr), "--resume", "--quiet", "--set", "planner.radius_m=0.1"]) == 2
    assert "different configuration (sim)" in capsys.readouterr().err


def test_a_one_off_transmitter_needs_no_task_file(building, tmp_path, capsys):
    png = tmp_path / "one.png"
    assert main(["demo", "--map", str(building / "offices.yaml"), "--tx", "1.25,-4.6", "--agent", "oracle",
                 "--mode", "fast", "--config", "quick", "--out", str(png)]) == 0
    assert "offices1 (" in capsys.readouterr().out and png.exists()  # a start drawn with --seed
    assert main(["demo", "--map", str(building / "offices.yaml"), "--tx", "1.25,-4.6", "--start", "6.65,-2.35,50",
                 "--agent", "oracle", "--mode", "fast", "--config", "quick", "--out", str(png)]) == 0
    assert "offices1 (2+-NLOS from the start): found" in capsys.readouterr().out  # as offices7 of the task file
    assert main(["demo", "--map", str(building / "offices.yaml"), "--tx", "1.25,-4.6", "--agent", "oracle",
                 "--mode", "fast", "--config", "quick", "--out", str(tmp_path / "bare")]) == 0
    assert f"wrote {tmp_path / 'bare.png'}" in capsys.readouterr().out and (tmp_path / "bare.png").exists()
    assert main(["demo", "--map", str(building / "offices.yaml")]) == 2
    assert "needs both --map FILE and --tx X,Y" in capsys.readouterr().err
    assert main(["demo", "--map", str(building / "offices.yaml"), "--tx", "1.25,-4.6", "--start", "0.02,-0.02,0",
                 "--out", str(png)]) == 2
    assert "is not open floor" in capsys.readouterr().err


def test_a_floor_plan_file_is_not_a_task_id(capsys):
    assert main(["demo", "--task", "/data/lab.out"]) == 2
    assert "is a file name, not a task id" in capsys.readouterr().err


@pytest.mark.slow
def test_generate_tasks_for_a_users_floor_plan(building, tmp_path, capsys):
    """The whole generator on the user's ROS map with a fixed start (minutes: every target is traced)."""
    out = tmp_path / "generated.json"
    assert main(["tasks", "generate", str(building / "offices.yaml"), "--out", str(out), "--start",
                 "6.65,-2.35,50", "--jobs", "1", "--config", "quick"]) == 0
    m = load_tasks(out)["offices"]
    assert (m.start.x_m, m.start.y_m, m.start.heading_deg) == (6.65, -2.35, 50.0)
    assert [t.link_state for t in m.targets] == [1] * 3 + [2] * 3 + [3] * 4
    assert [t.id for t in m.targets] == [f"offices{i}" for i in range(1, 11)]


def test_gymnasium_makes_an_environment_of_a_users_task(building):
    import gymnasium as gym

    env = gym.make("piprl/WinOption-v0", task="offices1", tasks_file=str(building / "tasks.json"), mode="fast",
                   render_mode="rgb_array", config=QUICK)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.task.scene == str(building / "offices.yaml") and obs is not None
    frame = env.render()
    assert frame.shape == (520, 640, 3) and frame.dtype == np.uint8 and frame.std() > 10
    env.step((0, 17))
    assert not np.array_equal(env.render(), frame)  # the robot moved
    env.close()
    from piprl.navigation.envs import WinOptionEnv

    with pytest.raises(ValueError, match="renders 'rgb_array'"):
        WinOptionEnv("offices1", tasks_file=building / "tasks.json", render_mode="ansi")


def test_a_classifier_trained_on_a_users_task_file(building, tmp_path, capsys):
    """The settings file may name the classifier before it exists: training it is how it comes to."""
    from piprl.experiments.settings import load_settings
    from piprl.radio.classifier import LinkStateClassifier

    out, run = tmp_path / "weights.pt", tmp_path / "run.yaml"
    run.write_text(QUICK_RADIO_YAML + "classifier: weights.pt\n")
    with pytest.raises(ValueError, match="classifier: no such file"):
        load_settings(run)
    assert main(["radio", "classifier", "--train", "--tasks", str(building / "tasks.json"), "--train-maps", "offices",
                 "--test-maps", "offices", "--per-map", "40", "--out", str(out), "--config", str(run)]) == 0
    assert "link-state classifier on maps offices: accuracy" in capsys.readouterr().out
    assert f"--tasks {building / 'tasks.json'} --train-maps offices" in LinkStateClassifier.load(out).info["command"]
    assert load_settings(run)[0].classifier == str(out)
    capsys.readouterr()
    assert main(["radio", "classifier", "--report", "--tasks", str(building / "tasks.json"), "--config", str(run),
                 "--set", "classifier=none.pt"]) != 0  # reporting on a classifier needs it
    assert "classifier: no such file" in capsys.readouterr().err


def test_a_map_that_holds_no_task_set_is_left_out_and_recorded(tmp_path, capsys):
    """``--keep-going``: a 2 m closet cannot hold targets 3 m along the floor; it is named with the reason, and a
    run that leaves no map at all is an error, not an empty task file."""
    from piprl.navigation.task_generator import generate_tasks
    from piprl.world import MapEntry

    c = np.full((41, 41), CellClass.NAVIGABLE, dtype=np.int8)
    c[:2], c[-2:], c[:, :2], c[:, -2:] = CellClass.WALL, CellClass.WALL, CellClass.WALL, CellClass.WALL
    closet = save_ros_map(FloorPlan(c, 0.05, (0.0, 0.0), "closet"), tmp_path / "closet.yaml")
    dropped: dict[str, str] = {}
    assert generate_tasks([MapEntry("closet", str(closet), "test")], processes=1, dropped=dropped) == []
    assert "3.0 m or more along the floor" in dropped["closet"]
    with pytest.raises(ValueError, match=r"3\.0 m or more"):
        generate_tasks([MapEntry("closet", str(closet), "test")], processes=1)
    assert main(["tasks", "generate", str(closet), "--keep-going", "--jobs", "1", "--out", str(tmp_path / "t.json")]
                ) != 0
    assert "no map holds a task set: closet:" in capsys.readouterr().err
    assert not (tmp_path / "t.json").exists()


def test_the_largest_maps_are_started_first(tmp_path):
    """With several workers a large map started last would run alone at the end, so the generator starts maps by
    navigable area, largest first; a file that cannot be read goes last, for its worker to report."""
    from piprl.navigation.task_generator import largest_first
    from piprl.world import MapEntry

    def room(name: str, side: int) -> str:
        c = np.full((side, side), CellClass.NAVIGABLE, dtype=np.int8)
        c[:2], c[-2:], c[:, :2], c[:, -2:] = CellClass.WALL, CellClass.WALL, CellClass.WALL, CellClass.WALL
        return str(save_ros_map(FloorPlan(c, 0.05, (0.0, 0.0), name), tmp_path / f"{name}.yaml"))

    (tmp_path / "broken.yaml").write_text("image: nowhere.pgm\n")
    entries = [MapEntry("small", room("small", 41), "test"), MapEntry("broken", str(tmp_path / "broken.yaml"), "test"),
               MapEntry("large", room("large", 81), "test"), MapEntry("middle", room("middle", 61), "test")]
    assert largest_first(entries) == [2, 3, 0, 1]


def test_a_stopped_generation_is_continued_by_the_same_command(building, tmp_path, capsys):
    """``--out`` is saved after every map, and the same command run again keeps the maps it holds (no tracing)
    and makes only the others; a file made under other radio settings is refused and left as it was."""
    c = np.full((41, 41), CellClass.NAVIGABLE, dtype=np.int8)
    c[:2], c[-2:], c[:, :2], c[:, -2:] = CellClass.WALL, CellClass.WALL, CellClass.WALL, CellClass.WALL
    closet = save_ros_map(FloorPlan(c, 0.05, (0.0, 0.0), "closet"), tmp_path / "closet.yaml")
    out = tmp_path / "tasks.json"
    save_tasks([MapTasks("offices", str(building / "offices.yaml"), START, TARGETS)], out, QUICK.radio,
               TaskGenerator())  # what a run stopped after its first map saved
    argv = ["tasks", "generate", str(building / "offices.yaml"), str(closet), "--keep-going", "--jobs", "1",
            "--out", str(out)]
    assert main([*argv, "--config", "quick"]) == 0
    said = capsys.readouterr().out
    assert "1 of these 2 maps are done from an earlier run; generating the other 1" in said
    assert "closet: left out:" in said
    doc = json.loads(out.read_text())
    assert list(doc["maps"]) == ["offices"] and list(doc["dropped"]) == ["closet"]
    assert load_tasks(out)["offices"].targets == TARGETS  # kept as it was, not traced again
    assert main([*argv, "--config", "quick"]) == 0  # all done: nothing is made again
    assert "2 of these 2 maps are done" in capsys.readouterr().out and json.loads(out.read_text()) == doc
    before = out.read_text()
    assert main(argv) != 0  # the default radio is not the one the file was made under
    assert "made with other generator or radio settings" in capsys.readouterr().err
    assert out.read_text() == before


def test_relabel_keeps_the_targets_and_reads_their_classes_under_other_radio_settings(building, tmp_path, capsys):
    """A task file carried into other radio settings: same start and targets, classes from each target's own
    radio map under them, and the file says where it came from and what changed."""
    out = tmp_path / "relabelled.json"
    assert main(["tasks", "relabel", "--tasks", str(building / "tasks.json"), "--out", str(out),
                 "--config", "quick", "--set", "radio.crossing_order=none"]) == 0
    printed = capsys.readouterr().out
    before, after = load_tasks(building / "tasks.json")["offices"], load_tasks(out)["offices"]
    assert after.start == before.start and after.scene == before.scene
    assert [(t.id, t.x_m, t.y_m, t.geodesic_m) for t in after.targets] == [
        (t.id, t.x_m, t.y_m, t.geodesic_m) for t in before.targets]
    doc = json.loads(out.read_text())
    changed = {i: tuple(v) for i, v in doc["relabelled"]["changed"].items()}
    # crossings count for nothing under crossing_order none: the straight path to offices7 through two walls is
    # then line of sight; offices1 is heard first by a bounce either way
    assert changed == {"offices7": (3, 1)}
    assert {t.id: t.link_state for t in after.targets} == {
        t.id: changed.get(t.id, (t.link_state, t.link_state))[1] for t in before.targets}
    assert doc["relabelled"]["from"] == "tasks.json"
    assert doc["radio_config"] == quick_radio(crossing_order="none").digest() != doc["relabelled"]["from_radio_config"]
    assert f"{len(changed)} of 2 targets changed class" in printed
    for task_id in changed:
        assert task_id in printed


def test_relabel_refuses_a_task_file_whose_generator_settings_it_cannot_carry(building, tmp_path, capsys):
    doc = json.loads((building / "tasks.json").read_text())
    doc["generator"]["nonsense"] = 1
    source, out = tmp_path / "tasks.json", tmp_path / "relabelled.json"
    source.write_text(json.dumps(doc))
    shutil.copy(building / "offices.yaml", tmp_path)
    shutil.copy(building / "offices.pgm", tmp_path)
    assert main(["tasks", "relabel", "--tasks", str(source), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'generator' holds settings this piprl's task generator lacks" in err and "nonsense" in err
    assert "link states" not in err and not out.exists()  # refused before any radio map is read
