"""The GL backend is chosen before MuJoCo loads, and the check command renders a frame."""

import os
import subprocess
import sys


def test_backend_is_set_on_import():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", "import moca_sim, os; print(os.environ['MUJOCO_GL'])"],
                         capture_output=True, text=True, env=env, check=True).stdout.strip()
    assert out in ("egl", "osmesa")


def test_user_choice_is_kept():
    env = dict(os.environ, MUJOCO_GL="osmesa")
    out = subprocess.run([sys.executable, "-c", "import moca_sim, os; print(os.environ['MUJOCO_GL'])"],
                         capture_output=True, text=True, env=env, check=True).stdout.strip()
    assert out == "osmesa"


def test_gl_check_renders():
    result = subprocess.run([sys.executable, "-m", "moca_sim.gl_check"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_gl_failure_names_the_packages_to_install():
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    result = subprocess.run([sys.executable, "-m", "moca_sim.gl_check"], capture_output=True, text=True, env=env)
    assert result.returncode == 1
    assert "apt-get install" in result.stderr and "libegl1" in result.stderr
