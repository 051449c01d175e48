"""What the vehicle knows: the ray-cast sensor, the threat tracker, the motion prediction and the crossing map."""
