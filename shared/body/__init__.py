"""The body: the arm's facts, its MJCF, the MuJoCo sim, forward kinematics, the motor-sensory layout."""
