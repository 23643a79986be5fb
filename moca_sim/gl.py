"""Choice of MuJoCo's offscreen OpenGL backend.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so the choice has to be made
before that: this is the one import-time effect of the package. EGL is preferred (it runs on
Mesa's software rasteriser with no X server); OSMesa is the fallback.
"""

from __future__ import annotations

import ctypes.util
import os

#: Debian packages that provide each backend's libraries.
DEBIAN_PACKAGES = {
    "egl": ["libegl1", "libegl-mesa0", "libgl1-mesa-dri"],
    "osmesa": ["libosmesa6"],
}

_LIBRARIES = {"egl": ["EGL", "OpenGL"], "osmesa": ["OSMesa"]}


def backend_available(name: str) -> bool:
    """Whether the shared libraries of backend ``name`` (``egl`` or ``osmesa``) can be found."""
    return all(ctypes.util.find_library(lib) for lib in _LIBRARIES[name])


def choose_backend() -> str:
    """Set ``MUJOCO_GL`` (and PyOpenGL's platform) unless the user chose; return the backend."""
    chosen = os.environ.get("MUJOCO_GL")
    if not chosen:
        chosen = "egl" if backend_available("egl") or not backend_available("osmesa") else "osmesa"
        os.environ["MUJOCO_GL"] = chosen
    if chosen in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    return chosen
