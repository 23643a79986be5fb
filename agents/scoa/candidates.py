"""WaTA's question candidates, made on the fly from the current view: what the project's mask generator detects
and where, filled into the oracle's yes/no template ("Should I go {direction} to the {object}?").

The detector is :class:`agents.maskgen.MaskGenerator` (never the simulator's ground truth): each detection's class
and the side of the frame its mask's centre lies in (the left, middle or right third: ``left``, ``ahead``,
``right``) make one question. Beside them, the four yes/no questions about the episode's target, one per
direction of :data:`moca_sim.dialog.DIRECTIONS` (the questions ``MocaSim/VDN-v0``'s own ``Ask`` actions put), so
that there is always something to ask. A (class, direction) pair is asked once; the first ``limit`` candidates
are kept, the target's first, then the detections best score first.

:class:`DetectorViews` reads each frame once: the questions and, from the same pass of the detector's backbone, the
view features SCoA's policy attends over (its frozen, pretrained encoder, as the paper's ResNet-152 features
are). It remembers a frame's view by the frame's bytes: the houses stand still while the agent walks, so a pose
seen again (turning in place, a revisited cell, the next episode in the same house) renders the same frame, and
the mask generator, the larger share of a SCoA step's time, runs once per distinct frame.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import torch

from agents.maskgen.model import MaskGenerator
from agents.maskgen.train import KIND as MASKGEN_KIND
from agents.maskgen.train import maskgen_from_checkpoint, read_checkpoint
from agents.reference import REFERENCE, reference_path
from moca_sim.dialog.questions import DIRECTIONS, Question
from moca_sim.errors import InvalidValueError
from moca_sim.language.vocab import Vocab, tokenize

#: The side of the frame a detection's centre lies in, by thirds of its width.
SIDES = ("left", "ahead", "right")
#: The words of a question's id row (the template's longest question is well under this).
QUESTION_LENGTH = 12


@dataclass(frozen=True)
class Candidate:
    """One question the agent may ask: the question, its direction, and where it came from (``target``: one of
    the four about the episode's target; ``view``: a detection of the current frame)."""

    question: Question
    source: str

    @property
    def direction(self) -> str:
        return self.question.direction


@dataclass(frozen=True)
class DetectorConfig:
    """The mask generator WaTA detects with: a ``maskgen`` checkpoint (``moca-sim train maskgen``; ``reference``
    names the committed one), or, with ``checkpoint`` None, an untrained one of ``width`` and ``input_size``
    initialised from ``seed`` (the tests: its detections are arbitrary, but deterministic); detections under
    ``min_pixels`` are dropped."""

    checkpoint: str | None = "reference"
    width: float = 0.125
    input_size: int = 32
    seed: int = 0
    min_pixels: int = 4


def build_detector(config: DetectorConfig) -> MaskGenerator:
    """The detector of ``config``, in eval mode."""
    if config.checkpoint is not None:
        return maskgen_from_checkpoint(read_checkpoint(config.checkpoint))
    with torch.random.fork_rng():
        torch.manual_seed(config.seed)
        return MaskGenerator(width=config.width, input_size=config.input_size).eval()


def _reference_sha256() -> str:
    return hashlib.sha256(reference_path((MASKGEN_KIND,)).read_bytes()).hexdigest()


def detector_state(model: MaskGenerator, config: DetectorConfig) -> dict:
    """A detector as a policy checkpoint holds it: the committed reference mask generator by its file's sha256
    (it is in every clone; its 12 MB of weights would otherwise be saved again at every checkpoint), any other
    embedded (so that the policy checkpoint is evaluated without the detector's file)."""
    if config.checkpoint == REFERENCE:
        return {"reference_sha256": _reference_sha256()}
    return {"n_classes": model.n_classes, "width": model.width, "input_size": model.input_size,
            "model": model.state_dict()}


def detector_from_state(state: dict) -> MaskGenerator:
    """The detector a checkpoint holds (:func:`detector_state`), in eval mode; a reference that is no longer the
    committed one is an error."""
    if "reference_sha256" in state:
        committed = _reference_sha256()
        if state["reference_sha256"] != committed:
            raise InvalidValueError(f"this checkpoint was trained with the reference mask generator of sha256 "
                                    f"{state['reference_sha256'][:12]}…, and agents/reference/{MASKGEN_KIND}.pt is "
                                    f"now {committed[:12]}…; train it again with --detector reference")
        return build_detector(DetectorConfig(checkpoint=REFERENCE))
    model = MaskGenerator(state["n_classes"], state["width"], state["input_size"])
    model.load_state_dict(state["model"])
    return model.eval()


def side_of(mask: np.ndarray) -> str:
    """The third of the frame (:data:`SIDES`) that a mask's centre of mass lies in."""
    cols = np.nonzero(mask)[1]
    if cols.size == 0:
        raise InvalidValueError("an empty detection mask has no side")
    return SIDES[min(2, int(3 * cols.mean() / mask.shape[1]))]


def detected_questions(detections) -> list[tuple[Question, float]]:
    """The questions of one frame's detections: a yes/no question per detected (class, side), with the best
    detection's score, best first."""
    found: dict[tuple[str, str], float] = {}
    for det in detections:
        key = (det.class_name, side_of(det.mask))
        found[key] = max(found.get(key, 0.0), det.score)
    ranked = sorted(found.items(), key=lambda kv: (-kv[1], kv[0]))
    return [(Question("yes_no", cls, side), score) for (cls, side), score in ranked]


@dataclass(frozen=True)
class View:
    """What the detector reads in one frame: its questions (:func:`detected_questions`) and its backbone's last
    stage pooled to the policy's patch grid, ``features`` (P, C): SCoA's view features, as the paper's are a
    pretrained network's."""

    questions: tuple[tuple[Question, float], ...]
    features: torch.Tensor


class DetectorViews:
    """:class:`View` of each frame from a frozen ``detector`` (one backbone pass gives both), detections under
    ``min_pixels`` dropped, features pooled to ``patches`` (rows, columns), remembered for the last ``capacity``
    distinct frames (keyed by a digest of the frame's bytes and shape: the same frame, the same view, as the
    detector is deterministic in eval mode). ``hits`` and ``misses`` count the look-ups."""

    def __init__(self, detector: MaskGenerator, min_pixels: int = 4, patches: tuple[int, int] = (2, 3),
                 capacity: int = 100_000):
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 0:
            raise InvalidValueError(f"the frame cache's capacity must be an integer >= 0, got {capacity!r}")
        self.detector, self.min_pixels, self.patches, self.capacity = detector, min_pixels, tuple(patches), capacity
        self._seen: OrderedDict[bytes, View] = OrderedDict()
        self.hits = self.misses = 0

    @property
    def channels(self) -> int:
        """The feature size C of a patch (the backbone's last stage)."""
        return int(self.detector.backbone.channels["C5"])

    def __call__(self, rgb: np.ndarray) -> View:
        frame = np.ascontiguousarray(rgb)
        key = hashlib.blake2b(frame.data, digest_size=16, person=repr(frame.shape).encode()[:16]).digest()
        found = self._seen.get(key)
        if found is not None:
            self.hits += 1
            self._seen.move_to_end(key)
            return found
        self.misses += 1
        detections, last = self.detector.predict_with_features(frame, min_pixels=self.min_pixels)
        pooled = torch.nn.functional.adaptive_avg_pool2d(last, self.patches)[0].flatten(1).T.contiguous()
        found = View(tuple(detected_questions(detections[0])), pooled)
        if self.capacity:
            self._seen[key] = found
            if len(self._seen) > self.capacity:
                self._seen.popitem(last=False)
        return found


def candidates(target_class: str | None, seen: list[tuple[Question, float]], limit: int) -> list[Candidate]:
    """The candidates of one step (see the module doc): the target's four, then the view's, at most ``limit``."""
    if limit < 1:
        raise InvalidValueError(f"the candidate limit must be >= 1, got {limit!r}")
    out: list[Candidate] = []
    asked: set[tuple[str, str]] = set()
    if target_class is not None:
        for d in DIRECTIONS:
            out.append(Candidate(Question("yes_no", target_class, d), "target"))
            asked.add((target_class, d))
    for question, _ in seen:
        if (question.object_type, question.direction) not in asked:
            out.append(Candidate(question, "view"))
            asked.add((question.object_type, question.direction))
    return out[:limit]


def encode_texts(texts: list[str], vocab: Vocab, rows: int, length: int = QUESTION_LENGTH) -> tuple[np.ndarray,
                                                                                                     np.ndarray]:
    """Token ids (rows, length) of ``texts`` (0-padded, cut at ``length``) and which rows hold one (rows,)."""
    if len(texts) > rows:
        raise InvalidValueError(f"{len(texts)} texts do not fit {rows} rows")
    ids = np.zeros((rows, length), np.int64)
    for k, text in enumerate(texts):
        words = vocab.encode(tokenize(text))[:length]
        ids[k, :len(words)] = words
    valid = np.zeros(rows, bool)
    valid[:len(texts)] = True
    return ids, valid
