"""The flight's builder: :class:`Mission` puts a world, a vehicle, its sensing and its decisions together.

A mission is built once per flight and flown by :class:`~sim.flight.loop.Flight`
(``Mission.run`` is a loop of ``Flight.step``). What it builds, in the flow's
order:

- the scenario (unless ``nominal``, the seed first draws one from the world's
  ``[scenario]`` ranges, worlds/scenario.py; the planner and the sensor take
  their own streams of the same seed, the faults of ``[faults]`` theirs) and the planner
  (sim/flight/planner_choice.py);
- the PyBullet world: the scene's bodies (sim/world/scene.py) and the vehicle, in its wind
  (sim/world/wind.py);
- what the vehicle knows (sim/sensing/): the ray-cast sensor, the motion
  prediction, the threat tracker and the crossing map, as one
  :class:`~sim.sensing.perception.Perception`, and the noisy state the planner, the follower
  and the safety layer read (sim/sensing/state_estimate.py; None without state noise);
- what it does about it (sim/decide/): the plan policy, the planner's turn at
  each replan, the reactive safety layer, the autopilot (follower -> PID) and
  the evasive velocity hold;
- the sense-and-plan cycle that joins them (sim/flight/cycle.py) and the video
  (sim/flight/recording.py).

Every tuning number comes from the world's tuning tables (worlds/tuning.py).
Simulated time stops while the planner thinks; the wall time it takes is
logged per replan, so planning cost is measured, not hidden.
"""

from __future__ import annotations

import functools
import math
from contextlib import ExitStack
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from controllers.follower import WaypointFollower
from controllers.gains import design_gains
from planning.api import Planner
from planning.warmup import warm_up
from sim.decide.autopilot import Autopilot, VelocityHold
from sim.decide.latency import Latency
from sim.decide.planner_guard import check_limit
from sim.decide.policy import PlanPolicy
from sim.decide.timed_policy import TimedPolicy
from sim.decide.replanner import Replanner, check_budget
from sim.decide.safety import SafetyMonitor
from sim.flight.cycle import SensePlan
from sim.flight.log import MissionLog
from sim.flight.loop import Flight
from sim.flight.planner_choice import choose_planner
from sim.flight.recording import FlightVideo
from sim.flight.result import MissionResult, Replan
from sim.sensing.crossing import CrossingMap
from sim.sensing.perception import Perception
from sim.sensing.prediction import MotionInflator
from sim.sensing.sensor import Sensor
from sim.sensing.tracker import ThreatTracker
from sim.sensing.tracks import BodyTracker
from sim.video.camera import attach_egl
from sim.video.frames import FrameMaker
from sim.video.process import VideoProcess
from sim.video.replay import VehicleLook
from sim.world.scene import Scene
from sim.sensing.state_estimate import StateEstimate
from sim.world.vehicle import CONTROL_HZ, PHYSICS_HZ, Vehicle
from sim.world.wind import Wind
from worlds.scenario import describe, draw, fault_streams, streams
from worlds.spec import WorldSpec

__all__ = ["CONTROL_HZ", "PHYSICS_HZ", "Mission"]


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
    replan_limit : float, optional
        Wall seconds a replan (or the planner's warm-up) may run at all before it is
        abandoned (sim/decide/planner_guard.py); default the world's ``[mission]
        replan_limit``. Unlike the budget it stops a hung planner, not a slow one.
    latency : {"none", "model", "wall"}, optional
        When a replan's result is flown (sim/decide/latency.py); default the world's ``[mission] latency``.
    latency_scale : float, optional
        Factor on a replan's cost; default the world's ``[mission] latency_scale``.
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

    A set-up that fails part way releases what it had built (the PyBullet
    client, the video process) before the error propagates.
    """

    def __init__(self, spec: WorldSpec, planner: str | Planner | None = None, seed: int | None = None,
                 dropout: float | None = None, iterations: int | None = None, replan_budget: float | None = None,
                 replan_limit: float | None = None, latency: str | None = None, latency_scale: float | None = None,
                 nominal: bool = False, route: Any = None, safety: bool = True, record: str | Path | None = None,
                 fps: int = 24, size: tuple[int, int] = (640, 480), camera: str = "chase", egl: bool | None = None,
                 frames: bool = False):
        seed = check_seed(spec.mission.seed if seed is None else seed)
        if not isinstance(frames, bool):
            raise ValueError(f"frames must be True or False, got {frames!r}")
        self._source = spec
        self.replan_budget = check_budget(replan_budget)
        self.replan_limit = check_limit(spec.mission.replan_limit if replan_limit is None else replan_limit)
        self._options = dict(planner=planner, dropout=dropout, iterations=iterations, replan_budget=replan_budget,
                             replan_limit=replan_limit, latency=latency, latency_scale=latency_scale, nominal=nominal, route=route, safety=safety, record=record, fps=fps, size=size,
                             camera=camera, egl=egl, frames=frames)
        self.seed = seed
        self.nominal = bool(nominal) and spec.drawn_seed is None
        self.spec = spec = draw(spec, seed) if spec.drawn_seed is None and not nominal else spec
        _, planner_seed, sensor_seed = streams(seed)
        self._fault_rngs = fault_streams(seed)  # the faults' own streams: the three above stay as they were
        route_xy = None if route is None else np.asarray(route, dtype=float).reshape(-1, 2)
        choice = choose_planner(spec, planner, planner_seed, route_xy is not None, iterations)
        self.planner, self.planner_name, self.planner_params = choice.planner, choice.name, choice.params
        self.iterations = choice.iterations
        self.latency = Latency(spec.mission.latency if latency is None else latency,
                               spec.mission.latency_scale if latency_scale is None else latency_scale,
                               type(self.planner).work_seconds if self.planner is not None else 1e-3)
        with ExitStack() as undo:  # a failed set-up releases what it built
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
            undo.callback(self._disconnect)
            self._make_world(frames, egl)
            self.sensor = Sensor(self.scene, dropout=dropout, rng=sensor_seed, noise_rng=self._fault_rngs.sensor)
            self.estimate = StateEstimate.of(spec.faults, self._fault_rngs.state)
            self.dropout = self.sensor.dropout
            self.grid_frame = self.sensor.frame
            self._make_control(safety, route_xy)
            self._make_video(record, frames, fps, size, camera)
            undo.callback(self.video.close, False)
            if self.cycle.replanner is not None:  # planner code: on its thread, a fault ends the flight at t = 0
                self.cycle.replanner.warm(functools.partial(warm_up, type(self.planner), self.planner.params))
                undo.callback(self.cycle.replanner.close)
            undo.pop_all()

    def _make_world(self, renders: bool, egl: bool | None) -> None:
        """EGL attached to the client first when frames are rendered, the scene and the vehicle."""
        spec = self.spec
        #: Whether the EGL renderer is attached to this mission's client (frames drawn with it).
        self.uses_egl = False
        if renders:
            # The EGL plugin draws only bodies created after it loads.
            self.uses_egl = attach_egl(self.client) if egl is not False else False
            if egl is True and not self.uses_egl:
                raise RuntimeError("EGL rendering was required but the eglRenderer plugin could not be loaded")
        self.scene = Scene(spec, self.client)
        v = spec.vehicle
        self.altitude = v.altitude if v.altitude > 0 else 0.5 * (spec.altitude[0] + spec.altitude[1])
        self.vehicle = Vehicle(self.client, (spec.start[0], spec.start[1], self.altitude), radius=v.radius,
                               mass=v.mass, physics_hz=PHYSICS_HZ, control_hz=CONTROL_HZ,
                               wind=Wind.of(spec.faults, 1.0 / CONTROL_HZ, self._fault_rngs.wind))
        # Missiles and radars (kinds not solid) are kill and detection volumes:
        # the vehicle must not bounce off them (a radar switching on around it
        # would fling it away); PyBullet still measures the distance to them.
        for ob in self.scene.obstacles:
            if not ob.solid:
                self.client.setCollisionFilterPair(self.vehicle.body, ob.body_id, -1, -1, 0)

    def _make_control(self, safety: bool, route_xy: np.ndarray | None) -> None:
        """What the vehicle knows and does: perception, the plan policy, the safety layer, the autopilot."""
        spec, v, frame = self.spec, self.spec.vehicle, self.grid_frame
        half_diagonal = 0.5 * math.sqrt(2.0) * spec.cell_size
        self.inflator = MotionInflator(spec.cell_size, horizon=spec.prediction.horizon_periods * spec.sensor.period,
                                       max_speed=v.max_speed, tuning=spec.prediction)
        self.tracker = ThreatTracker(frame.origin, spec.cell_size, max_speed=v.max_speed, tuning=spec.tracker)
        self.crossing = CrossingMap(frame.origin, spec.cell_size, speed=v.cruise_speed,
                                    radius=self.sensor.inflation + half_diagonal, tuning=spec.crossing)
        self.tracks = BodyTracker(frame.origin, spec.cell_size, tuning=spec.tracks)
        self.perception = Perception(self.sensor, self.inflator, self.tracker, self.crossing, self.tracks,
                                     v.max_speed)
        self.safety = None
        if safety:
            self.safety = SafetyMonitor(clearance=v.radius + spec.safety.margin + half_diagonal, accel=v.max_accel,
                                        speed=v.max_speed, vehicle_radius=v.radius, tuning=spec.safety)
        c = spec.control
        gains = design_gains(c.bandwidth, c.damping, v.mass, self.vehicle.drag, CONTROL_HZ)
        self.pid = gains.make_pid(min(c.accel_cap, v.max_accel * c.accel_headroom))
        self.follower = WaypointFollower(1.0 / CONTROL_HZ, speed=v.cruise_speed, accel=min(c.follow_accel, v.max_accel))
        self.autopilot = Autopilot(self.vehicle, self.follower, self.pid)
        self.velocity_hold = VelocityHold(spec.safety.gain, v.max_accel, gains.kp, gains.kd,
                                          self.vehicle.drag / self.vehicle.mass, self.altitude)
        self.goal_xy = np.array(spec.goal, dtype=float)
        self.goal_cell = tuple(int(x) for x in frame.world_to_cell(spec.goal))
        # A planner that plans in time flies its timed plans without the crossing rules.
        policy = TimedPolicy if self.planner is not None and self.planner.plans_in_time else PlanPolicy
        self.policy = policy(frame, self.goal_xy, self.altitude, self.follower.accel,
                                 spec.planner.switch_margin, tuning=spec.policy)
        route = None if route_xy is None else np.column_stack([route_xy, np.full(len(route_xy), self.altitude)])
        replanner = None if self.planner is None else Replanner(self.planner, self.iterations, self.replan_budget,
                                                                self.replan_limit)
        self.cycle = SensePlan(self.perception, self.policy, self.follower, self.goal_cell, replanner, self.safety,
                               route, spec.policy.watch_range, self.latency)

    def _make_video(self, record: str | Path | None, frames: bool, fps: int, size: tuple[int, int], camera: str) -> None:
        """The video process (``record``) and the in-process frame maker (``frames``)."""
        self.fps = int(fps)
        recorder = frame_maker = None
        if record is not None:
            look = VehicleLook.of(self.vehicle, (self.spec.start[0], self.spec.start[1], self.altitude))
            recorder = VideoProcess(self.spec, record, self.grid_frame, look, fps=self.fps, size=size, camera=camera,
                                    egl=self._options["egl"])
        if frames:
            try:
                frame_maker = FrameMaker(self.client, size, camera, egl=self.uses_egl, fps=self.fps)
            except BaseException:
                if recorder is not None:
                    recorder.close()
                raise
        self.video = FlightVideo(self.spec, self.grid_frame, self.client, self.scene, self.vehicle.body, recorder,
                                 frame_maker, self.planner, self.planner_name, self.cycle)

    @property
    def recorder(self) -> VideoProcess | None:
        """The video process writing the MP4, or None."""
        return self.video.recorder

    @property
    def meta(self) -> dict[str, Any]:
        """What a log needs to fly this mission again (sim.run --replay) and the drawn scenario."""
        return {
            "scenario": describe(self.spec) if not self.nominal else "nominal",
            "inputs": {
                "seed": self.seed, "nominal": self.nominal, "planner": self.planner_name,
                "params": dict(self.planner_params), "dropout": self.dropout, "iterations": self.iterations,
                "replan_budget": self.replan_budget, "replan_limit": self.replan_limit,
                "latency": self.latency.mode, "latency_scale": self.latency.scale,
                "work_seconds": self.latency.work_seconds,
                "faults": asdict(self.spec.faults),
            },
        }

    def run(self, max_time: float | None = None, progress: Callable[[float, float], None] | None = None,
            wall_limit: float | None = None, stop: Callable[[], bool] | None = None) -> tuple[MissionResult, MissionLog]:
        """Fly until arrival, collision, the time limit (s), a planner's fault or ``wall_limit``
        (wall seconds; None: none); ``progress(t, limit)`` about once per simulated second.

        ``stop()`` is asked after every control period; once it is true, the flight ends there,
        outcome "interrupted" (sim/flight/stop.py: Ctrl-C), and its result and log are the flight so far.
        """
        if self.cycle.replanner is not None:  # a stop request must not wait for a hung planner
            self.cycle.replanner.worker.stop = stop
        flight = Flight(self, max_time, progress, wall_limit)
        while not flight.step():
            if stop is not None and stop():
                flight.interrupt()
                break
        return flight.result()

    def rebuilt(self, seed: int) -> "Mission":
        """Close this mission and build it again for ``seed``, with the same options
        (a new scenario draw unless the spec was drawn already or ``nominal``)."""
        seed = check_seed(seed)  # before closing this one
        self.close()
        return Mission(self._source, seed=seed, **self._options)

    def render_frame(self, t: float, replans: list[Replan], flown: np.ndarray) -> np.ndarray:
        """The (H, W + H, 3) uint8 frame a recorder would write now (needs ``frames=True``)."""
        pos, vel = self.vehicle.read_state()
        return self.video.render(t, pos, vel, replans, flown)

    def close(self, finished: bool = True) -> None:
        """Finish the video (the frames sent so far; raises if the video process failed) and disconnect.

        ``finished`` False (an interrupted or failed flight): the video stays in its partial
        file beside the target (``NAME.partial.mp4``), and an earlier video there is kept.
        """
        try:
            self.video.close(finished)
        finally:
            if self.cycle.replanner is not None:
                self.cycle.replanner.close()
            self.scene.close()
            self._disconnect()

    def _disconnect(self) -> None:
        if self.client.isConnected():
            self.client.disconnect()

    def __enter__(self) -> "Mission":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.close(finished=exc_type is None)


def check_seed(seed: Any) -> int:
    """``seed`` as an int, or a ValueError unless it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)
