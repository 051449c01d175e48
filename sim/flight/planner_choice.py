"""Which planner flies a mission, with which parameters and how many iterations per period."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.api import Planner, canonical_name, make_planner
from sim.decide.planner_guard import PlannerFault, PlannerWorker
from worlds.spec import WorldError, WorldSpec


@dataclass(frozen=True)
class PlannerChoice:
    """The planner (None when flying a route), its registry name ("route" then), its
    parameters, and its iterations per sensing period."""

    planner: Planner | None
    name: str
    params: dict[str, Any]
    iterations: int


def choose_planner(spec: WorldSpec, planner: str | Planner | None, seed: int, flies_route: bool,
                   iterations: int | None) -> PlannerChoice:
    """The planner of a mission through ``spec``.

    Parameters
    ----------
    spec : WorldSpec
    planner : str, Planner or None
        A name, alias or ``package.module:Class`` (the world's own planner's
        parameters apply only to it), an instance (flown as built: its own seed
        and parameters), or None: the world's.
    seed : int
        The planner's stream of the mission seed.
    flies_route : bool
        The mission flies a given route: no planner is built.
    iterations : int or None
        Per sensing period; None: the world's (1 for a one-shot planner).

    Raises
    ------
    WorldError
        An unknown planner, or parameters it refuses (naming the world file's table).
    ValueError
        ``iterations`` not an integer of at least 1.
    PlannerFault
        The planner's module or constructor raised something else (SystemExit and
        KeyboardInterrupt included: they run on a thread of their own).
    """
    built: Planner | None = None
    if isinstance(planner, Planner):
        name, params, built = planner.name, dict(planner.params), planner
    else:
        try:
            name = canonical_name(planner or spec.planner.name)
            own = planner is None or name == canonical_name(spec.planner.name)
        except ValueError as err:
            raise WorldError(f"{'planner' if planner else f'{spec.source}: [planner] name'}: {err}") from None
        params = dict(spec.planner.params) if own else {}
    if not flies_route and built is None:
        built = _build(spec, name, seed, params)
    if iterations is None:
        iterations = 1 if built is not None and built.one_shot else spec.planner.iterations_per_period
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise ValueError(f"iterations per period must be an integer of at least 1, got {iterations!r}")
    flown = None if flies_route else built
    return PlannerChoice(flown, "route" if flies_route else name, params, int(iterations))


def _build(spec: WorldSpec, name: str, seed: int, params: dict[str, Any]) -> Planner:
    """``make_planner`` on a thread of its own: its import and constructor are planner code."""
    worker = PlannerWorker(name, None)
    try:
        return worker.call(functools.partial(make_planner, name, seed=seed, **params), where="its construction")[1]
    except PlannerFault as fault:
        if isinstance(fault.error, (ValueError, TypeError)):
            where = f"{spec.source}: [planner.params]" if params else "planner"
            raise WorldError(f"{where}: {fault.error}") from None
        raise
    finally:
        worker.close()
