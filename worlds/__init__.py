"""World files (TOML) and their schema; see :mod:`worlds.spec`.

``worlds.load("battlefield")`` loads a shipped world by name, or any TOML
file by path. This package imports nothing else of the project.
"""

from worlds.spec import (
    BoxSpec,
    MissileSpec,
    MissionSpec,
    MoverSpec,
    PathSpec,
    PlannerSpec,
    RadarFieldSpec,
    RadarSpec,
    SensorSpec,
    VehicleSpec,
    WorldError,
    WorldSpec,
    available,
    load,
    loads,
    nominal_position,
)

__all__ = [
    "BoxSpec", "MissileSpec", "MissionSpec", "MoverSpec", "PathSpec", "PlannerSpec",
    "RadarFieldSpec", "RadarSpec", "SensorSpec", "VehicleSpec", "WorldError", "WorldSpec",
    "available", "load", "loads", "nominal_position",
]
