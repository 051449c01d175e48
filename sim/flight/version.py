"""The flight version: which flights a result describes (Gymnasium's ``-vN`` habit).

Every change that alters a flight (the same world, planner and seed flying
differently: the loop, the sensing, the policy, the safety layer, a tuning
default, a planner's defaults) bumps :data:`FLIGHT_VERSION`, and every result
records it, so a results page says which flights it describes. A change of
shape that flies every flight as before (a refactor, a new option whose
default is off) keeps it.
"""

#: Version 1: the flights of the project up to the sub-package layout (sim/world, sim/sensing,
#: sim/decide, sim/flight, sim/video), which flies them unchanged.
#: Version 2: the shield reads body tracks (Kalman filters) beside the fronts, and its static map
#: is the sensor's samples less the movers' cells, with no slack and never deeper (issue 27).
#: Version 3: the shield's horizon covers braking from the speed flown; what the static
#: check flies instead is checked against the threats; an evasive move is held while it keeps
#: the buffer; by a wall the buffer is what the vehicle has; the last resort is chosen by the
#: mean clearance (issue 27; docs/results/shield.md's first tables are its flights).
#: Version 4: no evasive move is held (version 3's hold dashed across convoy lanes ahead of
#: trucks: 2 contacts and a time-out in its arena of every planner); the rest as version 3.
FLIGHT_VERSION = 4
