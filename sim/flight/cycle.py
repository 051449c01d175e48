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
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from controllers.follower import WaypointFollower
from planning.grid import Grid
from sim.decide.autopilot import brake_point
from sim.decide.policy import Command, Decision, PlanPolicy, Proposal, Reason, Situation
from sim.decide.replanner import Replanner
from sim.decide.safety import SafetyMonitor
from sim.flight.result import Replan
from sim.sensing.perception import Perception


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

    Attributes
    ----------
    grid : Grid or None
        The planner's grid of the last replan.
    """

    def __init__(self, perception: Perception, policy: PlanPolicy, follower: WaypointFollower,
                 goal_cell: tuple[int, int], replanner: Replanner | None, safety: SafetyMonitor | None,
                 route: np.ndarray | None, watch_range: float):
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
        return self.policy.watch(occ, self.perception.crossing, position)

    def replan(self, t: float, position: np.ndarray, trigger: Reason | None = None,
               velocity: np.ndarray | None = None) -> Replan:
        """Scan, plan and decide at ``t`` (s), the vehicle at ``position`` (m) flying ``velocity`` (m/s;
        None: unknown); ``trigger`` says why (None: the sensing period; watch, evade or evading).
        Returns the log's record."""
        occ = self.sense(t, position)
        held = self.perception.held(occ)
        blocked = self.policy.plan.blocked(held, position)
        start = self._start_cell(occ, position[:2])
        occ[start] = held[start] = False  # escaping a predicted volume beats standing in it
        self.grid = Grid(occ)
        if self.replanner is None:
            return self._fly_route(t, position, trigger)
        turn = self.replanner.turn(self.grid, start, self.goal_cell)
        if turn.abandoned:
            return self._unanswered(t, position, velocity, turn.abandoned, turn.seconds, blocked)
        situation = Situation(t, position, velocity, trigger, occ, self.grid, held, self.perception.crossing, start,
                              blocked, self.perception.threats)
        verdict = self.policy.decide(situation, Proposal(turn.cells, turn.length))
        self._command(verdict.command, position)
        wp = self.policy.plan.waypoints
        return Replan(round(t, 4), verdict.reason, turn.iterations, turn.seconds, turn.length,
                      0 if wp is None else len(wp), verdict.decision, turn.cut, verdict.why)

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
