"""The closed loop: sense -> plan -> follow -> log.

Every sensing period the ray-cast sensor scans the world around the vehicle;
cells that moved in since the last scan are grown by how far their threat
can travel before the next look (sim/prediction.py); the planner is handed
the new grid and the vehicle's cell as start (``iterate(grid, start)``, so
PDACO keeps its pheromone) and runs its iterations for the period; the best
cell path is pruned by line of sight into waypoints, which the follower
flies through the PID at the control rate while PyBullet steps at 240 Hz.

A replan happens every period; its reason is "blocked" when a newly occupied
cell lies on the remaining path, "no path" while none exists (the vehicle
then moves to the roomiest reachable place nearby, or hovers, and keeps
trying) and "period" otherwise. Between periods the sensor takes a short
look around the vehicle every 0.125 s; when a cell of the remaining path has
become occupied the mission scans and replans at once ("watch") and a new
sensing period starts. The mission
ends on arrival, on a collision, or at its time limit with a reason.

Simulated time stops while the planner thinks; the wall time it takes is
logged per replan, so planning cost is measured, not hidden.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient
from scipy import ndimage

from controllers.follower import WaypointFollower
from controllers.tuning import design_gains
from planning.api import Planner, make_planner
from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune
from sim.camera import attach_egl
from sim.panel import MapPanel
from sim.prediction import MotionInflator
from sim.render import Recorder
from sim.scene import Scene
from sim.sensor import Sensor
from sim.threats import threat_states
from sim.vehicle import Vehicle
from worlds.spec import WorldSpec

#: Planners whose one iteration is already the optimum: one per period.
DETERMINISTIC = {"astar", "dijkstra", "dstar-lite"}
PHYSICS_HZ = 240
CONTROL_HZ = 48
#: Controller design (see benchmarks/vehicle.py and controllers/tuning.py).
BANDWIDTH, DAMPING, ACCEL_LIMIT = 2.0, 0.8, 6.0
#: How far (m) the vehicle looks for a safer place to wait when no path exists.
EVADE_RADIUS = 10.0
#: Between full scans the sensor looks this far (m) every WATCH_PERIOD (s); a
#: newly occupied cell on the remaining path triggers a replan at once.
WATCH_RANGE, WATCH_PERIOD = 12.0, 0.125
#: Seconds the vehicle needs to react to a threat that appears (a short look,
#: a replan and the controller's lag); a radar switching on closer than
#: cruise speed times this is an unavoidable ambush, not a collision.
AMBUSH_REACTION = 0.6


@dataclass
class Replan:
    """One replan: when (s), why, iterations run, wall seconds, path length (cells, inf if none)."""

    t: float
    reason: str
    iterations: int
    seconds: float
    length: float
    waypoints: int


@dataclass
class MissionResult:
    """The outcome and summary of one flight.

    Attributes
    ----------
    arrived : bool
    reason : str
        Why the mission ended, in words.
    flight_time : float
        Simulated seconds flown.
    distance : float
        Metres flown.
    replans : int
    min_clearance : float
        Least signed distance (m) from the vehicle to any box or active
        threat volume over the whole flight, from PyBullet.
    min_clearance_to : str
        The obstacle it was measured to.
    planning_seconds : float
        Wall seconds spent planning.
    wall_seconds : float
        Wall seconds of the whole flight.
    max_period_planning : float
        The longest single replan, wall seconds.
    ambushes : int
        Radars that switched on around the vehicle (see :class:`FlightLog`);
        ``min_clearance`` leaves them out until the vehicle is clear.
    """

    world: str
    planner: str
    seed: int
    arrived: bool
    reason: str
    flight_time: float
    distance: float
    replans: int
    min_clearance: float
    min_clearance_to: str
    planning_seconds: float
    wall_seconds: float
    max_period_planning: float
    frames: int = 0
    ambushes: int = 0

    @property
    def planning_share(self) -> float:
        return self.planning_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    def summary(self) -> str:
        """A few lines for people."""
        head = "ARRIVED" if self.arrived else "FAILED"
        return "\n".join(
            [
                f"{head} ({self.world}, {self.planner}, seed {self.seed}): {self.reason}",
                f"  flight time {self.flight_time:.1f} s, distance {self.distance:.1f} m, {self.replans} replans",
                f"  least clearance {self.min_clearance:.2f} m (to {self.min_clearance_to or '-'})"
                + (f"; ambushed by {self.ambushes} radar(s) switching on around it" if self.ambushes else ""),
                f"  wall {self.wall_seconds:.1f} s ({self.flight_time / max(self.wall_seconds, 1e-9):.1f}x real time), "
                f"planning {100 * self.planning_share:.0f} % of it, longest replan {1e3 * self.max_period_planning:.0f} ms",
            ]
        )


@dataclass
class FlightLog:
    """Everything logged, at the control rate (``k`` samples).

    Attributes
    ----------
    t : (k,) s
    position, velocity, setpoint : (k, 3) m, m/s, m
    clearance : (k, n_obstacles) m, inf for far or inactive ones
    replans : list of Replan
    ambushes : list of (t s, radar name, clearance m when it switched on)
        Radars that appeared closer than the vehicle could react; their
        clearance does not count as a collision until the vehicle is clear.
    """

    names: tuple[str, ...]
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    setpoint: np.ndarray
    clearance: np.ndarray
    replans: list[Replan] = field(default_factory=list)
    ambushes: list[tuple[float, str, float]] = field(default_factory=list)

    def to_json(self, result: MissionResult) -> dict[str, Any]:
        def arr(a: np.ndarray, nd: int = 3) -> list:
            a = np.round(a.astype(float), nd)
            return np.where(np.isfinite(a), a, -1.0).tolist()  # JSON has no inf: far = -1

        return {
            "result": asdict(result),
            "obstacles": list(self.names),
            "clearance_note": "metres from the vehicle to each obstacle per sample; -1 = farther than 10 m or inactive",
            "t": arr(self.t),
            "position": arr(self.position),
            "velocity": arr(self.velocity),
            "setpoint": arr(self.setpoint),
            "clearance": arr(self.clearance),
            "replans": [asdict(r) | {"length": r.length if math.isfinite(r.length) else None} for r in self.replans],
            "ambushes": [{"t": t, "radar": name, "clearance": c} for t, name, c in self.ambushes],
        }


class Mission:
    """One flight through a world.

    Parameters
    ----------
    spec : WorldSpec
    planner : str, optional
        Planner name; default the world's. The world's planner parameters
        apply only to the world's own planner.
    seed : int, optional
        Seed of the planner and the sensor's ray dropout; default the world's.
    dropout : float, optional
        Fraction of sensor rays lost per scan; default the world's.
    iterations : int, optional
        Planner iterations per sensing period; default the world's (1 for
        the deterministic searches).
    record : path, optional
        Write an MP4 of the flight there (sim/render.py).
    fps : int
        Frames per simulated second of the video.
    size : (width, height)
        Pixels of the 3-D view; the map panel (height x height) sits beside it.
    camera : "chase" or "overview"
    egl : bool or None
        None: use EGL where it loads, else TinyRenderer (with a warning);
        True: require EGL; False: TinyRenderer.
    """

    def __init__(
        self,
        spec: WorldSpec,
        planner: str | None = None,
        seed: int | None = None,
        dropout: float | None = None,
        iterations: int | None = None,
        record: str | Path | None = None,
        fps: int = 24,
        size: tuple[int, int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
    ):
        self.spec = spec
        self.seed = int(spec.mission.seed if seed is None else seed)
        name = (planner or spec.planner.name).lower()
        params = dict(spec.planner.params) if name == spec.planner.name else {}
        self.planner_name = name
        self.planner: Planner = make_planner(name, seed=self.seed, **params)
        if iterations is None:
            iterations = 1 if name in DETERMINISTIC else spec.planner.iterations_per_period
        if iterations < 1:
            raise ValueError(f"iterations per period must be at least 1, got {iterations}")
        self.iterations = int(iterations)
        self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self._egl = False
        if record is not None:
            # The EGL plugin draws only bodies created after it loads.
            self._egl = attach_egl(self.client) if egl is not False else False
            if egl is True and not self._egl:
                self.client.disconnect()
                raise RuntimeError("EGL rendering was required but the eglRenderer plugin could not be loaded")
        self.scene = Scene(spec, self.client)
        v = spec.vehicle
        self.altitude = v.altitude if v.altitude > 0 else 0.5 * (spec.altitude[0] + spec.altitude[1])
        self.vehicle = Vehicle(
            self.client, (spec.start[0], spec.start[1], self.altitude), radius=v.radius, mass=v.mass,
            physics_hz=PHYSICS_HZ, control_hz=CONTROL_HZ,
        )
        # Missiles and radars are kill and detection volumes, not solids: the
        # vehicle must not bounce off them (a radar switching on around it
        # would fling it away); PyBullet still measures the distance to them.
        for ob in self.scene.obstacles:
            if ob.kind in ("missile", "radar"):
                self.client.setCollisionFilterPair(self.vehicle.body, ob.body_id, -1, -1, 0)
        self.sensor = Sensor(self.scene, dropout=dropout, rng=self.seed)
        self.frame = self.sensor.frame
        period = spec.sensor.period
        self.inflator = MotionInflator(spec.cell_size, horizon=2.0 * period, max_speed=v.max_speed)
        gains = design_gains(BANDWIDTH, DAMPING, v.mass, self.vehicle.drag, CONTROL_HZ)
        self.pid = gains.make_pid(min(ACCEL_LIMIT, v.max_accel * 1.5))
        self.follower = WaypointFollower(1.0 / CONTROL_HZ, speed=v.cruise_speed, accel=min(2.5, v.max_accel))
        self.fps = int(fps)
        self.recorder: Recorder | None = None
        if record is not None:
            self.recorder = Recorder(self.client, record, fps=self.fps, size=size, camera=camera, egl=self._egl)
        _warm_up(name, params)
        self.goal_xy = np.array(spec.goal, dtype=float)
        self.goal_cell = tuple(int(x) for x in self.frame.world_to_cell(spec.goal))
        self.grid: Grid | None = None
        self._extra = np.zeros(self.frame.shape, dtype=bool)
        self._panel_maps: tuple[np.ndarray, np.ndarray | None] | None = None
        self.path_cells: np.ndarray | None = None
        self.waypoints: np.ndarray | None = None
        self._planned = False

    # -- planning -----------------------------------------------------------
    def _start_cell(self, occ: np.ndarray, xy: np.ndarray) -> tuple[int, int]:
        """The vehicle's cell, or the nearest free cell if the prediction covers it."""
        cell = tuple(int(x) for x in self.frame.world_to_cell(xy, clip=True))
        if not occ[cell]:
            return cell
        if occ.all():
            return cell
        _, idx = ndimage.distance_transform_edt(occ, return_indices=True)
        return int(idx[0][cell]), int(idx[1][cell])

    def _evasion(self, start: tuple[int, int]) -> np.ndarray | None:
        """With no path to the goal: the way to the reachable cell nearby that is
        farthest from every obstacle (hovering in a missile's way is worse)."""
        occ = self.grid.occupied
        reach = cost_to_go(self.grid, start)
        near = np.isfinite(reach) & (reach <= EVADE_RADIUS / self.spec.cell_size)
        if not near.any():
            return None
        room = ndimage.distance_transform_edt(~occ)
        score = np.where(near, room, -1.0)
        target = np.unravel_index(int(np.argmax(score)), occ.shape)
        if room[target] <= room[start]:
            return None  # already the safest place in reach: hold
        return astar(self.grid, start, target)[0]

    def _remaining(self, position: np.ndarray) -> np.ndarray | None:
        """The cells of the current path from the one nearest the vehicle on, (m, 2)."""
        if self.path_cells is None or len(self.path_cells) == 0:
            return None
        here = self.frame.world_to_fractional(position[:2])
        i = int(np.argmin(np.sum((self.path_cells - here) ** 2, axis=1)))
        return self.path_cells[i:]

    def _remaining_blocked(self, occ: np.ndarray, position: np.ndarray) -> bool:
        rest = self._remaining(position)
        return rest is not None and bool(occ[rest[:, 0], rest[:, 1]].any())

    def _watch(self, position: np.ndarray) -> bool:
        """A short look around between full scans: True when a cell of the
        remaining path is newly occupied (then replan at once)."""
        self.sensor.scan(position, radius=min(WATCH_RANGE, self.sensor.range))
        return self._remaining_blocked(self.sensor.occupied | self._extra, position)

    def _sense_and_plan(self, t: float, position: np.ndarray, trigger: str = "") -> Replan:
        self.sensor.scan(position)
        self._extra = self.inflator.update(self.sensor.raw, self.sensor.last_observed, t)
        occ = self.sensor.occupied | self._extra
        blocked = self._remaining_blocked(occ, position)
        start = self._start_cell(occ, position[:2])
        occ[start] = False  # escaping a predicted volume beats standing in it
        self.grid = Grid(occ)
        self._panel_maps = None
        t0 = time.perf_counter()
        length, n = float("inf"), 0
        if not occ[self.goal_cell]:
            if not self._planned:
                self.planner.reset(self.grid, start, self.goal_cell)
                self._planned = True
                self.planner.iterate()
            else:
                self.planner.iterate(self.grid, start)
            for _ in range(self.iterations - 1):
                self.planner.iterate()
            n = self.iterations
            length = self.planner.best_length
        seconds = time.perf_counter() - t0
        if math.isfinite(length):
            reason = trigger or ("blocked" if blocked else "period")
            self.path_cells = self.planner.best
            cells = prune(self.grid, self.path_cells)
            xy = self.frame.cell_to_world(cells)
            wp = np.column_stack([xy, np.full(len(xy), self.altitude)])
            wp[-1, :2] = self.goal_xy  # the goal point itself, not its cell centre
            if len(wp) == 1:
                wp = np.vstack([np.append(position[:2], self.altitude), wp])
            self.waypoints = wp
            self.follower.set_path(wp, position)
        else:
            reason = "no path"
            self.path_cells = self._evasion(start)
            if self.path_cells is None:
                self.waypoints = None
                self.follower.hold(position)
            else:
                xy = self.frame.cell_to_world(prune(self.grid, self.path_cells))
                self.waypoints = np.column_stack([xy, np.full(len(xy), self.altitude)])
                self.follower.set_path(self.waypoints, position)
        wp_n = 0 if self.waypoints is None else len(self.waypoints)
        return Replan(round(t, 4), reason, n, seconds, length, wp_n)

    # -- the loop -----------------------------------------------------------
    def run(self, max_time: float | None = None, progress: Callable[[float, float], None] | None = None) -> tuple[MissionResult, FlightLog]:
        """Fly until arrival, collision or the time limit (s).

        ``progress(t, limit)`` is called about once per simulated second.
        """
        limit = float(self.spec.mission.time_limit if max_time is None else max_time)
        if not limit > 0:
            raise ValueError(f"max_time must be positive seconds, got {limit}")
        dt = 1.0 / CONTROL_HZ
        substeps = PHYSICS_HZ // CONTROL_HZ
        dt_phys = 1.0 / PHYSICS_HZ
        n_steps = int(math.ceil(limit / dt))
        n_obs = len(self.scene.obstacles)
        log = FlightLog(
            self.scene.names, np.zeros(n_steps), np.zeros((n_steps, 3)), np.zeros((n_steps, 3)),
            np.zeros((n_steps, 3)), np.full((n_steps, n_obs), np.inf, dtype=np.float32),
        )
        drag_over_m = self.vehicle.drag / self.vehicle.mass
        ff = np.zeros(3)
        period = self.spec.sensor.period
        steps_per_scan = max(1, int(round(period / dt)))
        steps_per_watch = max(1, int(round(WATCH_PERIOD / dt)))
        next_scan = 0
        frame_every = 1.0 / self.fps
        next_frame = 0.0
        tol = self.spec.mission.goal_tolerance
        distance = 0.0
        min_clear, min_to = float("inf"), ""
        arrived, reason = False, ""
        frames = 0
        was_active = self.scene.active.copy()
        switches = self.scene.switches
        clear_buf = np.empty(n_obs)
        ambushed = np.zeros(n_obs, dtype=bool)
        ambush_reach = self.spec.vehicle.cruise_speed * AMBUSH_REACTION
        wall0 = time.perf_counter()
        pos, vel = self.vehicle.read_state()
        self.pid.reset(pos.copy())
        self.follower.hold(pos.copy())
        last = pos.copy()
        k = 0
        t = 0.0
        next_progress = 1.0
        for k in range(n_steps):
            t = k * dt
            pos, vel = self.vehicle.read_state()
            if k >= next_scan:
                log.replans.append(self._sense_and_plan(t, pos.copy()))
                next_scan = k + steps_per_scan
            elif k % steps_per_watch == 0 and self._watch(pos):
                # A newly occupied cell on the way: scan and replan now, and
                # start a new sensing period from here.
                log.replans.append(self._sense_and_plan(t, pos.copy(), trigger="watch"))
                next_scan = k + steps_per_scan
            sp = self.follower.update(pos, vel)
            np.multiply(sp.velocity, drag_over_m, out=ff)
            ff += sp.acceleration
            u = self.pid.update(sp.position, pos, sp.velocity, ff)
            self.vehicle.command(u)
            self.vehicle.update_attitude()
            for s in range(substeps):
                self.scene.update(t + (s + 1) * dt_phys)
                self.vehicle.apply_forces()
                self.client.stepSimulation()
            pos, vel = self.vehicle.read_state()
            clear = self.scene.clearances(self.vehicle.body, out=clear_buf)
            if self.scene.switches != switches:
                # A radar that switches on around the vehicle (closer than it can
                # react) is an ambush: logged, and not counted as a collision
                # until the vehicle has got clear of it once.
                switches = self.scene.switches
                active = self.scene.active
                for i in np.flatnonzero(active & ~was_active):
                    if clear[i] < ambush_reach:
                        ambushed[i] = True
                        log.ambushes.append((round(t + dt, 4), self.scene.names[i], round(float(clear[i]), 3)))
                was_active[:] = active
            if any_ambush := bool(ambushed.any()):
                ambushed &= ~(clear > 0.0)
            log.t[k] = t + dt
            log.position[k] = pos
            log.velocity[k] = vel
            log.setpoint[k] = sp.position
            log.clearance[k] = clear
            distance += math.dist(pos, last)
            last[:] = pos
            if len(clear):
                counted = np.where(ambushed, np.inf, clear) if any_ambush else clear
                i = int(np.argmin(counted))
                if counted[i] < min_clear:
                    min_clear, min_to = float(counted[i]), self.scene.names[i]
            if self.recorder is not None and t + dt >= next_frame - 1e-9:
                self._record(t + dt, pos, vel, log.replans, log.position[: k + 1 : 4])
                frames += 1
                next_frame += frame_every
            if progress is not None and t + dt >= next_progress:
                progress(t + dt, limit)
                next_progress += 1.0
            if min_clear <= 0.0:
                reason = f"collision with {min_to} at t = {t + dt:.2f} s"
                break
            if math.hypot(pos[0] - self.goal_xy[0], pos[1] - self.goal_xy[1]) <= tol:
                arrived = True
                reason = f"reached the goal within {tol:g} m"
                break
        else:
            why = log.replans[-1].reason if log.replans else ""
            reason = f"time limit of {limit:g} s reached" + (" with no path to the goal" if why == "no path" else "")
        n = k + 1
        for name in ("t", "position", "velocity", "setpoint", "clearance"):
            setattr(log, name, getattr(log, name)[:n])
        wall = time.perf_counter() - wall0
        plan_s = sum(r.seconds for r in log.replans)
        result = MissionResult(
            world=self.spec.name, planner=self.planner_name, seed=self.seed, arrived=arrived, reason=reason,
            flight_time=float(log.t[-1]), distance=distance, replans=len(log.replans), min_clearance=min_clear,
            min_clearance_to=min_to, planning_seconds=plan_s, wall_seconds=wall,
            max_period_planning=max((r.seconds for r in log.replans), default=0.0), frames=frames,
            ambushes=len(log.ambushes),
        )
        return result, log

    def _record(self, t: float, pos: np.ndarray, vel: np.ndarray, replans: list[Replan], flown: np.ndarray) -> None:
        """One video frame. The panel puts row 0 at the top; our rows grow
        north, so every row index is mirrored to draw north up."""
        frame, rows = self.frame, self.frame.shape[0]
        top = rows - 1.0

        def north_up(rc: np.ndarray) -> np.ndarray:
            out = np.asarray(rc, dtype=float).copy()
            out[..., 0] = top - out[..., 0]
            return out

        threats = []
        for s in threat_states(self.spec, t):
            r, c = frame.world_to_fractional(s.position[:2])
            threats.append((top - float(r), float(c), s.radius / self.spec.cell_size, s.active))
        if self._panel_maps is None:  # once per replan, not per frame
            tau = getattr(self.planner, "pheromone", None)
            self._panel_maps = (self.grid.occupied[::-1], None if tau is None else tau.sum(axis=2)[::-1])
        panel = MapPanel(
            occupancy=self._panel_maps[0],
            pheromone=self._panel_maps[1],
            path=None if self.path_cells is None else north_up(self.path_cells),
            flown=north_up(frame.world_to_fractional(flown[:, :2])) if len(flown) > 1 else None,
            threats=threats,
            vehicle=tuple(north_up(frame.world_to_fractional(pos[:2]))),
            goal=(top - self.goal_cell[0], float(self.goal_cell[1])),
            time=t,
            replans=len(replans),
            status=f"{self.planner_name}: {replans[-1].reason}" if replans else self.planner_name,
        )
        x0, x1, y0, y1 = frame.extent
        centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0)
        self.recorder.frame(pos, vel, panel, world_center=centre, world_extent=max(x1 - x0, y1 - y0))

    def close(self) -> None:
        """Finish the video (playable even after a crash) and disconnect."""
        try:
            if self.recorder is not None:
                self.recorder.close()
        finally:
            self.scene.close()
            if self.client.isConnected():
                self.client.disconnect()

    def __enter__(self) -> "Mission":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _warm_up(name: str, params: dict) -> None:
    """Load (or compile) the numba kernels of the flight on a 6 x 6 grid, so
    that the first replan's time is the planner's, not the JIT's."""
    grid = Grid(np.zeros((6, 6), dtype=bool))
    p = make_planner(name, seed=0, **params)
    p.reset(grid, (0, 0), (5, 5))
    p.iterate()
    p.iterate(grid.with_occupied(np.eye(6, k=3, dtype=bool)), (1, 0))
    prune(grid, np.array([[0, 0], [1, 1], [2, 2]]))
    cost_to_go(grid, (0, 0))
    astar(grid, (0, 0), (5, 5))


def save_log(path: str | Path, result: MissionResult, log: FlightLog) -> Path:
    """Write the log as JSON; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(log.to_json(result)))
    tmp.replace(path)  # never a half-written log
    return path
