"""The UR5: forward and inverse kinematics, collision checking, joint trajectories."""
