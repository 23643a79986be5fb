"""Reference checkpoints: the trained mask generator, MOCA and Seq2Seq of ``docs/results.md``,
committed with the code so that a user evaluates them without training anything.

They live in ``agents/reference/<kind>.pt``, their weights in float16 (half the size; they load into
the float32 models as they are), without optimiser state, beside ``manifest.json``, which gives
each file's sha256, size and the command that trained it. Anywhere a checkpoint path is read
(:func:`agents.runs.read_checkpoint`), the name :data:`REFERENCE` stands for the reference checkpoint
of the kind asked for::

    moca-sim eval --agent moca --checkpoint reference --data <dataset> --split valid_unseen

:func:`export_reference` (``python tools/export_reference.py``) writes them from finished runs.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch

from moca_sim.errors import InvalidValueError

#: The checkpoint name that stands for the reference checkpoint of a kind.
REFERENCE = "reference"
FOLDER = Path(__file__).resolve().parent / "reference"
MANIFEST = "manifest.json"


def reference_path(kinds: tuple[str, ...], folder: Path | None = None) -> Path:
    """The reference checkpoint of the one kind in ``kinds``; a clear error if it is ambiguous or missing."""
    folder = FOLDER if folder is None else folder
    if len(kinds) != 1:
        raise InvalidValueError(f"'{REFERENCE}' names one checkpoint per kind, and this accepts {' or '.join(kinds)}; "
                                "choose an agent of one kind (e.g. --agent moca or --agent seq2seq)")
    path = folder / f"{kinds[0]}.pt"
    if not path.is_file():
        present = sorted(p.stem for p in folder.glob("*.pt"))
        raise InvalidValueError(f"there is no reference checkpoint of kind {kinds[0]!r} in {folder} (there are: "
                                f"{', '.join(present) or 'none'}); train one, or give a checkpoint file")
    return path


def _half(value):
    """``value`` with every floating-point tensor in float16, recursively (dicts and lists)."""
    if isinstance(value, torch.Tensor):
        return value.half() if value.is_floating_point() else value
    if isinstance(value, dict):
        return {k: _half(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_half(v) for v in value)
    return value


def export_reference(checkpoint: str | Path, command: str, folder: Path | None = None) -> Path:
    """Write ``checkpoint`` (a finished run's) as the reference of its kind: float16 weights, no
    optimiser state (nor its embedded mask generator's), and its entry in the manifest; its path."""
    folder = FOLDER if folder is None else folder
    ckpt = torch.load(checkpoint, map_location="cpu", weights_only=True)
    kind = ckpt.get("kind") if isinstance(ckpt, dict) else None
    if not kind:
        raise InvalidValueError(f"{checkpoint} is not a moca_sim checkpoint (it has no kind)")
    ckpt = {k: v for k, v in ckpt.items() if k != "optimizer"}
    if "maskgen" in ckpt:
        ckpt["maskgen"] = {k: v for k, v in ckpt["maskgen"].items() if k != "optimizer"}
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{kind}.pt"
    torch.save(_half(ckpt), path)
    manifest_path = folder / MANIFEST
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    manifest[path.name] = {"kind": kind, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                           "bytes": path.stat().st_size, "command": command, "from": str(checkpoint)}
    manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return path
