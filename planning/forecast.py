"""The forecast a time-aware planner reads: the moving bodies the vehicle tracks, in its grid's cells.

A planner that declares ``reads_forecast = True`` (planning/api.py) finds,
before each replan's iterations, :attr:`Planner.forecast` set to the flight's
:class:`Forecast` of that scan (sim/sensing/forecast.py builds it from the body
tracks, sim/sensing/tracks.py): each mover's filtered centre and velocity, the
radius its body and the vehicle's inflation cover, and the standard deviations
of both estimates. Extrapolating is the planner's: :meth:`Forecast.discs`
carries each body at constant velocity, its radius grown by ``z`` standard
deviations of where it may be; :meth:`Forecast.unsafe` rasterises them per tick
for the searches over time (planning/time_search.py). Snapshot planners never
see it. Units: cells and seconds; a centre is (row, col), fractional.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.grid import Grid
from planning.time_search import unsafe_from_discs


@dataclass(frozen=True)
class Forecast:
    """The tracked moving bodies at time ``t`` (s).

    Attributes
    ----------
    t : float
        When the scan saw them, seconds.
    centres : (n, 2) float
        Filtered centres (row, col), cells.
    velocities : (n, 2) float
        Filtered velocities (d row, d col) per second, cells/s.
    radii : (n,) float
        Radius each body covers with the vehicle's inflation, cells.
    position_std, velocity_std : (n,) float
        Standard deviations of the centre (cells) and the velocity (cells/s), the larger axis's.
    cruise : float
        The vehicle's cruise speed, cells/s (a search over time sets its ticks by it).
    """

    t: float
    centres: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    position_std: np.ndarray
    velocity_std: np.ndarray
    cruise: float = 1.0

    def __post_init__(self) -> None:
        if isinstance(self.cruise, bool) or not isinstance(self.cruise, (int, float)) \
                or not (0 < self.cruise < 1e6):
            raise ValueError(f"forecast cruise must be a positive speed in cells/s, got {self.cruise!r}")
        n = len(self.centres)
        shapes = {"centres": (n, 2), "velocities": (n, 2), "radii": (n,), "position_std": (n,), "velocity_std": (n,)}
        for name, shape in shapes.items():
            a = getattr(self, name)
            if not (isinstance(a, np.ndarray) and a.shape == shape and np.all(np.isfinite(a))):
                raise ValueError(f"forecast {name} must be a finite array of shape {shape}, got "
                                 f"{getattr(a, 'shape', type(a).__name__)}")
        for name in ("radii", "position_std", "velocity_std"):
            if np.any(getattr(self, name) < 0):
                raise ValueError(f"forecast {name} must not be negative")

    @classmethod
    def empty(cls, t: float = 0.0, cruise: float = 1.0) -> "Forecast":
        """No moving body (the vehicle cruising at ``cruise`` cells/s)."""
        z2, z1 = np.zeros((0, 2)), np.zeros(0)
        return cls(float(t), z2, z2.copy(), z1, z1.copy(), z1.copy(), cruise)

    def __len__(self) -> int:
        return len(self.centres)

    def discs(self, tick: float, steps: int, z: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
        """Each body at ticks 0..``steps`` of ``tick`` seconds from :attr:`t`: centres (steps + 1, n, 2)
        cells at constant velocity, radii (steps + 1, n) cells grown by ``z`` standard deviations."""
        if not (tick > 0 and steps >= 0 and z >= 0):
            raise ValueError(f"need tick > 0 s, steps >= 0 and z >= 0, got {tick!r}, {steps!r}, {z!r}")
        s = np.arange(steps + 1)[:, None] * tick
        centres = self.centres[None] + self.velocities[None] * s[..., None]
        spread = np.sqrt(self.position_std[None] ** 2 + (self.velocity_std[None] * s) ** 2)
        return centres, self.radii[None] + z * spread

    def unsafe(self, grid: Grid, tick: float, steps: int, z: float = 2.0) -> np.ndarray:
        """(steps + 1, rows, cols) bool: the grid's occupied cells and every disc of :meth:`discs`."""
        return unsafe_from_discs(grid, *self.discs(tick, steps, z))
