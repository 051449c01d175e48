"""The reactive layer under the planner (the shield): predicted contact -> evasive command.

Mobile robots keep two layers of decision: a global planner that proposes
a route, and under it a reactive layer that keeps the vehicle out of
contact whatever the plan says. This module is that layer, and it reads
only what the sensor saw (never the world file's truth):

- the moving threats (sim/sensing/perception.py's ``shield``): the fronts of
  :class:`~sim.sensing.tracker.ThreatTracker` and the cells of the movers of
  :class:`~sim.sensing.tracks.BodyTracker` (bodies of the opaque view, each a
  constant-velocity Kalman filter), each with its velocity and the time seen;
- the static map (perception's ``shield_static``): the sensor's samples that
  hit (k x k a cell), less the cells of the tracked movers: a mover is not a
  wall (the hunter's last scan standing in the static map caught A* on
  battlefield 7081 dithering), and a sample is finer than the obstacle's cell.

:class:`SafetyMonitor` runs every control step. It predicts the next
``horizon`` seconds of the motion the follower asks for (a double integrator
reaching the commanded velocity at the acceleration limit) and, when that
motion comes within ``clearance`` of a predicted threat point (widened by
``spread`` m/s for the time it is extrapolated: a threat may turn), it scores
candidate manoeuvres (brake, and a move at full and half speed in each of 16
directions) by their least predicted clearance to the threats and to the
static map, and returns the best one's velocity: the move nearest the command
among those that keep a buffer (from the static map, no less than the vehicle
has when it has less: parked against a wall, no move kept half a metre from it;
of them, those that do not end where a threat
fast enough to trap a vehicle at rest, ``trap_speed``, is coming in the
``rest`` seconds after the horizon, when any); with none, the one whose
predicted contact comes latest (then the one that keeps the most from the
threats on average over the horizon), among the moves after which the vehicle can
still brake to a stop short of the static map (with none of those, the one
that stops farthest from it: the last resort never moves toward what was
seen). With no threat near, it checks that the command, flown for ``commit``
seconds and then braked, stops short of the static map and never deeper than
the vehicle already is (an agent steering straight at a pillar crept into it
when each step was allowed a little deeper). What the static check flies instead (a brake
against a wall) is checked against the threats as a command is. The horizon is
stretched, at the same sample spacing, to cover braking to a stop from the
speed flown (``commit + speed / accel``: 2.25 s at 8 m/s; 1.5 s at cruise, as
tuned). Every step chooses again: a move held while it kept the buffer dashed
across a convoy lane ahead of a truck, and a held last resort ran a vehicle
between two trucks of a lane. The mission then overrides the
follower, logs an ``evade`` event, replans every sensing period once the
evasion has lasted ``[policy] evade_patience`` and hands the plan back at the
vehicle's speed when the danger is over.

What it assumes (each a field of the flight's tuning or the world's schema):

- no threat moves faster than ``[tracks] speed_bound`` (5 m/s by default); a
  track measured faster (``BodyTracker.over_bound``) breaks the assumption,
  and a flight that then touches something says so in its reason. A threat
  that moves past the association gate between two scans (above about
  11 m/s at a scan every 0.5 s) is never measured: the check cannot see it;
- a threat is sensed, and tracked as a mover (``[tracks] confirm`` scans and
  ``moved`` metres: about a second), before it is within the vehicle's
  stopping distance plus what it covers meanwhile: the sensor's ``range`` and
  ``period`` (``[sensor]``), its ``dropout``, and the line of sight. Broken by a
  Gymnasium agent accelerating to 8 m/s at a convoy truck first seen 6.6 m off
  (its velocity not yet measured), and at a ping-pong reversal, when the
  filter's track is lost and the body is new again (A* on battlefield 7081, the
  hunter). Growing an unconfirmed body at the speed bound kept that agent clear
  but cost the fast convoy's planners 8 contacts in 200 flights against 2 (the
  bodies reborn after each occlusion or reversal left no move clear): not kept;
- the vehicle brakes and turns at ``[vehicle] max_accel`` and the command
  takes hold within ``commit`` seconds at the control rate (48 Hz,
  sim/world/vehicle.py's ``CONTROL_HZ``);
- the static obstacles are where the sensor's samples hit, to within half a
  sample pitch (the ``blind`` band).

What it does not do: a confirmed track's reachable set is its constant-velocity
prediction widened by ``spread`` (0.25 m/s), not a disc grown at the speed
bound, which at the bound of 5 m/s (the cruise speed) would keep the vehicle
7.5 m from every truck and hold it out of every lane; a threat that turns
sharply (a patrol at a corner, a ping-pong reversal) departs from it faster
than that, and the shield sees the turn a scan later. There is no proof that a
backup manoeuvre exists after every accepted command: the check is of the
command's own motion over the horizon, and when no move keeps clear the last
resort buys the most time (issue 27, part 3).

Units: metres, seconds; positions are world (x, y).
"""

from __future__ import annotations

import math

import numpy as np

from sim.decide import _safety_kernels as K
from sim.decide.static_map import StaticMap
from sim.sensing.tracks import ThreatSet
from worlds.tuning import SafetyTuning


class SafetyMonitor:
    """Predicts contact over a short horizon and picks an evasive velocity.

    Parameters
    ----------
    clearance : float
        Least distance (m) kept between the vehicle's centre and a front
        cell's centre: vehicle radius plus half a cell's diagonal plus the
        tuning's margin.
    accel : float
        Acceleration limit of the manoeuvres, m/s^2.
    speed : float
        Top speed of the evasive moves, m/s (they are tried at it and at the
        tuning's ``slow_share`` of it).
    vehicle_radius : float
        Metres, for the clearance to static obstacles.
    tuning : worlds.tuning.SafetyTuning
        The horizon, its samples, the spread of a predicted front, the commit
        before braking, the buffer, the rest check and the candidate
        directions; each field says its unit and why.
    """

    def __init__(self, clearance: float, accel: float, speed: float, vehicle_radius: float,
                 tuning: SafetyTuning = SafetyTuning()):
        if not (clearance > 0 and accel > 0 and speed > 0 and vehicle_radius > 0):
            raise ValueError("safety monitor: clearance, accel, speed and vehicle_radius must be positive; "
                             f"got {clearance}, {accel}, {speed}, {vehicle_radius}")
        horizon, samples = tuning.horizon, tuning.samples
        self.tuning = tuning
        self.clearance = float(clearance)
        self.horizon = float(horizon)
        self.accel = float(accel)
        self.speed = float(speed)
        self.radius = float(vehicle_radius)
        self.spread = float(tuning.spread)
        # The samples keep their spacing when the horizon is stretched to cover braking
        # from a speed above the one it was set for (see :meth:`_stretch`).
        self._dt = horizon / samples
        n_max = max(samples, math.ceil((tuning.commit + speed / accel) / self._dt - 1e-9))
        self._taus_all = self._dt * np.arange(1, n_max + 1)
        self.taus = self._taus_all[:samples]
        #: Seconds a move is flown before the vehicle could brake (the velocity hold's lag).
        self.commit = float(tuning.commit)
        # Samples of a move flown for ``commit`` and then braked to a stop.
        self._brake_taus = np.linspace(self.commit / 2, self.commit + tuning.brake_span * speed / accel, 2 * samples)
        a = np.linspace(0.0, 2.0 * math.pi, tuning.directions, endpoint=False)
        self._dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
        self._occupied: np.ndarray | None = None  # the last sensed occupancy (rows, cols), None if empty
        # Its nearest-cell maps, made row by row as read (two full distance transforms a
        # scan were most of a battlefield flight's safety check: sim/decide/static_map.py).
        self._map: StaticMap | None = None
        self._frame: tuple[float, float, float] = (0.0, 0.0, 1.0)
        self._blind = 0.0
        #: metres an evasive move keeps beyond ``clearance`` when it can
        self.buffer = float(tuning.buffer)
        # what the commanded motion must keep before the layer hands control back (m)
        self._handback = tuning.handback * self.buffer
        #: seconds past the horizon that the place a move ends (braked to a stop) is checked
        #: for a front coming there, when several moves keep the buffer
        self.rest = float(tuning.rest)
        n_rest = tuning.rest_samples
        self._rest_steps = np.linspace(self.rest / n_rest, self.rest, n_rest)
        self._rest_taus = self.horizon + self._rest_steps
        #: m/s a front must move at for the rest check: sqrt(2 accel buffer), the speed
        #: at which it gains ``buffer`` on a vehicle that starts running from rest
        self.trap_speed = math.sqrt(2.0 * self.accel * self.buffer)
        # The candidate moves (row 0: the command, set per check) and the
        # check's buffers: it runs every control step.
        self._targets = np.vstack([np.zeros((2, 2)), self.speed * self._dirs,
                                   tuning.slow_share * self.speed * self._dirs])
        self._traj_all = np.empty((len(self._targets), n_max, 2))
        self._clear_all = np.empty((len(self._targets), n_max))
        self._brake_traj = np.empty((len(self._targets), len(self._brake_taus), 2))
        self._cmd = self._targets[:1]
        self._stretch(samples)
        self._stop_clear = np.empty((len(self._targets), len(self._brake_taus)))
        self._here = np.empty((1, 1, 2))
        self._here_clear = np.empty((1, 1))
        self._near = np.zeros(0, dtype=bool)
        self._p = np.zeros(2)
        self._v = np.zeros(2)
        self._asked = np.zeros(2)  # the command, while the static check's replacement is checked

    def _stretch(self, n: int) -> None:
        """Predict over the first ``n`` samples (a horizon of ``n`` sample steps): the views the
        check writes into. Allocation-free: the buffers are made for the longest horizon."""
        self.taus = self._taus_all[:n]
        self.horizon = float(self.taus[-1])
        self._traj, self._clear = self._traj_all[:, :n], self._clear_all[:, :n]
        self._cmd_traj, self._cmd_clear = self._traj[:1], self._clear[:1]
        self._rest_taus = self.horizon + self._rest_steps

    def set_static(self, occupied: np.ndarray, origin: tuple[float, float], cell: float, blind: float = 0.0) -> None:
        """Take the sensed occupancy (rows, cols) bool, once per scan (copied: the sensor reuses
        its buffer); ``blind`` (m): how far an obstacle may reach past its sensed cells unseen
        (half the sensor's sample pitch). Its distance maps are made as the checks read them."""
        self._occupied = None
        if occupied.any():
            if self._map is None or self._map.shape != occupied.shape:
                self._map = StaticMap(occupied.shape)
            self._map.take(occupied)
            self._occupied = self._map.occupied
        self._frame = (float(origin[0]), float(origin[1]), float(cell))
        self._blind = float(blind)

    def _trajectories(self, p: np.ndarray, v: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(k, n, 2) positions over ``taus`` when velocity ``v`` is driven to each of ``targets`` (k, 2):
        accelerate at the limit until the target velocity (reached at ``|dv| / accel``), then hold it."""
        targets = np.ascontiguousarray(targets, dtype=float)
        out = np.empty((len(targets), len(self.taus), 2))
        return K.trajectories(np.asarray(p, dtype=float), np.asarray(v, dtype=float), targets, self.taus, self.accel, out)

    def _threat_clearances(self, traj: np.ndarray, tracker: ThreatSet, t: float,
                           near: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """(k, n) least distance (m) minus ``clearance`` from each trajectory's samples to the predicted
        fronts (those with ``near`` (m,) set; default all), widened by ``spread`` for the time ahead."""
        if near is None:
            near = np.ones(len(tracker.times), dtype=bool)
        if out is None:
            out = np.empty(traj.shape[:2])
        # A moving front may turn: the farther ahead, the wider it may be.
        return K.front_clearances(traj, tracker.points, tracker.velocities, tracker.times, near, float(t),
                                  self.taus[:traj.shape[1]], self.spread, self.clearance, out)

    def _threat_clear(self, traj: np.ndarray, tracker: ThreatSet, t: float) -> np.ndarray:
        """(k,) least distance (m) minus ``clearance`` from each trajectory to the predicted fronts."""
        return self._threat_clearances(traj, tracker, t).min(axis=1)

    def _static_clearances(self, traj: np.ndarray, skip: bool = True, out: np.ndarray | None = None) -> np.ndarray:
        """(k, n) signed clearance (m) of the samples of ``traj`` (k, n, 2) to the sensed occupancy:
        the distance from the vehicle's centre to the nearest occupied cell's square, less its
        radius and the sensor's blind band (inside a cell, less how deep too); -1 less those off
        the grid. With ``skip`` the first two samples count as clear (the vehicle cannot be
        elsewhere by then). Written into ``out`` (k, n) when given."""
        if out is None:
            out = np.empty(traj.shape[:2])
        if self._occupied is None:
            out[:] = np.inf
            return out
        x0, y0, cell = self._frame
        maps = self._map.prepare(traj, x0, y0, cell)
        val = K.static_clearances(traj, *maps, x0, y0, cell, self.radius + self._blind, out)
        if skip and val.shape[1] > 2:
            val[:, :2] = np.inf
        return val

    def check(self, t: float, position: np.ndarray, velocity: np.ndarray, command: np.ndarray,
              tracker: ThreatSet, evading: bool = False) -> np.ndarray | None:
        """None when the commanded motion keeps clear of every front, else the evasive velocity.

        Parameters
        ----------
        t : float
            Now, seconds.
        position, velocity : ndarray, shape (2,) or (3,)
            The vehicle (x, y used), m and m/s.
        command : ndarray, shape (2,) or (3,)
            The velocity the follower asks for, m/s.
        tracker : ThreatSet
            The moving threats' points (the fronts and the tracked movers' cells), their
            velocities and when each was seen; anything with ``points``, ``velocities`` and ``times``.
        evading : bool
            Whether the last step evaded: then the commanded motion must keep
            half the buffer before control goes back to it (no chattering).

        Returns
        -------
        ndarray, shape (2,), or None
            The horizontal velocity (m/s) to fly instead.
        """
        m = len(tracker.times)
        if len(self._near) < m:
            self._near = np.zeros(2 * m, dtype=bool)
        near = self._near[:m]
        p, v, targets = self._p, self._v, self._targets
        p[0], p[1] = position[0], position[1]
        v[0], v[1] = velocity[0], velocity[1]
        targets[0, 0], targets[0, 1] = command[0], command[1]
        # The horizon covers braking to a stop from the speed flown, after the commit: an agent
        # at 8 m/s needs 2.25 s, not the 1.5 s set for cruise. (Not from the speed asked for: an
        # agent at rest in a street, asking for 8 m/s, had every move run into a building over
        # 2.25 s, and no evasion kept clear.)
        need = self.commit + math.hypot(v[0], v[1]) / self.accel
        n = min(max(self.tuning.samples, math.ceil(need / self._dt - 1e-9)), len(self._taus_all))
        if n != len(self.taus):
            self._stretch(n)
        any_near = False
        if m:
            any_near, least = self._command_least(p, v, tracker, t, near)
        if not any_near or least >= (self._handback if evading else 0.0):
            short = self._stop_short(p, v, evading)
            if short is None or not any_near:
                return short
            # What the static check flies instead must keep clear of the threats too (an agent
            # held braked against a wall, the command checked and not the brake, was run into by
            # a patrol it saw coming for 4 s, battlefield 41201): else it is the command evaded
            # (the moves scored against the command asked for, not the brake).
            self._asked[:] = targets[0]
            targets[0] = short
            _, least = self._command_least(p, v, tracker, t, near)
            targets[0] = self._asked
            if least >= (self._handback if evading else 0.0):
                return short
        return self._evade(p, v, tracker, t, near, evading)

    def _command_least(self, p: np.ndarray, v: np.ndarray, tracker: ThreatSet, t: float,
                       near: np.ndarray) -> tuple[bool, float]:
        """Mark in ``near`` (m,) the threat points near the vehicle at ``p``, ``v`` (2,); return whether
        any is, and the least clearance (m beyond ``clearance``; inf with none) of the command in
        the targets' row 0 to them over the horizon."""
        return K.command_clearance(
            p, v, self._cmd, self.taus, self.accel, tracker.points, tracker.velocities, tracker.times, float(t),
            self.reach_for(self.horizon), self.horizon, self.spread, self.clearance, near, self._cmd_traj,
            self._cmd_clear)

    def _evade(self, p: np.ndarray, v: np.ndarray, tracker: ThreatSet, t: float, near: np.ndarray,
               evading: bool) -> np.ndarray:
        """The evasive velocity (m/s, (2,)) for the vehicle at ``p``, ``v`` (2,) against the threat
        points with ``near`` (m,) set, the command in the targets' row 0 (see :meth:`check`)."""
        targets = self._targets
        traj = K.trajectories(p, v, targets, self.taus, self.accel, self._traj)
        threat = self._threat_clearances(traj, tracker, t, near, self._clear)  # (k, n)
        static = self._static_clearances(traj)
        # The buffer from the static map, or no less than the vehicle has now when it has less
        # (as the static check asks): parked against a wall, no move kept half a metre from it,
        # and the last resort swapped between moves along it, battlefield 41201's agent.
        self._here[0, 0] = p
        here = float(self._static_clearances(self._here, skip=False, out=self._here_clear)[0, 0])
        wall = min(self.buffer, max(here, 0.0)) - self.buffer  # <= 0: how much less than the buffer
        score = np.minimum(threat, static - wall).min(axis=1)
        # Of the moves that keep a buffer, the one nearest the commanded
        # velocity; of those, the ones that do not stop where a front is
        # coming when any do.
        good = np.flatnonzero(score >= self.buffer)
        if len(good) > 1:
            # Only a front fast enough to trap a vehicle that stops: one slower
            # than sqrt(2 accel buffer) gains less than the buffer on it running
            # from rest (a convoy's trucks; checking them too held PDACO convoy
            # 1003 and 1065 and A* 1034 back from their lanes until time ran out).
            vel = tracker.velocities
            trap = near & (vel[:, 0] ** 2 + vel[:, 1] ** 2 >= self.trap_speed ** 2)
            if trap.any():
                out_of_way = good[self._rest_clearances(traj[good], tracker, t, trap) >= 0.0]
                if len(out_of_way):
                    good = out_of_way
        if len(good) == 0:
            # Not held (a last resort held for a second ran a vehicle between two trucks
            # of a lane into one of them, fast convoy 44000 and 44003).
            return self._last_resort(p, v, threat, here)
        # Not held either: a move held while it kept the buffer dashed across a convoy lane
        # ahead of a truck (PDACO 43008, Dijkstra 43036) and held A* 43084 from the goal.
        return self._nearest_command(good)

    def _last_resort(self, p: np.ndarray, v: np.ndarray, threat: np.ndarray, here: float) -> np.ndarray:
        """With no move keeping the buffer, the velocity (m/s, (2,)) of the move whose first predicted
        contact (``threat`` (k, n), m beyond the clearance) comes latest, then the one that keeps the
        most from the threats on average over the horizon, among those after which the vehicle at
        ``p``, ``v`` (2,) (``here`` m from the sensed occupancy, negative inside it) can still stop
        short of the sensed occupancy when any can."""
        targets = self._targets
        # Every step chooses again, so time bought is a later choice; by the least
        # clearance, now's when every move starts inside the clearance, it flipped between
        # opposite moves at each step (an agent parked by a patrol's street, battlefield
        # 41201). An obstacle is where it was seen, a threat only may be where it is
        # predicted: the moves that can stop short of it first.
        stop = K.brake_after(p, v, targets, self.commit, self._brake_taus, self.accel, self._brake_traj)
        # Already inside a sensed cell (they are coarser than the obstacle):
        # then the moves that go no deeper.
        floor = min(0.0, here)
        stop_clear = self._static_clearances(stop, skip=False).min(axis=1)
        pool = np.flatnonzero(stop_clear >= floor - 1e-9)
        if len(pool) == 0:
            # None can: the one that stops farthest from it, never one toward it.
            pool = np.array([int(np.argmax(stop_clear))])
        hit = threat[pool] < 0.0
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), hit.shape[1])
        pool = pool[first == first.max()]
        return targets[pool[int(np.argmax(threat[pool].mean(axis=1)))]].copy()

    def _nearest_command(self, good: np.ndarray) -> np.ndarray:
        """The velocity (m/s, (2,)) of the move, among the targets' rows ``good``, nearest the command (row 0)."""
        targets = self._targets
        return targets[good[int(np.argmin(np.hypot(*(targets[good] - targets[0]).T)))]].copy()

    def _stop_short(self, p: np.ndarray, v: np.ndarray, evading: bool) -> np.ndarray | None:
        """None when the command (``self._targets[0]``) flown for ``commit`` seconds still lets the
        vehicle at ``p``, ``v`` (2,) brake to a stop short of the sensed occupancy, else the velocity
        (m/s, (2,)) of the move nearest the command that does (with the buffer when any can), or
        of the one that keeps the most. An obstacle is where it was seen: this needs no threat (a
        replanned corner a metre ahead of a vehicle at cruise speed, battlefield 9022)."""
        if self._occupied is None:
            return None
        targets, stop = self._targets, self._brake_traj
        K.brake_after(p, v, targets[:1], self.commit, self._brake_taus, self.accel, stop[:1])
        least = float(self._static_clearances(stop[:1], skip=False, out=self._stop_clear[:1]).min())
        # How far into the map's squares a stop may go ([safety] stop_slack, in the map's
        # squares: the sensor's samples; none by default).
        slack = self.tuning.stop_slack * self._frame[2]
        if least >= self._handback - slack:
            return None  # clear whatever the vehicle's own clearance (most steps: no second lookup)
        self._here[0, 0] = p
        # Already inside a sensed cell (they are coarser than the obstacle): then only going deeper counts.
        here = float(self._static_clearances(self._here, skip=False, out=self._here_clear)[0, 0])
        # Never deeper than it is: with the slack granted again from each new position, a
        # command creeping at a wall (an agent steering straight at the goal) went on into it.
        if least >= min((self._handback if evading else 0.0) - slack, here):
            return None
        # The moves flown over the horizon (a side-step round a corner must be
        # held to clear it), the nearest the command among those that keep clear;
        # with none, the one that can stop the farthest from the occupancy.
        traj = K.trajectories(p, v, targets, self.taus, self.accel, self._traj)
        keep = self._static_clearances(traj, skip=False, out=self._clear).min(axis=1)
        good = np.flatnonzero(keep >= min(self.buffer, max(here, 0.0)))
        if len(good) == 0:
            K.brake_after(p, v, targets, self.commit, self._brake_taus, self.accel, stop)
            keep = self._static_clearances(stop, skip=False, out=self._stop_clear).min(axis=1)
            return targets[int(np.argmax(keep))].copy()
        return self._nearest_command(good)

    def _rest_clearances(self, traj: np.ndarray, tracker: ThreatSet, t: float, near: np.ndarray) -> np.ndarray:
        """(k,) least clearance (m, less ``clearance``) to the fronts with ``near`` set, over the ``rest``
        seconds after the horizon, of where each move of ``traj`` (k, n, 2) ends braked to a stop
        (its last velocity braked at ``accel``). A move that keeps clear for the horizon may end in
        a pocket of the street a missile is coming down (battlefield 7064: a side street was open)."""
        dt = self.taus[-1] - self.taus[-2]
        v_end = (traj[:, -1] - traj[:, -2]) / dt
        stop = traj[:, -1] + v_end * (np.hypot(v_end[:, 0], v_end[:, 1]) / (2.0 * self.accel))[:, None]
        rest = np.repeat(stop[:, None, :], len(self._rest_taus), axis=1)
        out = np.empty(rest.shape[:2])
        return K.front_clearances(rest, tracker.points, tracker.velocities, tracker.times, near, float(t),
                                  self._rest_taus, self.spread, self.clearance, out).min(axis=1)

    def reach_for(self, horizon: float) -> float:
        """Metres round the vehicle within which a front (beyond its own travel and widening) is
        checked, for a prediction over ``horizon`` s: the fastest move's travel plus twice the clearance."""
        return self.speed * horizon + 2.0 * self.clearance
