"""PyBullet simulator and mock driver of a THOR-RD-like humanoid (the robot driver side)."""
