"""Where moca_sim finds its committed assets (meshes, convex decompositions, textures)."""

from __future__ import annotations

import os
from pathlib import Path

#: The repository's ``assets/`` folder; ``MOCA_SIM_ASSETS`` points elsewhere if set.
ASSETS_DIR = Path(os.environ.get("MOCA_SIM_ASSETS", Path(__file__).resolve().parents[1] / "assets"))
