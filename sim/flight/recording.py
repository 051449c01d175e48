"""The flight's pictures: video frames sent to the recorder, and frames rendered on demand.

:class:`FlightVideo` holds the flight's video process (``record=PATH``:
render and encoder processes draw the MP4 while the flight goes on,
sim/video/process.py) and its in-process frame maker (``frames=True``: the
Gymnasium environment's ``rgb_array``). Both draw the same map panel: the
planner's grid of the last replan (north up), its pheromone when the planner
shows one, the plan's cells, the flown track and a status line. The panel's
layers are made once per replan, not per frame.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from planning.api import Planner
from sim.flight.cycle import SensePlan
from sim.flight.result import Replan
from sim.video.frames import FrameMaker, flight_panel, world_view
from sim.video.process import VideoProcess
from sim.world.frame import GridFrame
from sim.world.scene import Scene
from worlds.spec import WorldSpec


class FlightVideo:
    """The recorder and the frame maker of one flight (either may be None).

    Parameters
    ----------
    spec : WorldSpec
    frame : GridFrame
    client : BulletClient
        The flight's client (the vehicle's pose).
    scene : Scene
    vehicle_body : int
    recorder : VideoProcess or None
    frame_maker : FrameMaker or None
    planner : Planner or None
        Whose heat map the panel shows, if it declares ``panel = "pheromone"``.
    planner_name : str
    cycle : SensePlan
        The flight's sensing and planning: its last grid, the plan's cells, the goal cell.
    """

    def __init__(self, spec: WorldSpec, frame: GridFrame, client: BulletClient, scene: Scene, vehicle_body: int,
                 recorder: VideoProcess | None, frame_maker: FrameMaker | None, planner: Planner | None,
                 planner_name: str, cycle: SensePlan):
        self.spec, self.frame, self.client, self.scene = spec, frame, client, scene
        self.vehicle_body = vehicle_body
        self.recorder = recorder
        self.frame_maker = frame_maker
        self.planner, self.planner_name = planner, planner_name
        self.cycle = cycle
        self._layers_of = None  # the grid the panel's layers were made from
        self._layers: tuple[np.ndarray, np.ndarray | None] | None = None

    def layers(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The map panel's occupancy and pheromone (north up), made once per replan (its grid)."""
        grid = self.cycle.grid
        if self._layers_of is not grid:
            planner = self.planner
            heat = planner.heat_map() if planner is not None and planner.panel == "pheromone" else None
            self._layers = (grid.occupied[::-1], None if heat is None else heat[::-1])
            self._layers_of = grid
        return self._layers

    def status(self, replans: Sequence[Replan]) -> str:
        """The panel's status line: the planner and the last replan's reason."""
        return f"{self.planner_name}: {replans[-1].reason}" if replans else self.planner_name

    def record(self, t: float, pos: np.ndarray, vel: np.ndarray, replans: Sequence[Replan],
               flown: np.ndarray) -> None:
        """One video frame at ``t`` (s): what the video process draws it from (poses, the panel's data)."""
        orn = self.client.getBasePositionAndOrientation(self.vehicle_body)[1]
        self.recorder.frame(t, self.scene.time, pos, orn, vel, self.layers(), self.cycle.policy.plan.cells, flown,
                            len(replans), self.status(replans))

    def panel(self, t: float, pos: np.ndarray, replans: Sequence[Replan], flown: np.ndarray):
        """The map panel at ``t`` (s) with the vehicle at ``pos`` (m) after ``flown`` ((k, 3) m)."""
        return flight_panel(self.spec, self.frame, self.layers(), self.cycle.policy.plan.cells, self.cycle.goal_cell,
                            t, pos, flown, len(replans), self.status(replans))

    def render(self, t: float, pos: np.ndarray, vel: np.ndarray, replans: Sequence[Replan],
               flown: np.ndarray) -> np.ndarray:
        """The (H, W + H, 3) uint8 frame a recorder would write now."""
        if self.frame_maker is None:
            raise RuntimeError("this mission renders no frames: build it with frames=True (or record=PATH)")
        return self.frame_maker.frame(pos, vel, self.panel(t, pos, replans, flown), **world_view(self.frame))

    def close(self, finished: bool = True) -> None:
        """Finish the video (the frames sent so far; raises if the video process failed) and the frame maker.

        ``finished`` False (the flight stopped short): the video stays in its partial file beside
        the target, which keeps what it held (sim/video/process.py).
        """
        try:
            if self.recorder is not None:
                self.recorder.close(finished)
        finally:
            if self.frame_maker is not None:
                self.frame_maker.close()
