"""Can the network learn what the physics says? PPO on the LOS tasks of A–O alone, then the LOS targets of P–U.

Slow (about 10 minutes on 2 cores): ``python -m pytest -m slow tests/agents/test_representation.py``. It runs
``benchmarks/representation_check.py`` with 40 episodes per task: the learner as it is (``trig-world``
features, rewards scaled by 0.005, waypoints at the wall) against the learner as it was before the encodings
(``deg-scaled``, 0.05, 2.5 m waypoints).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tests.conftest import QUICK

OLD = "deg-scaled:scale=0.05:fixed-waypoint"
BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "representation_check.py"


def _benchmark():
    spec = importlib.util.spec_from_file_location("representation_check", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _mean(row: dict) -> float:
    return float(row["npl"].split()[0])


@pytest.mark.slow
def test_the_learner_learns_to_walk_in_line_of_sight_and_the_old_one_did_not(tmp_path):
    import torch

    torch.set_num_threads(1)
    rows = _benchmark().run(["trig-world", OLD], episodes=40, repeats=1, out=tmp_path, sim=QUICK)["rows"]
    new, old, back = rows["nprl, trig-world"], rows[f"nprl, {OLD}"], rows["reverse AoA (piprl)"]
    assert _mean(back) < 1.2
    # the learner as it is finds nearly every target and walks far straighter than the one before it
    assert new["found"] >= 0.9 and _mean(new) < 0.5 * _mean(old), (new, old)
    # the learner before the encodings, whose value loss swamped its policy, is as lost as a random walk
    assert old["found"] < 0.85 and _mean(old) > 10, old
