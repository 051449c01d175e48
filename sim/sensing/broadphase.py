"""Bullet's broadphase answer for a :class:`~sim.sensing.sensor.Sensor`'s samples.

The sensor's samples lie on a fine grid of pitch ``h`` (metres): sample
``(i, j)`` sits at ``(x0 + (j + 0.5) h, y0 + (i + 0.5) h)``. A sample outside
every body's axis-aligned bounding box is known free without a ray; one deeper
than :data:`EDGE` inside the bounding box of an axis-aligned box body (the
kinds ``sensed_as_box`` in :data:`sim.world.threats.KINDS`: buildings,
movers), which is the box itself, is a known hit. :class:`Broadphase` keeps
the bodies' bounding boxes and sorts a window of samples into those three.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Sequence

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from sim.world.scene import Scene

#: Samples deeper than this inside a box body's bounding box are hits
#: without a ray (metres; more than Bullet's 0.04 m collision margin).
EDGE = 0.05


class Broadphase:
    """The bodies' bounding boxes against a sensor's fine grid of samples.

    Parameters
    ----------
    scene : Scene or None
        The world's bodies; None for a bare client, where every body counts
        and counts as moving.
    client : BulletClient
        The scene's client (or the bare one).
    exclude : sequence of int
        Body ids to ignore (with a bare client).
    origin : (x0, y0), m
        The grid's lower-left corner.
    h : float, m
        Sample pitch (cell / k).
    band : (z_bottom, z_top), m
        The flight band: bodies wholly below or above it are left out.
    """

    def __init__(self, scene: Scene | None, client: BulletClient, exclude: Sequence[int],
                 origin: tuple[float, float], h: float, band: tuple[float, float]):
        self.scene = scene
        self.client = client
        self.exclude = set(int(b) for b in exclude)
        self.origin = origin
        self.h = h
        self.z_bottom, self.z_top = band
        if scene is not None:
            obstacles = scene.obstacles
            self._is_box = np.array([o.sensed_as_box for o in obstacles], dtype=bool)
            self._moves = np.array([o.moves for o in obstacles], dtype=bool)
            self._moving_index = np.flatnonzero(self._moves)
            self._lo = np.zeros((len(obstacles), 3))
            self._hi = np.zeros((len(obstacles), 3))
            self._active = np.zeros(len(obstacles), dtype=bool)
            self._bounds_switches = -1
            self._aabb = partial(pybullet.getAABB, physicsClientId=scene.client._client)

    def cull(self, fwin: tuple[int, int, int, int], exact_boxes: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sort the samples of a fine window by what the bounding boxes say of them.

        Parameters
        ----------
        fwin : (i0, i1, j0, j1)
            Rows ``i0:i1`` and columns ``j0:j1`` of the fine grid of samples.
        exact_boxes : bool
            Report the inside of box bodies as known hits.

        Returns
        -------
        near_moving, near_still, inside : ndarray of bool, shape (i1 - i0, j1 - j0)
            Samples inside the bounding box of some moving body and of some
            still one (they need a ray), and samples deeper than :data:`EDGE`
            inside the bounding box of an axis-aligned box body, which equals
            the box, so the ray's answer is known to be a hit (with
            ``exact_boxes``; else none). On a bare client every body counts as
            moving.
        """
        i0, i1, j0, j1 = fwin
        near = {True: np.zeros((i1 - i0, j1 - j0), dtype=bool), False: np.zeros((i1 - i0, j1 - j0), dtype=bool)}
        inside = np.zeros((i1 - i0, j1 - j0), dtype=bool)
        x0, y0 = self.origin
        h = self.h
        lo, hi, is_box, moves = self.bounds()
        # Only bodies in the band whose box comes near the window (a sample
        # spacing of slack: _span() is the exact test).
        xa, xb = x0 + (j0 - 0.5) * h, x0 + (j1 + 0.5) * h
        ya, yb = y0 + (i0 - 0.5) * h, y0 + (i1 + 0.5) * h
        keep = ((hi[:, 2] > self.z_bottom) & (lo[:, 2] < self.z_top) & (hi[:, 0] >= xa) & (lo[:, 0] <= xb)
                & (hi[:, 1] >= ya) & (lo[:, 1] <= yb))
        for b in np.flatnonzero(keep):
            (lx, ly, _), (hx, hy, _) = lo[b], hi[b]
            ja, jb = _span(lx, hx, x0, h, j0, j1)
            ia, ib = _span(ly, hy, y0, h, i0, i1)
            if ja < jb and ia < ib:
                near[bool(moves[b])][ia - i0:ib - i0, ja - j0:jb - j0] = True
                if is_box[b] and exact_boxes:
                    ja, jb = _span(lx + EDGE, hx - EDGE, x0, h, j0, j1)
                    ia, ib = _span(ly + EDGE, hy - EDGE, y0, h, i0, i1)
                    if ja < jb and ia < ib:
                        inside[ia - i0:ib - i0, ja - j0:jb - j0] = True
        return near[True], near[False], inside

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The bodies that exist now.

        Returns
        -------
        lo, hi : ndarray, shape (n, 3), m
            Their bounding boxes.
        is_box, moves : ndarray of bool, shape (n,)
            Whether each is an axis-aligned box and whether it moves.

        Still bodies' boxes are read once per switch of the scene
        (``Scene.switches``), moving ones' at every call; a bare client's,
        every call.
        """
        if self.scene is None:
            c = self.client
            ids = [c.getBodyUniqueId(i) for i in range(c.getNumBodies())]
            ids = [b for b in ids if b not in self.exclude]
            boxes = [c.getAABB(b) for b in ids]
            lo = np.array([b[0] for b in boxes], dtype=float).reshape(-1, 3)
            hi = np.array([b[1] for b in boxes], dtype=float).reshape(-1, 3)
            return lo, hi, np.zeros(len(ids), dtype=bool), np.ones(len(ids), dtype=bool)
        sc = self.scene
        if self._bounds_switches != sc.switches:
            self._active = sc.active
            for i in np.flatnonzero(self._active & ~self._moves):
                self._lo[i], self._hi[i] = self._aabb(sc.obstacles[i].body_id)
            self._bounds_switches = sc.switches
        for i in self._moving_index:
            self._lo[i], self._hi[i] = self._aabb(sc.obstacles[i].body_id)
        a = self._active
        return self._lo[a], self._hi[a], self._is_box[a], self._moves[a]


def _span(lo: float, hi: float, origin: float, h: float, a: int, b: int) -> tuple[int, int]:
    """The indices ``a <= j < b`` of the samples ``origin + (j + 0.5) h`` inside ``[lo, hi]`` (metres)."""
    return (max(a, math.ceil((lo - origin) / h - 0.5)), min(b, math.floor((hi - origin) / h - 0.5) + 1))
