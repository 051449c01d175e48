"""Control laws, no pybullet: PID, waypoint follower, gain design.

``analyse`` and ``LoopReport`` (controllers/tuning.py) need python-control,
which loads scipy.signal and matplotlib (about a second); they are imported
on first use, so ``import controllers`` and a flight do not pay for them.
"""

from __future__ import annotations

import importlib
from typing import Any

from controllers.follower import Setpoint, WaypointFollower
from controllers.gains import Gains, design_gains
from controllers.pid import PID

__all__ = ["PID", "Setpoint", "WaypointFollower", "Gains", "LoopReport", "analyse", "design_gains"]

#: Names loaded from their module on first access (PEP 562).
_LAZY = {"LoopReport": "controllers.tuning", "analyse": "controllers.tuning"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'controllers' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
