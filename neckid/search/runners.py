"""Where a search's tasks run: local processes (joblib) or a Dask cluster.

A task is a picklable ``(function, payload)`` pair that returns a plain dict; a
runner maps tasks to results in task order. Every task is seeded, so the same
tasks give the same results on either backend (tested on a Dask LocalCluster).

* ``local``: joblib (loky processes), ``n_jobs=-1`` uses every core (the default,
  as ``GridSearchCV(n_jobs=-1)``); each worker's torch uses one thread, so the
  processes do not fight over the cores. ``n_jobs=1`` runs in this process.
* ``dask``: ``dask.distributed``; ``address`` names a running scheduler, otherwise
  a ``LocalCluster`` is started for the search (``processes``/``n_workers`` from the
  runner config) and closed after it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from neckid.errors import ConfigError

__all__ = ["RunnerConfig", "run_tasks", "cpu_count"]

BACKENDS = ("local", "dask")


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class RunnerConfig:
    """``runner:`` section of a grid config."""

    backend: str = "local"
    n_jobs: int = -1
    address: str | None = None
    n_workers: int = 2
    processes: bool = True
    threads_per_worker: int = 1

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ConfigError(f"runner.backend: expected one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if isinstance(self.n_jobs, bool) or not isinstance(self.n_jobs, int) or self.n_jobs == 0 \
                or self.n_jobs < -1:
            raise ConfigError(f"runner.n_jobs: an integer >= 1 or -1 (all cores), got {self.n_jobs!r}")
        if not isinstance(self.n_workers, int) or self.n_workers < 1:
            raise ConfigError(f"runner.n_workers: an integer >= 1, got {self.n_workers!r}")

    @property
    def workers(self) -> int:
        return cpu_count() if self.n_jobs == -1 else self.n_jobs


def _call(fn: Callable[[Any], dict], payload: Any, threads: int) -> dict:
    """Run one task with ``threads`` torch threads (0: leave them), restoring them after."""
    if threads <= 0:
        return fn(payload)
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        return fn(payload)
    finally:
        torch.set_num_threads(before)


def run_tasks(fn: Callable[[Any], dict], payloads: Sequence[Any], runner: RunnerConfig,
              *, costs: Sequence[float] | None = None, progress: Any = None) -> list[dict]:
    """Run ``fn(payload)`` for every payload; results in payload order.

    Args:
        fn: a module-level function (picklable).
        payloads: one per task.
        runner: where to run.
        costs: optional relative costs; tasks start largest first (better packing).
        progress: optional tqdm-like object with ``update(1)``.
    """
    n = len(payloads)
    order = list(range(n))
    if costs is not None:
        order.sort(key=lambda i: -costs[i])
    results: list[dict | None] = [None] * n
    if runner.backend == "local":
        workers = min(runner.workers, max(n, 1))
        if workers <= 1:
            for i in order:
                results[i] = _call(fn, payloads[i], max(1, cpu_count()))
                if progress is not None:
                    progress.update(1)
            return results  # type: ignore[return-value]
        from joblib import Parallel, delayed

        par = Parallel(n_jobs=workers, backend="loky", return_as="generator")
        for i, res in zip(order, par(delayed(_call)(fn, payloads[i], 1) for i in order)):
            results[i] = res
            if progress is not None:
                progress.update(1)
        return results  # type: ignore[return-value]
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if runner.address:
        client = Client(runner.address)
    else:
        cluster = LocalCluster(n_workers=runner.n_workers, processes=runner.processes,
                               threads_per_worker=runner.threads_per_worker,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        threads = runner.threads_per_worker if runner.processes else 0
        futures = {client.submit(_call, fn, payloads[i], threads, pure=False): i for i in order}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            if progress is not None:
                progress.update(1)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results  # type: ignore[return-value]
