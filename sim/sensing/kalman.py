"""A constant-velocity Kalman filter in the plane, for n tracks at once.

The state of a track is (x, y, vx, vy) in metres and m/s; its covariance is
(4, 4). The motion model is the textbook one for a body whose acceleration is
white noise of spectral density ``q`` (m^2/s^3) (Bar-Shalom, Li and
Kirubarajan, *Estimation with Applications to Tracking and Navigation*,
6.2.2): over ``dt`` seconds the position grows by ``v dt`` and the
covariance by

    Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]].

A measurement is the position alone, with noise ``r`` (m) on each axis. The
functions take and return plain arrays (tracks along the first axis), so a
test can compare them with a reference solution; sim/sensing/tracks.py owns
the tracks themselves. No numba: a flight holds a handful of tracks and
filters them twice a second.
"""

from __future__ import annotations

import numpy as np

__all__ = ["predict", "update", "transition", "process_noise"]

#: The measurement matrix: the position of the state (x, y, vx, vy).
H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def transition(dt: float) -> np.ndarray:
    """(4, 4) state transition over ``dt`` seconds."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    return f


def process_noise(dt: float, q: float) -> np.ndarray:
    """(4, 4) covariance (m^2, m^2/s, m^2/s^2) that white acceleration of density ``q`` (m^2/s^3) adds over ``dt`` s."""
    a, b, c = dt ** 3 / 3.0, dt ** 2 / 2.0, dt
    return q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]], dtype=float)


def predict(x: np.ndarray, p: np.ndarray, dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """The states (n, 4) and covariances (n, 4, 4) ``dt`` seconds after ``x``, ``p``.

    Parameters
    ----------
    x : ndarray, shape (n, 4)
        States (m, m, m/s, m/s).
    p : ndarray, shape (n, 4, 4)
        Their covariances.
    dt : float
        Seconds ahead, >= 0.
    q : float
        Spectral density of the white-noise acceleration, m^2/s^3.
    """
    if not dt >= 0:
        raise ValueError(f"a prediction goes forward in time; got dt = {dt!r} s")
    f = transition(dt)
    return np.asarray(x, dtype=float) @ f.T, f @ p @ f.T + process_noise(dt, q)


def update(x: np.ndarray, p: np.ndarray, z: np.ndarray, r: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The states (n, 4) and covariances (n, 4, 4) after measuring positions ``z`` (n, 2) m with noise
    ``r`` m (a scalar, or one per track, (n,)).

    The Joseph form keeps the covariance symmetric and positive definite
    whatever the rounding.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float).reshape(-1, 2)
    rr = np.broadcast_to(np.asarray(r, dtype=float), (len(x),))[:, None, None] ** 2 * np.eye(2)
    s = p[:, :2, :2] + rr  # H P H^T + R
    gain = p[:, :, :2] @ np.linalg.inv(s)  # P H^T S^-1, (n, 4, 2)
    innovation = z - x[:, :2]
    x_new = x + np.einsum("nij,nj->ni", gain, innovation)
    ikh = np.broadcast_to(np.eye(4), p.shape) - gain @ H
    p_new = ikh @ p @ np.transpose(ikh, (0, 2, 1)) + gain @ rr @ np.transpose(gain, (0, 2, 1))
    return x_new, p_new
