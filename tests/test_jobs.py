"""Parallel jobs: local processes and Ray give the same results for the same jobs; early stops cancel the rest."""

from __future__ import annotations

import dataclasses
import importlib.util

import pytest

from piprl.errors import InputError
from piprl.jobs import Backend, JobQueue, one_core, run_jobs
from tests.conftest import QUICK


def square_plus(x: int, y: int) -> int:
    return x * x + y


JOBS = [(i, 10 * i) for i in range(6)]


def niceness(_: int) -> int:
    import os

    return os.nice(0)


def slow_square(x: int) -> int:
    import time

    time.sleep(1.0)
    return x * x


def threads_after_one_core(_: int) -> tuple[int, list[int]]:
    import torch
    from threadpoolctl import threadpool_info

    one_core()
    return torch.get_num_threads(), [p["num_threads"] for p in threadpool_info()]


def test_process_backend_returns_every_job_once():
    got = dict(run_jobs(square_plus, JOBS, Backend(workers=2)))
    assert got == {i: square_plus(*j) for i, j in enumerate(JOBS)}
    assert dict(run_jobs(square_plus, JOBS, Backend(workers=1))) == got


def worker_pid(_: int) -> int:
    import os

    return os.getpid()


def test_fresh_processes_run_each_job_in_a_process_of_its_own():
    import os

    for workers in (1, 2):
        pids = dict(run_jobs(worker_pid, [(i,) for i in range(4)], Backend(workers=workers), fresh_process=True))
        assert len(set(pids.values())) == 4 and os.getpid() not in pids.values()
    # one job needs no process of its own: it runs here, as without fresh processes
    assert dict(run_jobs(worker_pid, [(0,)], Backend(workers=1), fresh_process=True)) == {0: os.getpid()}


def killed_on_three(x: int) -> int:
    import os
    import signal

    if x == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer ends a process
    return x


def test_a_worker_killed_by_the_system_is_one_line_that_says_what_to_do():
    with pytest.raises(InputError, match=r"worker process was killed .*for memory .*GB free now.*fewer --jobs"):
        dict(run_jobs(killed_on_three, [(i,) for i in range(5)], Backend(workers=2)))


def test_jobs_queued_while_results_come_in_run_too():
    for workers in (1, 2):
        got = {}
        with JobQueue(Backend(workers=workers)) as queue:
            assert queue.workers == workers
            queue.submit(0, square_plus, 0, 0)
            for key, result in queue.results():  # each result queues the next job, as a finished training does
                got[key] = result
                if key < 5:
                    queue.submit(key + 1, square_plus, key + 1, 1)
            assert len(queue) == 0
        assert got == {0: 0, **{k: k * k + 1 for k in range(1, 6)}}
    with JobQueue(Backend(workers=8), most_jobs=3) as queue:
        assert queue.workers == 3


def test_a_caller_is_called_back_while_it_waits():
    # what the reproduction's training bar polls with: a job that runs a while calls on_wait meanwhile
    polls = []
    with JobQueue(Backend(workers=2)) as queue:
        queue.submit("a", slow_square, 3)
        got = list(queue.results(on_wait=lambda: polls.append(len(queue)), every_s=0.1))
    assert got == [("a", 9)] and len(polls) >= 3 and set(polls) == {1}


def test_workers_end_with_a_parent_that_was_killed():
    import signal
    import subprocess
    import sys
    import time

    # a parent that starts two workers on long jobs, says their process ids, and is then killed outright
    parent = subprocess.Popen([sys.executable, "-c", (
        "import multiprocessing, time\n"
        "from piprl.jobs import Backend, JobQueue\n"
        "with JobQueue(Backend(workers=2)) as q:\n"
        "    q.submit(0, time.sleep, 0.1)\n"
        "    q.submit(1, time.sleep, 300)\n"
        "    q.submit(2, time.sleep, 300)\n"
        "    next(q.results())\n"
        "    print(*[p.pid for p in multiprocessing.active_children()], flush=True)\n"
        "    list(q.results())\n")], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    workers = [int(pid) for pid in parent.stdout.readline().split()]
    parent.send_signal(signal.SIGKILL)
    parent.wait()

    def alive(pid: int) -> bool:  # a zombie (ended, not yet reaped by whoever adopted it) counts as ended
        try:
            with open(f"/proc/{pid}/stat") as f:
                return f.read().rpartition(")")[2].split()[0] != "Z"
        except FileNotFoundError:
            return False

    deadline = time.monotonic() + 20
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(workers) >= 2 and not any(alive(p) for p in workers)


def test_a_job_keeps_to_one_thread():
    # a worker process of its own, so the limit does not stay on the test process
    for _, (torch_threads, blas_threads) in run_jobs(threads_after_one_core, [(0,), (1,)], Backend(workers=2)):
        assert torch_threads == 1 and blas_threads and set(blas_threads) == {1}


def test_stopping_early_cancels_the_rest():
    it = run_jobs(square_plus, JOBS * 20, Backend(workers=2))
    first = next(it)
    it.close()  # returns once the running jobs are done; the queued ones never start
    assert first[1] == square_plus(*(JOBS * 20)[first[0]])


def test_backend_options_are_checked():
    with pytest.raises(ValueError, match="unknown backend"):
        Backend("dask")
    with pytest.raises(ValueError, match="needs --backend ray"):
        Backend("process", address="auto")


def test_without_ray_the_command_stops_before_writing_anything(tmp_path, monkeypatch, capsys):
    from piprl.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    with pytest.raises(InputError, match=r"pip install -e '\.\[ray\]'"):
        Backend("ray")
    out = tmp_path / "eval"
    assert main(["evaluate", "--agent", "wan", "--maps", "U", "--backend", "ray", "--out", str(out)]) == 2
    assert "needs Ray" in capsys.readouterr().err and not out.exists()
    assert main(["radio", "build", "--all-tasks", "--maps", "U", "--backend", "ray"]) == 2
    assert "radio maps" not in capsys.readouterr().err  # refused before its progress bar


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is an optional extra: pip install -e '.[ray]'")
def test_ray_gives_what_processes_give():
    from piprl.experiments.evaluate import evaluate

    assert dict(run_jobs(square_plus, JOBS, Backend("ray", workers=2))) == dict(run_jobs(square_plus, JOBS))
    import os

    # a local Ray's workers run at the caller's priority (Ray's default would be nice 15)
    assert set(dict(run_jobs(niceness, [(0,), (1,)], Backend("ray", workers=2))).values()) == {os.nice(0)}

    def untimed(eps):
        return [dataclasses.replace(e, seconds=0.0) for e in eps]

    local = evaluate("wan", "U", 1, "fast", backend=Backend(workers=2), progress=False, config=QUICK)
    on_ray = evaluate("wan", "U", 1, "fast", backend=Backend("ray", workers=2), progress=False, config=QUICK)
    assert untimed(on_ray) == untimed(local)


def test_own_memory_counts_what_this_process_holds():
    """A worker's own memory counts as free to its next trace (``check_memory``): it must grow with what it holds."""
    import numpy as np

    from piprl.jobs import memory_gb, own_memory_gb

    before = own_memory_gb()
    held = np.ones(50_000_000)  # 0.4 GB, written, so resident
    assert own_memory_gb() - before > 0.3
    total, _ = memory_gb()
    assert 0 < own_memory_gb() < total
    del held
