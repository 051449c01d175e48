"""World files (TOML) and their schema; see :mod:`worlds.spec`.

``worlds.load("battlefield")`` loads a shipped world by name, or any TOML
file by path; the dataclasses it returns are in :mod:`worlds.schema`. This
package imports nothing else of the project.
"""

from worlds.spec import WorldError, WorldSpec, available, load, loads

__all__ = ["WorldError", "WorldSpec", "available", "load", "loads"]
