"""The expert's actions with learned masks: how far the mask generator alone lets a task get.

The agent replays the expert's low-level actions as :class:`~agents.expert_replay.ExpertReplayAgent`
does, but each interaction's mask is the mask generator's, found as trained MOCA finds it
(:func:`~agents.moca.perception.class_mask`: the detections of the class of the expert's target,
associated in time, else the region around that class's probability peak). The policy is perfect by
construction, so its results row is the ceiling that perception sets on MOCA: the gap between it and
expert replay is the mask generator's, the gap between it and MOCA the policy's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from agents.expert_replay.agent import ExpertReplayAgent
from agents.maskgen.train import load_maskgen
from agents.moca.perception import class_mask
from moca_sim.data.datasets import CLASS_VOCAB
from moca_sim.errors import InvalidValueError
from moca_sim.eval.agent import AgentAction, EpisodeStart, Observation
from moca_sim.sim.slicing import class_of

_CLASS_INDEX = {name: k for k, name in enumerate(CLASS_VOCAB)}


class ExpertLearnedMasksAgent(ExpertReplayAgent):
    """The expert's actions; each interaction's mask from the mask generator of ``checkpoint`` (a
    ``moca-sim train maskgen`` checkpoint, or ``reference``)."""

    def __init__(self, checkpoint: str | Path | None, seed: int = 0, data: Path | None = None):
        if checkpoint is None:
            raise InvalidValueError("expert-learned-masks needs a mask-generator checkpoint: give --checkpoint "
                                    "(the checkpoint.pt of moca-sim train maskgen, or reference)")
        super().__init__(seed, data)
        self.maskgen = load_maskgen(checkpoint)
        self.associated = None

    def reset(self, start: EpisodeStart) -> None:
        super().reset(start)
        self.associated = None

    @torch.no_grad()
    def act(self, observation: Observation) -> AgentAction:
        expert = super().act(observation)
        if expert.mask is None:
            return expert
        name = class_of(self.actions[self.next - 1].target)
        if name not in _CLASS_INDEX:
            raise InvalidValueError(f"the expert's target class {name!r} is not in the mask generator's "
                                    f"vocabulary ({len(CLASS_VOCAB)} classes, moca_sim.data.datasets.CLASS_VOCAB)")
        pixels = torch.from_numpy(np.array(observation.rgb)).permute(2, 0, 1)[None]
        chosen = class_mask(self.maskgen, pixels, _CLASS_INDEX[name], self.associated)
        self.associated = chosen.associated
        return AgentAction(expert.action, chosen.mask, note=f"class {name}{chosen.how}")


def expert_learned_masks(seed: int = 0, data: Path | None = None,
                         checkpoint: str | Path | None = None) -> ExpertLearnedMasksAgent:
    """The expert's actions with the mask generator's masks (``moca-sim eval --agent expert-learned-masks``)."""
    return ExpertLearnedMasksAgent(checkpoint, seed, data)
