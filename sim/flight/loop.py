"""A steppable flight: ``reset(seed)``, then ``step()`` one control period at a time.

:class:`Flight` flies a :class:`~sim.flight.builder.Mission` (the world, the
sensor, the planner and the plan decisions) through its parts: the vehicle
step (sim/decide/autopilot.py), the flight's books (sim/flight/monitor.py), the log
writer (sim/flight/log.py) and the recorder's frame clock
(sim/video/frames.py). ``Mission.run`` is a loop around it; so is the
Gymnasium environment (sim/env.py), which passes its own velocity command
to :meth:`Flight.step` instead of the follower's.

Per control period: the follower's setpoint (or the given velocity), the
safety layer's check (it may override the follower with an evasion; the
periods it overrides, over all periods flown, are the flight's
``intervention_share``), the
PID, the world's threats moved once to where they are at the period's end,
the physics, the clearances, the log and a video frame when due; then, unless the flight is
over, what the next period starts with: a full scan and replan every
sensing period (during an evasion once it has lasted the policy's
``evade_patience``; before that, scans without planning), and a short look
every ``watch_period`` that replans at once when the remaining plan is
blocked (worlds/tuning.py: ``[policy]``). With a latency (``[mission] latency``:
sim/decide/latency.py) a replan's result is flown once its cost has passed in
simulated time; meanwhile the vehicle flies the plan it has, the scans go on,
and the planner is not called again.

A planner's fault at a replan (it raised, SystemExit and KeyboardInterrupt
included, or answered outside the protocol: sim/decide/planner_guard.py)
ends the planning: the vehicle is commanded to hover where braking brings
it to rest, the flight goes on scanning (the safety layer's map) without
planning for at least ``[policy] fault_periods`` control periods until it
is slower than ``fault_hover_speed`` (at most ``fault_brake_time``), and ends
as outcome "error" with the fault's line as its reason. A flight given a
``wall_limit`` ends as "error" at the first step past it (a hung planner
cannot hold the loop: the replan limit abandons its turn).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Callable

import numpy as np

from sim.decide.autopilot import brake_point
from sim.decide.planner_guard import PlannerFault, check_limit
from sim.decide.policy import Decision, Reason
from sim.flight.metrics import evading_samples, route_reversals
from sim.video.frames import FrameClock
from sim.flight.log import LogWriter, MissionLog
from sim.flight.monitor import FlightMonitor
from sim.flight.result import MissionResult, Replan
from worlds.spec import MAX_TIME

if TYPE_CHECKING:
    from sim.flight.builder import Mission

#: Seconds of samples the flight log grows by.
LOG_CHUNK_SECONDS = 60


class Flight:
    """One flight of ``mission``, stepped from outside.

    Parameters
    ----------
    mission : Mission
        Freshly built (not flown yet).
    max_time : float, optional
        Simulated seconds before the flight is over (timeout); default the world's.
    progress : callable(t, limit), optional
        Called about once per simulated second.
    wall_limit : float, optional
        Wall seconds the flight may take; past them it ends as "error" (None: no limit).

    Attributes
    ----------
    t : float
        Simulated seconds flown.
    done : bool
        Arrived, collided or out of time; then :meth:`result` has the outcome.
    outcome : {"arrived", "collision", "timeout", "error", "interrupted", ""}
        "" while flying; "error": the planner failed, or the wall limit was passed;
        "interrupted" after :meth:`interrupt`.
    fault : str
        The planner's fault in one line ("" when none): planning stopped, the vehicle brakes to a hover.
    setpoint : controllers.follower.Setpoint or None
        The follower's setpoint of the last step (its buffers: copy to keep),
        what the plan asked for even when :meth:`step` was given a velocity.
    """

    def __init__(self, mission: Mission, max_time: float | None = None,
                 progress: Callable[[float, float], None] | None = None, wall_limit: float | None = None):
        limit = mission.spec.mission.time_limit if max_time is None else max_time
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not (0 < limit <= MAX_TIME):
            raise ValueError(f"max_time must be seconds in (0, {MAX_TIME:g}], got {limit!r}")
        self.limit = float(limit)
        self.wall_limit = check_limit(wall_limit, "wall_limit")
        self.progress = progress
        self.mission = mission
        self._begin()

    # -- the life of a flight -----------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Fly again from the start: the mission is rebuilt (sim.flight.builder.Mission.rebuilt)
        for ``seed`` (None: its own), which draws that seed's scenario with the same options."""
        m = self.mission
        self.mission = m.rebuilt(m.seed if seed is None else seed)
        self._begin()

    def _begin(self) -> None:
        m = self.mission
        self.dt = m.vehicle.dt
        self.n_steps = int(math.ceil(self.limit / self.dt))
        self.k, self.t, self.done = 0, 0.0, False
        self.arrived, self.outcome, self.reason = False, "", ""
        self.frames = 0
        self.setpoint = None
        self.fault, self._fault_step = "", 0
        self._evading = False
        self._evade_start = 0.0
        self._overridden = 0  # control periods the safety layer overrode the command in
        self._next_scan = 0
        self._steps_per_scan = max(1, int(round(m.spec.sensor.period / self.dt)))
        self._steps_per_watch = max(1, int(round(m.spec.policy.watch_period / self.dt)))
        self._patience = m.spec.policy.evade_patience
        self._next_progress = 1.0
        self._clock = FrameClock(m.fps) if m.recorder is not None else None
        self._u = np.zeros(3)
        self._clear = np.empty(len(m.scene.obstacles))
        self._switches = m.scene.switches
        self._wall0 = time.perf_counter()
        pos, vel = m.vehicle.read_state()
        m.autopilot.hold(pos)
        reaction = m.spec.mission.ambush_reaction
        reach = m.spec.vehicle.cruise_speed * reaction
        self.monitor = FlightMonitor(m.scene.names, m.scene.active, pos, reach, floor=m.vehicle.radius,
                                     reaction=reaction)
        self.writer = LogWriter(m.scene.names, self.n_steps, LOG_CHUNK_SECONDS * m.vehicle.control_hz)
        self.writer.log.ambushes = self.monitor.ambushes  # one list, kept by the monitor
        self._schedule(0.0, self._sensed(pos))

    @property
    def evading(self) -> bool:
        """Whether the safety layer overrides the command now."""
        return self._evading

    @property
    def intervention_share(self) -> float:
        """The share of the control periods flown so far in which the safety layer overrode the command."""
        return self._overridden / self.k if self.k else 0.0

    @property
    def log(self) -> MissionLog:
        """The log so far (its arrays hold spare room until the flight is over)."""
        return self.writer.log

    # -- one control period ---------------------------------------------------
    def step(self, velocity: np.ndarray | None = None) -> bool:
        """Fly one control period; True when the flight is over.

        Parameters
        ----------
        velocity : (2,) m/s, optional
            Fly this horizontal velocity at the cruise altitude instead of
            the follower's plan; the sensor and the planner go on as usual,
            and the mission's safety layer (if it has one) checks this
            command as it checks the follower's and may override it.
        """
        if self.done:
            raise RuntimeError(f"the flight is over ({self.outcome}); reset() it to fly again")
        m = self.mission
        pos, vel = m.vehicle.read_state()
        if m.estimate is not None:  # state noise: the estimate drawn at the last period's end (the books keep the truth)
            pos, vel = m.estimate.position, m.estimate.velocity
        t = self.k * self.dt
        sp, u = self._control(t, pos, vel, velocity)
        self.setpoint = sp
        # The kinematic bodies move once per control period, to where they
        # are at its end: the clearances after the physics are then exact,
        # and a body's pose inside the period matters only to a contact,
        # which ends the flight anyway.
        m.scene.update(t + self.dt)
        m.vehicle.step(u)
        pos = self._books(t + self.dt, sp.position)
        self.k += 1
        if not self.done:
            self._schedule(self.k * self.dt, self._sensed(pos))
        return self.done

    def _sensed(self, pos: np.ndarray) -> np.ndarray:
        """The position (m, (3,)) the planner, the follower and the safety layer read from here: the true
        ``pos``, or this period's draw of the state estimate (sim/sensing/state_estimate.py)."""
        est = self.mission.estimate
        return pos if est is None else est.update(*self.mission.vehicle.read_state())[0]

    def _schedule(self, t: float, pos: np.ndarray) -> None:
        """What the period starting at ``t`` (s) starts with: scan and replan, scan, or a short look."""
        m, k = self.mission, self.k
        if self.fault:
            if k >= self._next_scan:  # no planning after a fault; the safety layer still needs its map
                m.cycle.sense(t, pos)
                self._next_scan = k + self._steps_per_scan
        elif m.cycle.pending is not None:
            self._await(t, pos)
        elif k >= self._next_scan and self._evading and t - self._evade_start < self._patience:
            m.cycle.sense(t, pos)  # a short evasion: the plan stays (replanning at once made routes flip)
            self._next_scan = k + self._steps_per_scan
        elif k >= self._next_scan:
            # A long evasion too: the layer flies the safe move nearest the
            # plan's command, so the plan must learn where the threat went.
            self._replan(t, pos, Reason.EVADING if self._evading else None)
        elif k % self._steps_per_watch == 0 and not self._evading and m.cycle.watch(pos):
            # A newly occupied cell on the way: scan and replan now, and
            # start a new sensing period from here.
            self._replan(t, pos, Reason.WATCH)

    def _await(self, t: float, pos: np.ndarray) -> None:
        """A turn's result waits for its latency: flown once due; meanwhile the plan flown goes
        on and the sensing periods scan (the safety layer's map), with no planning."""
        m = self.mission
        if t >= m.cycle.pending.ready - 1e-9:
            vel = (m.vehicle.read_state()[1] if m.estimate is None else m.estimate.velocity).copy()
            self.log.replans.append(m.cycle.apply(t, pos.copy(), vel))
        elif self.k >= self._next_scan:
            m.cycle.sense(t, pos)
            self._next_scan = self.k + self._steps_per_scan

    def _replan(self, t: float, pos: np.ndarray, trigger: Reason | None = None) -> None:
        m = self.mission
        if self.fault or m.cycle.pending is not None:  # the planner is busy: its result comes first
            return
        vel = (m.vehicle.read_state()[1] if m.estimate is None else m.estimate.velocity).copy()  # ``pos``'s state
        try:
            record = m.cycle.replan(t, pos.copy(), trigger, vel)
            if record is not None:
                self.log.replans.append(record)
        except PlannerFault as fault:
            # Planning is over: hover where braking ends, and end the flight once there.
            self.fault, self._fault_step = str(fault), self.k
            m.autopilot.hold(brake_point(pos, vel, m.follower.accel, m.altitude))
            self.log.replans.append(Replan(round(t, 4), Reason.ERROR, 0, 0.0, math.inf, 0, Decision.NONE))
        self._next_scan = self.k + self._steps_per_scan

    def _control(self, t: float, pos: np.ndarray, vel: np.ndarray, velocity: np.ndarray | None):
        """The setpoint and the acceleration command (m/s^2) of this period."""
        m = self.mission
        sp = m.autopilot.setpoint(pos, vel)
        wanted = sp.velocity if velocity is None else velocity
        target = None if m.safety is None else m.safety.check(t, pos, vel, wanted, m.perception.shield, self._evading)
        if target is not None:
            self._overridden += 1
            if not self._evading:
                self._evading = True
                self._evade_start = t
                self.log.evades.append([round(t, 4), None])
            return sp, m.velocity_hold.command(pos, vel, target, self._u)
        if self._evading:
            # Clear again: fly on from here, replanning at once.
            self._evading = False
            self.log.evades[-1][1] = round(t, 4)
            m.autopilot.hold(pos, vel)  # on at the speed it has: braking in a truck's lane is no refuge
            self._replan(t, pos, Reason.EVADE)
            sp = m.autopilot.setpoint(pos, vel)
        if velocity is not None:
            return sp, m.velocity_hold.command(pos, vel, velocity, self._u)
        return sp, m.autopilot.track(sp, pos)

    def _books(self, t: float, setpoint: np.ndarray) -> np.ndarray:
        """After the physics, at ``t`` (s): clearances, ambushes, the log, a frame, progress, the end.
        Returns the vehicle's position (3,) m (its buffer)."""
        m = self.mission
        pos, vel = m.vehicle.read_state()
        clear = m.scene.clearances(m.vehicle.body, out=self._clear)
        if m.scene.switches != self._switches:
            self._switches = m.scene.switches
            self.monitor.switched(t, m.scene.active, clear)
        self.monitor.observe(t, pos, clear)
        self.writer.append(t, pos, vel, setpoint, clear)
        self.t = t
        if self._clock is not None and self._clock.due(t):
            m.video.record(t, pos, vel, self.log.replans, self.writer.flown[::4])
            self.frames += 1
        if self.progress is not None and t >= self._next_progress:
            self.progress(t, self.limit)
            self._next_progress += 1.0
        self._check_end(t, pos, vel)
        return pos

    def _check_end(self, t: float, pos: np.ndarray, vel: np.ndarray) -> None:
        mon, goal, tol = self.monitor, self.mission.goal_xy, self.mission.spec.mission.goal_tolerance
        if self.fault:
            self._check_braked(vel)
            return
        if mon.contact:
            self.reason, self.outcome = f"collision with {mon.min_clearance_to} at t = {t:.2f} s", "collision"
            broke = self.mission.tracks.over_bound
            if broke:  # the shield promised nothing then: say so
                t_b, tid, speed = broke[0]
                self.reason += (f" (the shield's assumption was broken: track {tid} moved at {speed:g} m/s, over "
                                f"the bound of {self.mission.spec.tracks.speed_bound:g} m/s, at t = {t_b:g} s)")
        elif math.hypot(pos[0] - goal[0], pos[1] - goal[1]) <= tol:
            self.arrived, self.outcome = True, "arrived"
            self.reason = f"reached the goal within {tol:g} m"
        elif self.k + 1 == self.n_steps:
            why = self.log.replans[-1].reason if self.log.replans else ""
            self.outcome = "timeout"
            self.reason = f"time limit of {self.limit:g} s reached" + (" with no path to the goal" if why == Reason.NO_PATH else "")
        elif self.wall_limit is not None and time.perf_counter() - self._wall0 > self.wall_limit:
            self.outcome = "error"
            self.reason = f"the flight ran past its wall limit of {self.wall_limit:g} s (at t = {t:.2f} s simulated)"
        self.done = bool(self.outcome)

    def interrupt(self, why: str = "interrupted") -> None:
        """End the flight where it is, between two control periods: outcome "interrupted",
        ``why`` (and the time) its reason; :meth:`result` then returns the flight so far."""
        if not self.done:
            self.outcome, self.reason, self.done = "interrupted", f"{why} at t = {self.t:.2f} s", True

    def _check_braked(self, vel: np.ndarray) -> None:
        """After a planner's fault: over once the vehicle hovers, has braked for ``[policy]
        fault_brake_time``, touched something, or ran out of time; outcome "error", the fault its reason."""
        tune = self.mission.spec.policy
        steps = self.k + 1 - self._fault_step
        slow = steps >= tune.fault_periods and math.hypot(vel[0], vel[1]) < tune.fault_hover_speed
        contact = self.monitor.contact
        if slow or contact or steps * self.dt >= tune.fault_brake_time or self.k + 1 == self.n_steps:
            self.outcome, self.done = "error", True
            self.reason = self.fault + (f"; touched {self.monitor.min_clearance_to} while braking" if contact else "")

    # -- the outcome ------------------------------------------------------------
    def result(self) -> tuple[MissionResult, MissionLog]:
        """The outcome and the log of the finished flight (call once, when :attr:`done`)."""
        if not self.done:
            raise RuntimeError("the flight is not over yet: step() until it returns True")
        if self._evading:
            self.log.evades[-1][1] = round(self.t, 4)
        log = self.writer.finish()
        m, mon = self.mission, self.monitor
        decisions = [r.decision for r in log.replans]
        result = MissionResult(
            world=m.spec.name, planner=m.planner_name, seed=m.seed, arrived=self.arrived, reason=self.reason,
            flight_time=float(log.t[-1]) if len(log.t) else 0.0, distance=mon.distance, replans=len(log.replans),
            min_clearance=mon.min_clearance, min_clearance_to=mon.min_clearance_to,
            planning_seconds=sum(r.seconds for r in log.replans), wall_seconds=time.perf_counter() - self._wall0,
            max_period_planning=max((r.seconds for r in log.replans), default=0.0), frames=self.frames,
            ambushes=len(log.ambushes), outcome=self.outcome, reversals=route_reversals(log.position, self.dt),
            plan_reversals=route_reversals(log.position, self.dt, exclude=evading_samples(log.t, log.evades)),
            evades=len(log.evades), kept=decisions.count(Decision.KEPT), switched=decisions.count(Decision.SWITCHED),
            blocked=decisions.count(Decision.BLOCKED), nominal=m.nominal, cut=sum(r.cut for r in log.replans),
            abandoned=sum(r.reason in (Reason.ABANDONED, Reason.BUSY) for r in log.replans),
            intervention_share=self.intervention_share, invalid=decisions.count(Decision.INVALID),
            over_bound=len(m.tracks.over_bound),
        )
        return result, log
