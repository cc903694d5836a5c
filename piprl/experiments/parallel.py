"""Running independent jobs in parallel: local processes by default, or Ray (a local one, or a cluster).

Jobs are top-level functions and their arguments (picklable); results come back as each job finishes, so
callers can store them at once and a stopped run loses only the jobs still running. Every job calls
:func:`one_core` itself: one core per job.
"""

from __future__ import annotations

import importlib.util
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

BACKENDS = ("process", "ray")
_NO_RAY = "--backend ray needs Ray: pip install -e '.[ray]'"


def one_core() -> None:
    """Keep this process to one thread: PyTorch's, and the BLAS and OpenMP pools NumPy's linear algebra uses
    (the path estimator's SVD at every wireless reading). A run's jobs already fill the cores, and a second
    BLAS thread per job made each reading 2.4x slower on the busy 2-core machine
    (``python benchmarks/radio_query.py --busy 1``)."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)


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
            raise ValueError(f"unknown backend {self.kind!r}; choose one of {', '.join(BACKENDS)}")
        if self.address is not None and self.kind != "ray":
            raise ValueError("--address joins a Ray cluster; it needs --backend ray")
        if self.kind == "ray" and importlib.util.find_spec("ray") is None:
            # said here, before a command writes its folder or draws its progress bar
            raise ImportError(_NO_RAY)


def run_jobs(fn: Callable, jobs: Sequence[tuple], backend: Backend = Backend()) -> Iterator[tuple[int, Any]]:
    """``(index, fn(*jobs[index]))`` for every job, in the order they finish. Closing the iterator early cancels
    the jobs that have not started."""
    if not jobs:
        return
    if backend.kind == "ray":
        yield from _run_ray(fn, jobs, backend)
        return
    workers = min(len(jobs), backend.workers or os.cpu_count() or 1)
    if workers == 1:
        for i, args in enumerate(jobs):
            yield i, fn(*args)
        return
    # spawn, not fork: a parent that has loaded Dr.Jit's LLVM or PyTorch's thread pools cannot be forked safely
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(fn, *args): i for i, args in enumerate(jobs)}
        for f in as_completed(futures):
            yield futures[f], f.result()
    finally:  # a caller that stops early (a time budget) waits for the running jobs only
        pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(fn: Callable, jobs: Sequence[tuple], backend: Backend) -> Iterator[tuple[int, Any]]:
    try:
        import ray
    except ImportError:
        raise ImportError(_NO_RAY) from None
    started_here = not ray.is_initialized()
    pending: dict = {}
    if started_here:
        # a local Ray unless an address is given; no dashboard, and its logs stay out of the way
        ray.init(address=backend.address, num_cpus=backend.workers if backend.address is None else None,
                 include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        remote = ray.remote(num_cpus=1)(fn)
        pending.update({remote.remote(*args): i for i, args in enumerate(jobs)})
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        for ref in pending:  # stopped early: jobs not yet run are dropped
            ray.cancel(ref)
        if started_here:
            ray.shutdown()
