"""The flight loop and its books: the builder (:class:`Mission`), :class:`Flight`, the monitor, the log and the result.

``from sim.flight import Mission, Flight, MissionResult`` is the public surface.
"""

from sim.flight.builder import Mission
from sim.flight.loop import Flight
from sim.flight.result import MissionResult, Replan

__all__ = ["Flight", "Mission", "MissionResult", "Replan"]
