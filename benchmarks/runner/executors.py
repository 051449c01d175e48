"""The one executor interface: local processes, inline, or Dask; and the one Ctrl-C path.

:func:`open_executor` gives a ``concurrent.futures`` executor (None for
inline), :func:`completed` yields ``(item, result)`` as tasks finish, and on
Ctrl-C cancels what has not started, still yields what is running (so its
results are written) and re-raises. :func:`run_ordered` runs a list of
:class:`~benchmarks.runner.tasks.Call` and returns the results in order.

- ``local``: a process pool, ``spawn`` context (the parent's numba OpenMP
  runtime must not be forked), each worker set up by
  :func:`benchmarks.runner.workers.init_worker` (it ends with the parent);
- ``dask``: a ``dask.distributed`` client's executor, of ``scheduler`` or of a
  LocalCluster of ``jobs`` single-threaded worker processes;
- ``inline``: this process, one task after another.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from typing import Any, Callable, Iterator, Sequence, TypeVar

from benchmarks.progress import Progress
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.tasks import Call, check_importable, execute_call
from benchmarks.runner.workers import init_worker

__all__ = ["EXECUTORS", "MAX_JOBS", "check_jobs", "open_executor", "completed", "run_ordered"]

EXECUTORS = ("local", "dask", "inline")
#: Most worker processes of one run.
MAX_JOBS = 256
T = TypeVar("T")


def check_jobs(jobs: Any, what: str = "--jobs") -> int | None:
    """``jobs`` as an int in [1, :data:`MAX_JOBS`] (None stays None: all cores)."""
    if jobs is None:
        return None
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise RunnerError(f"{what} must be an integer in [1, {MAX_JOBS}], got {jobs!r}")
    return jobs


def open_executor(stack: ExitStack, kind: str, jobs: int | None = None, scheduler: str | None = None,
                  client: Any = None) -> Executor | None:
    """An executor of ``kind`` closed with ``stack`` (None for inline).

    Parameters
    ----------
    stack : ExitStack
        Shuts the pool down (or closes the Dask client it opened) on exit.
    kind : {"local", "dask", "inline"}
    jobs : int, optional
        Worker processes (local, or a LocalCluster's); default all cores.
    scheduler : str, optional
        A Dask scheduler's address (dask).
    client : dask.distributed.Client, optional
        Used as given and left open (dask).
    """
    n = jobs or os.cpu_count() or 1
    if kind == "inline":
        return None
    if kind == "local":
        pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=init_worker, initargs=(os.getpid(),))
        stack.callback(pool.shutdown, wait=True, cancel_futures=True)
        return pool
    if kind == "dask":
        if client is None:
            try:
                from dask.distributed import Client, LocalCluster
            except ImportError:
                raise RunnerError("the dask executor needs dask.distributed: pip install -e '.[dask]'") from None
            if scheduler:
                try:
                    client = stack.enter_context(Client(scheduler, timeout="20s"))
                except (OSError, TimeoutError) as err:
                    raise RunnerError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
            else:
                cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1,
                                                           dashboard_address=None))
                client = stack.enter_context(Client(cluster))
        # pure=False: a rerun must run again, not return a cached result.
        ex = client.get_executor(pure=False)
        stack.callback(ex.shutdown, wait=False)
        return ex
    raise RunnerError(f"unknown executor {kind!r}; choose one of {', '.join(EXECUTORS)}")


def completed(executor: Executor | None, fn: Callable[[T], Any], items: Sequence[T],
              remote: bool = False) -> Iterator[tuple[T, Any]]:
    """``(item, fn(item))`` for each item, as they finish (in order when inline).

    On KeyboardInterrupt the tasks not started are cancelled, those under way
    are waited for and yielded (a second Ctrl-C stops waiting), then the
    interrupt is raised again. ``remote``: the executor runs in other
    processes, so ``fn`` and the items must be importable by module path.
    """
    if executor is None:
        for item in items:
            yield item, fn(item)
        return
    if remote:
        check_importable(fn)
        for item in items[:1]:
            check_importable(item)
    futures: dict[Future, T] = {executor.submit(fn, item): item for item in items}
    seen: set[Future] = set()
    try:
        for fut in as_completed(futures):
            seen.add(fut)
            yield futures[fut], fut.result()
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()
        running = [f for f in futures if f not in seen and not f.cancelled()]
        for fut in as_completed(running):
            if fut.exception() is None:
                yield futures[fut], fut.result()
        raise


def run_ordered(calls: Sequence[Call], jobs: int, label: str, executor: str = "local") -> list:
    """The results of ``calls`` in their order, with a progress bar on stderr.

    ``jobs`` == 1 runs them in this process; more runs them through
    ``executor`` (local processes by default) with that many workers.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number of at least 1, got {jobs!r}")
    indexed = list(enumerate(calls))
    out: list = [None] * len(indexed)
    with Progress(len(indexed), label, stream=sys.stderr) as bar, ExitStack() as stack:
        kind = "inline" if jobs == 1 else executor
        ex = open_executor(stack, kind, jobs)
        if kind != "inline" and calls:
            check_importable(calls[0])
        for (i, _), result in completed(ex, _call_indexed, indexed):
            out[i] = result
            bar.update()
    return out


def _call_indexed(item: tuple[int, Call]) -> Any:
    return execute_call(item[1])
