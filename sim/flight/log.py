"""The flight log of a mission and the writer that fills it.

:class:`MissionLog` holds every sample at the control rate (arrays) and the
events (replans, evasions, ambushes); :meth:`MissionLog.to_json` is the JSON
a ``--log`` file holds. :class:`LogWriter` appends one sample per control
step to arrays that grow a chunk at a time (not preallocated for the whole
time limit) and trims them when the flight ends. No PyBullet here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: The sample arrays, in the order :meth:`LogWriter.append` takes them.
SAMPLES = ("t", "position", "velocity", "setpoint", "clearance")


@dataclass
class MissionLog:
    """Everything logged, at the control rate (``k`` samples).

    Attributes
    ----------
    names : tuple of str
        The obstacles, in the order of the clearance columns.
    t : (k,) s
    position, velocity, setpoint : (k, 3) m, m/s, m
    clearance : (k, n_obstacles) m, inf for far or inactive ones (null in JSON)
    replans : list of Replan
    evades : list of [t_start s, t_end s or None]
        When the safety layer overrode the follower.
    ambushes : list of (t s, radar name, clearance m when it switched on)
        Radars that appeared closer than the vehicle could react; their
        clearance does not count as a collision until the vehicle is clear.
    """

    names: tuple[str, ...]
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    setpoint: np.ndarray
    clearance: np.ndarray
    replans: list = field(default_factory=list)
    ambushes: list[tuple[float, str, float]] = field(default_factory=list)
    evades: list[list] = field(default_factory=list)

    def grow(self, capacity: int) -> None:
        """Enlarge the sample arrays to ``capacity`` samples, keeping what they hold."""
        for name in SAMPLES:
            a = getattr(self, name)
            b = np.full((capacity,) + a.shape[1:], np.inf if name == "clearance" else 0.0, dtype=a.dtype)
            b[: len(a)] = a
            setattr(self, name, b)

    def to_json(self, result: Any, meta: dict[str, Any] | None = None) -> dict[str, Any]:
        """The log as a JSON-ready dict with ``result`` (a MissionResult); ``meta`` (scenario, replay inputs) is merged in."""

        def arr(a: np.ndarray, nd: int = 3) -> list:
            a = np.round(a.astype(float), nd)
            if np.isfinite(a).all():
                return a.tolist()
            # JSON has no inf or NaN: far or inactive is null, so that a
            # number below 0 means contact and nothing else.
            return np.where(np.isfinite(a), a, None).tolist()

        res = asdict(result)
        res["min_clearance"] = result.min_clearance if math.isfinite(result.min_clearance) else None
        return (meta or {}) | {
            "result": res,
            "obstacles": list(self.names),
            "clearance_note": "metres from the vehicle to each obstacle per sample; null = farther than 10 m or inactive",
            "t": arr(self.t),
            "position": arr(self.position),
            "velocity": arr(self.velocity),
            "setpoint": arr(self.setpoint),
            "clearance": arr(self.clearance),
            "replans": [asdict(r) | {"length": r.length if math.isfinite(r.length) else None} for r in self.replans],
            "ambushes": [{"t": t, "radar": name, "clearance": c} for t, name, c in self.ambushes],
            "evades": [{"start": a, "end": b} for a, b in self.evades],
        }


class LogWriter:
    """Appends samples to a :class:`MissionLog` whose arrays grow ``chunk`` samples at a time.

    Parameters
    ----------
    names : sequence of str
        The obstacles (clearance columns).
    max_samples : int
        The most samples the flight can write (its time limit in control steps).
    chunk : int
        Samples the arrays grow by.
    """

    def __init__(self, names: tuple[str, ...], max_samples: int, chunk: int):
        for what, v in (("max_samples", max_samples), ("chunk", chunk)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{what} must be a positive whole number of samples, got {v!r}")
        self.max_samples, self.chunk = int(max_samples), int(chunk)
        cap, n_obs = min(self.max_samples, self.chunk), len(names)
        self.log = MissionLog(
            tuple(names), np.zeros(cap), np.zeros((cap, 3)), np.zeros((cap, 3)),
            np.zeros((cap, 3)), np.full((cap, n_obs), np.inf, dtype=np.float32),
        )
        self.n = 0  # samples written

    def append(self, t: float, position: np.ndarray, velocity: np.ndarray, setpoint: np.ndarray,
               clearance: np.ndarray) -> None:
        """One sample: time (s), position (m), velocity (m/s), setpoint (m), clearances (m)."""
        log, k = self.log, self.n
        if k == self.max_samples:
            raise RuntimeError(f"the log is full ({self.max_samples} samples, the flight's time limit)")
        if k == len(log.t):
            log.grow(min(self.max_samples, k + self.chunk))
        log.t[k] = t
        log.position[k] = position
        log.velocity[k] = velocity
        log.setpoint[k] = setpoint
        log.clearance[k] = clearance
        self.n = k + 1

    @property
    def flown(self) -> np.ndarray:
        """The positions written so far, (n, 3) m (a view)."""
        return self.log.position[: self.n]

    def finish(self) -> MissionLog:
        """Trim the arrays to the samples written and return the log."""
        for name in SAMPLES:
            setattr(self.log, name, getattr(self.log, name)[: self.n])
        return self.log
