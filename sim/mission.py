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
trying) and "period" otherwise.

Plan commitment: at every replan the remaining part of the current plan is
checked against the new grid. It stays the plan ("kept") unless it is
blocked ("blocked") or the planner's new path is shorter by more than the
world's ``switch_margin`` ("switched"); a flight does not flip between two
nearly equal routes because one period's iterations found the other.

Under the planner, the reactive safety layer (sim/safety.py) checks the
motion the follower asks for against the moving fronts the sensor saw,
every control step; when contact is predicted within its horizon it
overrides the follower with an evasive velocity ("evade" events) and
replans once the danger is over.

Scenarios: unless ``nominal``, the mission's seed first draws one scenario
from the world's ``[scenario]`` ranges (worlds/scenario.py); the planner
and the sensor take their own streams of the same seed. Between periods the sensor takes a short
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
from planning.api import Planner, canonical_name, make_planner
from planning import _smoothing_kernels as LOS
from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune
from sim.camera import attach_egl
from sim.files import atomic_write_text, check_output_path
from sim.flight_metrics import route_reversals
from sim.panel import MapPanel
from sim.prediction import MotionInflator
from sim.render import Recorder
from sim.safety import SafetyMonitor, ThreatTracker
from sim.scene import Scene
from sim.sensor import Sensor
from sim.threats import threat_states
from sim.vehicle import Vehicle
from worlds.scenario import describe, draw, streams
from worlds.spec import MAX_TIME, WorldError, WorldSpec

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
#: The safety layer looks this far ahead (s) and keeps this much (m) beyond
#: the vehicle radius and half a cell's diagonal from a moving front.
SAFETY_HORIZON, SAFETY_MARGIN = 1.5, 0.3
#: Samples the flight log grows by (one minute at the control rate).
LOG_CHUNK = 60 * CONTROL_HZ
#: Gain (1/s) of the evasive velocity command.
EVADE_GAIN = 4.0


@dataclass
class Replan:
    """One replan: when (s), why, iterations run, wall seconds, the planner's
    path length (cells, inf if none), waypoints flown and what was decided."""

    t: float
    reason: str
    iterations: int
    seconds: float
    length: float
    waypoints: int
    #: "kept" (the current plan stays), "switched" (a shorter one replaced it),
    #: "blocked" (the current plan was blocked), "new" (no plan before), "none"
    decision: str = "new"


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
    outcome : {"arrived", "collision", "timeout"}
    reversals : int
        Times the flown route turned back on itself (sim/flight_metrics.py).
    evades : int
        Times the safety layer overrode the follower.
    kept, switched, blocked : int
        Replan decisions (see :class:`Replan`).
    nominal : bool
        True when the world's nominal values were flown (no scenario draw).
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
    outcome: str = "timeout"
    reversals: int = 0
    evades: int = 0
    kept: int = 0
    switched: int = 0
    blocked: int = 0
    nominal: bool = False

    @property
    def planning_share(self) -> float:
        return self.planning_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    def summary(self) -> str:
        """A few lines for people."""
        head = "ARRIVED" if self.arrived else "FAILED"
        scenario = "nominal scenario" if self.nominal else "scenario drawn"
        return "\n".join(
            [
                f"{head} ({self.world}, {self.planner}, seed {self.seed}, {scenario}): {self.reason}",
                f"  flight time {self.flight_time:.1f} s, distance {self.distance:.1f} m, {self.replans} replans "
                f"(plan kept {self.kept}, switched {self.switched}, blocked {self.blocked}); "
                f"{self.evades} evasion(s), {self.reversals} route reversal(s)",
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
    clearance : (k, n_obstacles) m, inf for far or inactive ones (null in JSON)
    replans : list of Replan
    evades : list of [t_start s, t_end s or None]
        When the safety layer overrode the follower.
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
    evades: list[list] = field(default_factory=list)

    def grow(self, capacity: int) -> None:
        """Enlarge the sample arrays to ``capacity`` samples, keeping what they hold."""
        for name in ("t", "position", "velocity", "setpoint", "clearance"):
            a = getattr(self, name)
            b = np.full((capacity,) + a.shape[1:], np.inf if name == "clearance" else 0.0, dtype=a.dtype)
            b[: len(a)] = a
            setattr(self, name, b)

    def to_json(self, result: MissionResult, meta: dict[str, Any] | None = None) -> dict[str, Any]:
        """The log as a JSON-ready dict; ``meta`` (scenario, replay inputs) is merged in."""

        def arr(a: np.ndarray, nd: int = 3) -> list:
            a = np.round(a.astype(float), nd)
            if np.isfinite(a).all():
                return a.tolist()
            # JSON has no inf or NaN: far or inactive is null, so that a
            # number below 0 means contact and nothing else.
            return np.where(np.isfinite(a), a, None).tolist()

        res = asdict(result)
        res["min_clearance"] = result.min_clearance if math.isfinite(result.min_clearance) else None
        return (meta or {}) | {
            "result": res,
            "obstacles": list(self.names),
            "clearance_note": "metres from the vehicle to each obstacle per sample; null = farther than 10 m or inactive",
            "t": arr(self.t),
            "position": arr(self.position),
            "velocity": arr(self.velocity),
            "setpoint": arr(self.setpoint),
            "clearance": arr(self.clearance),
            "replans": [asdict(r) | {"length": r.length if math.isfinite(r.length) else None} for r in self.replans],
            "ambushes": [{"t": t, "radar": name, "clearance": c} for t, name, c in self.ambushes],
            "evades": [{"start": a, "end": b} for a, b in self.evades],
        }


class Mission:
    """One flight through a world.

    Parameters
    ----------
    spec : WorldSpec
        As loaded (its nominal values) or already drawn (worlds/scenario.py).
    planner : str or Planner, optional
        Planner name, alias or ``package.module:Class`` (planning/api.py);
        default the world's. The world's planner parameters apply only to
        the world's own planner. A Planner instance flies as built (its own
        seed and parameters; ``seed`` then draws only the scenario and the sensor).
    seed : int, optional
        Seed of the scenario, the planner and the sensor's ray dropout (three
        streams of it); default the world's.
    dropout : float, optional
        Fraction of sensor rays lost per scan; default the world's.
    iterations : int, optional
        Planner iterations per sensing period; default the world's (1 for
        a one-shot planner, see ``Planner.one_shot``).
    nominal : bool
        Fly the world file's values (no scenario draw); the planner and the
        sensor are still seeded by ``seed``.
    route : array_like, shape (n, 2), optional
        Fly these waypoints (m) instead of planning: the sensor, the
        prediction and the safety layer run as usual, no planner does (for
        testing the layers under the planner).
    safety : bool
        Run the reactive safety layer (default True).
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
        planner: str | Planner | None = None,
        seed: int | None = None,
        dropout: float | None = None,
        iterations: int | None = None,
        nominal: bool = False,
        route: Any = None,
        safety: bool = True,
        record: str | Path | None = None,
        fps: int = 24,
        size: tuple[int, int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
    ):
        seed = spec.mission.seed if seed is None else seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.nominal = bool(nominal) and spec.drawn_seed is None
        if spec.drawn_seed is None and not nominal:
            spec = draw(spec, self.seed)
        self.spec = spec
        _, planner_seed, sensor_seed = streams(self.seed)
        self.route = None if route is None else np.asarray(route, dtype=float).reshape(-1, 2)
        self.planner: Planner | None = None
        if isinstance(planner, Planner):  # an instance flies as built (its own seed and parameters)
            name, params, self.planner = planner.name, dict(planner.params), planner
        else:
            try:
                name = canonical_name(planner or spec.planner.name)
                own = planner is None or name == canonical_name(spec.planner.name)
            except ValueError as err:
                raise WorldError(f"{'planner' if planner else f'{spec.source}: [planner] name'}: {err}") from None
            params = dict(spec.planner.params) if own else {}
        self.planner_name = "route" if self.route is not None else name
        self.planner_params = params
        if self.route is None and self.planner is None:
            try:
                self.planner = make_planner(name, seed=planner_seed, **params)
            except (ValueError, TypeError) as err:
                where = f"{spec.source}: [planner.params]" if params else "planner"
                raise WorldError(f"{where}: {err}") from None
        if iterations is None:
            one_shot = self.planner is not None and self.planner.one_shot
            iterations = 1 if one_shot else spec.planner.iterations_per_period
        if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
            raise ValueError(f"iterations per period must be an integer of at least 1, got {iterations!r}")
        self.iterations = int(iterations)
        self.switch_margin = float(spec.planner.switch_margin)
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
        # Missiles and radars (kinds not solid) are kill and detection volumes:
        # the vehicle must not bounce off them (a radar switching on around it
        # would fling it away); PyBullet still measures the distance to them.
        for ob in self.scene.obstacles:
            if not ob.solid:
                self.client.setCollisionFilterPair(self.vehicle.body, ob.body_id, -1, -1, 0)
        self.sensor = Sensor(self.scene, dropout=dropout, rng=sensor_seed)
        self.dropout = self.sensor.dropout
        self.frame = self.sensor.frame
        period = spec.sensor.period
        self.inflator = MotionInflator(spec.cell_size, horizon=2.0 * period, max_speed=v.max_speed)
        self.tracker = ThreatTracker(self.frame.origin, spec.cell_size, max_speed=v.max_speed)
        self.accel_limit = min(ACCEL_LIMIT, v.max_accel * 1.5)
        self.safety = None
        if safety:
            self.safety = SafetyMonitor(
                clearance=v.radius + SAFETY_MARGIN + 0.5 * math.sqrt(2.0) * spec.cell_size,
                horizon=SAFETY_HORIZON, accel=v.max_accel, speed=v.max_speed, vehicle_radius=v.radius,
            )
        gains = design_gains(BANDWIDTH, DAMPING, v.mass, self.vehicle.drag, CONTROL_HZ)
        self.pid = gains.make_pid(self.accel_limit)
        self._gains = gains
        self.follower = WaypointFollower(1.0 / CONTROL_HZ, speed=v.cruise_speed, accel=min(2.5, v.max_accel))
        self.fps = int(fps)
        self.recorder: Recorder | None = None
        if record is not None:
            self.recorder = Recorder(self.client, record, fps=self.fps, size=size, camera=camera, egl=self._egl)
        if self.planner is not None:
            _warm_up(self.planner)
        self.goal_xy = np.array(spec.goal, dtype=float)
        self.goal_cell = tuple(int(x) for x in self.frame.world_to_cell(spec.goal))
        self.grid: Grid | None = None
        self._extra = np.zeros(self.frame.shape, dtype=bool)
        self._panel_maps: tuple[np.ndarray, np.ndarray | None] | None = None
        self.path_cells: np.ndarray | None = None
        self._wp_cells: np.ndarray | None = None
        self._path_to_goal = False
        self.waypoints: np.ndarray | None = None
        self._planned = False

    @property
    def meta(self) -> dict[str, Any]:
        """What a log needs to fly this mission again (sim.run --replay) and the drawn scenario."""
        return {
            "scenario": describe(self.spec) if not self.nominal else "nominal",
            "inputs": {
                "seed": self.seed, "nominal": self.nominal, "planner": self.planner_name,
                "params": dict(self.planner_params), "dropout": self.dropout, "iterations": self.iterations,
            },
        }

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
        """Whether the rest of the current plan is no longer free in ``occ``."""
        if not self._path_to_goal:
            return self.path_cells is not None and bool(occ[self.path_cells[:, 0], self.path_cells[:, 1]].any())
        cell = tuple(int(x) for x in self.frame.world_to_cell(position[:2], clip=True))
        return self._incumbent(occ, cell, position) is None

    def _watch(self, position: np.ndarray) -> bool:
        """A short look around between full scans: True when a cell of the
        remaining path is newly occupied (then replan at once)."""
        self.sensor.scan(position, radius=min(WATCH_RANGE, self.sensor.range))
        return self._remaining_blocked(self.sensor.occupied | self._extra, position)

    def _incumbent(self, occ: np.ndarray, start: tuple[int, int], position: np.ndarray) -> tuple[np.ndarray, float] | None:
        """The rest of the current plan as flown: waypoint cells from ``start`` on, (m, 2), and
        its length (cells, straight segments), or None if it no longer sees its way through ``occ``.

        The follower flies straight segments between the pruned waypoints, so
        the plan is checked segment by segment by line of sight (the vehicle
        may be cells away from the 8-connected path it was pruned from).
        """
        if not self._path_to_goal or self._wp_cells is None:
            return None
        wp = self._wp_cells
        here = self.frame.world_to_fractional(position[:2])
        i = 0
        if len(wp) >= 2:
            a, b = wp[:-1].astype(float), wp[1:].astype(float)
            ab = b - a
            den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
            u = np.clip(np.einsum("ij,ij->i", here - a, ab) / den, 0.0, 1.0)
            d = np.hypot(*(a + u[:, None] * ab - here).T)
            i = int(np.argmin(d)) + 1
        rest = wp[i:]
        if tuple(rest[0]) != start:
            rest = np.vstack([np.asarray(start, dtype=rest.dtype)[None, :], rest])
        was = occ[start]
        occ[start] = False  # the vehicle's own cell: escaping beats standing (as in planning)
        try:
            for p, q in zip(rest[:-1], rest[1:]):
                if not LOS.line_of_sight(occ, int(p[0]), int(p[1]), int(q[0]), int(q[1])):
                    return None
        finally:
            occ[start] = was
        return rest, _polyline_length(rest)

    def _fly(self, cells: np.ndarray, position: np.ndarray, to_goal: bool, pruned: np.ndarray | None = None) -> None:
        """Make ``cells`` the plan: prune by line of sight (unless ``pruned`` is given)
        and hand the waypoints to the follower."""
        self.path_cells = cells
        self._path_to_goal = to_goal
        self._fly_waypoints(prune(self.grid, cells) if pruned is None else pruned, position, to_goal)

    def _fly_waypoints(self, wp_cells: np.ndarray, position: np.ndarray, to_goal: bool = True) -> None:
        """Hand the waypoints of cells ``wp_cells`` (m, 2) to the follower."""
        self._wp_cells = wp_cells
        xy = self.frame.cell_to_world(wp_cells)
        wp = np.column_stack([xy, np.full(len(xy), self.altitude)])
        if to_goal:
            wp[-1, :2] = self.goal_xy  # the goal point itself, not its cell centre
            if len(wp) == 1:
                wp = np.vstack([np.append(position[:2], self.altitude), wp])
        self.waypoints = wp
        self.follower.set_path(wp, position)

    def _sense(self, t: float, position: np.ndarray) -> np.ndarray:
        """A full scan: update the prediction, the tracker and the safety map; the planner's occupancy."""
        self.sensor.scan(position)
        raw, seen = self.sensor.raw, self.sensor.last_observed
        self._extra = self.inflator.update(raw, seen, t)
        self.tracker.update(raw, seen, t)
        if self.safety is not None:
            self.safety.set_static(raw, self.frame.origin, self.frame.cell)
        return self.sensor.occupied | self._extra

    def _sense_and_plan(self, t: float, position: np.ndarray, trigger: str = "") -> Replan:
        occ = self._sense(t, position)
        blocked = self._remaining_blocked(occ, position)
        start = self._start_cell(occ, position[:2])
        occ[start] = False  # escaping a predicted volume beats standing in it
        self.grid = Grid(occ)
        self._panel_maps = None
        if self.planner is None:  # flying a given route: sensing only
            if self.waypoints is None or trigger == "evade":
                self.waypoints = np.column_stack([self.route, np.full(len(self.route), self.altitude)])
                self.follower.set_path(self.waypoints, position)
            return Replan(round(t, 4), trigger or "route", 0, 0.0, float("nan"), len(self.waypoints), "kept")
        incumbent = self._incumbent(occ, start, position)
        had_plan = self._path_to_goal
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
        reason = trigger or ("blocked" if blocked else "period")
        kept_length = incumbent[1] if incumbent is not None else float("inf")
        pruned = prune(self.grid, self.planner.best) if math.isfinite(length) else None
        new_length = _polyline_length(pruned) if pruned is not None else length
        if incumbent is not None and not new_length < (1.0 - self.switch_margin) * kept_length:
            decision = "kept"  # still valid, and the new one is not clearly shorter
            if trigger == "evade":  # the follower was holding: fly the kept plan on from here
                self._fly_waypoints(incumbent[0], position)
        elif math.isfinite(length):
            decision = "switched" if incumbent is not None else ("blocked" if had_plan else "new")
            self._fly(self.planner.best, position, to_goal=True, pruned=pruned)
        else:
            decision, reason = ("blocked" if had_plan else "none"), "no path"
            cells = self._evasion(start)
            if cells is None:
                self.path_cells, self._path_to_goal, self.waypoints = None, False, None
                self.follower.hold(position)
            else:
                self._fly(cells, position, to_goal=False)
        wp_n = 0 if self.waypoints is None else len(self.waypoints)
        return Replan(round(t, 4), reason, n, seconds, length, wp_n, decision)

    def _evade_command(self, pos: np.ndarray, vel: np.ndarray, target: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Acceleration (m/s^2, (3,)) flying the horizontal velocity ``target`` at the cruise altitude."""
        out[0] = EVADE_GAIN * (target[0] - vel[0])
        out[1] = EVADE_GAIN * (target[1] - vel[1])
        norm = math.hypot(out[0], out[1])
        if norm > self.spec.vehicle.max_accel:
            out[:2] *= self.spec.vehicle.max_accel / norm
        out[:2] += vel[:2] * (self.vehicle.drag / self.vehicle.mass)
        g = self._gains
        out[2] = g.kp * (self.altitude - pos[2]) - g.kd * vel[2] + vel[2] * (self.vehicle.drag / self.vehicle.mass)
        return out

    # -- the loop -----------------------------------------------------------
    def run(self, max_time: float | None = None, progress: Callable[[float, float], None] | None = None) -> tuple[MissionResult, FlightLog]:
        """Fly until arrival, collision or the time limit (s).

        ``progress(t, limit)`` is called about once per simulated second.
        """
        limit = self.spec.mission.time_limit if max_time is None else max_time
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not (0 < limit <= MAX_TIME):
            raise ValueError(f"max_time must be seconds in (0, {MAX_TIME:g}], got {limit!r}")
        limit = float(limit)
        dt = 1.0 / CONTROL_HZ
        substeps = PHYSICS_HZ // CONTROL_HZ
        dt_phys = 1.0 / PHYSICS_HZ
        n_steps = int(math.ceil(limit / dt))
        n_obs = len(self.scene.obstacles)
        # The log grows in chunks (a minute at a time), not preallocated for the whole limit.
        cap = min(n_steps, LOG_CHUNK)
        log = FlightLog(
            self.scene.names, np.zeros(cap), np.zeros((cap, 3)), np.zeros((cap, 3)),
            np.zeros((cap, 3)), np.full((cap, n_obs), np.inf, dtype=np.float32),
        )
        drag_over_m = self.vehicle.drag / self.vehicle.mass
        ff = np.zeros(3)
        u_evade = np.zeros(3)
        period = self.spec.sensor.period
        steps_per_scan = max(1, int(round(period / dt)))
        steps_per_watch = max(1, int(round(WATCH_PERIOD / dt)))
        next_scan = 0
        frame_every = 1.0 / self.fps
        next_frame = 0.0
        tol = self.spec.mission.goal_tolerance
        distance = 0.0
        min_clear, min_to = float("inf"), ""
        arrived, reason, outcome = False, "", "timeout"
        frames = 0
        was_active = self.scene.active.copy()
        switches = self.scene.switches
        clear_buf = np.empty(n_obs)
        ambushed = np.zeros(n_obs, dtype=bool)
        ambush_reach = self.spec.vehicle.cruise_speed * AMBUSH_REACTION
        evading = False
        wall0 = time.perf_counter()
        pos, vel = self.vehicle.read_state()
        self.pid.reset(pos.copy())
        self.follower.hold(pos.copy())
        last = pos.copy()
        k = 0
        t = 0.0
        next_progress = 1.0
        trigger = ""
        for k in range(n_steps):
            t = k * dt
            pos, vel = self.vehicle.read_state()
            if k >= next_scan and not evading:
                log.replans.append(self._sense_and_plan(t, pos.copy(), trigger))
                next_scan, trigger = k + steps_per_scan, ""
            elif k >= next_scan:
                self._sense(t, pos)  # keep sensing while evading; plan once clear
                next_scan = k + steps_per_scan
            elif k % steps_per_watch == 0 and not evading and self._watch(pos):
                # A newly occupied cell on the way: scan and replan now, and
                # start a new sensing period from here.
                log.replans.append(self._sense_and_plan(t, pos.copy(), trigger="watch"))
                next_scan = k + steps_per_scan
            sp = self.follower.update(pos, vel)
            target = None if self.safety is None else self.safety.check(t, pos, vel, sp.velocity, self.tracker, evading)
            if target is not None:
                if not evading:
                    evading = True
                    log.evades.append([round(t, 4), None])
                u = self._evade_command(pos, vel, target, u_evade)
            else:
                if evading:
                    # Clear again: fly on from here, replanning at once.
                    evading = False
                    log.evades[-1][1] = round(t, 4)
                    self.pid.reset(pos.copy())
                    self.follower.hold(pos.copy())
                    log.replans.append(self._sense_and_plan(t, pos.copy(), trigger="evade"))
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
            if k == len(log.t):
                log.grow(min(n_steps, k + LOG_CHUNK))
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
                reason, outcome = f"collision with {min_to} at t = {t + dt:.2f} s", "collision"
                break
            if math.hypot(pos[0] - self.goal_xy[0], pos[1] - self.goal_xy[1]) <= tol:
                arrived, outcome = True, "arrived"
                reason = f"reached the goal within {tol:g} m"
                break
        else:
            why = log.replans[-1].reason if log.replans else ""
            reason = f"time limit of {limit:g} s reached" + (" with no path to the goal" if why == "no path" else "")
        if evading:
            log.evades[-1][1] = round(t + dt, 4)
        n = k + 1
        for name in ("t", "position", "velocity", "setpoint", "clearance"):
            setattr(log, name, getattr(log, name)[:n])
        wall = time.perf_counter() - wall0
        plan_s = sum(r.seconds for r in log.replans)
        decisions = [r.decision for r in log.replans]
        result = MissionResult(
            world=self.spec.name, planner=self.planner_name, seed=self.seed, arrived=arrived, reason=reason,
            flight_time=float(log.t[-1]), distance=distance, replans=len(log.replans), min_clearance=min_clear,
            min_clearance_to=min_to, planning_seconds=plan_s, wall_seconds=wall,
            max_period_planning=max((r.seconds for r in log.replans), default=0.0), frames=frames,
            ambushes=len(log.ambushes), outcome=outcome, reversals=route_reversals(log.position, dt),
            evades=len(log.evades), kept=decisions.count("kept"), switched=decisions.count("switched"),
            blocked=decisions.count("blocked"), nominal=self.nominal,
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
            heat = self.planner.heat_map() if self.planner is not None and self.planner.panel == "pheromone" else None
            self._panel_maps = (self.grid.occupied[::-1], None if heat is None else heat[::-1])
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


def _polyline_length(cells: np.ndarray) -> float:
    """Length (cells) of the straight segments through ``cells`` (m, 2)."""
    d = np.diff(np.asarray(cells, dtype=float), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def _warm_up(planner: Planner) -> None:
    """Load (or compile) the numba kernels of the flight on a 6 x 6 grid, so
    that the first replan's time is the planner's, not the JIT's."""
    grid = Grid(np.zeros((6, 6), dtype=bool))
    type(planner).warm_up(**planner.params)
    prune(grid, np.array([[0, 0], [1, 1], [2, 2]]))
    cost_to_go(grid, (0, 0))
    astar(grid, (0, 0), (5, 5))


def save_log(path: str | Path, result: MissionResult, log: FlightLog, meta: dict[str, Any] | None = None) -> Path:
    """Write the log as JSON (``meta``, e.g. :attr:`Mission.meta`, merged in); returns the path."""
    path = check_output_path(path, "log")
    return atomic_write_text(path, json.dumps(log.to_json(result, meta)), what="log")  # never half-written
