"""PoE inverse kinematics and adaptive Fuzzy-PI end-effector control (the controller side)."""
