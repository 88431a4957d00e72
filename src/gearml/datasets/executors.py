"""Where shard work runs: worker processes here, or a Dask cluster (the ``executor`` group).

One executor for everything that maps a function over the shards of a dataset: simulating
them (:mod:`gearml.datasets.generation`) and computing their features for training
(:mod:`gearml.datasets.feature_cache`), so a user who moved ``generate`` to a cluster moves
feature extraction with the same ``executor=dask executor.address=tcp://...``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Sequence

__all__ = ["ExecutorConfig", "resolve_n_jobs", "run_tasks"]


@dataclass(frozen=True)
class ExecutorConfig:
    """The ``executor`` group (``conf/generate/executor/*.yaml``, also ``train executor=...``):
    where the shards are processed."""

    kind: str = "local"          # local: worker processes here | dask: a Dask cluster
    n_jobs: int | None = -1      # local: worker processes (-1 or None: one per core)
    address: str | None = None   # dask: tcp://host:8786 of a running scheduler; None: a LocalCluster
    n_workers: int = 2           # dask LocalCluster: single-threaded worker processes

    def __post_init__(self) -> None:
        if self.kind not in ("local", "dask"):
            raise ValueError(f"executor.kind = {self.kind!r}: must be local or dask")


def resolve_n_jobs(n_jobs: int | None) -> int:
    """Worker processes for ``n_jobs``: -1, 0 or None mean one per core."""
    return (os.cpu_count() or 1) if (n_jobs is None or n_jobs <= 0) else int(n_jobs)


def run_tasks(fn: Callable, tasks: Sequence[tuple], executor: ExecutorConfig,
              on_done: Callable[[int, object], None] | None = None, *,
              preload: Sequence[str] = (), initializer: Callable[[], None] | None = None) -> list:
    """``[fn(*task) for task in tasks]``, run on ``executor``; ``on_done(i, result)`` is called
    as each task finishes (in completion order), the list comes back in task order.

    Local: ``n_jobs`` worker processes started by a *forkserver* (workers fork from a clean
    server that imported ``preload`` but started no numba / OpenMP threads: forking a
    threaded parent can deadlock, and they skip the imports "spawn" would repeat), each run
    through ``initializer``; one job or one task runs here, in this process. Dask: a running
    scheduler at ``address``, else a ``LocalCluster`` of ``n_workers`` single-threaded worker
    processes for this call. A task's exception is raised here.
    """
    results: list = [None] * len(tasks)

    def done(i, value):
        results[i] = value
        if on_done is not None:
            on_done(i, value)

    if executor.kind == "dask":
        _run_dask(fn, tasks, executor, done)
        return results
    n_jobs = resolve_n_jobs(executor.n_jobs)
    if n_jobs == 1 or len(tasks) <= 1:
        for i, task in enumerate(tasks):
            done(i, fn(*task))
        return results
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    ctx = mp.get_context("forkserver")
    if preload:
        ctx.set_forkserver_preload(list(preload))
    with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx, initializer=initializer) as pool:
        futures = {pool.submit(fn, *task): i for i, task in enumerate(tasks)}
        for fut in as_completed(futures):
            done(futures[fut], fut.result())
    return results


def _run_dask(fn, tasks, executor: ExecutorConfig, done) -> None:
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if executor.address:
        client = Client(executor.address)
    else:
        cluster = LocalCluster(n_workers=int(executor.n_workers), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(fn, *task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            done(index[fut.key], fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
