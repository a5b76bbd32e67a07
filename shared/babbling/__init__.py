"""Babbling: the task geometry (the arc, the starts), the oracle (IK + minimum jerk), the babbling curriculum."""
