"""The forecast of one scan, for planners that read one: the body tracks' movers in the grid's cells.

:func:`forecast_of` turns the movers of :class:`~sim.sensing.tracks.BodyTracker`
(and its tracks seen moving in two scans, not yet confirmed)
(filtered centre and velocity, their covariances, the body's radius) into a
:class:`planning.forecast.Forecast` in the planner's cells, the vehicle's
inflation added to each radius; the planner extrapolates it
(planning/forecast.py). Built only when the flight's planner declares
``reads_forecast``.
"""

from __future__ import annotations

import numpy as np

from planning.forecast import Forecast
from sim.sensing.tracks import BodyTracker
from sim.world.frame import GridFrame


def forecast_of(tracks: BodyTracker, frame: GridFrame, t: float, inflation: float, cruise: float) -> Forecast:
    """The movers of ``tracks`` at ``t`` (s) in ``frame``'s cells, each radius grown by ``inflation`` (m),
    for a vehicle cruising at ``cruise`` (m/s).

    Returns
    -------
    Forecast
        Centres (row, col) and velocities in cells and cells/s; standard deviations of the larger axis.
    """
    # The movers, and the tracks not yet confirmed that two scans saw moving ([tracks] moved from
    # where they were born), with their spread: a body moving since it was born (a truck reborn after
    # a reversal, a threat just seen) is forecast by its velocity a scan before it is confirmed. Not
    # the newborns nor the tracks that stay: a wall's edge flickering between scans bears them on
    # still walls, and grown by their spread they left SIPP no way in 31 of 100 flights of the static
    # world. (On 20 fast-convoy seeds the confirmed movers alone and this choice both had 2 contacts.)
    states, cov, radii = tracks.mover_bodies(seen_twice=True)
    cell = frame.cell
    if not len(states):
        return Forecast.empty(t, cruise / cell)
    x0, y0 = frame.origin
    # Cell (r, c) has its centre at (x0 + (c + 0.5) cell, y0 + (r + 0.5) cell): row from y, col from x.
    centres = np.stack([(states[:, 1] - y0) / cell - 0.5, (states[:, 0] - x0) / cell - 0.5], axis=1)
    velocities = states[:, [3, 2]] / cell
    pos_std = np.sqrt(np.maximum(cov[:, 0, 0], cov[:, 1, 1])) / cell
    vel_std = np.sqrt(np.maximum(cov[:, 2, 2], cov[:, 3, 3])) / cell
    return Forecast(float(t), centres, velocities, (radii + inflation) / cell, pos_std, vel_std, cruise / cell)
