"""The benchmarks still import against the package as it is now, and ``side_by_side`` measures each tree's own code."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"benchmark_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # top level only: every benchmark runs under ``if __name__ == "__main__"``
    return module


@pytest.mark.parametrize("path", sorted(BENCHMARKS.glob("*.py")), ids=lambda p: p.stem)
def test_every_benchmark_imports(path, monkeypatch):
    # `python benchmarks/NAME.py` puts the benchmarks' folder first on the path, so one may import another
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    _load(path)


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout


@pytest.fixture
def two_versions(tmp_path) -> tuple[Path, str]:
    """A repository whose commit has ``piprl.SPEED = 1`` and whose working tree has ``piprl.SPEED = 2``, with a
    benchmark printing it."""
    repo = tmp_path / "repo"
    (repo / "piprl").mkdir(parents=True)
    (repo / "piprl" / "__init__.py").write_text("SPEED = 1\n")
    (repo / "bench.py").write_text(
        "import json, sys\nimport piprl\nprint('a line for people')\n"
        "print(json.dumps({'speed': {'per_s': piprl.SPEED}, 'arg': sys.argv[1:], 'label': 'v' + str(piprl.SPEED)}))\n")
    _git(repo, "init", "--quiet")
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "--quiet", "-m", "one")
    sha = _git(repo, "rev-parse", "HEAD").strip()
    (repo / "piprl" / "__init__.py").write_text("SPEED = 2\n")
    return repo, sha


def test_side_by_side_runs_each_tree_with_its_own_code(two_versions):
    side = _load(BENCHMARKS / "side_by_side.py")
    repo, sha = two_versions
    res = side.side_by_side("bench.py", ["--x"], runs=2, warm_ups=0, against=sha, repo=repo)
    speed = res["numbers"]["speed.per_s"]
    assert (speed["here"], speed["there"], speed["ratio"]) == (2, 1, 2.0)
    assert speed["here_runs"] == [2, 2] and speed["there_runs"] == [1, 1]
    assert res["differ"] == {"label": {"here": ["v2", "v2"], "there": ["v1", "v1"]}}  # "arg" is the same: not listed
    assert res["there"] == sha
    assert _git(repo, "worktree", "list").count("\n") == 1  # the temporary worktree is gone


def test_side_by_side_tries_extra_arguments_in_this_tree(two_versions):
    side = _load(BENCHMARKS / "side_by_side.py")
    repo, sha = two_versions
    res = side.side_by_side("bench.py", ["--x"], runs=1, warm_ups=1, extra=["--y", "1"], repo=repo)
    assert res["there"] is None and res["numbers"]["speed.per_s"]["ratio"] == 1.0  # this tree on both sides
    assert res["differ"] == {"arg": {"here": [["--x", "--y", "1"]], "there": [["--x"]]}}
    both = side.side_by_side("bench.py", [], runs=1, warm_ups=0, against=sha, extra=["--y"], repo=repo)
    assert both["numbers"]["speed.per_s"]["ratio"] == 2.0 and both["differ"]["arg"] == {"here": [["--y"]],
                                                                                           "there": [[]]}


def test_side_by_side_refuses_what_it_cannot_measure(two_versions):
    side = _load(BENCHMARKS / "side_by_side.py")
    repo, sha = two_versions
    with pytest.raises(SystemExit, match="is not a commit"):
        side.side_by_side("bench.py", [], runs=1, against="no-such-rev", repo=repo)
    with pytest.raises(SystemExit, match="nothing to compare"):
        side.side_by_side("bench.py", [], runs=1, repo=repo)
    with pytest.raises(SystemExit, match="does not exist"):
        side.side_by_side("missing.py", [], runs=1, against=sha, repo=repo)
    (repo / "bench.py").write_text("print('no JSON here')\n")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "--quiet", "-am", "two")
    with pytest.raises(SystemExit, match="not a JSON object"):
        side.side_by_side("bench.py", [], runs=1, warm_ups=0, against="HEAD", repo=repo)
    assert _git(repo, "worktree", "list").count("\n") == 1
