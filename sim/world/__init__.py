"""The PyBullet scene: threat kinds, path tables, bodies, the vehicle and the grid frame."""
