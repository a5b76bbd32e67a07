"""Classical planning baselines (the way MoveIt plans), to compare the learned planner against."""
