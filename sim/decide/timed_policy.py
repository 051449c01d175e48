"""The plan decisions for a planner that plans in time: :class:`TimedPolicy`.

A planner with ``plans_in_time`` (planning/api.py; SIPP, planning/time_planners.py)
has already put the movers' future into its plan: which cells, and how long to
wait in each. The hand-made rules :class:`~sim.decide.policy.PlanPolicy` keeps
around a snapshot planner (the crossing map, waiting for a crossing, flying on
through it, braking before a sharp replacement, the switch margin) are left
out; the timed plan is flown as given, re-made every replan:

- **new / switched**: the plan is flown to its first wait (the follower stops
  there) or, waiting nowhere, to the goal; the same waypoints as the plan flown
  are **kept** (the follower carries on).
- **wait**: a plan that waits where it starts holds the centre of the start
  cell until a replan's plan sets off.
- **no path**: no timed way (not even on the bare forecast): the vehicle brakes
  to a hover; the shield keeps a mover out of contact.
- **invalid**: a path :func:`~sim.decide.plan_check.check_plan` refuses is not
  flown, as in :class:`PlanPolicy`.

The grids it decides on hold the static obstacles only (sim/sensing/perception.py's
``static_occupancy``): a plan is blocked by what does not move. Kinodynamics are
not planned (planning/time_planners.py says so): a wait that a fast vehicle
cannot make in its cell is braked into, the shield below keeping it clear.
"""

from __future__ import annotations

import numpy as np

from planning.smoothing import prune
from sim.decide.autopilot import brake_point
from sim.decide.plan_check import check_plan
from sim.decide.policy import (CARRY_ON, Command, Decision, Hold, HoldKind, PlanPolicy, Proposal, Reason, Situation,
                               Verdict)


def first_wait(waits: np.ndarray | None) -> int:
    """Index of the first cell a timed plan waits in, of its (k,) waits (s); the last cell when none."""
    if waits is None or len(waits) < 2:
        return 0 if waits is None else len(waits) - 1
    idx = np.flatnonzero(waits[:-1] > 0)
    return int(idx[0]) if len(idx) else len(waits) - 1


class TimedPolicy(PlanPolicy):
    """The plan decisions of a flight whose planner plans in time (the same constructor as
    :class:`PlanPolicy`; its tuning's crossing, yield and brake rules are not used)."""

    def watch(self, occ: np.ndarray, crossing: np.ndarray, position: np.ndarray) -> bool:
        """Whether a short look's static occupancy ``occ`` (rows, cols) bool blocks the plan (no crossing map)."""
        return self.plan.blocked(occ, position)

    def decide(self, s: Situation, proposal: Proposal) -> Verdict:
        """The decision on the timed plan ``proposal`` (cells and waits) in situation ``s``."""
        if proposal.cells is None:
            return self._stop(s)
        why = check_plan(proposal.cells, s.grid, s.start, self.goal_cell)
        if why is not None:
            verdict = self._stop(s)
            return Verdict(Decision.INVALID, verdict.reason, verdict.command, why)
        cells = proposal.cells
        cut = first_wait(proposal.waits)
        if cut == 0 and len(cells) > 1:
            return self._wait(s, cells)
        fly = cells[: cut + 1]
        to_goal = cut == len(cells) - 1
        pruned = prune(s.grid, fly)
        first = self.plan.waypoints is None
        same = (self.hold is None and s.trigger is None and not first
                and self.plan.to_goal == to_goal and self._same_way(pruned, s))
        if same:
            self.plan.cells = cells
            return self._verdict(Decision.KEPT, s.trigger or Reason.PERIOD, CARRY_ON)
        decision = Decision.NEW if first else Decision.SWITCHED
        self.hold = None
        self.plan.adopt(cells if to_goal else fly, pruned, s.position, to_goal=to_goal)
        waypoints = self.plan.waypoints
        return self._verdict(decision, s.trigger or (Reason.BLOCKED if s.blocked else Reason.PERIOD),
                             Command(waypoints))

    def _same_way(self, pruned: np.ndarray, s: Situation) -> bool:
        """Whether waypoint cells ``pruned`` (m, 2) are the rest of the plan flown (no new command needed)."""
        old = self.plan.waypoint_cells
        rest = old[-len(pruned):] if len(old) >= len(pruned) else None
        return rest is not None and np.array_equal(rest[1:], pruned[1:]) and bool(
            not self.plan.blocked(s.held, s.position))

    def _wait(self, s: Situation, cells: np.ndarray) -> Verdict:
        """The plan waits where it starts: hold the start cell's centre (a command only when newly held)."""
        here = self.frame.cell_to_world(cells[:1])[0]
        point = np.array([here[0], here[1], self.altitude])
        first = self.plan.waypoints is None
        self.plan.adopt(cells[:1], cells[:1], s.position, to_goal=False)
        if self.hold is not None and self.hold.kind is HoldKind.WAIT and np.allclose(self.hold.at, point):
            return self._verdict(Decision.KEPT, Reason.WAIT, CARRY_ON)
        self.hold = Hold(HoldKind.WAIT, s.t, point)
        # A path to the point, not a point hold: the follower brakes along it instead of the PID's pull.
        return self._verdict(Decision.NEW if first else Decision.SWITCHED, Reason.WAIT, Command(point[None]))

    def _stop(self, s: Situation) -> Verdict:
        """No timed way: brake to a hover where the vehicle is."""
        decision = Decision.BLOCKED if self.plan.to_goal else Decision.NONE
        self.plan.drop()
        self.hold = None
        return self._verdict(decision, Reason.NO_PATH, Command(point=brake_point(s.position, s.velocity,
                                                                                 self.brake_accel, self.altitude)))
