"""Comparing evaluations over training runs: the two-level interval, the per-class table, `piprl compare`."""

import json

import numpy as np
import pytest

from piprl.cli import main
from piprl.errors import InputError
from piprl.experiments.compare import compare
from piprl.experiments.stats import difference_interval, runs_difference_interval, runs_interval

HEADER = "task,map,link_state,seed,success,actions,fewest_actions,npl,seconds,oracle_actions,oracle_npl\n"


def evaluation(folder, npl_by_task: dict[str, list[float]]):
    """An evaluation folder as `piprl evaluate --out` leaves it: tasks X1–X3 LOS, X4–X6 first-order, X7–X10
    higher-order NLOS; fewest 40 actions, the oracle 50."""
    folder.mkdir(parents=True)
    rows = [HEADER]
    for task, npls in npl_by_task.items():
        state = 1 if int(task[1:]) <= 3 else 2 if int(task[1:]) <= 6 else 3
        for seed, v in enumerate(npls):
            rows.append(f"{task},X,{state},{seed},True,{round(40 * v)},40,{v},0.1,50,{round(40 * v) / 50}\n")
    (folder / "episodes.csv").write_text("".join(rows))
    return folder


def test_the_two_level_interval_holds_the_spread_between_training_runs():
    rng = np.random.default_rng(1)
    targets = rng.uniform(2, 6, size=20)
    same = np.tile(targets, (4, 1))
    d = runs_difference_interval(same + 1.0, same)
    assert (d.estimate, d.low, d.high, d.n) == pytest.approx((1.0, 1.0, 1.0, 20))
    # four runs of one agent that differ by a whole offset each: resampling runs widens the interval
    spread = same + np.array([[-0.6], [-0.2], [0.2], [0.6]])
    one_level = runs_difference_interval(spread.mean(axis=0, keepdims=True), same[:1])
    two_level = runs_difference_interval(spread, same[:1])
    assert two_level.estimate == pytest.approx(0.0, abs=1e-12) and one_level.high - one_level.low < 1e-9
    assert two_level.low < -0.2 and two_level.high > 0.2
    with pytest.raises(ValueError, match="same targets"):
        runs_difference_interval(same, same[:, :5])
    # on per-target dicts: one run a side is the report's paired bootstrap, more are resampled in two levels
    a = [{f"T{i}": v + k for i, v in enumerate(targets)} for k in (0.0, 0.5)]
    b = [{f"T{i}": v for i, v in enumerate(targets) if i != 3}]  # T3 is not in the reference
    assert runs_interval(a[:1], b) == difference_interval(a[0], b[0])
    assert runs_interval(a, b) == runs_difference_interval(np.array([[m[t] for t in sorted(b[0])] for m in a]),
                                                           np.array([[b[0][t] for t in sorted(b[0])]]))
    assert runs_interval(a, [{"elsewhere": 1.0}]) is None and runs_interval([], b) is None


def test_compare_reads_each_class_over_the_targets_every_folder_holds(tmp_path):
    base = {f"X{i}": [1.0 + 0.1 * i, 1.2 + 0.1 * i] for i in range(1, 11)}
    worse_far = {t: [v + (3.0 if int(t[1:]) >= 7 else 0.0) for v in vs] for t, vs in base.items()}
    runs = [evaluation(tmp_path / f"run{k}", {t: [v + 0.01 * k for v in vs] for t, vs in worse_far.items()})
            for k in range(2)]
    ref = evaluation(tmp_path / "ref", {t: vs for t, vs in base.items() if t != "X10"})  # one target fewer
    out = compare(runs, [ref], resamples=999)
    los, far = out["classes"]["LOS"], out["classes"]["2+-NLOS"]
    assert far["targets"] == 3 and los["targets"] == 3  # X10 is only in the runs
    assert far["verdict"] == "higher" and far["difference"][0] == pytest.approx(3.005, abs=1e-3)
    assert los["verdict"] == "not told apart" and los["per_run"] == [pytest.approx(1.3), pytest.approx(1.31)]
    assert compare([ref], runs, resamples=999)["classes"]["2+-NLOS"]["verdict"] == "lower"
    with pytest.raises(InputError, match=r"no episodes\.csv"):
        compare([tmp_path / "missing"], [ref])
    other = evaluation(tmp_path / "other", {"X1": [1.0], "X4": [1.0], "X7": [1.0]})
    with pytest.raises(ValueError, match="share no class"):
        compare([other], [ref])


def test_piprl_compare_prints_the_classes_and_writes_json(tmp_path, capsys):
    a = evaluation(tmp_path / "a", {f"X{i}": [2.0, 2.2] for i in range(1, 11)})
    b = evaluation(tmp_path / "b", {f"X{i}": [1.0, 1.2] for i in range(1, 11)})
    assert main(["compare", str(a), "--reference", str(b), "--resamples", "199", "--json",
                 str(tmp_path / "c.json")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2] == ("2+-NLOS: 4 targets; runs 2.10, mean 2.10; reference 1.10, mean 1.10; difference +1.00 "
                        "[+1.00, +1.00]: higher")
    saved = json.loads((tmp_path / "c.json").read_text())
    assert saved["classes"]["LOS"]["difference"] == [1.0, 1.0, 1.0] and saved["key"] == "npl"
    assert main(["compare", str(a), "--reference", str(b), "--over-oracle", "--resamples", "199"]) == 0
    assert "difference +0.80" in capsys.readouterr().out  # 80 and 88 actions over the oracle's 50, against 40 and 48
    assert main(["compare", str(tmp_path / "nothing"), "--reference", str(b)]) == 2
    assert "nothing: no episodes.csv" in capsys.readouterr().err
