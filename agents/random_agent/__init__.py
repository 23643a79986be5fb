"""The random baseline: uniformly random actions, interactions on a random disc of the frame."""

from agents.random_agent.agent import RandomAgent

__all__ = ["RandomAgent"]
