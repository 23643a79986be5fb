"""moca_sim: an ALFRED-style interactive instruction-following benchmark built on MuJoCo.

Importing the package chooses MuJoCo's offscreen GL backend (``MUJOCO_GL``) before MuJoCo is
loaded, unless the user has set it: see :mod:`moca_sim.gl`.
"""

from moca_sim import gl as _gl

_gl.choose_backend()

__version__ = "0.1.0"
