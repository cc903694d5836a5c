"""Speed of this tree against another commit or another setting, side by side: a benchmark's runs alternate.

This VM's speed drifts by ±20 % within minutes and by a third between days, so a figure from another session says
little about a change; two versions run in turn, in the same minutes, do. ``--against REV`` checks the commit out
into a temporary git worktree; each run imports piprl from its own tree (``PYTHONPATH``, checked before the first
run). ``--extra ARGS`` adds arguments to this tree's runs only (a setting to try against the default). The
benchmark must print one JSON object as its last line, as those of ``benchmarks/`` do; every number in it (nested
keys joined by dots) is reported as the median of its runs on each side and their ratio. Other values that differ
between the sides are printed, since they say the two did not run the same thing.

    python benchmarks/side_by_side.py --against 7ef0091 -- benchmarks/env_steps.py --repeats 3
    python benchmarks/side_by_side.py --extra "--set planner.replan_on_berth=false" -- benchmarks/env_steps.py
    python benchmarks/side_by_side.py --against HEAD~1 --runs 5 -- benchmarks/episode_speed.py --agent wan

"This tree" is the working tree as it stands, uncommitted changes included. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from piprl.experiments.settings import leaves

ROOT = Path(__file__).resolve().parents[1]


def last_json(stdout: str, what: str) -> dict:
    """The JSON object on the last non-empty line of a benchmark's output."""
    lines = [line for line in stdout.splitlines() if line.strip()]
    try:
        obj = json.loads(lines[-1]) if lines else None
    except json.JSONDecodeError:
        obj = None
    if not isinstance(obj, dict):
        tail = lines[-1] if lines else "(no output)"
        raise SystemExit(f"{what}: the last line is not a JSON object: {tail[:200]}")
    return obj


def _env(tree: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _check_imports_from(tree: Path) -> None:
    """Refuse to measure when ``import piprl`` would not come from ``tree`` (an installed copy shadowing it)."""
    out = subprocess.run([sys.executable, "-c", "import piprl; print(piprl.__file__)"], env=_env(tree), cwd=tree,
                         capture_output=True, text=True, check=False)
    where = Path(out.stdout.strip() or ".").resolve()
    if out.returncode != 0 or tree.resolve() not in where.parents:
        raise SystemExit(f"piprl imports from {where} instead of {tree}: {out.stderr.strip()[-300:]}")


def run_once(tree: Path, script: str, args: Sequence[str]) -> dict:
    """One run of ``script`` (a path relative to the repository) from ``tree``: its last line's JSON, flattened."""
    path = tree / script
    if not path.is_file():
        raise SystemExit(f"{script} does not exist in {tree}")
    out = subprocess.run([sys.executable, str(path), *args], env=_env(tree), cwd=tree, capture_output=True,
                         text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{script} failed in {tree} (exit {out.returncode}):\n{out.stderr.strip()[-2000:]}")
    return dict(leaves(last_json(out.stdout, f"{script} in {tree}")))


def compare(here: list[dict], there: list[dict]) -> dict:
    """Medians per numeric key on each side, their ratio (here / there), every run's value; and the other keys
    whose values differ between runs."""
    numbers, differ = {}, {}
    keys = dict.fromkeys(k for run in here + there for k in run)
    for k in keys:
        a, b = [run.get(k) for run in here], [run.get(k) for run in there]
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in a + b)
        if numeric:
            ma, mb = statistics.median(a), statistics.median(b)
            numbers[k] = {"here": ma, "there": mb, "ratio": round(ma / mb, 3) if mb else None,
                          "here_runs": a, "there_runs": b}
        elif len({json.dumps(v, sort_keys=True) for v in a + b}) > 1:
            differ[k] = {"here": a, "there": b}
    return {"numbers": numbers, "differ": differ}


def _commit(rev: str, repo: Path) -> str:
    out = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{rev!r} is not a commit of {repo}")
    return out.stdout.strip()


def side_by_side(script: str, args: Sequence[str], runs: int, warm_ups: int = 1, against: str | None = None,
                 extra: Sequence[str] = (), repo: Path = ROOT) -> dict:
    """``runs`` runs of ``script args`` on each side, alternating, after ``warm_ups`` uncounted runs on each side (a
    fresh worktree compiles its Numba kernels on first use). "There" is commit ``against`` (or this tree when
    None), "here" this tree with ``extra`` appended to the arguments; there runs first."""
    if runs < 1 or warm_ups < 0:
        raise SystemExit(f"--runs: at least 1 (got {runs}); --warm-ups: 0 or more (got {warm_ups})")
    if against is None and not extra:
        raise SystemExit("nothing to compare: give --against REV, --extra ARGS or both")
    sha = None if against is None else _commit(against, repo)
    here_args = [*args, *extra]
    with tempfile.TemporaryDirectory(prefix="piprl-side-") as tmp:
        tree = repo if sha is None else Path(tmp) / "tree"
        if sha is not None:
            subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", "--quiet", str(tree), sha],
                           check=True)
        try:
            for t in dict.fromkeys((repo, tree)):
                _check_imports_from(t)
            for _ in range(warm_ups):
                run_once(tree, script, args)
                run_once(repo, script, here_args)
            here, there = [], []
            for i in range(runs):
                there.append(run_once(tree, script, args))
                here.append(run_once(repo, script, here_args))
                print(f"run {i + 1} of {runs} done", file=sys.stderr)
        finally:
            if sha is not None:
                subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(tree)], check=False)
    return {"script": script, "args": list(args), "there": sha, "extra": list(extra), "runs": runs,
            "warm_ups": warm_ups, **compare(here, there)}


def report(result: dict) -> None:
    here = "this tree" + (f" with {' '.join(result['extra'])}" if result["extra"] else "")
    there = result["there"][:10] if result["there"] else "this tree"
    runs = f"{result['runs']} run{'s' if result['runs'] != 1 else ''}"
    print(f"{' '.join([result['script'], *result['args']])}: {here} against {there}, {runs} each after "
          f"{result['warm_ups']} uncounted, alternating (medians; ratio = {here} / {there})")
    same = []
    for k, v in result["numbers"].items():
        if len(set(v["here_runs"] + v["there_runs"])) == 1:
            same.append(f"{k} {v['here']:,.6g}")
            continue
        ratio = "" if v["ratio"] is None else f"  {v['ratio']:.2f}x"
        print(f"  {k}: {v['here']:,.6g} against {v['there']:,.6g}{ratio}   "
              f"(runs {v['here_runs']} / {v['there_runs']})")
    if same:
        print(f"  the same in every run on both sides: {', '.join(same)}")
    for k, v in result["differ"].items():
        print(f"  {k} differs: {v['here']} / {v['there']}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        usage="%(prog)s [--against REV] [--extra ARGS] [--runs N] [--warm-ups N] -- BENCHMARK [ARGS ...]")
    ap.add_argument("--against", metavar="REV", help="the commit to measure against (a hash, tag or HEAD~1)")
    ap.add_argument("--extra", default="", metavar="ARGS",
                    help="arguments added to this tree's runs only, one quoted string (a setting to try)")
    ap.add_argument("--runs", type=int, default=3, help="runs on each side (default 3)")
    ap.add_argument("--warm-ups", type=int, default=1, help="uncounted runs on each side first (default 1)")
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    a, bench = ap.parse_args(argv[:cut]), argv[cut + 1:]
    if not bench:
        ap.error("give the benchmark after --, e.g. -- benchmarks/env_steps.py --repeats 3")
    res = side_by_side(bench[0], bench[1:], a.runs, a.warm_ups, a.against, shlex.split(a.extra))
    report(res)
    print(json.dumps(res))
