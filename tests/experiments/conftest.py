"""A tiny benchmark run shared by the benchmark's and the HTML report's tests (seconds: map U's cached radio)."""

from __future__ import annotations

import pytest

from piprl.experiments.benchmark import BenchmarkConfig, run_benchmark
from tests.conftest import QUICK

TINY_BENCHMARK = BenchmarkConfig(tasks="quick", maps="U1,U7", reference_maps="U4", agents=("oracle", "wan"),
                                 repeats=1, mode="fast", replay_agent="wan", sim=QUICK)


@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory):
    out = tmp_path_factory.mktemp("benchmark") / "run"
    return out, run_benchmark(TINY_BENCHMARK, out, progress=False, log=lambda s: None)
