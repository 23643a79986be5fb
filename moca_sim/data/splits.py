"""ALFRED's dataset splits and which floor plans each one draws from.

Seen splits (``train``, ``valid_seen``, ``tests_seen``) use the training floor plans, of the seen
style; unseen splits (``valid_unseen``, ``tests_unseen``) use floor plans of the unseen style
whose seeds no seen split uses, so no training trajectory ever visits them. Test splits carry
only what an agent may see; their answers are written apart.
"""

from __future__ import annotations

from moca_sim.errors import check_choice
from moca_sim.tasks.types import TASK_ROOM_TYPES, TASK_TYPES

SPLITS = ("train", "valid_seen", "valid_unseen", "tests_seen", "tests_unseen")
TEST_SPLITS = ("tests_seen", "tests_unseen")

#: Floor plans per room type: seen splits draw scene seeds 0..SEEN-1, unseen ones the next UNSEEN.
SEEN_FLOOR_PLANS = 20
UNSEEN_FLOOR_PLANS = 4
#: Unseen floor plans start here, so that their seeds never meet a seen one's.
UNSEEN_SEED_BASE = 1000

_SPLIT_SALT = {name: k for k, name in enumerate(SPLITS)}


def check_split(split: str) -> str:
    """``split`` if it is one of ALFRED's split names, else an error listing them."""
    check_choice("split", split, SPLITS)
    return split


def is_unseen(split: str) -> bool:
    """Whether a split uses the unseen floor plans and style."""
    return check_split(split).endswith("unseen")


def episode_seeds(split: str, index: int) -> tuple[str, str, int, int, str]:
    """What trial ``index`` of ``split`` is: (task type, room type, scene seed, trial seed, style split).

    A pure function of its inputs, so any trajectory can be regenerated alone. The seven task
    types take turns, so a split holds them in equal shares as ALFRED's do; each task type's
    room types (ALFRED's ``task_room_types``) take turns in turn; the floor plan cycles through
    the split's pool; the trial seed is distinct for every (split, index).
    """
    check_split(split)
    task_type = TASK_TYPES[index % len(TASK_TYPES)]
    rooms = TASK_ROOM_TYPES[task_type]
    k = index // len(TASK_TYPES)
    room_type, plan = rooms[k % len(rooms)], k // len(rooms)
    trial_seed = 1_000_003 * _SPLIT_SALT[split] + index
    if is_unseen(split):
        return task_type, room_type, UNSEEN_SEED_BASE + plan % UNSEEN_FLOOR_PLANS, trial_seed, "unseen"
    return task_type, room_type, plan % SEEN_FLOOR_PLANS, trial_seed, "seen"
