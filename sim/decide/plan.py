"""The plan flown: its cells, the waypoints the follower flies, and whether it still holds.

A :class:`Plan` is the part of the plan policy's state that is geometry: the
planner's cell path, the waypoint cells it was pruned to (the follower flies
straight segments between them), whether it leads to the goal or only to a
refuge, and the waypoints in metres at the cruise altitude. It answers one
question for the policy and the watch between scans: does the rest of it
still see its way through an occupancy grid (:meth:`Plan.rest`).

No PyBullet: a plan lives on a :class:`~sim.world.frame.GridFrame`.
"""

from __future__ import annotations

import numpy as np

from planning.smoothing import segment_clear
from sim.world.frame import GridFrame


def polyline_length(cells: np.ndarray) -> float:
    """Length (cells) of the straight segments through ``cells`` (m, 2)."""
    d = np.diff(np.asarray(cells, dtype=float), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


class Plan:
    """The plan flown (none at first).

    Parameters
    ----------
    frame : GridFrame
        Where the grid lies in the world.
    goal_xy : (2,) m
        The goal point: a plan to the goal ends there, not at its cell's centre.
    altitude : float
        Cruise altitude of the waypoints, m.

    Attributes
    ----------
    cells : ndarray of int, shape (n, 2), or None
        The planner's cell path (or the refuge's), as the map panel draws it.
    waypoint_cells : ndarray of int, shape (m, 2), or None
        The cells the follower flies straight between.
    to_goal : bool
        Whether the plan leads to the goal (False: to a refuge, or none).
    waypoints : ndarray, shape (m, 3), or None
        The follower's waypoints, metres.
    """

    def __init__(self, frame: GridFrame, goal_xy: np.ndarray, altitude: float):
        self.frame = frame
        self.goal_xy = np.asarray(goal_xy, dtype=float)
        self.altitude = float(altitude)
        self.cells: np.ndarray | None = None
        self.waypoint_cells: np.ndarray | None = None
        self.to_goal = False
        self.waypoints: np.ndarray | None = None

    def cell_of(self, position: np.ndarray) -> tuple[int, int]:
        """The cell (row, col) holding ``position`` (m; clipped onto the grid)."""
        return tuple(int(x) for x in self.frame.world_to_cell(position[:2], clip=True))

    def adopt(self, cells: np.ndarray, waypoint_cells: np.ndarray, position: np.ndarray, to_goal: bool) -> np.ndarray:
        """Make ``cells`` (n, 2), pruned to ``waypoint_cells`` (m, 2), the plan; returns its waypoints (m, 3) m."""
        self.cells = cells
        self.to_goal = to_goal
        return self.fly(waypoint_cells, position, to_goal)

    def fly(self, waypoint_cells: np.ndarray, position: np.ndarray, to_goal: bool = True) -> np.ndarray:
        """The waypoints (m, 3) m through ``waypoint_cells`` (m, 2) from ``position`` (m), kept as the plan's.

        A plan to the goal ends at the goal point; a one-waypoint plan starts
        from the vehicle's position (the follower needs a segment). The goal
        point takes the place of the last waypoint only when that is the
        goal's own cell: the join never crosses a cell the plan was not
        checked on (sim/decide/plan_check.py refuses a path short of the goal).

        Raises
        ------
        ValueError
            A plan to the goal whose last waypoint is not the goal's cell.
        """
        if to_goal and self.cell_of(self.goal_xy) != tuple(int(v) for v in waypoint_cells[-1]):
            raise ValueError(f"a plan to the goal must end at the goal's cell {self.cell_of(self.goal_xy)}, not at "
                             f"{tuple(int(v) for v in waypoint_cells[-1])}: check the path first "
                             "(sim.decide.plan_check.check_plan)")
        self.waypoint_cells = waypoint_cells
        xy = self.frame.cell_to_world(waypoint_cells)
        wp = np.column_stack([xy, np.full(len(xy), self.altitude)])
        if to_goal:
            wp[-1, :2] = self.goal_xy  # the goal point itself, not its cell centre
            if len(wp) == 1:
                wp = np.vstack([np.append(position[:2], self.altitude), wp])
        self.waypoints = wp
        return wp

    def drop(self) -> None:
        """No plan: the vehicle holds where it is."""
        self.cells, self.to_goal, self.waypoints = None, False, None

    def rest(self, occ: np.ndarray, start: tuple[int, int], position: np.ndarray) -> tuple[np.ndarray, float] | None:
        """The rest of the plan to the goal as flown: waypoint cells from ``start`` on, (m, 2), and
        its length (cells, straight segments), or None if it no longer sees its way through ``occ``.

        The follower flies straight segments between the pruned waypoints, so
        the plan is checked segment by segment by line of sight (the vehicle
        may be cells away from the 8-connected path it was pruned from).
        ``occ`` (rows, cols) bool is restored before returning.
        """
        if not self.to_goal or self.waypoint_cells is None:
            return None
        wp = self.waypoint_cells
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
                if not segment_clear(occ, int(p[0]), int(p[1]), int(q[0]), int(q[1])):
                    return None
        finally:
            occ[start] = was
        return rest, polyline_length(rest)

    def blocked(self, occ: np.ndarray, position: np.ndarray) -> bool:
        """Whether the rest of the plan is no longer free in ``occ`` (rows, cols) bool, the vehicle at ``position`` (m)."""
        if not self.to_goal:
            return self.cells is not None and bool(occ[self.cells[:, 0], self.cells[:, 1]].any())
        return self.rest(occ, self.cell_of(position), position) is None
