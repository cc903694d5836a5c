"""Running independent jobs in parallel: local processes by default, or Ray (a local one, or a cluster).

Jobs are top-level functions and their arguments (picklable); results come back as each job finishes, so
callers can store them at once and a stopped run loses only the jobs still running. Every job calls
:func:`one_core` itself: one core per job.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib.util
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from piprl.errors import BadValue, WorkerDied

BACKENDS = ("process", "ray")
_NO_RAY = "--backend ray needs Ray: pip install -e '.[ray]'"


def _proc_kb(path: str, keys: tuple[str, ...]) -> dict[str, float]:
    """The ``key: N kB`` lines of a Linux /proc file, in GB; those it cannot read are left out."""
    found: dict[str, float] = {}
    try:
        with open(path) as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in keys:
                    found[key] = int(rest.split()[0]) / 1e6
    except (OSError, ValueError, IndexError):
        pass
    return found


def memory_gb() -> tuple[float | None, float | None]:
    """This machine's memory in GB: ``(total, available to a new process now)`` from Linux's MemTotal and
    MemAvailable; None where it cannot tell."""
    found = _proc_kb("/proc/meminfo", ("MemTotal", "MemAvailable"))
    return found.get("MemTotal"), found.get("MemAvailable")


def own_memory_gb() -> float:
    """What this process holds in memory now (its resident set, Linux's VmRSS) in GB; 0 where it cannot tell."""
    return _proc_kb("/proc/self/status", ("VmRSS",)).get("VmRSS", 0.0)


def one_core() -> None:
    """Keep this process to one thread: PyTorch's, and the BLAS and OpenMP pools NumPy's linear algebra uses
    (the path estimator's SVD at every wireless reading). A run's jobs already fill the cores, and a second
    BLAS thread per job made each reading 2.4x slower on the busy 2-core machine
    (``python benchmarks/radio_query.py --busy 1``)."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)


def _died() -> str:
    """What to say when a worker process ended without a result: the pool cannot go on without it."""
    total, free = memory_gb()
    now = f" ({free:.1f} of {total:.1f} GB free now)" if free is not None and total is not None else ""
    return (f"a worker process was killed before it finished, most likely for memory{now}; what finished before "
            "it is kept (stored results, radio maps in the cache): run the same command again with fewer --jobs, or "
            "with less running beside it")


def _die_with(parent_pid: int) -> None:
    """A worker's initializer: end this process when ``parent_pid`` ends, however it ends (Linux).

    A pool's workers outlive a parent that was killed (``kill``, SIGTERM, the machine's OOM killer) and go on
    computing results nobody will store: after one stopped ``piprl reproduce``, two of them ran for an hour
    beside its next run."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: signalled when the thread that started us ends
    if os.getppid() != parent_pid:  # the parent ended before the line above took effect
        os._exit(1)


@dataclass(frozen=True)
class Backend:
    """Where jobs run.

    Attributes:
        kind: ``"process"`` (local worker processes) or ``"ray"`` (``pip install -e '.[ray]'``).
        workers: most jobs at once (default: the machine's cores; with Ray, the cluster's CPUs).
        address: with Ray, the cluster to join (``ray://…`` or ``auto``); None starts a local Ray.
    """

    kind: str = "process"
    workers: int | None = None
    address: str | None = None

    def __post_init__(self):
        if self.kind not in BACKENDS:
            raise BadValue(f"unknown backend {self.kind!r}; choose one of {', '.join(BACKENDS)}")
        if self.address is not None and self.kind != "ray":
            raise BadValue("--address joins a Ray cluster; it needs --backend ray")
        if self.kind == "ray" and importlib.util.find_spec("ray") is None:
            # said here, before a command writes its folder or draws its progress bar
            raise BadValue(_NO_RAY)


class JobQueue:
    """Jobs submitted at any time, even while results come in, so that what one result makes possible (an
    evaluation, once its training is done) starts as soon as a worker is free.

    :meth:`results` yields ``(key, result)`` as each job finishes, until none is left; jobs start in the order
    they were submitted. A caller that wants to stop on time keeps at most :attr:`workers` jobs submitted and
    not yet yielded (``len(queue)``), and stops submitting at its deadline. Use it as a context manager:
    leaving it waits for the running jobs and drops the rest.
    """

    def __init__(self, backend: Backend = Backend(), most_jobs: int | None = None, fresh_process: bool = False):
        """``fresh_process``: every job runs in a process of its own, started for it and ended after it, even with
        one worker (more than one job), so what a job leaves in memory goes with it. Sionna RT's needs this: a
        process that traced floor plan after floor plan grew from 10.2 to 12.2 GB over five of them, and two
        such builds filled this 24 GiB machine."""
        self.backend, self._fresh = backend, fresh_process
        self._pending: dict = {}  # future or Ray reference -> key
        self._inline: list[tuple[Any, Callable, tuple]] = []  # one worker: run here, in order
        self._pool: ProcessPoolExecutor | None = None
        self._remote: dict = {}
        self._ray_started = False
        if backend.kind == "ray":
            try:
                import ray
            except ImportError:
                raise BadValue(_NO_RAY) from None
            if not ray.is_initialized():
                # a local Ray unless an address is given; no dashboard, and its logs stay out of the way. Ray
                # lowers its workers' priority (nice 15) for a driver that shares the machine; here the workers
                # are the work, and beside any other busy process they starved (--quick 14.5 min against 1)
                local = backend.address is None
                ray.init(address=backend.address, num_cpus=backend.workers if local else None,
                         include_dashboard=False, log_to_driver=False, configure_logging=False,
                         _system_config={"worker_niceness": 0} if local else None)
                self._ray_started = True
            self.workers = backend.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        else:
            self.workers = min(backend.workers or os.cpu_count() or 1, most_jobs or 1 << 30)
            if self.workers > 1 or (fresh_process and (most_jobs is None or most_jobs > 1)):
                # spawn, not fork: a parent that has loaded Dr.Jit's LLVM or PyTorch's thread pools cannot be
                # forked safely
                # each worker ends with this process (the pool starts them from the thread that submits)
                self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                                 mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_die_with, initargs=(os.getpid(),),
                                                 max_tasks_per_child=1 if fresh_process else None)

    def submit(self, key: Any, fn: Callable, *args) -> None:
        """Queue ``fn(*args)`` (a top-level function, picklable arguments); :meth:`results` yields
        ``(key, result)``."""
        if self.backend.kind == "ray":
            if fn not in self._remote:
                import ray

                self._remote[fn] = ray.remote(num_cpus=1, **({"max_calls": 1} if self._fresh else {}))(fn)
            self._pending[self._remote[fn].remote(*args)] = key
        elif self._pool is not None:
            self._pending[self._pool.submit(fn, *args)] = key
        else:
            self._inline.append((key, fn, args))

    def __len__(self) -> int:
        """Jobs submitted whose results have not been yielded yet."""
        return len(self._pending) + len(self._inline)

    def results(self, on_wait: Callable[[], None] | None = None, every_s: float = 5.0
                ) -> Iterator[tuple[Any, Any]]:
        """``(key, result)`` for every job, in the order they finish, jobs submitted meanwhile included;
        ``on_wait()`` runs every ``every_s`` seconds while no job finishes (a progress bar's poll)."""
        timeout = every_s if on_wait is not None else None
        while len(self):
            if self._inline:
                key, fn, args = self._inline.pop(0)
                yield key, fn(*args)
                continue
            if self.backend.kind == "ray":
                import ray

                done, _ = ray.wait(list(self._pending), num_returns=1, timeout=timeout)
                results = [(self._pending.pop(ref), ray.get(ref)) for ref in done]
            else:
                done, _ = wait(list(self._pending), timeout=timeout, return_when=FIRST_COMPLETED)
                try:
                    results = [(self._pending.pop(f), f.result()) for f in done]
                except BrokenProcessPool:
                    raise WorkerDied(_died()) from None
            if not results and on_wait is not None:
                on_wait()
            yield from results

    def close(self) -> None:
        """Wait for the running jobs and drop the rest; their results are not yielded."""
        self._inline.clear()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self.backend.kind == "ray":
            import ray

            for ref in self._pending:  # stopped early: jobs not yet run are dropped
                ray.cancel(ref)
            if self._ray_started:
                ray.shutdown()
                self._ray_started = False
        self._pending.clear()

    def __enter__(self) -> JobQueue:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_jobs(fn: Callable, jobs: Sequence[tuple], backend: Backend = Backend(), fresh_process: bool = False
             ) -> Iterator[tuple[int, Any]]:
    """``(index, fn(*jobs[index]))`` for every job, in the order they finish (``fresh_process``: each in a process
    of its own, :class:`JobQueue`). Closing the iterator early cancels the jobs that have not started."""
    if not jobs:
        return
    with JobQueue(backend, most_jobs=len(jobs), fresh_process=fresh_process) as queue:
        for i, args in enumerate(jobs):
            queue.submit(i, fn, *args)
        yield from queue.results()
