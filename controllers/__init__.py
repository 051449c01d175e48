"""Control laws, no pybullet: PID, waypoint follower, gain design."""

from controllers.follower import Setpoint, WaypointFollower
from controllers.pid import PID
from controllers.tuning import Gains, LoopReport, analyse, design_gains

__all__ = ["PID", "Setpoint", "WaypointFollower", "Gains", "LoopReport", "analyse", "design_gains"]
