"""One sense-and-plan cycle of a flight: scan, plan, decide, and hand the follower its command.

:class:`SensePlan` is what the flight loop (sim/flight/loop.py) calls at each
sensing period, each short look between scans and each hand-back from the
safety layer: :meth:`SensePlan.sense` (a scan, no planning: a short evasion
keeps its plan), :meth:`SensePlan.watch` (a short look: True when the plan is
blocked) and :meth:`SensePlan.replan` (a scan, the planner's turn, the plan
policy's verdict, the follower's new command), which returns the log's
:class:`~sim.flight.result.Replan`. Flying a given route (no planner), it
senses and flies the route. A replan the planner gave no answer to (its
turn abandoned at the replan limit, or the planner still busy with one)
keeps the plan flown unless it is blocked, else brakes to a hover; a
planner's fault (sim/decide/planner_guard.py) goes up to the flight loop.
A path that is no way to fly (sim/decide/plan_check.py) is not flown: the
policy's verdict is ``invalid``, and the record says why.

With a latency (sim/decide/latency.py) a turn's result waits: :meth:`SensePlan.replan`
plans from where the vehicle will be when it takes effect (the last delay ahead along
the path flown), keeps the result :attr:`SensePlan.pending` and returns None; the loop
calls :meth:`SensePlan.apply` once it is due, which decides and commands then, with
the vehicle's state of that moment and the scan the planner planned on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from controllers.follower import WaypointFollower
from planning.forecast import Forecast
from planning.grid import Grid
from sim.decide.autopilot import brake_point
from sim.decide.latency import Latency, ahead
from sim.decide.policy import Command, Decision, PlanPolicy, Proposal, Reason, Situation
from sim.decide.replanner import PlannerTurn, Replanner
from sim.decide.safety import SafetyMonitor
from sim.flight.result import Replan
from sim.sensing.forecast import forecast_of
from sim.sensing.perception import Perception


@dataclass(frozen=True)
class PendingPlan:
    """A turn's result waiting for its latency: the scan it planned on (``t`` s; occupancy,
    grid and held cells), its start cell, why it ran, the turn, and when it is flown (``ready`` s)."""

    t: float
    ready: float
    trigger: Reason | None
    occ: np.ndarray
    grid: Grid
    held: np.ndarray
    start: tuple[int, int]
    turn: PlannerTurn


class SensePlan:
    """The sensing, planning and plan decisions of one flight.

    Parameters
    ----------
    perception : Perception
    policy : PlanPolicy
    follower : WaypointFollower
        Takes the policy's commands.
    goal_cell : (row, col)
    replanner : Replanner or None
        None: fly ``route`` (no planner).
    safety : SafetyMonitor or None
        Its static map is renewed every scan.
    route : ndarray, shape (n, 3), or None
        Waypoints (m) flown instead of planning.
    watch_range : float
        Metres a short look between scans reaches.
    latency : Latency, optional
        When a turn's result is flown (default: at once).

    Attributes
    ----------
    grid : Grid or None
        The planner's grid of the last replan.
    pending : PendingPlan or None
        A turn's result waiting for its latency.
    """

    def __init__(self, perception: Perception, policy: PlanPolicy, follower: WaypointFollower,
                 goal_cell: tuple[int, int], replanner: Replanner | None, safety: SafetyMonitor | None,
                 route: np.ndarray | None, watch_range: float, latency: Latency | None = None):
        self.perception = perception
        self.policy = policy
        self.follower = follower
        self.goal_cell = goal_cell
        self.replanner = replanner
        self.safety = safety
        self.route = route
        self.watch_range = float(watch_range)
        if tuple(goal_cell) != policy.goal_cell:
            raise ValueError(f"the planner's goal cell {tuple(goal_cell)} is not the policy's {policy.goal_cell}: "
                             "build both from the same goal point and frame")
        frame = perception.frame
        # A sliver of an obstacle narrower than half a sample pitch may hide past its cells (m).
        self._blind = 0.5 * frame.cell / perception.sensor.samples
        self.grid: Grid | None = None
        self._route_flown = False
        self.latency = Latency() if latency is None else latency
        self.pending: PendingPlan | None = None
        self._expected = 0.0  # the last turn's delay (s): how far ahead the next one plans from
        #: The planner plans in time (planning/api.py): its grid is the static obstacles, its plan a timed one.
        self.timed = replanner is not None and replanner.planner.plans_in_time

    @property
    def waypoints(self) -> np.ndarray | None:
        """The waypoints (m, 3) m the follower flies (the route's, or the plan's), or None."""
        return self.route if self.replanner is None else self.policy.plan.waypoints

    def sense(self, t: float, position: np.ndarray) -> np.ndarray:
        """A full scan at ``t`` (s): the prediction, the tracker, the crossing map and the
        safety layer's static map renewed; returns the planner's occupancy (rows, cols) bool."""
        p = self.perception
        occ = p.scan(t, position)
        if self.safety is not None:
            frame = p.frame
            self.safety.set_static(p.shield_static, frame.origin, frame.cell / p.sensor.samples, self._blind)
        return occ

    def watch(self, position: np.ndarray) -> bool:
        """A short look between full scans: True when the plan is newly blocked (then replan at once)."""
        occ = self.perception.look(position, self.watch_range)
        if self.timed:
            occ &= ~self.perception.tracks.moving_cells  # a tracked mover is in the timed plan already
        return self.policy.watch(occ, self.perception.crossing, position)

    def replan(self, t: float, position: np.ndarray, trigger: Reason | None = None,
               velocity: np.ndarray | None = None) -> Replan | None:
        """Scan, plan and decide at ``t`` (s), the vehicle at ``position`` (m) flying ``velocity`` (m/s;
        None: unknown); ``trigger`` says why (None: the sensing period; watch, evade or evading).
        Returns the log's record, or None when the result waits for its latency (:attr:`pending`)."""
        if self.pending is not None:
            raise RuntimeError("a replan's result is still pending: apply() it before the next replan")
        occ = self.sense(t, position)
        if self.timed:
            occ = self.perception.static_occupancy()  # the movers are in the planner's forecast
        held = self.perception.held(occ)
        blocked = self.policy.plan.blocked(held, position)
        start = self._start_cell(occ, self._plan_from(position, velocity)[:2])
        occ[start] = held[start] = False  # escaping a predicted volume beats standing in it
        self.grid = Grid(occ)
        if self.replanner is None:
            return self._fly_route(t, position, trigger)
        turn = self.replanner.turn(self.grid, start, self.goal_cell, self._forecast(t))
        if turn.abandoned:
            return self._unanswered(t, position, velocity, turn.abandoned, turn.seconds, blocked)
        delay = self._expected = self.latency.delay(turn.work, turn.seconds)
        pending = PendingPlan(t, t + delay, trigger, occ, self.grid, held, start, turn)
        if delay > 0:
            self.pending = pending
            return None
        return self._decide(pending, t, position, velocity, blocked)

    def apply(self, t: float, position: np.ndarray, velocity: np.ndarray | None) -> Replan:
        """Fly the pending result now, at ``t`` (s), the vehicle at ``position`` (m) flying ``velocity``
        (m/s): the plan decisions on the scan it planned on, with the vehicle's state of now."""
        pending, self.pending = self.pending, None
        if pending is None:
            raise RuntimeError("no replan's result is pending")
        return self._decide(pending, t, position, velocity, self.policy.plan.blocked(pending.held, position))

    def _decide(self, p: PendingPlan, t: float, position: np.ndarray, velocity: np.ndarray | None,
                blocked: bool) -> Replan:
        situation = Situation(t, position, velocity, p.trigger, p.occ, p.grid, p.held, self.perception.crossing,
                              p.start, blocked, self.perception.threats)
        turn = p.turn
        verdict = self.policy.decide(situation, Proposal(turn.cells, turn.length, turn.waits))
        self._command(verdict.command, position)
        wp = self.policy.plan.waypoints
        return Replan(round(p.t, 4), verdict.reason, turn.iterations, turn.seconds, turn.length,
                      0 if wp is None else len(wp), verdict.decision, turn.cut, verdict.why, round(t - p.t, 4))

    def _forecast(self, t: float) -> Forecast | None:
        """The tracked movers for a planner that reads them (planning/forecast.py), else None."""
        if not self.replanner.planner.reads_forecast:
            return None
        p = self.perception
        return forecast_of(p.tracks, p.frame, t, p.sensor.inflation, self.follower.speed)

    def _plan_from(self, position: np.ndarray, velocity: np.ndarray | None) -> np.ndarray:
        """Where the vehicle will be when this turn's result is flown: the last delay ahead, at the
        speed it flies (m/s), along the path it follows (the position itself without a latency)."""
        if not self.latency.waits or self._expected <= 0 or velocity is None:
            return position
        f = self.follower
        speed = min(float(np.hypot(velocity[0], velocity[1])), f.speed)
        return ahead(position, f.waypoints, f.progress, speed * self._expected)

    def _unanswered(self, t: float, position: np.ndarray, velocity: np.ndarray | None, why: str, seconds: float,
                    blocked: bool) -> Replan:
        """The planner gave no answer (abandoned at the limit, or still busy): the plan flown holds
        unless the scan found it blocked; else (or with none) the vehicle brakes to a hover."""
        plan = self.policy.plan
        decision = Decision.KEPT
        if plan.waypoints is None or blocked:
            plan.drop()
            self.policy.hold = None
            self.follower.hold(brake_point(position, velocity, self.follower.accel, self.policy.altitude))
            decision = Decision.NONE
        wp = plan.waypoints
        return Replan(round(t, 4), Reason(why), 0, seconds, float("inf"), 0 if wp is None else len(wp), decision)

    def _fly_route(self, t: float, position: np.ndarray, why: Reason | None) -> Replan:
        """Flying a given route: (again) from here after an evasion, else on."""
        if not self._route_flown or why in (Reason.EVADE, Reason.EVADING):
            self.follower.set_path(self.route.copy(), position)
            self._route_flown = True
        return Replan(round(t, 4), why or Reason.ROUTE, 0, 0.0, float("nan"), len(self.route), Decision.KEPT)

    def _command(self, command: Command, position: np.ndarray) -> None:
        if command.waypoints is not None:
            self.follower.set_path(command.waypoints, position)
        elif command.point is not None:
            self.follower.hold(command.point)

    def _start_cell(self, occ: np.ndarray, xy: np.ndarray) -> tuple[int, int]:
        """The vehicle's cell, or the nearest free cell if the prediction covers it."""
        cell = tuple(int(x) for x in self.perception.frame.world_to_cell(xy, clip=True))
        if not occ[cell] or occ.all():
            return cell
        _, idx = ndimage.distance_transform_edt(occ, return_indices=True)
        return int(idx[0][cell]), int(idx[1][cell])
