"""The agent: a 0.2 m-radius body on the navigation grid with an egocentric camera.

Pose follows ALFRED: a grid cell, a rotation in {0, 90, 180, 270} degrees (0 faces +y, turning
right adds 90, as AI2-THOR's y rotation) and a camera horizon in degrees (positive looks down,
from −30 up to 60 down, starting at 30).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moca_sim.catalog.classes import alfred_tables
from moca_sim.sim.render import View

_SETTINGS = alfred_tables()["simulator_settings"]
STEP = float(_SETTINGS["step_size_m"])
ROTATE = int(_SETTINGS["rotate_deg"])
HORIZON_STEP = int(_SETTINGS["horizon_step_deg"])
HORIZON_MIN, HORIZON_MAX, HORIZON_START = -30, 60, 30
EYE_HEIGHT = 1.5
AGENT_RADIUS = 0.2
_FORWARD = {0: (0, 1), 90: (1, 0), 180: (0, -1), 270: (-1, 0)}


@dataclass(frozen=True)
class AgentPose:
    """Where the agent stands and looks: grid cell, rotation (degrees) and horizon (degrees down)."""

    cell: tuple[int, int]
    rotation: int = 0
    horizon: int = HORIZON_START

    @property
    def position(self) -> tuple[float, float]:
        """The floor position in metres."""
        return (self.cell[0] * STEP, self.cell[1] * STEP)

    @property
    def forward(self) -> tuple[float, float]:
        """The unit direction the agent faces on the floor plan."""
        return tuple(float(v) for v in _FORWARD[self.rotation])

    def ahead(self) -> tuple[int, int]:
        """The cell one ``MoveAhead`` away."""
        dx, dy = _FORWARD[self.rotation]
        return (self.cell[0] + dx, self.cell[1] + dy)

    def turned(self, degrees: int) -> AgentPose:
        return AgentPose(self.cell, (self.rotation + degrees) % 360, self.horizon)

    def tilted(self, degrees: int) -> AgentPose:
        return AgentPose(self.cell, self.rotation, self.horizon + degrees)

    def after(self, action: str) -> AgentPose:
        """The pose a navigation action leads to if it succeeds (any other action leaves it as it is;
        the horizon is not clamped: the simulator refuses a tilt past its limits)."""
        if action == "MoveAhead":
            return AgentPose(self.ahead(), self.rotation, self.horizon)
        if action in ("RotateLeft", "RotateRight"):
            return self.turned(-ROTATE if action == "RotateLeft" else ROTATE)
        if action in ("LookUp", "LookDown"):
            return self.tilted(-HORIZON_STEP if action == "LookUp" else HORIZON_STEP)
        return self

    def view(self, eye_height: float = EYE_HEIGHT) -> View:
        """The egocentric camera's viewpoint."""
        x, y = self.position
        return View((x, y, eye_height), 90.0 - self.rotation, float(self.horizon))

    def eye(self, eye_height: float = EYE_HEIGHT) -> np.ndarray:
        return np.array([*self.position, eye_height])
