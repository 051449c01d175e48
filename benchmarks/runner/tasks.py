"""What a worker runs: :func:`execute` a task, by module path.

Every executor submits :func:`execute` (``benchmarks.runner.tasks.execute``)
with a task object whose class lives in an importable module, so a worker
on a real Dask cluster, started apart from the submitting process,
unpickles both by module path. A task defined in ``__main__`` (a script run
with ``python -m``) cannot be found there: :func:`check_importable` refuses
it before any run.

A task is any object with ``run() -> dict``; :class:`Call` wraps a
module-level function and its arguments.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from benchmarks.runner.errors import RunnerError
from benchmarks.runner.provenance import now, provenance

__all__ = ["Task", "Call", "execute", "execute_call", "check_importable"]


class Task(Protocol):
    """What the runner executes: ``run()`` returns the task's result (a mapping of columns)."""

    def run(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class Call:
    """``fn(*args)`` as a task; ``fn`` must be a module-level function of an importable module."""

    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()

    def run(self) -> Any:
        return self.fn(*self.args)


def _numba_one_thread() -> None:
    # Per thread: a Dask worker's thread, or a pool worker's main thread.
    import numba

    numba.set_num_threads(1)


def execute(task: Task) -> dict[str, Any]:
    """Run ``task`` and return its result with this process's provenance block and the date."""
    _numba_one_thread()
    result = dict(task.run())
    result.update(provenance())
    result["date"] = now()
    return result


def execute_call(task: Call) -> Any:
    """Run a :class:`Call` and return what its function returns (no provenance)."""
    _numba_one_thread()
    return task.run()


def check_importable(obj: Any) -> None:
    """Refuse a task (or function) defined in ``__main__``: a separate worker cannot import it.

    Raises
    ------
    RunnerError
        Naming the object and what to do.
    """
    for o in (obj, getattr(obj, "fn", None)):
        if o is None:
            continue
        module = getattr(o, "__module__", None) if isinstance(o, (types.FunctionType, type)) else type(o).__module__
        if module in (None, "__main__", "__mp_main__"):
            name = getattr(o, "__qualname__", type(o).__qualname__)
            raise RunnerError(f"task {name} is defined in __main__, which workers on another process cannot "
                              "import; move it into a module of a package (benchmarks.runner holds the run kinds)")
