"""Export the mask generator, MOCA and Seq2Seq that ``tools/results.py`` trained as the reference
checkpoints (``agents/reference/``: float16, with their sha256 and the command that made each in
``manifest.json``), loadable as ``--checkpoint reference``.

    python tools/export_reference.py                     # from out/results, after tools/results.py
    python tools/export_reference.py --results DIR       # another results folder
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import shlex
import sys
from pathlib import Path

from results import parser as results_parser
from results import plan

from agents.reference import FOLDER, export_reference

#: The results.py jobs whose checkpoints become the references.
JOBS = ("maskgen", "train:moca", "train:seq2seq")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--results", default="out/results", help="tools/results.py's --out (default out/results)")
    p.add_argument("--folder", default=str(FOLDER), help=f"where the references go (default {FOLDER})")
    args = p.parse_args(argv)
    jobs = {j.name: j for j in plan(results_parser().parse_args(["--out", args.results]))}
    for name in JOBS:
        job = jobs[name]
        checkpoint = job.done.parent / "checkpoint.pt"
        if not job.finished() or not checkpoint.is_file():
            raise SystemExit(f"{name} has not finished in {args.results} (no {job.done}); run tools/results.py first")
        command = shlex.join([Path(job.argv[0]).name, *job.argv[1:]])
        path = export_reference(checkpoint, command, Path(args.folder))
        print(f"{name}: {checkpoint} -> {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
