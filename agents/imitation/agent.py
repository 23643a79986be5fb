"""Trained MOCA and Seq2Seq policies as evaluation-harness agents (:mod:`moca_sim.eval.agent`).

At every step the agent passes the frame through its checkpoint's frozen mask-generator backbone,
steps the policy with the previous action, and takes the most likely action (``<<pad>>`` and
``<<seg>>`` excluded; ``<<stop>>`` is ``Stop``). Then:

- **obstruction detection** (MOCA Sec. 3.4, :class:`~agents.moca.obstruction.ObstructionDetector`):
  a repeated ``MoveAhead`` whose frame did not change becomes the likelier rotation;
- an interaction's **mask**: MOCA predicts the target class (``<<none>>`` excluded); the mask
  generator's detections of that class are associated in time by eq. 5
  (:func:`~agents.moca.association.choose_instance`), or drawn at random in the "w/o instance
  association" ablation; no detection of the class gives an empty mask (a failed step, as in MOCA).
  A model with a mask decoder (Seq2Seq, MOCA w/o object-centric) upsamples its mask logits to the
  frame and thresholds them at probability 0.5.

**Oracle perception** (``masks="oracle"``: ``moca-oracle-masks``, ``seq2seq-oracle-masks``) keeps
the trained policy, actions and classes as they are, and replaces only the mask by a ground-truth
instance mask from the harness (the agent declares ``wants_ground_truth``, so its observations carry
``instances`` and ``instance_classes``), so that a results row tells the policy's errors from the
perception's:

- MOCA (a class head): the ground-truth instances of the predicted class visible in the frame are
  the candidates of eq. 5 (:func:`~agents.moca.association.choose_instance`), each scored by its
  pixel count (a new class takes the largest, a repeated one the nearest the last chosen); with
  none visible the mask is empty (a failed step, no peak-region fallback) and the note says
  ``oracle: no ... visible``. The mask generator's detections are not computed.
- Seq2Seq (a mask decoder; also MOCA w/o object-centric masks): the visible instance whose mask
  has the largest IoU with the predicted (thresholded) mask; if the predicted mask is empty or
  overlaps no instance, the instance nearest the pixel where the predicted mask probability peaks
  (see :func:`oracle_instance_for_mask`); with no instance visible, an empty mask.

Each action carries a ``note`` (the predicted class and its probability, or the mask's size, then
what the oracle chose) that episode records keep and ``moca-sim viz`` draws. The factories below
are the names ``moca-sim eval --agent`` knows: ``moca``, ``seq2seq``, ``moca-random-instance``,
``moca-no-obstruction``, ``moca-oracle-masks`` and ``seq2seq-oracle-masks``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from agents.imitation.train import load_policy
from agents.maskgen.train import maskgen_from_checkpoint
from agents.moca.association import choose_instance
from agents.moca.model import START_ACTION
from agents.moca.obstruction import ObstructionDetector
from agents.moca.perception import ASSOCIATIONS, class_mask
from moca_sim.data.datasets import ACTION_VOCAB, CLASS_VOCAB
from moca_sim.errors import InvalidValueError
from moca_sim.eval.agent import AgentAction, EpisodeStart, Observation
from moca_sim.language.vocab import language_tokens
from moca_sim.sim.actions import ALFRED_NAMES, INTERACTION, STOP, canonical_action

#: ACTION_VOCAB indices the policy may not choose (they are never targets).
_NOT_ACTIONS = [ACTION_VOCAB.index("<<pad>>"), ACTION_VOCAB.index("<<seg>>")]
#: Simulator action name → ACTION_VOCAB index, for the obstruction detector.
_SIM_INDEX = {canonical_action(name): k for k, name in enumerate(ACTION_VOCAB) if not name.startswith("<<")}
MASKS = ("learned", "oracle")
_CLASS_INDEX = {name: k for k, name in enumerate(CLASS_VOCAB)}


def visible_instances(observation: Observation) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The ground-truth objects seen in ``observation``: their indices into the scene's objects (sorted),
    their masks (N, H, W) bool and their class names. Refuses an observation without the ground truth."""
    if observation.instances is None or observation.instance_classes is None:
        raise InvalidValueError("an oracle-mask agent needs observations with ground-truth instances; "
                                "the harness gives them to an agent whose wants_ground_truth is true")
    seg = np.asarray(observation.instances)
    ids = np.unique(seg[seg >= 0])
    masks = seg[None] == ids[:, None, None] if len(ids) else np.zeros((0, *seg.shape), bool)
    return ids, masks, [observation.instance_classes[int(i)] for i in ids]


def oracle_instance_for_mask(predicted: np.ndarray, probs: np.ndarray, masks: np.ndarray) -> tuple[int | None, str]:
    """Which ground-truth instance (an index into ``masks``, N×H×W bool) stands for a predicted mask,
    and how it was chosen (``"IoU 0.42"`` or ``"nearest its peak"``); ``(None, "")`` with no instance.

    - The instance with the largest IoU with ``predicted`` (H×W bool), if any overlaps it (IoU > 0);
      a tie goes to the first (the lowest object index), so the choice is deterministic. IoU, not
      the overlap alone, so that a large object (the counter) under a small predicted mask does not
      win against the small object the mask covers.
    - Otherwise (an empty predicted mask, or one on walls and floor only) the instance with a pixel
      nearest (Euclidean, in pixels) to the peak of ``probs`` (H×W, the predicted mask probability;
      its first argmax in row-major order): thresholding at 0.5 may leave nothing, but the peak is
      still where the decoder thinks the target most likely is, and an instance covering the peak
      is at distance 0. Distance to the instance's nearest pixel rather than to its centre, so that
      a large object the peak lies next to is not passed over for a small one whose centre is
      nearer. Ties again go to the first.
    """
    if len(masks) == 0:
        return None, ""
    flat = masks.reshape(len(masks), -1)
    pred = np.asarray(predicted, bool).reshape(-1)
    inter = (flat & pred).sum(axis=1)
    union = (flat | pred).sum(axis=1)
    iou = inter / np.maximum(union, 1)
    if iou.max() > 0:
        best = int(np.argmax(iou))
        return best, f"IoU {iou[best]:.2f}"
    peak = np.array(np.unravel_index(int(np.argmax(probs)), probs.shape))
    distances = [np.min(np.linalg.norm(np.argwhere(m) - peak, axis=1)) for m in masks]
    return int(np.argmin(distances)), "nearest its peak"


class PolicyAgent:
    """A trained policy checkpoint (``moca-sim train moca|seq2seq``) acting in the harness.

    ``association`` is ``"time"`` (eq. 5) or ``"random"``; ``obstruction`` switches obstruction
    detection; ``masks`` is ``"learned"`` (the model's own perception) or ``"oracle"`` (ground-truth
    instance masks, see the module docstring; the agent then sets ``wants_ground_truth``);
    ``kinds`` are the checkpoint kinds accepted; ``seed`` seeds the random association.
    """

    wants_ground_truth = False

    def __init__(
        self,
        checkpoint: str | Path | None,
        seed: int = 0,
        association: str = "time",
        obstruction: bool = True,
        kinds: tuple[str, ...] = ("moca", "seq2seq"),
        masks: str = "learned",
    ):
        if checkpoint is None:
            raise InvalidValueError(
                f"this agent needs a trained checkpoint of kind {' or '.join(kinds)}: give --checkpoint"
            )
        if association not in ASSOCIATIONS:
            raise InvalidValueError(f"association must be one of {', '.join(ASSOCIATIONS)}, got {association!r}")
        if masks not in MASKS:
            raise InvalidValueError(f"masks must be one of {', '.join(MASKS)}, got {masks!r}")
        if masks == "oracle" and association != "time":
            raise InvalidValueError("oracle masks use instance association in time; give association='time'")
        policy = load_policy(checkpoint, kinds)
        self.model, self.vocab, self.maskgen = policy.model, policy.vocab, maskgen_from_checkpoint(policy.maskgen)
        self.association, self.seed, self.masks = association, seed, masks
        self.wants_ground_truth = masks == "oracle"
        self.obstruction = ObstructionDetector() if obstruction else None
        self.episode = 0

    def reset(self, start: EpisodeStart) -> None:
        goal, descs = language_tokens(start.goal, list(start.instructions))
        goal_ids = torch.tensor([self.vocab.encode(goal)])
        instruction_ids = torch.tensor([self.vocab.encode([w for d in descs for w in d])])
        with torch.no_grad():
            self.state = self.model.start(goal_ids, instruction_ids)
        self.prev_action = START_ACTION
        self.associated = None
        self.rng = np.random.default_rng([self.seed, self.episode])
        self.episode += 1
        if self.obstruction is not None:
            self.obstruction.reset()

    @torch.no_grad()
    def act(self, observation: Observation) -> AgentAction:
        frame = observation.rgb
        pixels = torch.from_numpy(np.array(frame)).permute(2, 0, 1)[None]
        out, self.state = self.model.step(self.state, self.maskgen.encode(pixels), torch.tensor([self.prev_action]))
        logits = out["action_logits"][0].clone()
        logits[_NOT_ACTIONS] = float("-inf")
        name = ACTION_VOCAB[int(logits.argmax())]
        if name != "<<stop>>":
            name = canonical_action(name)
            if self.obstruction is not None:
                name = self.obstruction.restrict(logits, _SIM_INDEX, frame)
                self.obstruction.update(frame, name)
        self.prev_action = ACTION_VOCAB.index(ALFRED_NAMES.get(name, name))
        if name == "<<stop>>":
            return AgentAction(STOP)
        if name not in INTERACTION:
            return AgentAction(name)
        if "class_logits" in out:
            if self.masks == "oracle":
                return self._oracle_class_mask(name, out["class_logits"][0], observation)
            return self._object_centric_mask(name, out["class_logits"][0], pixels)
        probs = torch.sigmoid(
            F.interpolate(out["mask_logits"], size=frame.shape[:2], mode="bilinear", align_corners=False)
        )[0, 0].numpy()
        mask = probs > 0.5
        note = f"mask {int(mask.sum())} px"
        if self.masks == "oracle":
            ids, masks, classes = visible_instances(observation)
            best, how = oracle_instance_for_mask(mask, probs, masks)
            if best is None:
                return AgentAction(name, np.zeros_like(mask), note=note + ", oracle: no instance visible")
            return AgentAction(name, masks[best], note=note + f", oracle mask {classes[best]} ({how})")
        return AgentAction(name, mask, note=note)

    @torch.no_grad()
    def observe_expert(self, observation: Observation, action: AgentAction) -> None:
        """Subgoal evaluation: step the policy on the expert's frame, then feed it the expert's action
        as the previous one (teacher forcing, as in training)."""
        pixels = torch.from_numpy(np.array(observation.rgb)).permute(2, 0, 1)[None]
        _, self.state = self.model.step(self.state, self.maskgen.encode(pixels), torch.tensor([self.prev_action]))
        name = canonical_action(action.action)
        self.prev_action = ACTION_VOCAB.index(ALFRED_NAMES.get(name, name))
        if self.obstruction is not None:
            self.obstruction.update(observation.rgb, name)

    def _object_centric_mask(self, action: str, class_logits: torch.Tensor, pixels: torch.Tensor) -> AgentAction:
        """The mask of the predicted class's instance in the frame ``pixels`` (1, 3, H, W)
        (:func:`~agents.moca.perception.class_mask`)."""
        probs = class_logits.softmax(0)
        probs[0] = 0  # <<none>> is never an interaction's target
        target = int(probs.argmax())
        chosen = class_mask(self.maskgen, pixels, target, self.associated, self.association, self.rng)
        self.associated = chosen.associated
        return AgentAction(action, chosen.mask, note=f"class {CLASS_VOCAB[target]} ({float(probs[target]):.2f})"
                           + chosen.how)

    def _oracle_class_mask(self, action: str, class_logits: torch.Tensor, observation: Observation) -> AgentAction:
        """The ground-truth mask of the predicted class's visible instance that eq. 5 picks (scores:
        pixel counts); an empty mask if no instance of the class is visible."""
        probs = class_logits.softmax(0)
        probs[0] = 0  # <<none>> is never an interaction's target
        target = int(probs.argmax())
        note = f"class {CLASS_VOCAB[target]} ({float(probs[target]):.2f})"
        ids, masks, classes = visible_instances(observation)
        mask = None
        if len(ids):
            class_ids = np.array([_CLASS_INDEX.get(c, -1) for c in classes])
            mask, self.associated = choose_instance(masks, masks.reshape(len(masks), -1).sum(axis=1), class_ids,
                                                    target, self.associated)
        if mask is None:
            return AgentAction(action, np.zeros(observation.rgb.shape[:2], bool),
                               note=note + f", oracle: no {CLASS_VOCAB[target]} visible")
        return AgentAction(action, mask, note=note + ", oracle mask")


def moca(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """MOCA (any of its trained ablations) with instance association in time and obstruction detection."""
    return PolicyAgent(checkpoint, seed, kinds=("moca",))


def seq2seq(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """The Seq2Seq baseline: its own upsampled masks, no obstruction detection (it has none)."""
    return PolicyAgent(checkpoint, seed, obstruction=False, kinds=("seq2seq",))


def moca_random_instance(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """MOCA w/o instance association in time: a random instance of the predicted class."""
    return PolicyAgent(checkpoint, seed, association="random", kinds=("moca",))


def moca_no_obstruction(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """MOCA w/o obstruction detection."""
    return PolicyAgent(checkpoint, seed, obstruction=False, kinds=("moca",))


def moca_oracle_masks(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """MOCA's policy (MOCA's checkpoint) with ground-truth instance masks of the class it predicts."""
    return PolicyAgent(checkpoint, seed, kinds=("moca",), masks="oracle")


def seq2seq_oracle_masks(seed: int = 0, data: Path | None = None, checkpoint: str | Path | None = None) -> PolicyAgent:
    """Seq2Seq's policy with its predicted mask replaced by the ground-truth instance it best overlaps."""
    return PolicyAgent(checkpoint, seed, obstruction=False, kinds=("seq2seq",), masks="oracle")
