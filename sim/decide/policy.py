"""The plan decisions of a flight, as one object: :class:`PlanPolicy`.

Every replan the flight hands the policy what it knows (a :class:`Situation`:
the sensed grids, the vehicle's state, the tracked fronts) and what the
planner offers (a :class:`Proposal`); :meth:`PlanPolicy.decide` returns a
:class:`Verdict`: the :class:`Decision`, its :class:`Reason` and what the
follower must do (:class:`Command`). Between scans :meth:`PlanPolicy.watch`
says whether a short look blocked the plan. The rules, each with its tuning
in :class:`worlds.tuning.PolicyTuning`:

- **kept**: the rest of the plan still sees its way through the grid and the
  new path is not shorter by the world's ``switch_margin``: a flight does not
  flip between two nearly equal routes because one period's iterations found
  the other.
- **switched**: a new path shorter by the margin replaces a valid plan.
- **blocked**: the plan no longer holds; the new path replaces it (**new**
  when there was none).
- **yield**: a plan blocked only by a predicted crossing (the crossing map) is
  waited on, for at most ``yield_time``, where the vehicle's braking brings it
  to rest if no front is or passes within ``yield_keep`` of there, when the
  way round is more than ``yield_ratio`` times as long (``yield_stay`` once
  waiting: hysteresis), or turns back (more than ``turn_back`` from the plan)
  without being shorter by the switch margin.
- **crossing**: the same plan with nowhere near to wait is flown on, the
  safety layer below keeping it clear: a prediction does not send the vehicle
  the long way round.
- **brake**: a blocked plan's replacement turning more than ``brake_turn``
  from the heading of a vehicle faster than ``brake_speed`` is taken only once
  it has braked (turning at speed overshoots the corner).
- **no path**: the vehicle goes to the roomiest reachable place within
  ``refuge_radius`` (hovering in a missile's way is worse), or holds.
- **invalid**: a path that is no way to fly (sim/decide/plan_check.py: not
  from the start, a jump, a standstill, a corner cut, an occupied cell, short
  of the goal) is never flown: the replan decides as if the planner had found
  none (the plan flown is kept while it holds, else the refuge or the hold of
  **no path**), and its verdict says ``invalid`` and why.

The policy's state is explicit: the :class:`~sim.decide.plan.Plan` flown, at
most one :class:`Hold` (a yield or a brake) and whether the plan is flown
knowingly through a crossing. No PyBullet: the tests build plain grids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import ndimage

from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune, segment_clear
from sim.decide.plan import Plan, polyline_length
from sim.decide.plan_check import check_plan
from sim.world.frame import GridFrame
from worlds.tuning import PolicyTuning


class Decision(StrEnum):
    """What a replan did with the plan (the log's ``decision``)."""

    KEPT = "kept"          # the current plan stays (with reason yield or crossing: waited on, or flown on)
    SWITCHED = "switched"  # a shorter path replaced a valid plan
    BLOCKED = "blocked"    # the plan was blocked (with reason brake: the vehicle brakes before the replacement)
    NEW = "new"            # the first plan
    NONE = "none"          # no plan, and none before
    INVALID = "invalid"    # the planner's path is no way to fly (the verdict's why says what): not flown


class Reason(StrEnum):
    """Why the replan happened, or what it chose (the log's ``reason``)."""

    PERIOD = "period"      # a sensing period's replan
    BLOCKED = "blocked"    # the plan was found blocked at the scan
    WATCH = "watch"        # a short look between scans found the plan blocked
    EVADE = "evade"        # the safety layer handed the plan back
    EVADING = "evading"    # during a long evasion
    ROUTE = "route"        # flying a given route (no planner)
    YIELD = "yield"        # waiting for a predicted crossing
    CROSSING = "crossing"  # flying on through a predicted crossing, nowhere to wait
    BRAKE = "brake"        # braking before a sharp replacement
    NO_PATH = "no path"    # the planner found no path
    WAIT = "wait"          # a timed plan waits where the vehicle is (sim/decide/timed_policy.py)
    ABANDONED = "abandoned"  # the planner ran past the replan limit: the plan flown (or a hover) holds
    BUSY = "busy"          # the planner still ran an abandoned replan: not called, the plan flown (or a hover) holds
    ERROR = "error"        # the planner failed (raised, or answered outside the protocol): the vehicle brakes to a hover


#: Triggers under which the vehicle has left its plan (the safety layer flew it elsewhere).
EVASIONS = (Reason.EVADE, Reason.EVADING)


class HoldKind(StrEnum):
    """Why the vehicle holds a point."""

    YIELD = "yield"
    BRAKE = "brake"
    WAIT = "wait"  # a timed plan's wait


@dataclass
class Hold:
    """The vehicle holds ``at`` ((3,) m) since ``since`` (s), for ``kind``."""

    kind: HoldKind
    since: float
    at: np.ndarray


@dataclass(frozen=True)
class Situation:
    """What the policy decides on, at one replan.

    Attributes
    ----------
    t : float
        Now, s.
    position : ndarray, shape (3,)
        The vehicle, m.
    velocity : ndarray, shape (3,), or None
        m/s (None: not known; no yield or brake is considered).
    trigger : Reason or None
        What asked for the replan (None: the sensing period).
    occupied : ndarray of bool, shape (rows, cols)
        The planner's occupancy, the start cell freed.
    grid : Grid
        The same as the planner's grid.
    held : ndarray of bool, shape (rows, cols)
        What blocks the plan already flown (the planner's occupancy less the
        motion growth beyond the vehicle's reach), the start cell freed.
    crossing : ndarray of bool, shape (rows, cols)
        The crossing map's cells (part of both).
    start : (row, col)
        The planner's start: the vehicle's cell, or the nearest free one.
    blocked : bool
        Whether the plan was blocked in ``held`` before the start was freed.
    threats : (points (m, 2) m, velocities (m, 2) m/s, times (m,) s)
        The tracked fronts.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray | None
    trigger: Reason | None
    occupied: np.ndarray
    grid: Grid
    held: np.ndarray
    crossing: np.ndarray
    start: tuple[int, int]
    blocked: bool
    threats: tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Proposal:
    """What the planner offers: its best cell path (n, 2) or None, its length (cells, inf if none),
    and from a planner that plans in time the seconds (n,) it waits in each cell (else None)."""

    cells: np.ndarray | None
    length: float
    waits: np.ndarray | None = None

    def pruned(self, grid: Grid) -> np.ndarray | None:
        """The path's waypoint cells pruned by line of sight on ``grid``, or None."""
        return prune(grid, self.cells) if math.isfinite(self.length) else None


@dataclass(frozen=True)
class Command:
    """What the follower does: fly ``waypoints`` ((m, 3) m), hold ``point`` ((3,) m), or carry on."""

    waypoints: np.ndarray | None = None
    point: np.ndarray | None = None


#: The follower carries on with what it flies.
CARRY_ON = Command()


@dataclass(frozen=True)
class Verdict:
    """A replan's decision, its reason, the follower's command and, for an invalid path, what is wrong with it."""

    decision: Decision
    reason: Reason
    command: Command
    why: str = ""


def cos_deg(degrees: float) -> float:
    """cos of ``degrees``, exactly 0 at 90 (a first leg at right angles does not turn back)."""
    c = math.cos(math.radians(degrees))
    return 0.0 if abs(c) < 1e-12 else c


class PlanPolicy:
    """The plan decisions of one flight.

    Parameters
    ----------
    frame : GridFrame
        Where the grid lies in the world.
    goal_xy : (2,) m
        The goal point.
    altitude : float
        Cruise altitude, m.
    brake_accel : float
        The follower's braking, m/s^2 (where a hold brings the vehicle to rest).
    switch_margin : float
        A new path replaces a valid plan only when shorter by this fraction
        (the world's ``[planner] switch_margin``); a way round that turns back
        needs it too.
    tuning : worlds.tuning.PolicyTuning

    Attributes
    ----------
    plan : Plan
        The plan flown.
    hold : Hold or None
        The one hold (a yield or a brake) in force.
    through_crossing : bool
        The plan is flown knowingly through a predicted crossing.
    """

    def __init__(self, frame: GridFrame, goal_xy: np.ndarray, altitude: float, brake_accel: float,
                 switch_margin: float, tuning: PolicyTuning = PolicyTuning()):
        if not (brake_accel > 0 and 0 <= switch_margin < 1):
            raise ValueError(f"need brake_accel > 0 and switch_margin in [0, 1); got {brake_accel}, {switch_margin}")
        self.frame = frame
        self.tuning = tuning
        self.altitude = float(altitude)
        self.brake_accel = float(brake_accel)
        self.switch_margin = float(switch_margin)
        self.plan = Plan(frame, goal_xy, altitude)
        #: The goal's cell, where every plan to the goal must end.
        self.goal_cell = self.plan.cell_of(self.plan.goal_xy)
        self.hold: Hold | None = None
        self.through_crossing = False

    # -- between scans ----------------------------------------------------------
    def watch(self, occ: np.ndarray, crossing: np.ndarray, position: np.ndarray) -> bool:
        """Whether a short look's occupancy ``occ`` (rows, cols) bool (modified) blocks the plan:
        then the flight scans and replans at once. The last scan's ``crossing`` counts
        too, unless the vehicle waits or flies knowingly through it."""
        if self.hold is None and not self.through_crossing:
            occ |= crossing  # a way that turns into a predicted crossing replans
        return self.plan.blocked(occ, position)

    # -- at a replan ----------------------------------------------------------------
    def decide(self, s: Situation, proposal: Proposal) -> Verdict:
        """The decision on ``proposal`` in situation ``s``; the policy's state follows it.

        A path :func:`~sim.decide.plan_check.check_plan` refuses is not flown: the
        decision is the one on no path at all, the verdict's decision ``invalid``
        and its ``why`` what is wrong with the path.
        """
        if proposal.cells is not None:
            why = check_plan(proposal.cells, s.grid, s.start, self.goal_cell)
            if why is not None:
                verdict = self._decide(s, Proposal(None, math.inf))
                return Verdict(Decision.INVALID, verdict.reason, verdict.command, why)
        return self._decide(s, proposal)

    def _decide(self, s: Situation, proposal: Proposal) -> Verdict:
        """The decision on a path that is a way to fly (or on none)."""
        reason = s.trigger or (Reason.BLOCKED if s.blocked else Reason.PERIOD)
        incumbent = self.plan.rest(s.held, s.start, s.position)
        kept_length = incumbent[1] if incumbent is not None else math.inf
        pruned = proposal.pruned(s.grid)
        new_length = polyline_length(pruned) if pruned is not None else proposal.length
        held = None
        if incumbent is None and self.plan.to_goal and s.velocity is not None:
            held = self._crossing_only(s)
            if held is not None and self.takes_way_round(new_length, held[1], waiting=self.hold is not None,
                                                         turns_back=self.turns_back(pruned, held[0], s.position)):
                held = None
        if incumbent is not None and not new_length < (1.0 - self.switch_margin) * kept_length:
            # Still valid, and the new one is not clearly shorter.
            return self._keep(s, incumbent[0], reason)
        if held is not None:
            return self._wait_or_fly_on(s, held)
        if math.isfinite(proposal.length):
            decision = Decision.SWITCHED if incumbent is not None else (
                Decision.BLOCKED if self.plan.to_goal else Decision.NEW)
            return self._replace(s, decision, reason, proposal.cells, pruned)
        return self._no_path(s)

    def _keep(self, s: Situation, rest: np.ndarray, reason: Reason) -> Verdict:
        """The plan stays; after an evasion or a wait it is flown on from here."""
        command = CARRY_ON
        if s.trigger in EVASIONS or self.hold is not None:
            command = Command(self.plan.fly(rest, s.position))  # the vehicle left the plan, or waited
        self.hold = None
        return self._verdict(Decision.KEPT, reason, command)

    def _wait_or_fly_on(self, s: Situation, held: tuple[np.ndarray, float, np.ndarray | None]) -> Verdict:
        """A plan blocked only by a predicted crossing: wait where the vehicle stops, or fly on."""
        rest, _, stop = held
        if stop is not None:
            command = CARRY_ON
            if self.hold is None:
                self.hold = Hold(HoldKind.YIELD, s.t, stop)
                command = Command(point=stop)
            return self._verdict(Decision.KEPT, Reason.YIELD, command)
        # Nowhere to wait near it: a prediction does not send the vehicle the long
        # way round (flipping back once it passed); the plan stays, the layer below
        # keeps it clear.
        command = CARRY_ON
        if s.trigger in EVASIONS or self.hold is not None:
            command = Command(self.plan.fly(rest, s.position))
        self.hold = None
        return self._verdict(Decision.KEPT, Reason.CROSSING, command)

    def _replace(self, s: Situation, decision: Decision, reason: Reason, cells: np.ndarray,
                 pruned: np.ndarray) -> Verdict:
        """The planner's path replaces the plan, unless it turns sharply at speed: then brake first."""
        stop = None
        if decision is Decision.BLOCKED and s.velocity is not None and self.sharp(pruned, s.position, s.velocity):
            if self.hold is None or s.t - self.hold.since <= self.tuning.yield_time:
                stop = self.stop_point(s.t, s.occupied, s.position, s.velocity, s.crossing, s.threats)
        if stop is not None:
            command = CARRY_ON
            if self.hold is None:
                self.hold = Hold(HoldKind.BRAKE, s.t, stop)
                command = Command(point=stop)
            return self._verdict(decision, Reason.BRAKE, command)
        self.hold = None
        return self._verdict(decision, reason, Command(self.plan.adopt(cells, pruned, s.position, to_goal=True)))

    def _no_path(self, s: Situation) -> Verdict:
        """No path to the goal: to the roomiest reachable place nearby, or hold."""
        decision = Decision.BLOCKED if self.plan.to_goal else Decision.NONE
        self.hold = None
        cells = self.refuge(s.grid, s.start)
        if cells is None:
            self.plan.drop()
            return self._verdict(decision, Reason.NO_PATH, Command(point=s.position))
        waypoints = self.plan.adopt(cells, prune(s.grid, cells), s.position, to_goal=False)
        return self._verdict(decision, Reason.NO_PATH, Command(waypoints))

    def _verdict(self, decision: Decision, reason: Reason, command: Command) -> Verdict:
        self.through_crossing = reason is Reason.CROSSING
        return Verdict(decision, reason, command)

    # -- the rules' geometry ------------------------------------------------------------
    def takes_way_round(self, new_length: float, held_length: float, waiting: bool, turns_back: bool = False) -> bool:
        """Whether a plan blocked only by a predicted crossing, ``held_length`` cells still to
        fly, is left for a way round of ``new_length`` cells: when it is about as short
        (under ``yield_ratio`` times; once waiting for the crossing, under ``yield_stay``
        times), or, for a way that ``turns_back`` from the plan, when it is shorter by the
        switch margin: turning back for a way about as long is what the wait saves, and the
        threat may close the way round next."""
        if turns_back:
            return new_length < (1.0 - self.switch_margin) * held_length
        ratio = self.tuning.yield_stay if waiting else self.tuning.yield_ratio
        return not new_length > ratio * held_length

    def first_leg(self, waypoints: np.ndarray, position: np.ndarray) -> np.ndarray | None:
        """Unit vector (2,) from ``position`` (m) to the first of waypoint cells (m, 2) at least
        ``first_leg`` cells away (nearer ones do not set a direction), or None if there is none."""
        d = self.frame.cell_to_world(waypoints) - position[:2]
        dist = np.hypot(d[:, 0], d[:, 1])
        ahead = np.flatnonzero(dist >= self.tuning.first_leg * self.frame.cell)
        return None if len(ahead) == 0 else d[ahead[0]] / dist[ahead[0]]

    def turns_back(self, new: np.ndarray | None, held: np.ndarray, position: np.ndarray) -> bool:
        """Whether the path through waypoint cells ``new`` (m, 2) sets off more than ``turn_back``
        from the plan ``held`` (k, 2) at ``position`` (m)."""
        if new is None:
            return False
        a, b = self.first_leg(new, position), self.first_leg(held, position)
        return a is not None and b is not None and float(a @ b) < cos_deg(self.tuning.turn_back)

    def sharp(self, waypoints: np.ndarray, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Whether the path through waypoint cells (m, 2) turns more than ``brake_turn`` from the
        heading of a vehicle at ``position`` (m) faster than ``brake_speed`` (``velocity``, m/s)."""
        speed = float(np.hypot(velocity[0], velocity[1]))
        if speed <= self.tuning.brake_speed:
            return False
        leg = self.first_leg(waypoints, position)
        return leg is not None and float(leg @ velocity[:2]) < math.cos(math.radians(self.tuning.brake_turn)) * speed

    def stop_point(self, t: float, occ: np.ndarray, position: np.ndarray, velocity: np.ndarray,
                   crossing: np.ndarray, threats: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray | None:
        """Where the follower's braking brings the vehicle to rest (3,) m (the point it already
        holds, if holding), if it can wait there: in sight through ``occ`` (rows, cols) bool
        (restored) and no front is, or passes (``crossing``), within ``yield_keep`` of it; else None."""
        if self.hold is not None:
            return self.hold.at
        speed = float(np.hypot(velocity[0], velocity[1]))
        stop = position.copy()
        stop[:2] += velocity[:2] * (speed / (2.0 * self.brake_accel))
        stop[2] = self.altitude
        here = self.plan.cell_of(position)
        cell = self.plan.cell_of(stop)
        was = occ[here]
        occ[here] = False
        try:
            if occ[cell] or not segment_clear(occ, here[0], here[1], cell[0], cell[1]):
                return None
        finally:
            occ[here] = was
        keep = self.tuning.yield_keep
        if crossing.any():
            rows, cols = np.nonzero(crossing)
            xy = self.frame.cell_to_world(np.column_stack([rows, cols]))
            if np.min(np.hypot(xy[:, 0] - stop[0], xy[:, 1] - stop[1])) <= keep:
                return None  # a front passes near where it would wait
        points, velocities, times = threats
        if len(points):
            now = points + velocities * (t - times)[:, None]
            if np.min(np.hypot(now[:, 0] - stop[0], now[:, 1] - stop[1])) <= keep:
                return None
        return stop

    def _crossing_only(self, s: Situation) -> tuple[np.ndarray, float, np.ndarray | None] | None:
        """If only a predicted crossing blocks the plan (for at most ``yield_time`` of waiting):
        its waypoint cells (m, 2), its length (cells) and where the vehicle may wait for the
        crossing (3,) m (None: nowhere near); else None."""
        if not s.crossing.any() or (self.hold is not None and s.t - self.hold.since > self.tuning.yield_time):
            return None
        base = s.held & ~s.crossing
        rest = self.plan.rest(base, s.start, s.position)
        if rest is None:
            return None
        return rest[0], rest[1], self.stop_point(s.t, base, s.position, s.velocity, s.crossing, s.threats)

    def refuge(self, grid: Grid, start: tuple[int, int]) -> np.ndarray | None:
        """With no path to the goal: the cells (n, 2) of the way to the reachable cell within
        ``refuge_radius`` that is farthest from every obstacle, or None when the vehicle is
        already at the safest place in reach (hovering in a missile's way is worse)."""
        occ = grid.occupied
        reach = cost_to_go(grid, start)
        near = np.isfinite(reach) & (reach <= self.tuning.refuge_radius / self.frame.cell)
        if not near.any():
            return None
        room = ndimage.distance_transform_edt(~occ)
        score = np.where(near, room, -1.0)
        target = np.unravel_index(int(np.argmax(score)), occ.shape)
        if room[target] <= room[start]:
            return None  # already the safest place in reach: hold
        return astar(grid, start, target)[0]
