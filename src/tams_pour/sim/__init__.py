"""The simulated cell and lab: arm, gripper, sensors, liquid plant, person, lab, in-process cell."""
