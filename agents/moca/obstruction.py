"""Obstruction detection (MOCA Sec. 3.4, eq. 7; Fig. 4).

When the agent repeats ``MoveAhead`` and the view did not change (‖I_t − I_{t-1}‖ < ε), it is
taken to be blocked, and its action is restricted to {RotateLeft, RotateRight}: whichever has the
larger logit (ties go to RotateRight, as in the code release, whose ``RotateLeft`` needs a strictly
larger logit). The paper leaves the norm and ε open; the release tests exact equality of the
frames. Here "unchanged" means a mean absolute difference per pixel value below ``eps``, on the
frames' own scale: the default ``eps = 1.0`` is for 0–255 frames, where it tolerates rendering
noise but not a 0.25 m step. Action names are those of ``moca_sim.sim.actions``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

MOVE_AHEAD = "MoveAhead"
ROTATE_LEFT, ROTATE_RIGHT = "RotateLeft", "RotateRight"


def _numpy(x) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


class ObstructionDetector:
    """Replaces a repeated, ineffective ``MoveAhead`` by the likelier rotation."""

    def __init__(self, eps: float = 1.0):
        self.eps = eps
        self.reset()

    def reset(self) -> None:
        """Forget the last step (call at the start of an episode)."""
        self.frame: np.ndarray | None = None
        self.action: str | None = None

    def update(self, frame, action: str) -> None:
        """Remember the frame the agent acted on and the action it took."""
        self.frame = _numpy(frame).astype(np.float32)
        self.action = action

    def unchanged(self, frame) -> bool:
        """Whether ``frame`` equals the remembered one within ``eps`` (eq. 7)."""
        if self.frame is None:
            return False
        return float(np.abs(_numpy(frame).astype(np.float32) - self.frame).mean()) < self.eps

    def restrict(self, logits, action_vocab: Mapping[str, int], frame) -> str:
        """The action to take now, given the policy's ``logits`` over ``action_vocab`` (name -> index).

        The argmax action, unless the previous action and the argmax are both ``MoveAhead`` and
        the current ``frame`` is unchanged: then the rotation with the larger logit.
        """
        logits = _numpy(logits)
        names = {index: name for name, index in action_vocab.items()}
        proposed = names[int(np.argmax(logits))]
        if proposed == MOVE_AHEAD and self.action == MOVE_AHEAD and self.unchanged(frame):
            left, right = logits[action_vocab[ROTATE_LEFT]], logits[action_vocab[ROTATE_RIGHT]]
            return ROTATE_LEFT if left > right else ROTATE_RIGHT
        return proposed
