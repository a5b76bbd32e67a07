"""Evaluation (paper VI): metrics."""
