"""PyTorch datasets over a written moca_sim (or ALFRED) dataset folder.

The layout is ALFRED's: ``ROOT/<split>/<task folder>/trial_*/traj_data.json`` with the frames in
``raw_images/`` (frame k is the observation before low action k, plus one final frame) and,
when written, ``instance_masks/`` (uint16 PNG, 0 = nothing, k + 1 = ``scene.object_ids[k]``).

:class:`TrajectoryDataset` serves whole expert demonstrations, one per (trial, annotation), the
way ALFRED and MOCA train their seq2seq agents; :func:`collate` batches them.
:class:`FrameDataset` serves single frames with their instance masks, for a mask generator.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch
from torch.nn.utils.rnn import pad_sequence
from torch.utils.data import Dataset

from moca_sim.catalog import CLASSES
from moca_sim.catalog.table import HOUSE_CLASSES
from moca_sim.data.alfred_format import Image, read_traj
from moca_sim.data.splits import SPLITS, TEST_SPLITS, check_split
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.language.vocab import SEG, STOP, Vocab, language_tokens, tokenize
from moca_sim.sim.actions import ALFRED_NAMES, INTERACTION
from moca_sim.sim.slicing import class_of

#: ALFRED's low-level action tokens; an action's index is its position.
ACTION_VOCAB = ("<<pad>>", "<<seg>>", "<<stop>>", "LookDown_15", "LookUp_15", "RotateLeft_90", "RotateRight_90",
                "MoveAhead_25", "PickupObject", "PutObject", "OpenObject", "CloseObject", "ToggleObjectOn",
                "ToggleObjectOff", "SliceObject")
#: Target-object classes: ``<<none>>`` (index 0, navigation and stop), then the catalog's classes of rooms
#: sorted, then the classes only houses have (:data:`~moca_sim.catalog.table.HOUSE_CLASSES`, a door) in the
#: order they were added. The vocabulary only ever grows at its end: models trained on it (the mask generator's
#: class heads, MOCA's class decoder, the reference checkpoints in ``agents/reference``) index it, so a class
#: added later must not move the index of any earlier one; a model trained before a class existed has fewer
#: outputs and still means the same class by each of them.
CLASS_VOCAB = ("<<none>>",) + tuple(sorted(set(CLASSES) - set(HOUSE_CLASSES))) + HOUSE_CLASSES

_ACTION_INDEX = {a: k for k, a in enumerate(ACTION_VOCAB)}
_CLASS_INDEX = {c: k for k, c in enumerate(CLASS_VOCAB)}
#: Fields :func:`collate` keeps as lists (their sizes differ along more than the first axis, or are not tensors).
_LIST_FIELDS = ("masks", "instructions")
#: ALFRED's ``max_subgoals``: the subgoal monitor's target is the subgoal index over this.
MAX_SUBGOALS = 25


def class_index(object_id: str) -> int:
    """The :data:`CLASS_VOCAB` index of an objectId's class; an unknown class is an error listing them."""
    name = class_of(object_id)
    if name not in _CLASS_INDEX:
        raise UnknownNameError("object class", name, CLASS_VOCAB[1:])
    return _CLASS_INDEX[name]


def trial_dirs(root: str | Path, split: str) -> list[Path]:
    """The trial folders of ``split`` under dataset ``root``, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise InvalidValueError(f"dataset folder {root} does not exist")
    check_split(split)
    if not (root / split).is_dir():
        present = [s for s in SPLITS if (root / s).is_dir()]
        raise InvalidValueError(f"dataset {root} has no split {split!r}; "
                                f"splits present: {', '.join(present) or 'none'}")
    # <split>/<task folder>/trial_*/ (test splits: <split>/trial_*/, no task folder to give the task away)
    found = [*(root / split).glob("*/trial_*/traj_data.json"), *(root / split).glob("trial_*/traj_data.json")]
    return sorted(p.parent for p in found)


def build_language_vocab(root: str | Path, split: str = "train") -> Vocab:
    """The word vocabulary of every annotation (goal and step descriptions) of a split."""
    texts = []
    for trial in trial_dirs(root, split):
        for ann in read_traj(trial / "traj_data.json").annotations:
            texts += [ann.task_desc, *ann.high_descs]
    return Vocab.build(texts)


def _read_frame(path: Path) -> np.ndarray:
    """An RGB uint8 H×W×3 frame; a missing or unreadable file is an error naming it."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if image is None:
        raise InvalidValueError(f"frame {path} is missing or unreadable")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


class TrajectoryDataset(Dataset):
    """Expert demonstrations of a split: one item per (trial, annotation), T low actions plus ``<<stop>>``.

    An item is a dict of:

    - ``frames`` uint8 [T+1, 3, H, W] RGB, the observation before each step (only with ``frames=True``):
      frame t is the first ``images`` entry with ``low_idx`` t, else ``raw_images/<t:09d>.jpg``;
    - ``actions`` long [T+1], :data:`ACTION_VOCAB` indices, the last ``<<stop>>``;
    - ``action_high`` long [T+1], the subgoal of each step (the stop is in the last subgoal);
    - ``interact`` bool [T+1], whether the step is an interaction;
    - ``masks`` bool [N_interact, H, W], the interaction masks in step order (only with ``masks=True``);
    - ``classes`` long [T+1], :data:`CLASS_VOCAB` index of each step's target (the receptacle for
      ``PutObject``, as in MOCA), 0 for navigation and stop;
    - ``goal`` long [L], the task description's words then ``<<goal>>``;
    - ``instructions``, one long tensor per step description, each ending with ``<<seg>>``, the last
      with ``<<seg>>`` then ``<<stop>>``;
    - ``subgoal_progress`` float [T+1], ``action_high`` / :data:`MAX_SUBGOALS` (ALFRED's
      ``subgoals_completed``: the subgoals done before the step, over 25), and
      ``overall_progress`` float [T+1], (t + 1) / (T + 1) (the targets of MOCA's progress monitors);
    - ``task_id``, ``task_type`` and ``path`` (the trial folder) as strings.

    ``annotation`` is ``"all"`` (each annotation its own item) or the index of the one to use.
    Test splits carry no expert actions, so they are refused.
    """

    def __init__(self, root: str | Path, split: str, vocab: Vocab, annotation: str | int = "all",
                 frames: bool = True, masks: bool = True):
        if split in TEST_SPLITS:
            raise InvalidValueError(f"split {split!r} is a test split: it carries no expert actions to train on")
        if annotation != "all" and (isinstance(annotation, bool) or not isinstance(annotation, int) or annotation < 0):
            raise InvalidValueError(f"annotation must be 'all' or an annotation index >= 0, got {annotation!r}")
        self.vocab, self.frames, self.masks = vocab, frames, masks
        self.items: list[tuple[Path, int]] = []
        for trial in trial_dirs(root, split):
            n = len(read_traj(trial / "traj_data.json").annotations)
            if annotation == "all":
                self.items += [(trial, k) for k in range(n)]
            elif annotation < n:
                self.items.append((trial, annotation))
            else:
                raise InvalidValueError(f"trial {trial} has {n} annotations, so no annotation {annotation}")

    def __len__(self) -> int:
        return len(self.items)

    def _words(self, tokens: list[str]) -> torch.Tensor:
        """The word indices of ``tokens`` as a long tensor."""
        return torch.tensor(self.vocab.encode(tokens), dtype=torch.long)

    def __getitem__(self, i: int) -> dict:
        trial, k = self.items[i]
        traj = read_traj(trial / "traj_data.json")
        low = traj.expert().low_actions
        n_steps = len(low) + 1
        high = [a.high_idx for a in low]
        high.append(high[-1] if high else 0)
        interact = [a.action in INTERACTION for a in low] + [False]
        ann = traj.annotations[k]
        goal, descs = language_tokens(ann.task_desc, ann.high_descs)
        item = {
            "actions": torch.tensor([_ACTION_INDEX[ALFRED_NAMES.get(a.action, a.action)] for a in low]
                                    + [_ACTION_INDEX[STOP]], dtype=torch.long),
            "action_high": torch.tensor(high, dtype=torch.long),
            "interact": torch.tensor(interact, dtype=torch.bool),
            "classes": torch.tensor([class_index(a.target) if a.action in INTERACTION else 0 for a in low] + [0],
                                    dtype=torch.long),
            "goal": self._words(goal),
            "instructions": [self._words(d) for d in descs],
            "subgoal_progress": torch.tensor(high, dtype=torch.float32) / MAX_SUBGOALS,
            "overall_progress": torch.arange(1, n_steps + 1, dtype=torch.float32) / n_steps,
            "task_id": traj.task_id,
            "task_type": traj.task.task_type,
            "path": str(trial),
        }
        if self.masks:
            masks = [a.mask(traj.frame_size) for a in low if a.action in INTERACTION]
            item["masks"] = (torch.from_numpy(np.stack(masks)) if masks
                             else torch.zeros((0, *traj.frame_size), dtype=torch.bool))
        if self.frames:
            frames = trial_frames(trial, traj.images, n_steps)
            item["frames"] = torch.from_numpy(frames).permute(0, 3, 1, 2).contiguous()
        return item


def trial_frames(trial: Path, images: tuple[Image, ...], n_steps: int) -> np.ndarray:
    """A trial's observations [n_steps, H, W, 3] uint8 RGB: frame t is the first ``images`` entry with
    ``low_idx`` t, else ``raw_images/<t:09d>.jpg``."""
    names: dict[int, str] = {}
    for image in images:
        names.setdefault(image.low_idx, image.image_name)
    return np.stack([_read_frame(Path(trial) / "raw_images" / names.get(t, f"{t:09d}.jpg")) for t in range(n_steps)])


def collate(batch: list[dict]) -> dict:
    """A batch of :class:`TrajectoryDataset` items: tensors zero-padded along time (0 is ``<<pad>>``).

    Adds ``n_steps`` (T + 1 of each item) and ``goal_len``; ``masks``, ``instructions`` and the
    string fields stay lists, one entry per item.
    """
    out = {}
    for key, first in batch[0].items():
        values = [item[key] for item in batch]
        padded = torch.is_tensor(first) and key not in _LIST_FIELDS
        out[key] = pad_sequence(values, batch_first=True) if padded else values
    out["n_steps"] = torch.tensor([len(item["actions"]) for item in batch], dtype=torch.long)
    out["goal_len"] = torch.tensor([len(item["goal"]) for item in batch], dtype=torch.long)
    return out


class FrameDataset(Dataset):
    """Frames that have an instance mask, for training a mask generator: one item per frame.

    An item is ``frame`` uint8 [3, H, W]; ``instances`` int32 [H, W], −1 for nothing, else an index
    into the trial's ``scene.object_ids``; ``classes`` long [K], the :data:`CLASS_VOCAB` index of
    each of those K objects; and ``path``, the frame's file.
    """

    def __init__(self, root: str | Path, split: str):
        self.items = [(trial, png) for trial in trial_dirs(root, split)
                      for png in sorted((trial / "instance_masks").glob("*.png"))]
        if not self.items:
            raise InvalidValueError(f"split {split!r} of {root} has no instance masks; regenerate the dataset "
                                    "with instance masks enabled")

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict:
        trial, png = self.items[i]
        frame_path = trial / "raw_images" / f"{png.stem}.jpg"
        instances = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
        if instances is None or instances.dtype != np.uint16 or instances.ndim != 2:
            raise InvalidValueError(f"instance mask {png} is not a single-channel uint16 PNG")
        object_ids = read_traj(trial / "traj_data.json").object_ids
        return {
            "frame": torch.from_numpy(_read_frame(frame_path)).permute(2, 0, 1).contiguous(),
            "instances": torch.from_numpy(instances.astype(np.int32) - 1),
            "classes": torch.tensor([class_index(oid) for oid in object_ids], dtype=torch.long),
            "path": str(frame_path),
        }


# --- navigation episodes (moca-sim generate --task-family navigation) --------------------------
#: The instruction styles :class:`NavigationDataset` serves: R2R-like routes, REVERIE-like goal descriptions,
#: CVDN-like hints with their dialog history.
NAVIGATION_STYLES = ("r2r", "reverie", "cvdn")
_NAVIGATION_FIELDS = ("instruction", "dialog", "actions", "cells", "frames")


def navigation_texts(record: dict) -> list[str]:
    """Every text of a navigation record: its instructions, goal descriptions, hint and dialog messages."""
    return [*record["instructions"], *record["goal_descriptions"], record["hint"],
            *(turn["message"] for turn in record["dialog_history"])]


def build_navigation_vocab(root: str | Path, split: str = "train") -> Vocab:
    """The word vocabulary of every text of a navigation split (:func:`navigation_texts`)."""
    from moca_sim.data.navigation import navigation_records

    return Vocab.build(text for record in navigation_records(root, split) for text in navigation_texts(record))


class NavigationDataset(Dataset):
    """Navigation episodes of a split, for training a navigator: one item per (episode, instruction) for the
    ``r2r`` and ``reverie`` styles (three each, as R2R's paths), one per episode for ``cvdn``.

    An item is a dict of:

    - ``instruction`` long [L]: the route instruction, the goal description, or the CVDN hint, ``<<goal>>``-free
      words;
    - ``dialog`` long [D]: with ``cvdn``, each recorded exchange's question words, its answer's, then ``<<seg>>``
      (empty for the other styles);
    - ``actions`` long [T+1]: the reference path's actions as :data:`ACTION_VOCAB` indices, the last ``<<stop>>``;
    - ``cells`` long [T+1, 2]: the grid cell before each action;
    - ``frames`` uint8 [T+1, 3, H, W]: the view before each action (only with ``frames=True``, from a dataset
      generated with ``--frames``);
    - ``id``, ``scan``, ``task_type``, ``text`` (the instruction's text), ``distance`` (m) and ``path`` (the folder).

    Test splits carry no reference path, so they are refused.
    """

    def __init__(self, root: str | Path, split: str, vocab: Vocab, style: str = "r2r", frames: bool = False):
        from moca_sim.data.navigation import episode_dirs, read_navigation_record
        from moca_sim.errors import check_choice

        if split in TEST_SPLITS:
            raise InvalidValueError(f"split {split!r} is a test split: it carries no reference paths to train on")
        check_choice("instruction style", style, NAVIGATION_STYLES)
        self.vocab, self.style, self.frames = vocab, style, frames
        self.items: list[tuple[Path, int]] = []
        for folder in episode_dirs(root, split):
            record = read_navigation_record(folder)
            if frames and not record["frames"]:
                raise InvalidValueError(f"{folder} has no frames: generate the dataset with --frames, or pass "
                                        "frames=False")
            n = 1 if style == "cvdn" else len(record["instructions" if style == "r2r" else "goal_descriptions"])
            self.items += [(folder, k) for k in range(n)]

    def __len__(self) -> int:
        return len(self.items)

    def _words(self, text: str) -> torch.Tensor:
        return torch.tensor(self.vocab.encode(tokenize(text)), dtype=torch.long)

    def __getitem__(self, i: int) -> dict:
        from moca_sim.data.navigation import read_navigation_record, record_episode

        folder, k = self.items[i]
        record = read_navigation_record(folder)
        episode = record_episode(record)
        if self.style == "cvdn":
            text = record["hint"]
            dialog = [w for turn in record["dialog_history"] for w in tokenize(turn["message"])
                      + ([SEG] if turn["role"] == "oracle" else [])]
        else:
            text = record["instructions" if self.style == "r2r" else "goal_descriptions"][k]
            dialog = []
        actions = [_ACTION_INDEX[ALFRED_NAMES.get(a, a)] for a in record["reference_actions"]] + [_ACTION_INDEX[STOP]]
        item = {
            "instruction": self._words(text),
            "dialog": torch.tensor(self.vocab.encode(dialog), dtype=torch.long),
            "actions": torch.tensor(actions, dtype=torch.long),
            "cells": torch.tensor([list(p.cell) for p in episode.reference_poses], dtype=torch.long),
            "id": record["id"],
            "scan": record["scan"],
            "task_type": record["task_type"],
            "text": text,
            "distance": float(record["distance"]),
            "path": str(folder),
        }
        if self.frames:
            frames = np.stack([_read_frame(folder / name) for name in record["frames"]])
            item["frames"] = torch.from_numpy(frames).permute(0, 3, 1, 2).contiguous()
        return item


def collate_navigation(batch: list[dict]) -> dict:
    """A batch of :class:`NavigationDataset` items: ``instruction``, ``dialog``, ``actions``, ``cells`` and
    ``frames`` zero-padded along their first axis (0 is ``<<pad>>``), with ``instruction_len``, ``dialog_len`` and
    ``n_steps``; the other fields as lists."""
    out = {}
    for key in batch[0]:
        values = [item[key] for item in batch]
        out[key] = pad_sequence(values, batch_first=True) if key in _NAVIGATION_FIELDS else values
    for key, name in (("instruction", "instruction_len"), ("dialog", "dialog_len"), ("actions", "n_steps")):
        out[name] = torch.tensor([len(item[key]) for item in batch], dtype=torch.long)
    return out
