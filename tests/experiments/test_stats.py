"""Bootstrap intervals: they cover the truth, pair by target, and say when two agents are not told apart."""

from __future__ import annotations

import numpy as np

from piprl.experiments.stats import difference_interval, mean_interval, per_target_means


def test_mean_interval_covers_the_mean_and_shrinks_with_more_targets():
    rng = np.random.default_rng(0)
    small = {str(i): v for i, v in enumerate(rng.normal(2.0, 1.0, 10))}
    large = {str(i): v for i, v in enumerate(rng.normal(2.0, 1.0, 400))}
    a, b = mean_interval(small), mean_interval(large)
    assert a.low < a.estimate < a.high and b.low < 2.0 < b.high
    assert (b.high - b.low) < (a.high - a.low)


def test_paired_difference_sees_a_small_consistent_gap():
    rng = np.random.default_rng(1)
    hard = rng.uniform(1, 10, 24)  # targets differ a lot; agent a is always 0.2 better
    a = {str(i): h - 0.2 for i, h in enumerate(hard)}
    b = {str(i): h for i, h in enumerate(hard)}
    d = difference_interval(a, b)
    assert d.high < 0 and abs(d.estimate + 0.2) < 1e-9  # pairing removes the targets' spread
    same = difference_interval(b, {k: v + rng.normal(0, 0.5) for k, v in b.items()})
    assert same.low < 0 < same.high


def test_ratio_and_per_target_means():
    assert per_target_means({"A1": [1.0, 3.0], "A2": [], "A3": [2.0]}) == {"A1": 2.0, "A3": 2.0}
    a, b = {"x": 3.0, "y": 3.0, "z": 3.0}, {"x": 10.0, "y": 10.0, "z": 10.0}
    assert difference_interval(a, b, ratio=0.6).estimate == -3.0


def test_figures_do_not_depend_on_the_order_jobs_finished_in():
    # parallel jobs store episodes as they end: the same episodes in another order must give the same bits
    rng = np.random.default_rng(2)
    episodes = {f"T{i}": list(rng.uniform(1, 9, 5) / 3) for i in range(24)}
    shuffled = {t: list(rng.permutation(episodes[t])) for t in rng.permutation(list(episodes))}
    a, b = per_target_means(episodes), per_target_means(shuffled)
    assert a == b
    assert mean_interval(a) == mean_interval(dict(reversed(list(b.items()))))
