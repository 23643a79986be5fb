"""MOCA (Singh et al. 2021, "A Modular Object-Centric Approach for Interactive Instruction Following").

MOCA splits the agent into an action policy module (APM: step-by-step instructions -> low-level
action) and a visual perception module (VPM: goal statement -> target object class -> instance
mask from a pre-trained instance segmenter). This package holds its building blocks, pure
torch/numpy:

- ``filters``: language attention and the language-guided dynamic filters of Sec. 3.3 (eq. 6).
- ``association``: instance association in time (Sec. 3.2.2, eq. 5) and its random-instance ablation.
- ``obstruction``: obstruction detection (Sec. 3.4, eq. 7).
- ``augment``: the colour swap augmentation (Sec. 4.2).
- ``loss``: the training objective (eq. 1).
"""

from agents.moca.association import AssociationState, choose_instance, random_instance
from agents.moca.augment import colour_swap
from agents.moca.filters import DynamicFilters, LanguageAttention
from agents.moca.loss import LossWeights, moca_loss
from agents.moca.obstruction import ObstructionDetector

__all__ = [
    "AssociationState",
    "DynamicFilters",
    "LanguageAttention",
    "LossWeights",
    "ObstructionDetector",
    "choose_instance",
    "colour_swap",
    "moca_loss",
    "random_instance",
]

# the network (Sec. 3.1-3.3, Fig. 2) and its training objective over a batch
from agents.moca.model import (  # noqa: E402
    START_ACTION,
    Moca,
    MocaConfig,
    MocaState,
    imitation_loss,
    previous_actions,
)

__all__ += ["START_ACTION", "Moca", "MocaConfig", "MocaState", "imitation_loss", "previous_actions"]
