"""The expert-replay baseline: the expert's own actions and masks, the ceiling of every results table."""

from agents.expert_replay.agent import ExpertReplayAgent

__all__ = ["ExpertReplayAgent"]
