"""Runs independent jobs (a shard of episodes each) in this process, in a local pool of worker
processes, or on Ray, and hands each job's result to the driver as it finishes.

One executor for every evaluation that shards: `rarbot eval` (a shard per object,
rarbot.eval.protocol) and `rarbot experiment` (a shard per variant and object,
rarbot.experiments.engine). A job's function is a module-level function (workers import it by
name) that keeps what it loads (memory, models) in its worker for the next job of the same run.

- workers <= 1, no Ray: the jobs run here, in order.
- workers > 1: a pool of spawned processes (a fork of a process holding LibTorch / GL state is
  unsafe), one LibTorch and MuJoCo thread each.
- ray_address given: Ray actors, one CPU each (`""`: a local Ray with `workers` CPUs; `auto` or
  `ray://HOST:PORT`: a running cluster whose nodes see the same paths)."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any


def add_ray_argument(parser: Any, what: str) -> None:
    """The verbs' --ray [ADDRESS] (rarbot eval, rarbot experiment): `what` says which files
    every node must see."""
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the episodes on Ray (--workers actors): no ADDRESS starts a local Ray; 'auto' "
        f"or ray://HOST:PORT joins a cluster (every node must see {what} at the same paths)",
    )


def init_worker() -> None:
    """One LibTorch thread per worker: the workers are the parallelism."""
    import torch

    torch.set_num_threads(1)


class JobActor:
    """A Ray actor: one worker process that keeps what its jobs loaded."""

    def __init__(self) -> None:
        init_worker()

    def run(self, fn: Callable[[Any], Any], job: Any) -> Any:
        return fn(job)


def execute(
    jobs: Sequence[Any],
    fn: Callable[[Any], Any],
    record: Callable[[Any], None],
    workers: int = 1,
    ray_address: str | None = None,
) -> None:
    """Runs fn(job) for every job; record(result) is called in this process as each finishes
    (in order here, in completion order in a pool or on Ray). An exception in a job stops the
    run and is raised here; jobs not yet started are cancelled."""
    if not jobs:
        return
    if ray_address is not None:
        _on_ray(jobs, fn, record, workers, ray_address)
    elif workers <= 1:
        init_worker()
        for job in jobs:
            record(fn(job))
    else:
        _in_pool(jobs, fn, record, workers)


def _in_pool(jobs: Sequence[Any], fn, record, workers: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("spawn")
    n = max(1, min(workers, len(jobs)))
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=init_worker) as ex:
        futures = [ex.submit(fn, job) for job in jobs]
        try:
            for f in as_completed(futures):
                record(f.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _on_ray(jobs: Sequence[Any], fn, record, workers: int, address: str) -> None:
    import ray
    from ray.util import ActorPool

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:  # a local Ray with `workers` CPUs
            # Ray nices its workers (15) to favour its own daemons; here the workers are the
            # job, as the local pool's processes are, so they run at the driver's priority.
            os.environ.setdefault("RAY_worker_niceness", "0")
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    try:
        actor = ray.remote(num_cpus=1)(JobActor)
        n = max(1, min(workers, len(jobs)))
        pool = ActorPool([actor.remote() for _ in range(n)])
        for result in pool.map_unordered(lambda a, job: a.run.remote(fn, job), list(jobs)):
            record(result)
    finally:
        if started_here:
            ray.shutdown()
