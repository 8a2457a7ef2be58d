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
from typing import Any, Callable, Sequence

from neckid.search.config_grid import RunnerConfig

__all__ = ["RunnerConfig", "run_tasks", "cpu_count"]

def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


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


def _indexed(i: int, fn: Callable[[Any], dict], payload: Any, threads: int) -> tuple[int, dict]:
    return i, _call(fn, payload, threads)


def run_tasks(fn: Callable[[Any], dict], payloads: Sequence[Any], runner: RunnerConfig,
              *, costs: Sequence[float] | None = None, progress: Any = None,
              when_all_started: Callable[[dict[int, dict]], bool] | None = None) -> list[dict]:
    """Run ``fn(payload)`` for every payload; results in payload order.

    Args:
        fn: a module-level function (picklable).
        payloads: one per task.
        runner: where to run.
        costs: optional relative costs; tasks start largest first (better packing).
        progress: optional tqdm-like object with ``update(1)``.
        when_all_started: optional ``when_all_started(done)``, called in this process
            with the results finished so far (``{task index: result}``) each time a task
            finishes once every task has started (no more tasks than workers are left),
            until it returns True: work for the cores the last tasks leave idle. It
            starts while the workers still run the last wave (the three processes share
            the cores, which keeps both busy to the end), because when the packing is
            tight the first idle core comes only seconds before the last task ends.
            Local processes only (one worker has no idle core; a Dask cluster's cores
            are not this machine's); the tasks keep running meanwhile.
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

        par = Parallel(n_jobs=workers, backend="loky", return_as="generator_unordered", batch_size=1)
        done: dict[int, dict] = {}
        for i, res in par(delayed(_indexed)(i, fn, payloads[i], 1) for i in order):
            results[i] = done[i] = res
            if progress is not None:
                progress.update(1)
            # no more tasks left than workers: every task has started
            if (when_all_started is not None and 0 < n - len(done) <= workers
                    and when_all_started(dict(done))):
                when_all_started = None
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
