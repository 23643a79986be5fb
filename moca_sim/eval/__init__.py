"""Evaluation: ALFRED's episode rules and metrics, the harness that drives agents, and results tables."""
