"""ALFRED-style templated language: goal statements and step-by-step instructions for expert demonstrations."""

from moca_sim.language.annotate import annotate, goal_statement

__all__ = ["annotate", "goal_statement"]
