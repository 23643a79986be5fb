"""``python -m moca_sim.gl_check``: render one frame offscreen, or say which packages are missing.

`make demo` and `make test` run this first so that a machine without EGL/Mesa gets an
instruction (the Debian packages to install) instead of an obscure error from deep inside GL.
"""

from __future__ import annotations

import os
import sys

import moca_sim  # noqa: F401  (sets MUJOCO_GL)
from moca_sim.gl import DEBIAN_PACKAGES


def main() -> int:
    backend = os.environ["MUJOCO_GL"]
    try:
        import mujoco

        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 8, 8) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as exc:  # any GL failure: explain it, then fail
        packages = " ".join(p for pkgs in DEBIAN_PACKAGES.values() for p in pkgs)
        print(
            f"moca_sim: offscreen rendering with MUJOCO_GL={backend} failed: {exc}\n"
            f"Install the EGL/Mesa libraries, e.g.\n  sudo apt-get install -y {packages}\n"
            "or choose another backend with MUJOCO_GL=egl|osmesa.",
            file=sys.stderr,
        )
        return 1
    print(f"moca_sim: offscreen rendering works (MUJOCO_GL={backend})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
