"""Runs independent tasks (one closed-loop simulation each) in worker processes: a local
process pool, or Ray tasks on a running cluster or a local one."""

import multiprocessing
from collections.abc import Callable, Iterable, Iterator

BACKENDS = ("pool", "ray")
"""Where the tasks run: this machine's process pool, or Ray (the optional `cluster` extra)."""


def results_as_completed(
    function: Callable[[dict], dict],
    tasks: Iterable[dict],
    *,
    workers: int,
    max_tasks_per_child: int | None = None,
    backend: str = "pool",
    address: str | None = None,
) -> Iterator[dict]:
    """function(task) for every task, in the order they complete. With backend "pool": in
    this process and in order for one worker, else in a 'spawn' process pool of `workers`
    processes (Drake objects do not pickle, so a task carries its scenario as YAML text),
    one task at a time; max_tasks_per_child: a worker is replaced after that many tasks
    (None: never). With backend "ray": one Ray task per task (one CPU each) on the cluster
    at `address` ("auto": the one this machine belongs to; HOST:PORT), or without an
    address on a local Ray of `workers` CPUs."""
    if backend == "ray":
        yield from _ray_results(function, list(tasks), workers=workers, address=address)
        return
    if backend != "pool":
        raise ValueError(f"backend: one of {', '.join(BACKENDS)}, got {backend!r}")
    if workers == 1:
        for task in tasks:
            yield function(task)
        return
    with multiprocessing.get_context("spawn").Pool(
        workers, maxtasksperchild=max_tasks_per_child
    ) as pool:
        yield from pool.imap_unordered(function, tasks, chunksize=1)


def ray_available() -> bool:
    """Whether Ray is installed (pip install -e ".[cluster]")."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _ray_results(function, tasks: list[dict], *, workers: int, address: str | None):
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(function)
        pending = [remote.remote(task) for task in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started_here:
            ray.shutdown()
