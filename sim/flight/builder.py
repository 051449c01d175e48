"""The closed loop: sense -> plan -> follow -> log.

Every sensing period the ray-cast sensor scans the world around the vehicle;
cells that moved in since the last scan are grown by how far their threat
can travel before the next look (sim/sensing/prediction.py), and the cells a
tracked threat will pass while the vehicle could be there are blocked too
(sim/sensing/crossing.py: a junction a missile is about to cross); the planner is handed
the new grid and the vehicle's cell as start (``iterate(grid, start)``, so
PDACO keeps its pheromone) and runs its iterations for the period; the best
cell path is pruned by line of sight into waypoints, which the follower
flies through the PID at the control rate while PyBullet steps at 240 Hz.

A replan happens every period; its reason is "blocked" when a newly occupied
cell lies on the remaining path, "no path" while none exists (the vehicle
then moves to the roomiest reachable place nearby, or hovers, and keeps
trying), "evading" while the safety layer overrides the follower (after
``sim.flight.loop.EVADE_PATIENCE``), and "period" otherwise.

Plan commitment: at every replan the remaining part of the current plan is
checked against the new grid. It stays the plan ("kept") unless it is
blocked ("blocked") or the planner's new path is shorter by more than the
world's ``switch_margin`` ("switched"); a flight does not flip between two
nearly equal routes because one period's iterations found the other. A
plan blocked only by a predicted crossing, when the way round is much
longer, is waited on (reason "yield", decision "kept"): the vehicle stops
where its braking brings it, if no threat is or passes near there, and
flies on once the crossing is clear (see ``YIELD_RATIO``). A blocked plan's
replacement that turns sharply from the heading of a fast vehicle is taken
only once it has braked (reason "brake", see ``BRAKE_TURN``): turning where
it is at 5 m/s overshoots the corner.

Under the planner, the reactive safety layer (sim/decide/safety.py) checks the
motion the follower asks for against the moving fronts the sensor saw,
every control step; when contact is predicted within its horizon it
overrides the follower with an evasive velocity ("evade" events), the
planner going on every period once the evasion has lasted
``sim.flight.loop.EVADE_PATIENCE``, and hands the plan back once the danger is
over.

Scenarios: unless ``nominal``, the mission's seed first draws one scenario
from the world's ``[scenario]`` ranges (worlds/scenario.py); the planner
and the sensor take their own streams of the same seed. Between periods the sensor takes a short
look around the vehicle every 0.125 s; when a cell of the remaining path has
become occupied the mission scans and replans at once ("watch") and a new
sensing period starts. The mission
ends on arrival, on a collision, or at its time limit with a reason.

Simulated time stops while the planner thinks; the wall time it takes is
logged per replan, so planning cost is measured, not hidden.

This module builds the flight (world, vehicle, sensor, planner, safety
layer) and makes the plan decisions; the control loop is sim/flight/loop.py
(``Flight``: ``reset(seed)`` and ``step()``), whose parts are the vehicle
step (sim/decide/autopilot.py), the flight's books (sim/flight/monitor.py), the log
(sim/flight/log.py) and the video's clock and panel (sim/video/frames.py).
``Mission.run`` is a loop around ``Flight.step``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient
from scipy import ndimage

from controllers.follower import WaypointFollower
from controllers.gains import design_gains
from planning.api import Planner, canonical_name, make_planner
from planning import _smoothing_kernels as LOS
from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune
from planning.warmup import warm_up
from sim.decide.autopilot import Autopilot, VelocityHold
from sim.sensing.crossing import CrossingMap
from sim.video.camera import attach_egl
from outputs.files import atomic_write_text, check_output_path
from sim.flight.loop import Flight
from sim.video.frames import FrameMaker, flight_panel, world_view
from sim.flight.log import MissionLog
from sim.flight.result import MissionResult, Replan
from sim.sensing.prediction import MotionInflator
from sim.decide.safety import SafetyMonitor
from sim.sensing.tracker import ThreatTracker
from sim.world.scene import Scene
from sim.sensing.sensor import Sensor
from sim.world.vehicle import Vehicle
from sim.video.process import VideoProcess
from sim.video.replay import VehicleLook
from worlds.scenario import describe, draw, streams
from worlds.spec import WorldError, WorldSpec

PHYSICS_HZ = 240
CONTROL_HZ = 48
#: Controller design (see benchmarks/vehicle.py and controllers/tuning.py).
BANDWIDTH, DAMPING, ACCEL_LIMIT = 2.0, 0.8, 6.0
#: How far (m) the vehicle looks for a safer place to wait when no path exists.
EVADE_RADIUS = 10.0
#: Between full scans the sensor looks this far (m) every
#: sim.flight.loop.WATCH_PERIOD (s); a newly occupied cell on the remaining path
#: triggers a replan at once.
WATCH_RANGE = 12.0
#: The safety layer looks this far ahead (s) and keeps this much (m) beyond
#: the vehicle radius and half a cell's diagonal from a moving front.
SAFETY_HORIZON, SAFETY_MARGIN = 1.5, 0.3
#: Gain (1/s) of the evasive velocity command.
EVADE_GAIN = 4.0
#: A plan blocked only by a predicted crossing (sim/sensing/crossing.py) is not left
#: for a way more than YIELD_RATIO times its length: it is waited on, for at
#: most YIELD_TIME s, where the vehicle's braking brings it to rest if no front
#: is or passes within YIELD_KEEP m of there ("yield"), else flown on ("crossing").
#: Once waiting, it leaves only for a way under YIELD_STAY times as long: the
#: way round a block is often just under YIELD_RATIO, and without the
#: hysteresis the vehicle turned back and forth at the threshold (PDACO
#: battlefield 14051, 1.207 then 1.197).
YIELD_RATIO, YIELD_STAY, YIELD_TIME, YIELD_KEEP = 1.2, 1.05, 5.0, 4.0
#: A blocked plan's replacement that turns more than BRAKE_TURN degrees from
#: the vehicle's heading while it flies faster than BRAKE_SPEED m/s is taken
#: only once it has braked (reason "brake"): turning at speed overshoots the
#: corner (battlefield A* 13025 into b22).
BRAKE_TURN, BRAKE_SPEED = 60.0, 2.5


def takes_way_round(new_length: float, held_length: float, waiting: bool, turns_back: bool = False,
                    margin: float = 0.05) -> bool:
    """Whether a plan blocked only by a predicted crossing, ``held_length`` cells still
    to fly, is left for a way round of ``new_length`` cells: when it is about as short
    (under YIELD_RATIO times; once waiting for the crossing, under YIELD_STAY times),
    or, for a way that ``turns_back`` from the plan, when it is shorter by ``margin``
    (a fraction): turning back for a way about as long is what the wait saves, and the
    threat may close the way round next (PDACO battlefield 14055 turned back three times)."""
    if turns_back:
        return new_length < (1.0 - margin) * held_length
    return not new_length > (YIELD_STAY if waiting else YIELD_RATIO) * held_length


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
    replan_budget : float, optional
        Wall seconds one replan may spend iterating: the iterations of a
        period stop early once it is spent (at least one always runs), and
        the replan is logged ``cut``. None (default): every iteration runs,
        so a seed gives the same flight on any machine; a budget trades
        that for a bounded replan on a slow or busy one.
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
        Write an MP4 of the flight there; render processes (two, drawing
        alternate frames) and an encoder process make it while the flight
        goes on (sim/video/process.py).
    fps : int
        Frames per simulated second of the video.
    size : (width, height)
        Pixels of the 3-D view; the map panel (height x height) sits beside it.
    camera : "chase" or "overview"
    egl : bool or None
        None: use EGL where it loads, else TinyRenderer (with a warning);
        True: require EGL; False: TinyRenderer.
    frames : bool
        Render frames on demand (:meth:`render_frame`, no file), as the
        recorder would write them (the Gymnasium environment's ``rgb_array``).
    """

    def __init__(
        self,
        spec: WorldSpec,
        planner: str | Planner | None = None,
        seed: int | None = None,
        dropout: float | None = None,
        iterations: int | None = None,
        replan_budget: float | None = None,
        nominal: bool = False,
        route: Any = None,
        safety: bool = True,
        record: str | Path | None = None,
        fps: int = 24,
        size: tuple[int, int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
        frames: bool = False,
    ):
        seed = _check_seed(spec.mission.seed if seed is None else seed)
        if not isinstance(frames, bool):
            raise ValueError(f"frames must be True or False, got {frames!r}")
        self._source = spec
        self.replan_budget = _check_budget(replan_budget)
        self._options = dict(planner=planner, dropout=dropout, iterations=iterations, replan_budget=replan_budget,
                             nominal=nominal, route=route,
                             safety=safety, record=record, fps=fps, size=size, camera=camera, egl=egl, frames=frames)
        self.seed = seed
        self.nominal = bool(nominal) and spec.drawn_seed is None
        if spec.drawn_seed is None and not nominal:
            spec = draw(spec, self.seed)
        self.spec = spec
        _, planner_seed, sensor_seed = streams(self.seed)
        self.route = None if route is None else np.asarray(route, dtype=float).reshape(-1, 2)
        self._make_planner(planner, planner_seed, iterations)
        self._make_world(frames, egl)  # the video process renders a recording in its own client
        self.sensor = Sensor(self.scene, dropout=dropout, rng=sensor_seed)
        self.dropout = self.sensor.dropout
        self.frame = self.sensor.frame
        self._make_control(safety)
        self._make_video(record, frames, fps, size, camera)
        if self.planner is not None:
            warm_up(type(self.planner), self.planner.params)
        self.goal_xy = np.array(spec.goal, dtype=float)
        self.goal_cell = tuple(int(x) for x in self.frame.world_to_cell(spec.goal))
        self.grid: Grid | None = None
        self._extra = np.zeros(self.frame.shape, dtype=bool)
        self._far_extra = np.zeros(self.frame.shape, dtype=bool)  # growth alone, beyond the vehicle's reach
        self._near_extra = np.zeros(self.frame.shape, dtype=bool)  # the rest of the growth
        self._crossing = np.zeros(self.frame.shape, dtype=bool)
        self._yield_since: float | None = None  # when the vehicle began to wait for a crossing
        self._yield_at = np.zeros(3)  # where, m
        self._through_crossing = False  # the plan was kept through a predicted crossing
        self._panel_maps: tuple[np.ndarray, np.ndarray | None] | None = None
        self.path_cells: np.ndarray | None = None
        self._wp_cells: np.ndarray | None = None
        self._path_to_goal = False
        self.waypoints: np.ndarray | None = None
        self._planned = False

    def _make_planner(self, planner: "str | Planner | None", planner_seed: int, iterations: int | None) -> None:
        """The planner (a name, ``package.module:Class`` or an instance), its parameters, iterations per period."""
        spec = self.spec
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

    def _make_world(self, renders: bool, egl: bool | None) -> None:
        """The PyBullet client (EGL attached first when frames are rendered), the scene and the vehicle."""
        spec = self.spec
        self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self._egl = False
        if renders:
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

    def _make_control(self, safety: bool) -> None:
        """Prediction, tracker and safety layer; the autopilot (follower -> PID) and the velocity hold."""
        spec, v = self.spec, self.spec.vehicle
        period = spec.sensor.period
        self.inflator = MotionInflator(spec.cell_size, horizon=2.0 * period, max_speed=v.max_speed)
        # Where the vehicle can be before the growth is renewed (m), and the cell centres (m).
        self._extra_reach = v.max_speed * self.inflator.horizon + self.sensor.inflation + math.sqrt(2.0) * spec.cell_size
        rows, cols = self.frame.shape
        self._cell_x = self.frame.origin[0] + (np.arange(cols) + 0.5) * self.frame.cell
        self._cell_y = self.frame.origin[1] + (np.arange(rows) + 0.5) * self.frame.cell
        self.tracker = ThreatTracker(self.frame.origin, spec.cell_size, max_speed=v.max_speed)
        self.crossing = CrossingMap(self.frame.origin, spec.cell_size, speed=v.cruise_speed,
                                    radius=self.sensor.inflation + 0.5 * math.sqrt(2.0) * spec.cell_size)
        self.accel_limit = min(ACCEL_LIMIT, v.max_accel * 1.5)
        self.safety = None
        # A sliver of an obstacle narrower than half a sample pitch may hide past its cells (m).
        self._blind = 0.5 * spec.cell_size / spec.sensor.samples
        if safety:
            self.safety = SafetyMonitor(
                clearance=v.radius + SAFETY_MARGIN + 0.5 * math.sqrt(2.0) * spec.cell_size,
                horizon=SAFETY_HORIZON, accel=v.max_accel, speed=v.max_speed, vehicle_radius=v.radius,
            )
        gains = design_gains(BANDWIDTH, DAMPING, v.mass, self.vehicle.drag, CONTROL_HZ)
        self.pid = gains.make_pid(self.accel_limit)
        self._gains = gains
        self.follower = WaypointFollower(1.0 / CONTROL_HZ, speed=v.cruise_speed, accel=min(2.5, v.max_accel))
        self.autopilot = Autopilot(self.vehicle, self.follower, self.pid)
        self.velocity_hold = VelocityHold(EVADE_GAIN, v.max_accel, gains.kp, gains.kd,
                                          self.vehicle.drag / self.vehicle.mass, self.altitude)

    def _make_video(self, record: str | Path | None, frames: bool, fps: int, size: tuple[int, int], camera: str) -> None:
        """The video process (``record``) and the in-process frame maker (``frames``)."""
        self.fps = int(fps)
        self.recorder: VideoProcess | None = None
        self.frame_maker: FrameMaker | None = None
        if record is not None:
            look = VehicleLook.of(self.vehicle, (self.spec.start[0], self.spec.start[1], self.altitude))
            self.recorder = VideoProcess(self.spec, record, self.frame, look, fps=self.fps, size=size, camera=camera,
                                         egl=self._options["egl"])
        if frames:
            self.frame_maker = FrameMaker(self.client, size, camera, egl=self._egl, fps=self.fps)

    @property
    def meta(self) -> dict[str, Any]:
        """What a log needs to fly this mission again (sim.run --replay) and the drawn scenario."""
        return {
            "scenario": describe(self.spec) if not self.nominal else "nominal",
            "inputs": {
                "seed": self.seed, "nominal": self.nominal, "planner": self.planner_name,
                "params": dict(self.planner_params), "dropout": self.dropout, "iterations": self.iterations,
                "replan_budget": self.replan_budget,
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
        occ = self.sensor.occupied | self._near_extra
        if self._yield_since is None and not self._through_crossing:  # (else the plan knowingly meets it)
            occ |= self._crossing  # the last scan's: a way that turns into a predicted crossing replans
        return self._remaining_blocked(occ, position)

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
        """A full scan: update the prediction, the tracker and the safety map; the planner's occupancy.

        The tracker reads the sensor's opaque view (no radars' cylinders: a missile inside one
        stays in sight); the prediction, the safety layer's static map and the planner, all of it
        (the prediction on the opaque view cost two slow-suite flights: battlefield 1828552942, 3025)."""
        self.sensor.scan(position)
        raw, seen = self.sensor.raw, self.sensor.last_observed
        self._extra = self.inflator.update(raw, seen, t)
        tracker = self.tracker
        tracker.update(self.sensor.raw_opaque, seen, t)
        if self.safety is not None:
            self.safety.set_static(raw, self.frame.origin, self.frame.cell, self._blind)
        occ = self.sensor.occupied | self._extra
        if len(tracker.points):
            here = tuple(int(x) for x in self.frame.world_to_cell(position[:2], clip=True))
            self._crossing = self.crossing.blocked(occ, here, tracker.points, tracker.velocities, t - tracker.times)
        else:
            self._crossing[:] = False
        self._far_extra[:] = False
        if self._extra.any():
            # The growth says where a threat may be before the sensor looks again. The
            # planner keeps clear of all of it (without the far growth convoy A* 14028
            # and 14095 met trucks in their lanes and timed out), but a plan is not
            # blocked by growth where the vehicle cannot be by then (what the sensor saw
            # there, and the crossing map, still block it): a hunter's growth 17 m off
            # closed every way across its street in turn, and PDACO battlefield 14055
            # turned back three times.
            dx = self._cell_x - position[0]
            dy = self._cell_y - position[1]
            np.greater(dy[:, None] ** 2 + dx[None, :] ** 2, self._extra_reach ** 2, out=self._far_extra)
            self._far_extra &= self._extra & ~self.sensor.occupied & ~self._crossing
        # What the watch between scans checks the plan against, made once per scan.
        self._near_extra = self._extra & ~self._far_extra
        return occ | self._crossing

    def _stop_point(self, t: float, occ: np.ndarray, position: np.ndarray, velocity: np.ndarray) -> np.ndarray | None:
        """Where the follower's braking brings the vehicle to rest (3,) m (the point it already
        waits at, if waiting), if it can wait there: in sight through ``occ`` and no front is
        or passes (the crossing map) within YIELD_KEEP m of it; else None."""
        if self._yield_since is not None:
            return self._yield_at
        speed = float(np.hypot(velocity[0], velocity[1]))
        stop = position.copy()
        stop[:2] += velocity[:2] * (speed / (2.0 * self.follower.accel))
        stop[2] = self.altitude
        here = tuple(int(x) for x in self.frame.world_to_cell(position[:2], clip=True))
        cell = tuple(int(x) for x in self.frame.world_to_cell(stop[:2], clip=True))
        was = occ[here]
        occ[here] = False
        try:
            if occ[cell] or not LOS.line_of_sight(occ, here[0], here[1], cell[0], cell[1]):
                return None
        finally:
            occ[here] = was
        if self._crossing.any():
            rows, cols = np.nonzero(self._crossing)
            xy = self.frame.cell_to_world(np.column_stack([rows, cols]))
            if np.min(np.hypot(xy[:, 0] - stop[0], xy[:, 1] - stop[1])) <= YIELD_KEEP:
                return None  # a front passes near where it would wait
        tr = self.tracker
        if len(tr.points):
            now = tr.points + tr.velocities * (t - tr.times)[:, None]
            if np.min(np.hypot(now[:, 0] - stop[0], now[:, 1] - stop[1])) <= YIELD_KEEP:
                return None
        return stop

    def _crossing_only(self, t: float, occ: np.ndarray, start: tuple[int, int], position: np.ndarray,
                       velocity: np.ndarray) -> tuple[np.ndarray, float, np.ndarray | None] | None:
        """If only a predicted crossing blocks the current plan (for at most YIELD_TIME s of
        waiting): its waypoint cells (m, 2), its length (cells) and where the vehicle may
        wait for the crossing (3,) m (None: nowhere near); else None."""
        if not self._crossing.any() or (self._yield_since is not None and t - self._yield_since > YIELD_TIME):
            return None
        base = occ & ~self._crossing
        held = self._incumbent(base, start, position)
        if held is None:
            return None
        return held[0], held[1], self._stop_point(t, base, position, velocity)

    def _first_leg(self, waypoints: np.ndarray, position: np.ndarray) -> np.ndarray | None:
        """Unit vector (2,) from ``position`` (m) to the first of waypoint cells (m, 2) at least
        1.5 cells away (nearer ones do not set a direction), or None if there is none."""
        d = self.frame.cell_to_world(waypoints) - position[:2]
        dist = np.hypot(d[:, 0], d[:, 1])
        ahead = np.flatnonzero(dist >= 1.5 * self.spec.cell_size)
        return None if len(ahead) == 0 else d[ahead[0]] / dist[ahead[0]]

    def _turns_back(self, new: np.ndarray | None, held: np.ndarray, position: np.ndarray) -> bool:
        """Whether the path through waypoint cells ``new`` (m, 2) sets off more than 90 degrees
        from the plan ``held`` (k, 2) at ``position`` (m)."""
        if new is None:
            return False
        a, b = self._first_leg(new, position), self._first_leg(held, position)
        return a is not None and b is not None and float(a @ b) < 0.0

    def _sharp(self, waypoints: np.ndarray, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Whether the path through waypoint cells (m, 2) turns more than BRAKE_TURN from the
        heading of a vehicle at ``position`` (m) faster than BRAKE_SPEED (``velocity``, m/s)."""
        speed = float(np.hypot(velocity[0], velocity[1]))
        if speed <= BRAKE_SPEED:
            return False
        leg = self._first_leg(waypoints, position)
        return leg is not None and float(leg @ velocity[:2]) < math.cos(math.radians(BRAKE_TURN)) * speed

    def _sense_and_plan(self, t: float, position: np.ndarray, trigger: str = "",
                        velocity: np.ndarray | None = None) -> Replan:
        occ = self._sense(t, position)
        held_occ = occ & ~self._far_extra  # what blocks the current plan (see _sense)
        blocked = self._remaining_blocked(held_occ, position)
        start = self._start_cell(occ, position[:2])
        occ[start] = held_occ[start] = False  # escaping a predicted volume beats standing in it
        self.grid = Grid(occ)
        self._panel_maps = None
        if self.planner is None:  # flying a given route: sensing only
            if self.waypoints is None or trigger in ("evade", "evading"):
                self.waypoints = np.column_stack([self.route, np.full(len(self.route), self.altitude)])
                self.follower.set_path(self.waypoints, position)
            return Replan(round(t, 4), trigger or "route", 0, 0.0, float("nan"), len(self.waypoints), "kept")
        incumbent = self._incumbent(held_occ, start, position)
        had_plan = self._path_to_goal
        t0 = time.perf_counter()
        length, n, cut = float("inf"), 0, False
        if not occ[self.goal_cell]:
            if not self._planned:
                self.planner.reset(self.grid, start, self.goal_cell)
                self._planned = True
                self.planner.iterate()
            else:
                self.planner.iterate(self.grid, start)
            n, budget = 1, self.replan_budget
            while n < self.iterations:
                if budget is not None and time.perf_counter() - t0 >= budget:
                    cut = True
                    break
                self.planner.iterate()
                n += 1
            length = self.planner.best_length
        seconds = time.perf_counter() - t0
        reason = trigger or ("blocked" if blocked else "period")
        kept_length = incumbent[1] if incumbent is not None else float("inf")
        pruned = prune(self.grid, self.planner.best) if math.isfinite(length) else None
        new_length = _polyline_length(pruned) if pruned is not None else length
        held = None
        if incumbent is None and had_plan and velocity is not None:
            held = self._crossing_only(t, held_occ, start, position, velocity)
            if held is not None and takes_way_round(new_length, held[1], waiting=self._yield_since is not None,
                                                    turns_back=self._turns_back(pruned, held[0], position),
                                                    margin=self.switch_margin):
                held = None
        if incumbent is not None and not new_length < (1.0 - self.switch_margin) * kept_length:
            decision = "kept"  # still valid, and the new one is not clearly shorter
            if trigger in ("evade", "evading") or self._yield_since is not None:
                self._fly_waypoints(incumbent[0], position)  # the vehicle left the plan, or waited: on from here
            self._yield_since = None
        elif held is not None and held[2] is not None:
            decision, reason = "kept", "yield"
            if self._yield_since is None:
                self._yield_since, self._yield_at = t, held[2]
                self.follower.hold(held[2])
        elif held is not None:
            # Nowhere to wait near it: a prediction does not send the vehicle the long
            # way round (flipping back once it passed); the plan stays, the layer below
            # keeps it clear.
            decision, reason = "kept", "crossing"
            if trigger in ("evade", "evading") or self._yield_since is not None:
                self._fly_waypoints(held[0], position)
            self._yield_since = None
        elif math.isfinite(length):
            decision = "switched" if incumbent is not None else ("blocked" if had_plan else "new")
            stop = None
            if decision == "blocked" and velocity is not None and self._sharp(pruned, position, velocity):
                if self._yield_since is None or t - self._yield_since <= YIELD_TIME:
                    stop = self._stop_point(t, occ, position, velocity)
            if stop is not None:
                reason = "brake"
                if self._yield_since is None:
                    self._yield_since, self._yield_at = t, stop
                    self.follower.hold(stop)
            else:
                self._fly(self.planner.best, position, to_goal=True, pruned=pruned)
                self._yield_since = None
        else:
            decision, reason = ("blocked" if had_plan else "none"), "no path"
            self._yield_since = None
            cells = self._evasion(start)
            if cells is None:
                self.path_cells, self._path_to_goal, self.waypoints = None, False, None
                self.follower.hold(position)
            else:
                self._fly(cells, position, to_goal=False)
        self._through_crossing = reason == "crossing"
        wp_n = 0 if self.waypoints is None else len(self.waypoints)
        return Replan(round(t, 4), reason, n, seconds, length, wp_n, decision, cut)

    # -- the loop -----------------------------------------------------------
    def run(self, max_time: float | None = None, progress: Callable[[float, float], None] | None = None) -> tuple[MissionResult, MissionLog]:
        """Fly until arrival, collision or the time limit (s); the steps are sim/flight/loop.py's.

        ``progress(t, limit)`` is called about once per simulated second.
        """
        flight = Flight(self, max_time, progress)
        while not flight.step():
            pass
        return flight.result()

    def rebuilt(self, seed: int) -> "Mission":
        """Close this mission and build it again for ``seed``, with the same options
        (a new scenario draw unless the spec was drawn already or ``nominal``)."""
        seed = _check_seed(seed)  # before closing this one
        self.close()
        return Mission(self._source, seed=seed, **self._options)

    def _panel_layers(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The map panel's occupancy and pheromone (north up), once per replan, not per frame."""
        if self._panel_maps is None:
            heat = self.planner.heat_map() if self.planner is not None and self.planner.panel == "pheromone" else None
            self._panel_maps = (self.grid.occupied[::-1], None if heat is None else heat[::-1])
        return self._panel_maps

    def _panel_status(self, replans: list[Replan]) -> str:
        return f"{self.planner_name}: {replans[-1].reason}" if replans else self.planner_name

    def _panel(self, t: float, pos: np.ndarray, replans: list[Replan], flown: np.ndarray):
        """The map panel at ``t`` (s) with the vehicle at ``pos`` (m) after ``flown`` ((k, 3) m)."""
        return flight_panel(self.spec, self.frame, self._panel_layers(), self.path_cells, self.goal_cell,
                            t, pos, flown, len(replans), self._panel_status(replans))

    def _record(self, t: float, pos: np.ndarray, vel: np.ndarray, replans: list[Replan], flown: np.ndarray) -> None:
        """One video frame: what the video process draws it from (poses, the panel's data)."""
        orn = self.client.getBasePositionAndOrientation(self.vehicle.body)[1]
        self.recorder.frame(t, self.scene.time, pos, orn, vel, self._panel_layers(), self.path_cells, flown,
                            len(replans), self._panel_status(replans))

    def render_frame(self, t: float, replans: list[Replan], flown: np.ndarray) -> np.ndarray:
        """The (H, W + H, 3) uint8 frame a recorder would write now (needs ``frames=True``)."""
        if self.frame_maker is None:
            raise RuntimeError("this mission renders no frames: build it with frames=True (or record=PATH)")
        pos, vel = self.vehicle.read_state()
        return self.frame_maker.frame(pos, vel, self._panel(t, pos, replans, flown), **world_view(self.frame))

    def close(self) -> None:
        """Finish the video (the frames sent so far; raises if the video process failed) and disconnect."""
        try:
            try:
                if self.recorder is not None:
                    self.recorder.close()
            finally:
                if self.frame_maker is not None:
                    self.frame_maker.close()
        finally:
            self.scene.close()
            if self.client.isConnected():
                self.client.disconnect()

    def __enter__(self) -> "Mission":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _check_budget(budget: Any) -> float | None:
    """``budget`` as positive finite seconds, or None; ValueError otherwise."""
    if budget is None:
        return None
    if isinstance(budget, bool) or not isinstance(budget, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"replan_budget must be a positive number of seconds or None, got {budget!r}")
    return float(budget)


def _check_seed(seed: Any) -> int:
    """``seed`` as an int, or a ValueError unless it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _polyline_length(cells: np.ndarray) -> float:
    """Length (cells) of the straight segments through ``cells`` (m, 2)."""
    d = np.diff(np.asarray(cells, dtype=float), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def save_log(path: str | Path, result: MissionResult, log: MissionLog, meta: dict[str, Any] | None = None) -> Path:
    """Write the log as JSON (``meta``, e.g. :attr:`Mission.meta`, merged in); returns the path."""
    path = check_output_path(path, "log")
    return atomic_write_text(path, json.dumps(log.to_json(result, meta)), what="log")  # never half-written
