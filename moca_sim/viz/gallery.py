"""The catalog gallery: every class rendered alone, in one labelled contact sheet."""

from __future__ import annotations

import math

import cv2
import numpy as np
from tqdm import tqdm

from moca_sim.catalog import CLASSES
from moca_sim.scene.generate import single_instance_scene
from moca_sim.scene.settle import build_settled
from moca_sim.sim.render import SceneRenderer, View


def render_class(object_type: str, seed: int = 0, size: int = 200, style_split: str = "seen") -> np.ndarray:
    """One class alone on a bare floor, seen from the front and a little above, framed to fit."""
    spec = single_instance_scene(object_type, seed, style_split)
    built, data, _ = build_settled(spec)
    inst = spec.instance(next(i.object_id for i in spec.instances if i.object_type == object_type))
    w, d, h = inst.size
    radius = max(w, d, h) * 0.75 + 0.05
    dist = radius / math.tan(math.radians(45.0)) + d / 2
    pitch = 25.0
    cz = inst.pos[2] + h / 2
    eye = (inst.pos[0] + dist * 0.35, inst.pos[1] + dist * 0.94, cz + dist * math.sin(math.radians(pitch)))
    yaw = math.degrees(math.atan2(inst.pos[1] - eye[1], inst.pos[0] - eye[0]))
    with SceneRenderer(built, size, size) as renderer:
        return renderer.rgb(data, View(eye, yaw, pitch))


def gallery(size: int = 160, columns: int = 10, seed: int = 0, style_split: str = "seen") -> np.ndarray:
    """A contact sheet of every catalog class, each tile labelled with its class name."""
    names = sorted(CLASSES)
    rows = math.ceil(len(names) / columns)
    sheet = np.full((rows * (size + 18), columns * size, 3), 255, dtype=np.uint8)
    for k, name in enumerate(tqdm(names, desc="rendering classes", unit="class")):
        r, c = divmod(k, columns)
        tile = render_class(name, seed, size, style_split)
        y = r * (size + 18)
        sheet[y:y + size, c * size:(c + 1) * size] = tile
        cv2.putText(sheet, name, (c * size + 3, y + size + 13), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    return sheet


