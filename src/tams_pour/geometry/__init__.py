"""Rigid transforms, the robot model tree and URDF: what every other part stands on."""
