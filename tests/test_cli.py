"""The command line, run in-process as a user would call it."""

from __future__ import annotations

import pytest
from PIL import Image

from piprl.cli import main
from piprl.world.maps import UNSEEN_MAPS


def test_maps_list(capsys):
    assert main(["maps", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["label", "name", "split"]
    assert len(out) == 22 + len(UNSEEN_MAPS)
    assert out[1].split()[:4] == ["A", "Bowlus", "train", "108.98"]
    assert out[21].split()[:3] == ["U", "Hometown", "test"]
    assert out[-1].split()[:3] == ["willow", "willow_wing", "unseen"]


def test_maps_show_writes_png(tmp_path, capsys):
    out = tmp_path / "bowlus.png"
    assert main(["maps", "show", "Bowlus", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size[0] > 400 and im.size[1] > 400


def test_unknown_map_is_one_clear_line(capsys):
    assert main(["maps", "show", "Bowlas"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("piprl: error: no bundled map 'Bowlas'; did you mean 'Bowlus'?")


def test_program_check_and_explain(tmp_path, capsys):
    from importlib import resources

    data = resources.files("piprl.programs") / "data"
    assert main(["program", "check", str(data / "meta.rlang"), str(data / "snr_prior.rlang")]) == 0
    assert "meta.rlang: ok" in capsys.readouterr().out
    bad = tmp_path / "bad.rlang"
    bad.write_text("Policy main:\n    Execute mvoe_forward\n")
    assert main(["program", "check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:2:13: error: unknown name 'mvoe_forward'" in err and "^" in err
    state = tmp_path / "state.json"
    state.write_text('{"snr": 12.0, "last_snr": 11.0, "movement_angle": 30.0, "pose_estimate": [1.0, 1.0, 30.0], '
                     '"last_pose_estimate": [0.0, 0.4, 30.0], "link_state_estimate": 3, '
                     '"last_link_state_estimate": 3}')
    assert main(["program", "explain", str(data / "snr_prior.rlang"), "--state", str(state), "--name",
                 "snr_prior"]) == 0
    out = capsys.readouterr().out
    assert "allowed angles: [20.0, 30.0, 40.0]" in out and "if snr_rose → True" in out


def test_tasks_list(capsys):
    assert main(["tasks", "list", "P"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("P Woonsocket: start (")
    assert len(out) == 12 and out[2].split()[0] == "P1" and out[-1].split()[0] == "P10"


def test_tasks_list_under_a_radio_world_lists_its_classes(capsys):
    # Q10 is higher-order in the quick world's set, where the generator made it, and first-order as the physical
    # and the wan world class it (tasks_physical_relabelled_v2.json, tasks_wan_relabelled_v2.json)
    assert main(["tasks", "list", "Q", "--config", "quick"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].split()[3] == "2+-NLOS"
    for world in (["--tasks", "physical_relabelled", "--config", "physical"], ["--tasks", "wan_relabelled"]):
        assert main(["tasks", "list", "Q", *world]) == 0
        assert capsys.readouterr().out.splitlines()[-1].split()[3] == "1-NLOS"


def test_radio_build_and_show_on_a_small_plan(tmp_path, capsys):
    import json

    plan = tmp_path / "room.json"
    plan.write_text(json.dumps({"bounds_m": [0, 0, 4, 3], "walls": [[[0, 0], [4, 0], [4, 0.1], [0, 0.1]],
                                                                   [[0, 2.9], [4, 2.9], [4, 3], [0, 3]]]}))
    cache = tmp_path / "cache"
    assert main(["radio", "build", str(plan), "--tx", "1.0,1.5", "--cache-dir", str(cache), "--config", "quick"]) == 0
    out = capsys.readouterr().out
    assert "LOS" in out and "cached at" in out and list((cache / "radio").glob("*.npz"))
    png = tmp_path / "radio.png"
    assert main(["radio", "show", str(plan), "--tx", "1.0,1.5", "--cache-dir", str(cache), "--config", "quick",
                 "--out", str(png)]) == 0
    assert png.exists() and png.stat().st_size > 10_000
    with pytest.raises(SystemExit) as e:  # argparse's usage error, not a traceback
        main(["radio", "build", str(plan), "--tx", "1.0"])
    assert e.value.code == 2 and "expected X,Y in metres" in capsys.readouterr().err


def test_train_resume_and_refusal(tmp_path, capsys):
    args = ["train", "--agent", "nprl", "--maps", "U1", "--max-episodes", "2", "--horizon", "40", "--config", "quick",
            "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "U1" in out and "1/1 stages done" in out and (tmp_path / "policy.pt").exists()
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path), "--resume", "--quiet"]) == 0  # options come from the checkpoint
    assert "1/1 stages done" in capsys.readouterr().out
    assert main(["train", "--out", str(tmp_path), "--resume", "--max-episodes", "5", "--quiet"]) == 2
    assert "different configuration (max_episodes)" in capsys.readouterr().err


def test_evaluate_refuses_a_checkpoint_for_a_baseline(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the default --out is runs/… under the working directory
    assert main(["evaluate", "--agent", "wan", "--checkpoint", "x.pt", "--maps", "U", "--repeats", "1"]) == 2
    assert "--checkpoint is for trained agents" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()  # nothing stamped that would refuse the next, right, command


def test_train_and_evaluate_with_a_program_of_ones_own(tmp_path, monkeypatch, capsys):
    """``piprl train --program``: a user's meta-program guides PiPRL, a broken one stops the run before it starts,
    and the policy keeps the program's text, so evaluating it later runs what it was trained with."""
    import json
    import shutil
    from importlib import resources
    from pathlib import Path

    from piprl.agents.policy_agent import PolicyAgent
    from piprl.programs.evaluator import allowed_actions
    from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG

    monkeypatch.chdir(tmp_path)
    data = resources.files("piprl.programs") / "data"
    prog = tmp_path / "prog"
    assert main(["program", "copy", str(prog)]) == 0
    assert sorted(f.name for f in prog.iterdir()) == sorted(f.name for f in data.iterdir() if f.name.endswith(".rlang"))
    shutil.copy(prog / "meta.rlang", prog / "wide.rlang")
    snr = prog / "snr_prior.rlang"
    snr.write_text(snr.read_text().replace("-10 <= wrap(angle - movement_angle) <= 10",
                                           "-30 <= wrap(angle - movement_angle) <= 30"))
    edited = snr.read_text()
    assert main(["program", "copy", str(prog)]) == 2  # never over a user's edits
    assert "already holds" in capsys.readouterr().err and snr.read_text() == edited
    state = json.loads((Path(__file__).resolve().parents[1] / "examples" / "state_nlos.json").read_text())
    args = ["train", "--maps", "U7", "--max-episodes", "2", "--horizon", "60", "--config", "quick", "--quiet"]

    typo = prog / "typo.rlang"
    typo.write_text((prog / "meta.rlang").read_text().replace("Execute reverse_aoa", "Execute revers_aoa"))
    assert main([*args, "--program", str(typo), "--out", "typo"]) == 1  # a program error, as `program check`
    err = capsys.readouterr().err
    assert "typo.rlang:13:" in err and "did you mean 'reverse_aoa'" in err
    no_main = prog / "no_main.rlang"
    no_main.write_text('import "win.rlang"\nPolicy other:\n    Execute move_forward\n')
    assert main([*args, "--program", str(no_main), "--out", "no_main"]) == 1
    assert "no Policy named 'main'" in capsys.readouterr().err
    assert main([*args, "--agent", "nprl", "--program", str(prog / "wide.rlang"), "--out", "nprl"]) == 2
    assert "NPRL runs without one" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in ("typo", "no_main", "nprl"))  # nothing written

    assert main([*args, "--program", str(prog / "wide.rlang"), "--out", "run"]) == 0
    assert "1/1 stages done" in capsys.readouterr().out
    snr.write_text("not a program any more")  # the run holds the text it trained with
    agent = PolicyAgent(tmp_path / "run" / "policy.pt")
    assert agent.name == "piprl-wide"
    wide = allowed_actions(agent.decider.program.program, "snr_prior", {**state, "Pi": WAYPOINT_ANGLES_DEG}).allowed
    assert len(wide) == 7  # ±30° about the movement angle (the SNR rose), where the paper's prior allows ±10°
    assert main(["train", "--out", "run", "--resume", "--quiet"]) == 0  # the checkpoint holds the program
    assert main(["train", "--out", "run", "--resume", "--program", str(data / "meta.rlang"), "--quiet"]) == 2
    assert "different configuration (learner)" in capsys.readouterr().err
    assert main(["evaluate", "--agent", "piprl", "--checkpoint", "run/policy.pt", "--maps", "U7", "--repeats", "1",
                 "--mode", "fast", "--jobs", "1", "--config", "quick", "--out", "eval"]) == 0  # a task id, not a map
    rows = (tmp_path / "eval" / "episodes.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rows] == ["task", "U7"]
    assert main(["evaluate", "--agent", "piprl", "--maps", "U11", "--repeats", "1", "--out", "bad"]) == 2
    assert "no task 'U11'" in capsys.readouterr().err and not (tmp_path / "bad").exists()  # nothing stamped
