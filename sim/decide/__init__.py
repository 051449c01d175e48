"""What the vehicle does about it: the plan policy, the safety layer and the autopilot."""
