"""Runs independent tasks (one closed-loop simulation each) in worker processes."""

import multiprocessing
from collections.abc import Callable, Iterable, Iterator


def results_as_completed(
    function: Callable[[dict], dict],
    tasks: Iterable[dict],
    *,
    workers: int,
    max_tasks_per_child: int | None = None,
) -> Iterator[dict]:
    """function(task) for every task: in this process and in order for one worker, else in
    a 'spawn' process pool of `workers` processes (Drake objects do not pickle, so a task
    carries its scenario as YAML text) in the order they complete, one task at a time.
    max_tasks_per_child: a worker is replaced after that many tasks (None: never)."""
    if workers == 1:
        for task in tasks:
            yield function(task)
        return
    with multiprocessing.get_context("spawn").Pool(
        workers, maxtasksperchild=max_tasks_per_child
    ) as pool:
        yield from pool.imap_unordered(function, tasks, chunksize=1)
