"""Ray-cast sensor: rasterizes the PyBullet scene into the planner's occupancy Grid.

:class:`GridFrame` says where the grid lies in the world and maps points to
cells and back; sim/decide/safety.py computes cell centres from the same origin and
cell size, and the mission, the threat prediction and the flight sweeps
scale lengths and speeds by the cell size. Convention: the grid's lower-left corner is the world
point ``origin = (x0, y0)``; a cell is ``(row, col)`` with

    row = floor((y - y0) / cell),   col = floor((x - x0) / cell)

so rows grow with y (north) and columns with x (east), and the centre of
cell ``(row, col)`` is ``(x0 + (col + 0.5) * cell, y0 + (row + 0.5) * cell)``.
Plot grids with ``origin="lower"``.

How a scan works. Each cell holds ``k x k`` sample points at offsets
``(i + 0.5) / k`` of the cell (sample pitch ``h = cell / k``). Through each
sample a vertical ray is cast with ``rayTestBatch`` from above every body
down to the bottom of the flight band; a hit means something occupies the
column inside the band (every body of a world stands on the ground or, for
missiles, is centred in the band, so a hit above the band still blocks the
band). A cell is *raw* occupied when any of its samples is hit. Because the
samples split the cell into strips of ``h``, any part of an obstacle that
covers a square wider than ``h`` (a third of a cell for k = 3) inside a cell
contains a sample, so such a cell is never reported free.

Inflation by ``r = vehicle radius + margin`` is exact with respect to the
sampled hits: a cell is occupied when its closed square comes within ``r``
of a hit sample. For obstacles wider than ``h`` this marks every cell the
obstacle touches at all once ``r >= h / sqrt(2)``.

Only cells whose centre lies within the sensor range of the vehicle are
observed; the others keep their last observed state (free until first
seen). A dropped ray (``dropout``) keeps its sample's previous value.
Samples outside every obstacle's bounding box are known free without a ray
(Bullet's own broadphase answer); for the axis-aligned boxes of buildings
and movers (the kinds ``sensed_as_box`` in :data:`sim.world.threats.KINDS`) the
bounding box is the box itself, so samples more than :data:`EDGE` inside one
are known hits (``exact_boxes``). Rays are cast for all other samples: near
box edges and over missiles, radars and other round kinds.

Sensor noise (``[faults] false_occupied`` and ``false_free``): after each
scan, every observed cell the scan found free is reported occupied with
chance ``false_occupied`` (all its samples set), every observed occupied
cell reported free with chance ``false_free`` (all its samples cleared),
drawn afresh per scan from their own Generator (the still bodies' cached
rays stay true). The noisy samples are what the sensor knows: the planner's
occupancy, the tracker's opaque view and the safety layer's static map all
read them, until the cell is observed again.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from planning.grid import Grid
from sim.world import threats
from sim.sensing._sensor_kernels import inflate
# EDGE and MAX_BATCH stay importable from here, where they were defined before.
from sim.sensing.broadphase import EDGE, Broadphase  # noqa: F401
from sim.sensing.rays import MAX_BATCH, cast_down  # noqa: F401
from sim.world.frame import GridFrame
from sim.world.scene import MOVING_GROUP, STILL_GROUP, ZONE_GROUP, Scene
from worlds.scenario import fault_streams
from worlds.spec import SensorSpec, WorldSpec


class Sensor:
    """A downward ray-cast occupancy sensor.

    Parameters
    ----------
    scene : Scene or BulletClient
        The world to sense. With a bare client, ``spec`` is required, every
        body whose bounding box reaches the band counts and rays hit
        anything (pass ``exclude`` to skip the vehicle).
    spec : WorldSpec, optional
        Defaults to ``scene.spec``.
    sensor : SensorSpec, optional
        Range, samples and margin; defaults to ``spec.sensor``.
    inflation : float, optional
        Metres to grow obstacles by; default vehicle radius + sensor margin.
    dropout : float, optional
        Fraction of rays lost per scan; default ``sensor.dropout``.
    rng : int or numpy.random.Generator, optional
        Source of the dropout; default the world's mission seed.
    corner_cutting : bool, default False
        Rule of the Grids returned.
    exclude : sequence of int, optional
        Body ids to ignore in culling (with a bare client).
    exact_boxes : bool, default True
        Take the inside of box bodies (buildings, movers) from Bullet's
        broadphase instead of casting a ray there; rays still go near
        their edges and everywhere else. False casts a ray at every sample
        that lies in some bounding box.
    noise_rng : numpy.random.Generator, optional
        Source of the false occupied and false free cells (``spec.faults``); default the
        sensor stream of ``fault_streams(spec.mission.seed)`` (worlds/scenario.py).

    Attributes
    ----------
    frame : GridFrame
    samples : int
        k, sub-cell rays per side.
    fine : ndarray of bool, shape (rows * k, cols * k)
        Last known hit of every sample (row-major like the grid).
    raw : ndarray of bool, shape (rows, cols)
        Uninflated occupancy: any sample of the cell hit.
    raw_opaque : ndarray of bool, shape (rows, cols)
        The same, of the bodies the sensor cannot see through: every body
        but transparent detection volumes (radars, sim/world/threats.py), so a
        missile inside a radar's cylinder shows here (the threat tracker's
        view). On a bare client, ``raw``.
    occupied : ndarray of bool, shape (rows, cols)
        Inflated occupancy, the planner's view.
    observed : ndarray of bool, shape (rows, cols)
        Cells seen at least once.
    last_observed : ndarray of bool, shape (rows, cols)
        Cells seen by the last scan.
    rays_cast : int
        Rays sent to pybullet by the last scan.
    false_cells : tuple of (int, int)
        Cells the last scan reported falsely (occupied, free).
    """

    def __init__(
        self,
        scene: Scene | BulletClient,
        spec: WorldSpec | None = None,
        *,
        sensor: SensorSpec | None = None,
        inflation: float | None = None,
        dropout: float | None = None,
        rng: int | np.random.Generator | None = None,
        corner_cutting: bool = False,
        exclude: Sequence[int] = (),
        exact_boxes: bool = True,
        noise_rng: np.random.Generator | None = None,
    ):
        if isinstance(scene, Scene):
            self.scene: Scene | None = scene
            self.client = scene.client
            spec = spec if spec is not None else scene.spec
            self._moving_mask = MOVING_GROUP
            # Transparent volumes need rays of their own (sim/world/scene.py's ZONE_GROUP).
            self._zones = any(threats.KINDS[o.kind].transparent for o in scene.obstacles)
        else:
            if spec is None:
                raise ValueError("a Sensor on a bare BulletClient needs the WorldSpec: Sensor(client, spec)")
            self.scene = None
            self.client = scene
            self._moving_mask = -1
            self._zones = False
        self.spec = spec
        self.settings = sensor if sensor is not None else spec.sensor
        self.frame = GridFrame.from_spec(spec)
        self.samples = k = int(self.settings.samples)
        if k < 1:
            raise ValueError(f"samples must be >= 1 ray per cell side, got {k}")
        self.range = float(self.settings.range)
        self.inflation = float(spec.inflation if inflation is None else inflation)
        if self.inflation < 0:
            raise ValueError(f"inflation must not be negative, got {self.inflation} m")
        self.dropout = float(self.settings.dropout if dropout is None else dropout)
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be a fraction in [0, 1), got {self.dropout}")
        self.rng = np.random.default_rng(spec.mission.seed if rng is None else rng)
        self.false_occupied, self.false_free = float(spec.faults.false_occupied), float(spec.faults.false_free)
        self._noisy = self.false_occupied > 0 or self.false_free > 0
        self.noise_rng = noise_rng if noise_rng is not None or not self._noisy else \
            fault_streams(spec.mission.seed).sensor
        self.false_cells = (0, 0)
        self.corner_cutting = bool(corner_cutting)
        exclude = tuple(int(b) for b in exclude)  # body ids, checked here: before the lay-out
        self.exact_boxes = bool(exact_boxes)
        self._lay_out(spec, exclude)
        self.reset()

    def _lay_out(self, spec: WorldSpec, exclude: Sequence[int]) -> None:
        """Build, once, what every scan reuses: the samples' and cells' coordinates (m), the
        flight band (m), the inflation levels and the broadphase over the bodies' bounding boxes."""
        rows, cols = self.frame.shape
        k = self.samples
        self.h = self.frame.cell / k
        x0, y0 = self.frame.origin
        # Ray end points of every sample, built once; a scan picks rows of them.
        self._xs = x0 + (np.arange(cols * k) + 0.5) * self.h
        self._ys = y0 + (np.arange(rows * k) + 0.5) * self.h
        self._z_top = float(spec.top)
        self._z_bottom = float(spec.altitude[0])
        self._cx = x0 + (np.arange(cols) + 0.5) * self.frame.cell
        self._cy = y0 + (np.arange(rows) + 0.5) * self.frame.cell
        # Inflation levels: a sample m steps outside a cell's samples lies
        # (m - 0.5) h from the cell's edge (m = 0: inside the cell).
        self._levels = self._inflation_levels()
        # reach[m]: the farthest y level within the radius of a sample at x level m.
        self._reach = np.array([max(ns) for _, ns in self._levels], dtype=np.int64)
        self._pad_cells = max(1, math.ceil(self._levels[-1][0] / k)) if self._levels else 1
        self._broadphase = Broadphase(self.scene, self.client, exclude, self.frame.origin, self.h,
                                      (self._z_bottom, self._z_top))

    # -- state ------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything seen: all cells free and unobserved."""
        rows, cols = self.frame.shape
        k = self.samples
        self.fine = np.zeros((rows * k, cols * k), dtype=bool)
        self.raw = np.zeros((rows, cols), dtype=bool)
        # Without transparent bodies the opaque view is the raw one (the same array).
        self.raw_opaque = np.zeros((rows, cols), dtype=bool) if self._zones else self.raw
        self.fine_opaque = np.zeros((rows * k, cols * k), dtype=bool) if self._zones else self.fine
        self.occupied = np.zeros((rows, cols), dtype=bool)
        self.observed = np.zeros((rows, cols), dtype=bool)
        self.last_observed = np.zeros((rows, cols), dtype=bool)
        self.rays_cast = 0
        # What a ray at each sample meets of the bodies that never move: it
        # changes only when a scheduled body switches (Scene.switches), so
        # those rays are cast once per switch, not once per scan.
        self._still_known = np.zeros_like(self.fine)
        self._still_hit = np.zeros_like(self.fine)  # an opaque still body (a building)
        self._zone_hit = np.zeros_like(self.fine)  # a transparent one (a radar's cylinder)
        self._still_switches = -1

    @property
    def grid(self) -> Grid:
        """The current inflated occupancy as a planning Grid."""
        return Grid(self.occupied, corner_cutting=self.corner_cutting)

    def cell_to_world(self, cells: Sequence[int] | np.ndarray) -> np.ndarray:
        """Cell centres in metres; see :meth:`GridFrame.cell_to_world`."""
        return self.frame.cell_to_world(cells)

    def world_to_cell(self, xy: Sequence[float] | np.ndarray, clip: bool = False) -> tuple[int, int] | np.ndarray:
        """Cells of points; see :meth:`GridFrame.world_to_cell`."""
        return self.frame.world_to_cell(xy, clip)

    # -- scanning ---------------------------------------------------------
    def scan(self, position: Sequence[float], radius: float | None = None) -> Grid:
        """Observe the cells within range of the vehicle and return the updated Grid.

        Parameters
        ----------
        position : (x, y) or (x, y, z)
            The vehicle, metres (z is ignored: the sensor sees the whole band).
        radius : float, optional
            Observe only this far (metres, at most the sensor range): a cheap
            look at the vehicle's surroundings between full scans.

        Returns
        -------
        Grid
            Inflated occupancy of the whole map; unobserved cells keep their
            last state.
        """
        px, py = float(position[0]), float(position[1])
        if not (math.isfinite(px) and math.isfinite(py)):
            raise ValueError(f"vehicle position must be finite, got {tuple(position)}")
        reach = self.range if radius is None else float(radius)
        if not 0.0 < reach <= self.range:
            raise ValueError(f"scan radius must be in (0, {self.range:g}] m (the sensor range), got {radius}")
        rows, cols = self.frame.shape
        c0 = int(np.searchsorted(self._cx, px - reach, side="left"))
        c1 = int(np.searchsorted(self._cx, px + reach, side="right"))
        r0 = int(np.searchsorted(self._cy, py - reach, side="left"))
        r1 = int(np.searchsorted(self._cy, py + reach, side="right"))
        mask = np.zeros((rows, cols), dtype=bool)
        if c1 > c0 and r1 > r0:
            dx = self._cx[c0:c1] - px
            dy = self._cy[r0:r1] - py
            mask[r0:r1, c0:c1] = dy[:, None] ** 2 + dx[None, :] ** 2 <= reach ** 2
        if not mask.any():
            r0 = r1 = c0 = c1 = 0
        return self._observe(mask, (r0, r1, c0, c1))

    def scan_full(self) -> Grid:
        """Observe every cell of the map and return the Grid."""
        rows, cols = self.frame.shape
        return self._observe(np.ones((rows, cols), dtype=bool), (0, rows, 0, cols))

    def _observe(self, mask: np.ndarray, window: tuple[int, int, int, int]) -> Grid:
        r0, r1, c0, c1 = window
        self.last_observed = mask
        self.rays_cast = 0
        if r1 > r0 and c1 > c0:
            k = self.samples
            win = mask[r0:r1, c0:c1]
            seen = np.repeat(np.repeat(win, k, axis=0), k, axis=1)
            if self.dropout > 0:
                seen &= self.rng.random(seen.shape) >= self.dropout
            fwin = (r0 * k, r1 * k, c0 * k, c1 * k)
            near_moving, near_still, inside = self._broadphase.cull(fwin, self.exact_boxes)
            hits = seen & inside  # boxes: never transparent
            want = seen & ~inside
            ii, jj = np.nonzero(want & near_moving)
            if len(ii):
                hits[ii, jj] = self._cast(self._xs[c0 * k + jj], self._ys[r0 * k + ii], self._moving_mask)
            ii, jj = np.nonzero(want & near_still)
            if len(ii):
                solid, zone = self._still_hits(fwin, ii, jj)
                hits[ii, jj] |= solid
            if self._zones:  # the opaque view: every hit but the transparent volumes'
                self.fine_opaque[r0 * k:r1 * k, c0 * k:c1 * k][seen] = hits[seen]
                if len(ii):
                    hits[ii, jj] |= zone
            fine = self.fine[r0 * k:r1 * k, c0 * k:c1 * k]
            fine[seen] = hits[seen]
            if self._noisy:
                self._add_noise(win, window)
            self.observed |= mask
            self._rasterize(window)
        return Grid(self.occupied, corner_cutting=self.corner_cutting)

    def _add_noise(self, win: np.ndarray, window: tuple[int, int, int, int]) -> None:
        """Report the observed cells ``win`` ((r1 - r0, c1 - c0) bool) of ``window`` falsely: a free
        one occupied with chance :attr:`false_occupied`, an occupied one free with :attr:`false_free`."""
        r0, r1, c0, c1 = window
        k, nr, nc = self.samples, r1 - r0, c1 - c0
        fine = self.fine[r0 * k:r1 * k, c0 * k:c1 * k].reshape(nr, k, nc, k)  # a view: split axes
        occupied = fine.any(axis=(1, 3))
        u = self.noise_rng.random((nr, nc))
        on = win & ~occupied & (u < self.false_occupied)
        off = win & occupied & (u < self.false_free)
        views = (fine, self.fine_opaque[r0 * k:r1 * k, c0 * k:c1 * k].reshape(nr, k, nc, k)) if self._zones \
            else (fine,)
        for f in views:
            f |= on[:, None, :, None]
            f &= ~off[:, None, :, None]
        self.false_cells = (int(on.sum()), int(off.sum()))

    def _still_hits(self, fwin: tuple[int, int, int, int], ii: np.ndarray,
                    jj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n,) bool each: whether the ray at samples (ii, jj) of the fine window meets an opaque
        still body, and a transparent one, from the cache, casting the rays it does not hold yet."""
        if self.scene.switches != self._still_switches:
            self._still_known.fill(False)
            self._still_switches = self.scene.switches
        gi, gj = fwin[0] + ii, fwin[2] + jj
        known = self._still_known[gi, gj]
        if not known.all():
            ui, uj = gi[~known], gj[~known]
            self._still_hit[ui, uj] = self._cast(self._xs[uj], self._ys[ui], STILL_GROUP)
            if self._zones:
                self._zone_hit[ui, uj] = self._cast(self._xs[uj], self._ys[ui], ZONE_GROUP)
            self._still_known[ui, uj] = True
        return self._still_hit[gi, gj], self._zone_hit[gi, gj]

    def _cast(self, x: np.ndarray, y: np.ndarray, mask: int) -> np.ndarray:
        """(n,) bool: whether the vertical ray at each (x, y) (m) through the band meets a body of
        collision group ``mask``; counted in :attr:`rays_cast`."""
        self.rays_cast += len(x)
        return cast_down(self.client, x, y, self._z_top, self._z_bottom, mask)

    # -- rasterization ----------------------------------------------------
    def _inflation_levels(self) -> list[tuple[int, list[int]]]:
        """For each x level m, the y levels n with d(m)^2 + d(n)^2 <= r^2.

        d(0) = 0 and d(m) = (m - 0.5) h: the distance from a sample m steps
        outside a cell's own samples to the cell's edge.
        """
        r = self.inflation
        if r <= 0:
            return []

        def d(m: int) -> float:
            return 0.0 if m == 0 else (m - 0.5) * self.h

        tol = 1e-9 * max(1.0, r)
        m_max = 0
        while d(m_max + 1) <= r + tol:
            m_max += 1
        out = []
        for m in range(m_max + 1):
            ns = [n for n in range(m_max + 1) if d(m) ** 2 + d(n) ** 2 <= r * r + tol]
            if ns:
                out.append((m, ns))
        return out

    def inflated(self, fine: np.ndarray) -> np.ndarray:
        """The cells (rows, cols) bool, a new array, that samples ``fine`` (rows * k, cols * k) bool
        occupy once inflated as a scan inflates its own (``inflated(fine)`` is ``occupied``)."""
        rows, cols = self.frame.shape
        k = self.samples
        if fine.shape != (rows * k, cols * k):
            raise ValueError(f"fine must be ({rows * k}, {cols * k}) samples, got {fine.shape}")
        if not self._levels:
            return fine.reshape(rows, k, cols, k).any(axis=(1, 3))
        out = np.zeros((rows, cols), dtype=bool)
        inflate(fine, k, self._reach, 0, rows, 0, cols, out)
        return out

    def _rasterize(self, window: tuple[int, int, int, int]) -> None:
        """Recompute raw and inflated cells that samples in ``window`` can affect."""
        rows, cols = self.frame.shape
        k = self.samples
        r0, r1, c0, c1 = window
        self.raw[r0:r1, c0:c1] = self.fine[r0 * k:r1 * k, c0 * k:c1 * k].reshape(r1 - r0, k, c1 - c0, k).any(axis=(1, 3))
        if self._zones:
            self.raw_opaque[r0:r1, c0:c1] = self.fine_opaque[r0 * k:r1 * k, c0 * k:c1 * k].reshape(
                r1 - r0, k, c1 - c0, k).any(axis=(1, 3))
        if not self._levels:
            self.occupied[r0:r1, c0:c1] = self.raw[r0:r1, c0:c1]
            return
        p = self._pad_cells
        ur0, ur1, uc0, uc1 = max(0, r0 - p), min(rows, r1 + p), max(0, c0 - p), min(cols, c1 + p)
        inflate(self.fine, k, self._reach, ur0, ur1, uc0, uc1, self.occupied[ur0:ur1, uc0:uc1])

    def _rasterize_numpy(self, window: tuple[int, int, int, int]) -> np.ndarray:
        """The inflated cells :meth:`_rasterize` updates for ``window``, by numpy's shifted
        arrays level by level: the reference its kernel is tested against. Returns them."""
        rows, cols = self.frame.shape
        k = self.samples
        r0, r1, c0, c1 = window
        p = self._pad_cells
        # Cells to update (u*) and the larger input they depend on (i*).
        ur0, ur1, uc0, uc1 = max(0, r0 - p), min(rows, r1 + p), max(0, c0 - p), min(cols, c1 + p)
        ir0, ir1, ic0, ic1 = max(0, ur0 - p), min(rows, ur1 + p), max(0, uc0 - p), min(cols, uc1 + p)
        f = self.fine[ir0 * k:ir1 * k, ic0 * k:ic1 * k]
        m_max = max(m for m, _ in self._levels)
        occ = np.zeros((ir1 - ir0, ic1 - ic0), dtype=bool)
        x_levels = _levels(f, k, m_max, axis=1)
        for m, ns in self._levels:
            y_levels = _levels(x_levels[m], k, max(ns), axis=0)
            for n in ns:
                occ |= y_levels[n]
        return occ[ur0 - ir0:ur1 - ir0, uc0 - ic0:uc1 - ic0]


def _levels(f: np.ndarray, k: int, m_max: int, axis: int) -> list[np.ndarray]:
    """Reduce samples to cells along one axis, by distance level.

    ``out[0][..., J]`` is True when a sample of cell J is hit;
    ``out[m][..., J]`` (m >= 1) when a sample m steps beyond cell J's own
    samples (either side) is hit. Samples beyond the array count as free.
    """
    a = np.moveaxis(f, axis, -1)
    n = a.shape[-1] // k
    pad = np.zeros(a.shape[:-1] + (a.shape[-1] + 2 * m_max,), dtype=bool)
    pad[..., m_max:m_max + a.shape[-1]] = a
    out = [a.reshape(a.shape[:-1] + (n, k)).any(axis=-1)]
    for m in range(1, m_max + 1):
        right = pad[..., m_max + k + m - 1::k][..., :n]
        left = pad[..., m_max - m::k][..., :n]
        out.append(right | left)
    return [np.moveaxis(o, -1, axis) for o in out]
