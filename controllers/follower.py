"""Waypoint follower: a list of world waypoints -> position, velocity and
acceleration setpoints at the control rate.

The polyline is smoothed: at each interior waypoint the corner is replaced by
a circular arc tangent to both segments, whose tangent points lie at most the
acceptance radius from the waypoint (so the path passes within the
acceptance radius of every waypoint). A reference point runs along this
smoothed path with a speed profile that respects

* the speed limit,
* a lateral-acceleration limit on the arcs, ``v <= sqrt(a R)``,
* braking into every arc and into the goal, ``v <= sqrt(v_next^2 + 2 a d)``,
  so it stops at the last waypoint and holds a hover there,
* an acceleration limit when speeding up.

The setpoint is the reference point, its velocity and acceleration (the
along-track change plus the centripetal term on arcs) are feed-forwards for
the PID. A look-ahead leash keeps the reference at most ``lookahead`` metres
from the vehicle: if the vehicle falls behind (a collision, saturation) the
reference waits for it.

:meth:`WaypointFollower.set_path` swaps the path mid-flight (a replan): the
new path starts at the current setpoint and heads for the new waypoints
(skipping the first when it lies behind), keeping the speed component along
the new direction, so the setpoint does not jump.

Pure numpy/Python; no pybullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_EPS = 1e-9
#: Turns sharper than this [rad] are taken as a stop-and-turn (no arc).
_MAX_TURN = math.radians(179.0)


@dataclass
class Setpoint:
    """One control step's setpoint (arrays owned by the follower, overwritten each step).

    Attributes
    ----------
    position : ndarray, shape (3,)
        [m]
    velocity : ndarray, shape (3,)
        Feed-forward velocity [m/s].
    acceleration : ndarray, shape (3,)
        Feed-forward acceleration [m/s^2].
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class WaypointFollower:
    """Turns waypoints into setpoints (see the module docstring).

    Parameters
    ----------
    dt : float
        Control period [s]; :meth:`update` is called once per period.
    speed : float, default 5.0
        Speed limit [m/s].
    accel : float, default 2.5
        Acceleration limit [m/s^2], along the path and on arcs.
    acceptance_radius : float, default 1.0
        How far from a waypoint the corner arc may start [m]; a waypoint is
        passed within this distance, and the goal is reached when the vehicle
        is within it and slower than ``arrive_speed``.
    lookahead : float, default 3.0
        Largest distance [m] the reference may run ahead of the vehicle.
    arrive_speed : float, default 0.2
        Speed [m/s] below which a vehicle at the goal counts as arrived.

    Raises
    ------
    ValueError
        For a non-positive ``dt``, speed, accel, acceptance radius or
        lookahead, or a negative ``arrive_speed``.
    """

    def __init__(
        self,
        dt: float,
        speed: float = 5.0,
        accel: float = 2.5,
        acceptance_radius: float = 1.0,
        lookahead: float = 3.0,
        arrive_speed: float = 0.2,
    ):
        for name, v in (("dt", dt), ("speed", speed), ("accel", accel), ("acceptance_radius", acceptance_radius), ("lookahead", lookahead)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"follower {name} must be a positive number, got {v!r}")
        if not (math.isfinite(arrive_speed) and arrive_speed >= 0):
            raise ValueError(f"arrive_speed must be >= 0 m/s, got {arrive_speed!r}")
        self.dt = float(dt)
        self.speed = float(speed)
        self.accel = float(accel)
        self.acceptance_radius = float(acceptance_radius)
        self.lookahead = float(lookahead)
        self.arrive_speed = float(arrive_speed)
        self.setpoint = Setpoint(np.zeros(3), np.zeros(3), np.zeros(3))
        self._waypoints = np.zeros((0, 3))
        self._prims: list[tuple] = []
        self._starts: list[float] = []
        self._limits: list[tuple[float, float]] = []  # (s where a limit starts, speed there)
        self._arc_ranges: list[tuple[float, float, float]] = []  # (s0, s1, v_max on the arc)
        self._length = 0.0
        self._s = 0.0
        self._v = 0.0
        self._k = 0
        self._has_setpoint = False
        self._arrived = False
        self._tan = np.zeros(3)

    # -- path ---------------------------------------------------------------
    @property
    def waypoints(self) -> np.ndarray:
        """(n, 3) the path being flown [m], starting at the setpoint where it was set (a copy)."""
        return self._waypoints.copy()

    @property
    def length(self) -> float:
        """Length of the smoothed path [m]."""
        return self._length

    @property
    def progress(self) -> float:
        """Arc length of the reference along the smoothed path [m]."""
        return self._s

    @property
    def remaining(self) -> float:
        """Smoothed-path length left to the goal [m]."""
        return self._length - self._s

    @property
    def arrived(self) -> bool:
        """True once the reference is at the goal and the vehicle is within the
        acceptance radius and slower than ``arrive_speed`` (as of the last update)."""
        return self._arrived

    def hold(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Drop the path and hover at ``position`` (3,) [m].

        With the vehicle's ``velocity`` (3,) [m/s], a path set next
        (:meth:`set_path`) starts at that speed along it rather than from
        rest: a vehicle handed back its plan after an evasion flies on
        instead of braking to a stop wherever it is.
        """
        self._build(np.asarray(position, dtype=float).reshape(1, 3))
        self._v = 0.0
        self._eval(0.0)
        if velocity is not None:
            speed = float(np.linalg.norm(velocity))
            if not math.isfinite(speed):
                raise ValueError(f"velocity must be 3 finite numbers in m/s, got {velocity!r}")
            if speed > _EPS:
                self._tan[:] = velocity
                self._tan /= speed
                self._v = speed
        self._has_setpoint = True

    def set_path(self, waypoints: np.ndarray, position: np.ndarray) -> None:
        """Fly ``waypoints`` from where the vehicle is, without a setpoint jump.

        Parameters
        ----------
        waypoints : array_like, shape (n, 3)
            World waypoints [m], n >= 1; the last is the goal.
        position : array_like, shape (3,)
            Current vehicle position [m]. Used as the start when no setpoint
            exists yet; otherwise the path starts at the current setpoint.
            The first waypoint is skipped when the start lies past it along
            the first segment (a plan from the cell the vehicle is in).

        Raises
        ------
        ValueError
            If the waypoints are not an (n, 3) array of finite numbers with
            n >= 1, or the position is not 3 finite numbers.
        """
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 1:
            raise ValueError(f"waypoints must be an (n, 3) array of metres with n >= 1, got shape {wp.shape}")
        if not np.all(np.isfinite(wp)):
            raise ValueError("waypoints must be finite numbers (no NaN or inf)")
        pos = np.asarray(position, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"position must be 3 finite numbers in metres, got {position!r}")
        if self._has_setpoint:
            start = self.setpoint.position.copy()
            old_dir = self._tan.copy()
            old_v = self._v
        else:
            start = pos.copy()
            old_dir = np.zeros(3)
            old_v = 0.0
        # A replanned path usually begins at the centre of the cell the vehicle
        # is in, which may lie behind it: drop that first waypoint when the
        # start already projects past it onto the first segment, so the
        # vehicle does not turn back. Only the first one, so that a path
        # doubling back is flown as given.
        j = 0
        if wp.shape[0] >= 2:
            ab = wp[1] - wp[0]
            if float(np.dot(start - wp[0], ab)) > 1e-9 * max(float(np.dot(ab, ab)), _EPS):
                j = 1
        rest = wp[j:]
        pts = [start]
        for q in rest:
            if np.linalg.norm(q - pts[-1]) > 1e-6:
                pts.append(q)
        self._build(np.array(pts))
        self._eval(0.0)
        # Keep the speed along the new direction: the velocity setpoint's
        # component along the path stays continuous.
        self._v = max(0.0, old_v * float(np.dot(old_dir, self._tan))) if len(pts) > 1 else 0.0
        self._has_setpoint = True
        self._arrived = False

    def _build(self, pts: np.ndarray) -> None:
        """Smoothed primitives of the polyline ``pts`` (k, 3)."""
        self._waypoints = pts.copy()
        n = pts.shape[0]
        prims: list[tuple] = []
        limits: list[tuple[float, float]] = []
        arcs: list[tuple[float, float, float]] = []
        starts: list[float] = []
        s = 0.0
        if n == 1:
            p0 = pts[0]
            prims.append(("line", p0.copy(), np.zeros(3), 0.0))
            starts.append(0.0)
        else:
            seg = pts[1:] - pts[:-1]
            lens = np.linalg.norm(seg, axis=1)
            dirs = seg / lens[:, None]
            cut, turn = self._corner_cuts(dirs, lens)
            cur = pts[0].copy()
            for i in range(n - 1):
                end_line = pts[i + 1] - dirs[i] * cut[i + 1]
                ll = float(np.linalg.norm(end_line - cur))
                if ll > 1e-9:
                    prims.append(("line", cur.copy(), dirs[i].copy(), ll))
                    starts.append(s)
                    s += ll
                if i + 1 < n - 1:
                    th = turn[i + 1]
                    if cut[i + 1] > 0.0:
                        prim, v_arc = self._arc(pts[i + 1], dirs[i], dirs[i + 1], cut[i + 1], th)
                        arc_len = prim[5]
                        prims.append(prim)
                        starts.append(s)
                        limits.append((s, v_arc))
                        arcs.append((s, s + arc_len, v_arc))
                        s += arc_len
                        cur = pts[i + 1] + dirs[i + 1] * cut[i + 1]
                    else:
                        cur = pts[i + 1].copy()
                        if th > _MAX_TURN:
                            # Reversal: stop at the waypoint, then go back.
                            limits.append((s, 0.0))
                            arcs.append((s, s, 0.0))
            if not prims:
                prims.append(("line", pts[-1].copy(), np.zeros(3), 0.0))
                starts.append(0.0)
        limits.append((s, 0.0))
        self._prims = prims
        self._starts = starts
        self._limits = limits
        self._arc_ranges = arcs
        self._length = s
        self._s = 0.0
        self._k = 0

    def _corner_cuts(self, dirs: np.ndarray, lens: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tangent distance m of the arc, turn angle rad) at each waypoint of a polyline with
        segment directions ``dirs`` (k - 1, 3) and lengths ``lens`` (k - 1,); 0 at the ends."""
        n = len(lens) + 1
        cut = np.zeros(n)
        turn = np.zeros(n)
        for i in range(1, n - 1):
            cos_t = float(np.clip(np.dot(dirs[i - 1], dirs[i]), -1.0, 1.0))
            th = math.acos(cos_t)
            turn[i] = th
            if th < 1e-6 or th > _MAX_TURN:
                continue
            lin = lens[i - 1] if i - 1 == 0 else 0.5 * lens[i - 1]
            lout = lens[i] if i + 1 == n - 1 else 0.5 * lens[i]
            cut[i] = min(self.acceptance_radius, lin, lout)
        return cut, turn

    def _arc(self, corner: np.ndarray, d_in: np.ndarray, d_out: np.ndarray, cut: float,
             th: float) -> tuple[tuple, float]:
        """(the arc primitive rounding ``corner`` (3,) m, its speed limit m/s)."""
        radius = cut / math.tan(0.5 * th)
        nrm = d_out - np.dot(d_out, d_in) * d_in
        nrm /= np.linalg.norm(nrm)
        a_pt = corner - d_in * cut
        centre = a_pt + nrm * radius
        arc_len = radius * th
        v_arc = min(self.speed, math.sqrt(self.accel * radius))
        return ("arc", centre, nrm.copy(), d_in.copy(), radius, arc_len), v_arc

    # -- evaluation -----------------------------------------------------------
    def _allowed_speed(self, s: float) -> float:
        v = self.speed
        a2 = 2.0 * self.accel
        for s0, s1, va in self._arc_ranges:
            if s0 <= s <= s1 and va < v:
                v = va
        for sj, vj in self._limits:
            if sj >= s:
                vb = math.sqrt(vj * vj + a2 * (sj - s))
                if vb < v:
                    v = vb
        return v

    def _eval(self, s: float) -> None:
        """Write the setpoint position and unit tangent at arc length ``s``; centripetal accel into acceleration."""
        k = self._k
        starts = self._starts
        while k + 1 < len(starts) and s >= starts[k + 1]:
            k += 1
        while k > 0 and s < starts[k]:
            k -= 1
        self._k = k
        prim = self._prims[k]
        ds = s - starts[k]
        pos, tan, acc = self.setpoint.position, self._tan, self.setpoint.acceleration
        if prim[0] == "line":
            _, p0, d, ll = prim
            ds = min(ds, ll)
            pos[:] = p0
            pos += ds * d
            tan[:] = d
            acc[:] = 0.0
        else:
            _, centre, nrm, d_in, radius, arc_len = prim
            phi = min(ds, arc_len) / radius
            cphi, sphi = math.cos(phi), math.sin(phi)
            # P = O - n R cos(phi) + d_in R sin(phi)
            pos[:] = centre
            pos -= (radius * cphi) * nrm
            pos += (radius * sphi) * d_in
            tan[:] = nrm
            tan *= sphi
            tan += cphi * d_in
            # Unit vector toward the centre, scaled by v^2 / R in update().
            acc[:] = nrm
            acc *= cphi
            acc -= sphi * d_in
            acc *= 1.0 / radius

    def update(self, position: np.ndarray, velocity: np.ndarray | None = None) -> Setpoint:
        """Advance the reference by one control period.

        Parameters
        ----------
        position : ndarray, shape (3,)
            Vehicle position [m].
        velocity : ndarray, shape (3,), optional
            Vehicle velocity [m/s], used only for the arrival test (taken as
            zero when omitted).

        Returns
        -------
        Setpoint
            :attr:`setpoint`, overwritten by the next call.
        """
        if not self._has_setpoint:
            self.hold(position)
        dt = self.dt
        s_old, v_old = self._s, self._v
        v_allow = self._allowed_speed(s_old)
        v = min(v_allow, v_old + self.accel * dt)
        s_new = s_old + 0.5 * (v_old + v) * dt
        if s_new >= self._length:
            s_new, v = self._length, 0.0
        self._eval(s_new)
        sp = self.setpoint
        dx = sp.position[0] - position[0]
        dy = sp.position[1] - position[1]
        dz = sp.position[2] - position[2]
        if s_new > s_old and dx * dx + dy * dy + dz * dz > self.lookahead * self.lookahead:
            # The vehicle fell behind: hold the reference where it was and
            # restart from rest once it catches up.
            s_new, v = s_old, 0.0
            self._eval(s_new)
        self._s, self._v = s_new, v
        # Feed-forwards: centripetal (set by _eval as curvature vector) and along-track.
        sp.acceleration *= v * v
        # Clamped: an abrupt speed drop (a replan right before the goal) must
        # not become a huge feed-forward kick.
        a_t = min(max((v - v_old) / dt, -self.accel), self.accel)
        sp.acceleration += a_t * self._tan
        sp.velocity[:] = self._tan
        sp.velocity *= v
        if s_new >= self._length:
            sp.acceleration[:] = 0.0
            speed2 = 0.0 if velocity is None else float(np.dot(velocity, velocity))
            self._arrived = (
                dx * dx + dy * dy + dz * dz <= self.acceptance_radius**2 and speed2 <= self.arrive_speed**2
            )
        else:
            self._arrived = False
        return sp
