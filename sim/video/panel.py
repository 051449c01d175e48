"""The 2-D map panel of a video frame, drawn with numpy and PIL (no PyBullet).

It shows the sensed occupancy, the pheromone as a heat map, the planned path
(a replan shows as the path changing), the path flown so far, the threats,
the vehicle, the goal and a text line (time, replans, status). Cells are
``(row, col)`` with row 0 at the top of the panel; the caller converts
metres to cells (sim/sensing/sensor.py), nothing here does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

__all__ = ["MapPanel", "cell_to_pixel", "compose", "render_panel"]

# -- colours of the map panel (RGB) -------------------------------------------
FREE_RGB = (246, 246, 246)
OBSTACLE_RGB = (38, 38, 46)
PATH_RGB = (255, 140, 0)
FLOWN_RGB = (200, 0, 120)
THREAT_RGB = (230, 25, 25)
INACTIVE_RGB = (150, 150, 150)
VEHICLE_RGB = (20, 20, 20)
GOAL_RGB = (0, 170, 60)
BAND_RGB = (28, 28, 34)
TEXT_RGB = (240, 240, 240)
_GRIDLINE_SHADE = 0.88  # cell borders darken the cell colour by this factor
_THREAT_FILL_ALPHA = 70
# Heat map anchors, low to high pheromone: light -> green -> teal -> deep blue,
# cool colours so that the orange path and the red threats stand out on them.
_HEAT_ANCHORS = np.array(
    [[0.0, 246, 246, 246], [0.35, 199, 233, 180], [0.65, 65, 182, 196], [1.0, 34, 94, 168]]
)


def _heat_lut() -> np.ndarray:
    x = np.linspace(0.0, 1.0, 256)
    lut = np.stack([np.interp(x, _HEAT_ANCHORS[:, 0], _HEAT_ANCHORS[:, c]) for c in (1, 2, 3)], axis=1)
    return np.round(lut).astype(np.uint8)


_HEAT_LUT = _heat_lut()


# -- the map panel ----------------------------------------------------------------
@dataclass
class MapPanel:
    """What the map panel shows; cells are (row, col), row 0 at the top.

    Attributes
    ----------
    occupancy : (rows, cols) bool array
        Sensed occupancy, True for an obstacle.
    pheromone : (rows, cols) float array or None
        Drawn log-scaled and normalised as a heat map on free cells.
    path : (k, 2) array of (row, col) or None
        The current planned path, cells.
    flown : (n, 2) float array of (row, col) or None
        The path flown so far, in (fractional) cells.
    threats : sequence of (row, col, radius_cells, active)
        Circles, in cells; active ones red, inactive ones faint.
    vehicle : (row, col) or None
        The vehicle, in (fractional) cells.
    goal : (row, col) or None
    time : float or None
        Mission time, seconds.
    replans : int or None
    status : str
    """

    occupancy: np.ndarray
    pheromone: np.ndarray | None = None
    path: np.ndarray | None = None
    flown: np.ndarray | None = None
    threats: Sequence[tuple[float, float, float, bool]] = field(default_factory=tuple)
    vehicle: Sequence[float] | None = None
    goal: Sequence[float] | None = None
    time: float | None = None
    replans: int | None = None
    status: str = ""

    def text(self) -> str:
        """The panel's top line."""
        parts = []
        if self.time is not None:
            parts.append(f"t {self.time:6.1f} s")
        if self.replans is not None:
            parts.append(f"replans {self.replans}")
        if self.status:
            parts.append(str(self.status))
        return "   ".join(parts)


def _band_height(size: int) -> int:
    return max(14, size // 24)


def _layout(shape: tuple[int, int], size: int) -> tuple[float, float, float]:
    """(x0, y0, pixels per cell) of the map inside a panel of ``size`` pixels."""
    rows, cols = shape
    band = _band_height(size)
    s = min((size - band) / rows, size / cols)
    x0 = (size - cols * s) / 2.0
    y0 = band + (size - band - rows * s) / 2.0
    return x0, y0, s


def cell_to_pixel(
    row: float, col: float, shape: tuple[int, int], size: int = 480
) -> tuple[float, float]:
    """Where the centre of cell ``(row, col)`` lands in the panel.

    Parameters
    ----------
    row, col : float
        Cell coordinates (fractional allowed).
    shape : (rows, cols)
        Shape of the occupancy grid.
    size : int
        Panel side, pixels.

    Returns
    -------
    (x, y) : float, pixels
        Column and row of the panel image (``panel[int(y), int(x)]``).
    """
    x0, y0, s = _layout(shape, size)
    return x0 + (col + 0.5) * s, y0 + (row + 0.5) * s


class _PanelPainter:
    """Per (grid shape, panel size): index maps and buffers reused every frame."""

    def __init__(self, shape: tuple[int, int], size: int):
        self.shape, self.size = shape, size
        rows, cols = shape
        self.band = _band_height(size)
        self.x0, self.y0, self.s = _layout(shape, size)
        # Pixel block of the map and, per pixel, the cell it shows.
        self.px0, self.px1 = int(round(self.x0)), int(round(self.x0 + cols * self.s))
        self.py0, self.py1 = int(round(self.y0)), int(round(self.y0 + rows * self.s))
        xs = (np.arange(self.px0, self.px1) + 0.5 - self.x0) / self.s
        ys = (np.arange(self.py0, self.py1) + 0.5 - self.y0) / self.s
        ci = np.clip(xs.astype(np.int64), 0, cols - 1)
        ri = np.clip(ys.astype(np.int64), 0, rows - 1)
        self.index = (ri[:, None] * cols + ci[None, :]).astype(np.intp)
        # Cell borders, drawn only where cells are large enough to tell apart.
        if self.s >= 6.0:
            self.border_rows = np.flatnonzero(np.diff(ri, prepend=-1) != 0)
            self.border_cols = np.flatnonzero(np.diff(ci, prepend=-1) != 0)
        else:
            self.border_rows = self.border_cols = np.zeros(0, np.intp)
        self.cells = np.empty((rows * cols, 3), np.uint8)
        self.map = np.empty((self.py1 - self.py0, self.px1 - self.px0, 3), np.uint8)
        self.panel = np.empty((size, size, 3), np.uint8)
        self.font = _font(max(10, self.band - 6))
        self._last_occ: np.ndarray | None = None
        self._last_tau: np.ndarray | None = None

    def xy(self, cells: np.ndarray) -> list[tuple[float, float]]:
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        x = self.x0 + (cells[:, 1] + 0.5) * self.s
        y = self.y0 + (cells[:, 0] + 0.5) * self.s
        return list(zip(x.tolist(), y.tolist()))

    def base(self, occupancy: np.ndarray, pheromone: np.ndarray | None) -> None:
        # The map changes only at replans, so most frames reuse the coloured
        # map; comparing with a copy (microseconds) beats colouring (milliseconds).
        same_tau = (pheromone is None and self._last_tau is None) or (
            pheromone is not None and self._last_tau is not None and np.array_equal(pheromone, self._last_tau)
        )
        if same_tau and self._last_occ is not None and np.array_equal(occupancy, self._last_occ):
            self._paint_panel()
            return
        self._last_occ = np.array(occupancy, dtype=bool)
        self._last_tau = None if pheromone is None else np.array(pheromone, dtype=float)
        occ = occupancy.reshape(-1)
        cells = self.cells
        if pheromone is None:
            cells[:] = FREE_RGB
        else:
            tau = np.asarray(pheromone, dtype=float).reshape(-1)
            free = ~occ & np.isfinite(tau) & (tau > 0)
            heat = np.zeros(tau.shape, np.intp)
            if free.any():
                lt = np.log(tau[free])
                lo, hi = float(lt.min()), float(lt.max())
                if hi > lo:  # a uniform pheromone shows as no preference at all
                    heat[free] = np.round((lt - lo) * (255.0 / (hi - lo))).astype(np.intp)
            np.take(_HEAT_LUT, heat, axis=0, out=cells)
        cells[occ] = OBSTACLE_RGB
        np.take(cells, self.index, axis=0, out=self.map)
        if self.border_rows.size:
            m = self.map
            m[self.border_rows] = (m[self.border_rows] * _GRIDLINE_SHADE).astype(np.uint8)
            m[:, self.border_cols] = (m[:, self.border_cols] * _GRIDLINE_SHADE).astype(np.uint8)
        self._paint_panel()

    def _paint_panel(self) -> None:
        self.panel[:] = FREE_RGB
        self.panel[: self.band] = BAND_RGB
        self.panel[self.py0 : self.py1, self.px0 : self.px1] = self.map


@lru_cache(maxsize=8)
def _font(px: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(px)
    except (TypeError, OSError):  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


@lru_cache(maxsize=8)
def _painter(shape: tuple[int, int], size: int) -> _PanelPainter:
    return _PanelPainter(shape, size)


def _as_cells(name: str, a: object, shape: tuple[int, int]) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=float)
    if arr.size == 0:
        return None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be a (k, 2) array of (row, col) cells, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} holds non-finite cells; pass (row, col) in cells, not NaN/inf")
    return arr


def render_panel(
    occupancy: np.ndarray,
    pheromone: np.ndarray | None = None,
    path: np.ndarray | None = None,
    flown: np.ndarray | None = None,
    threats: Sequence[tuple[float, float, float, bool]] = (),
    vehicle: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    time: float | None = None,
    replans: int | None = None,
    status: str = "",
    size: int = 480,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Draw the 2-D map panel (needs no pybullet).

    Parameters
    ----------
    occupancy : (rows, cols) bool array
        Obstacles (True) drawn dark.
    pheromone : (rows, cols) float array, optional
        Heat map on free cells, log-scaled and normalised to its range there.
    path : (k, 2) array of (row, col), optional
        Planned path, a bright orange line.
    flown : (n, 2) float array of (row, col), optional
        Path flown so far, a thin magenta line.
    threats : sequence of (row, col, radius_cells, active)
        Circles: active filled translucent red with a red rim, inactive a faint grey rim.
    vehicle : (row, col), optional
        A dark dot with a white rim.
    goal : (row, col), optional
        A green diamond.
    time : float, optional
        Seconds, shown in the text line at the top.
    replans : int, optional
    status : str
    size : int
        Panel side, pixels (the video's height).
    out : (size, size, 3) uint8 array, optional
        Where to write; a new array by default.

    Returns
    -------
    (size, size, 3) uint8 array
        RGB, row 0 of the grid at the top; cell (r, c) is centred at
        :func:`cell_to_pixel` ``(r, c, occupancy.shape, size)``.
    """
    occ, size = _check_panel_inputs(occupancy, pheromone, size, out)
    shape = occ.shape
    path_a = _as_cells("path", path, shape)
    flown_a = _as_cells("flown", flown, shape)

    pt = _painter(shape, size)
    pt.base(occ, pheromone)
    im = Image.fromarray(pt.panel)
    draw = ImageDraw.Draw(im, "RGBA")  # RGBA colours blend onto the RGB image
    _draw_threats(draw, pt, threats)
    _draw_lines(draw, pt, flown_a, path_a)
    _draw_markers(draw, pt, goal, vehicle)
    text = MapPanel(occ, time=time, replans=replans, status=status).text()
    if text:
        draw.text((6, pt.band / 2.0), text, fill=TEXT_RGB, font=pt.font, anchor="lm")

    result = out if out is not None else np.empty((size, size, 3), np.uint8)
    result[...] = np.asarray(im)
    return result


def _check_panel_inputs(occupancy: np.ndarray, pheromone: np.ndarray | None, size: int,
                        out: np.ndarray | None) -> tuple[np.ndarray, int]:
    """(occupancy as a (rows, cols) bool array, size as an int), or ValueError saying what is wrong."""
    occ = np.asarray(occupancy)
    if occ.ndim != 2 or occ.size == 0:
        raise ValueError(f"occupancy must be a non-empty (rows, cols) bool array, got shape {occ.shape}")
    occ = occ.astype(bool, copy=False)
    shape = (int(occ.shape[0]), int(occ.shape[1]))
    if int(size) != size or size < 64:
        raise ValueError(f"size must be a whole number of pixels >= 64, got {size!r}")
    size = int(size)
    if pheromone is not None and np.shape(pheromone) != shape:
        raise ValueError(f"pheromone must have the occupancy's shape {shape}, got {np.shape(pheromone)}")
    if out is not None and (out.shape != (size, size, 3) or out.dtype != np.uint8):
        raise ValueError(f"out must be a ({size}, {size}, 3) uint8 array, got {out.shape} {out.dtype}")
    return occ, size


def _draw_threats(draw: ImageDraw.ImageDraw, pt: _PanelPainter,
                  threats: Sequence[tuple[float, float, float, bool]]) -> None:
    """Active threats filled translucent red with a red rim, inactive ones a faint grey rim."""
    for threat in threats:
        try:
            r, c, rad, active = threat
        except (TypeError, ValueError):
            raise ValueError(f"a threat must be (row, col, radius_cells, active), got {threat!r}") from None
        (x, y), = pt.xy(np.array([[r, c]]))
        rp = float(rad) * pt.s
        box = (x - rp, y - rp, x + rp, y + rp)
        if active:
            draw.ellipse(box, fill=THREAT_RGB + (_THREAT_FILL_ALPHA,), outline=THREAT_RGB + (255,), width=2)
        else:
            draw.ellipse(box, outline=INACTIVE_RGB + (150,), width=1)


def _draw_lines(draw: ImageDraw.ImageDraw, pt: _PanelPainter, flown: np.ndarray | None, path: np.ndarray | None) -> None:
    """The path flown (thin magenta) and the planned path (bright orange; a dot when it is one cell)."""
    s = pt.s
    if flown is not None and len(flown) >= 2:
        draw.line(pt.xy(flown), fill=FLOWN_RGB, width=max(1, int(round(s * 0.12))), joint="curve")
    if path is not None:
        pts = pt.xy(path)
        wpath = max(3, int(round(s * 0.3)))
        if len(pts) >= 2:
            draw.line(pts, fill=PATH_RGB, width=wpath, joint="curve")
        else:
            x, y = pts[0]
            draw.ellipse((x - wpath, y - wpath, x + wpath, y + wpath), fill=PATH_RGB)


def _draw_markers(draw: ImageDraw.ImageDraw, pt: _PanelPainter, goal: Sequence[float] | None,
                  vehicle: Sequence[float] | None) -> None:
    """The goal (a green diamond) and the vehicle (a dark dot with a white rim)."""
    s = pt.s
    if goal is not None:
        (x, y), = pt.xy(np.asarray(goal, dtype=float))
        g = max(7.0, 0.6 * s)
        draw.polygon([(x, y - g), (x + g, y), (x, y + g), (x - g, y)], fill=GOAL_RGB, outline=(255, 255, 255))
    if vehicle is not None:
        (x, y), = pt.xy(np.asarray(vehicle, dtype=float))
        v = max(5.0, 0.45 * s)
        draw.ellipse((x - v, y - v, x + v, y + v), fill=VEHICLE_RGB, outline=(255, 255, 255), width=2)


def compose(view: np.ndarray, panel: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Put the map panel on the right of the 3-D view.

    Parameters
    ----------
    view : (H, W, 3) uint8 array
    panel : (H, H, 3) uint8 array
    out : (H, W + H, 3) uint8 array, optional
        Where to write; a new array by default.

    Returns
    -------
    (H, W + H, 3) uint8 array
    """
    if view.ndim != 3 or view.shape[2] != 3 or panel.shape != (view.shape[0], view.shape[0], 3):
        raise ValueError(
            f"compose needs view (H, W, 3) and panel (H, H, 3) of the same H, got {view.shape} and {panel.shape}"
        )
    h, w = view.shape[:2]
    if out is None:
        out = np.empty((h, w + h, 3), np.uint8)
    elif out.shape != (h, w + h, 3):
        raise ValueError(f"out must have shape {(h, w + h, 3)}, got {out.shape}")
    out[:, :w] = view
    out[:, w:] = panel
    return out
