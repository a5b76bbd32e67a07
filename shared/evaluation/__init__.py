"""Evaluation (paper VI), the protocol as pure functions: metrics, scoring a reach into its record,
the replay baseline, the test sets, the report's tables and trend verdicts."""
