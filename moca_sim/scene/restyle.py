"""Counterfactual houses: the same SceneSpec in another appearance (``restyle(spec, seed) -> SceneSpec``).

A restyled scene keeps every piece of geometry and every pose of the original: footprint, walls and their
openings, rooms, door ways, ceiling height, every instance's objectId, class, position, yaw, size, shape
seed, parent, state and style (which material names each part uses), and every light's position and
direction. Only what the materials and lights look like changes: each material is drawn again with another
texture of its family, another tint, other specular and shininess; each light gets another colour and
intensity. So the navigation grid, the shortest paths and every navigation episode of the original hold
in the restyled scene, and the same actions walk the same poses (``tests/scene/test_restyle.py``).

The new looks come from the **counterfactual pool**, the complement of the unseen style pool: the textures
of each family that the unseen split does not use (:data:`COUNTERFACTUAL_TEXTURES`) and the colour families
that are not the unseen split's (:data:`COUNTERFACTUAL_COLOURS`: no orange, teal, purple or pink, and none
of the neutrals the unseen split draws, grey and white), so training on restyled houses never shows an
agent the unseen split's own styles. Each material takes a texture other than its own where its family's
pool has another. A restyle is a pure function of ``(spec, seed)``.
"""

from __future__ import annotations

import colorsys
import dataclasses

import numpy as np

from moca_sim.catalog.materials import (COLOUR_FAMILIES, SPLIT_COLOURS, SPLIT_TEXTURES, MaterialSpec, colour_word,
                                        rendered_rgb)
from moca_sim.catalog.textures import TEXTURE_FAMILIES, TEXTURES_PER_FAMILY
from moca_sim.errors import InvalidValueError
from moca_sim.scene.spec import Light, SceneSpec

#: Colour families a restyle draws from: every family the unseen split's palettes do not.
COUNTERFACTUAL_COLOURS = tuple(f for f in COLOUR_FAMILIES if f not in SPLIT_COLOURS["unseen"])
#: Texture indices of each family a restyle draws from: those the unseen split does not use.
COUNTERFACTUAL_TEXTURES = tuple(i for i in range(TEXTURES_PER_FAMILY) if i not in SPLIT_TEXTURES["unseen"])
#: Chromatic families (for tints) and the dark one (for materials that were dark).
_CHROMATIC = tuple(f for f in COUNTERFACTUAL_COLOURS if f != "black")
#: How much a light's intensity is scaled, low and high.
LIGHT_SCALE = (0.7, 1.15)


def restyle(spec: SceneSpec, seed: int) -> SceneSpec:
    """``spec`` with every material and light drawn again from the counterfactual pool (see the module doc);
    its ``scene_id`` is ``<scene_id>_restyle<seed>``. Geometry and poses are unchanged."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError(f"restyle seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng([int(seed), *(int(b) for b in bytes.fromhex(spec.hash()[:16])), 53])
    materials = {name: restyle_material(spec.materials[name], rng) for name in sorted(spec.materials)}
    lights = tuple(restyle_light(light, rng) for light in spec.lights)
    return dataclasses.replace(spec, scene_id=f"{spec.scene_id}_restyle{int(seed)}", materials=materials,
                               lights=lights)


def counterfactual_texture(texture: str, rng: np.random.Generator) -> str:
    """Another texture of ``texture``'s family from the counterfactual pool (its own only if nothing else is)."""
    family, _, index = texture.rpartition("_")
    if family not in TEXTURE_FAMILIES:
        raise InvalidValueError(f"texture {texture!r} is not of a known family ({', '.join(TEXTURE_FAMILIES)})")
    others = [i for i in COUNTERFACTUAL_TEXTURES if str(i) != index] or list(COUNTERFACTUAL_TEXTURES)
    return f"{family}_{int(rng.choice(others))}"


def counterfactual_colour(rng: np.random.Generator, family: str) -> tuple[float, float, float, float]:
    """An opaque RGBA tint drawn from a colour family of the counterfactual pool."""
    if family not in COUNTERFACTUAL_COLOURS:
        raise InvalidValueError(f"colour family {family!r} is not in the counterfactual pool "
                                f"({', '.join(COUNTERFACTUAL_COLOURS)})")
    (h0, h1), (s0, s1), (v0, v1) = COLOUR_FAMILIES[family]
    r, g, b = colorsys.hsv_to_rgb((rng.uniform(h0, h1) % 360) / 360, rng.uniform(s0, s1), rng.uniform(v0, v1))
    return (round(r, 3), round(g, 3), round(b, 3), 1.0)


def restyle_material(material: MaterialSpec, rng: np.random.Generator) -> MaterialSpec:
    """``material`` drawn again: a pool texture of its family (if it has one), a pool tint (dark materials stay
    dark, translucent ones keep their alpha), specular and shininess jittered, and the colour word of the
    result (wood stays ``wooden``, metal ``silver``, glass ``clear``; the room's own surfaces keep none)."""
    texture = None if material.texture is None else counterfactual_texture(material.texture, rng)
    dark = colour_word(rendered_rgb(material.rgba, material.texture)) == "black" and material.texture is None
    family = "black" if dark else str(rng.choice(_CHROMATIC))
    r, g, b, _ = counterfactual_colour(rng, family)
    if material.colour in ("silver", "clear", "wooden") or (material.texture is not None and not material.colour
                                                             and material.rgba[:3] == (1.0, 1.0, 1.0)):
        # a named material or a plain texture: tinted lightly towards the drawn colour, so it stays what it is
        r, g, b = (round(0.75 + 0.25 * c, 3) for c in (r, g, b))
    rgba = (r, g, b, material.rgba[3])
    jitter = lambda v: round(float(np.clip(v * rng.uniform(0.6, 1.4), 0.0, 1.0)), 3)  # noqa: E731
    colour = material.colour
    if colour and colour not in ("silver", "clear", "wooden"):
        colour = colour_word(rendered_rgb(rgba, texture))
    return MaterialSpec(rgba, texture, material.texrepeat, jitter(material.specular), jitter(material.shininess),
                        colour)


def restyle_light(light: Light, rng: np.random.Generator) -> Light:
    """``light`` with another colour temperature and intensity; its position and direction as they were."""
    scale = rng.uniform(*LIGHT_SCALE)
    warmth = rng.uniform(-0.12, 0.12)  # > 0 warmer (more red), < 0 cooler (more blue)
    r, g, b = light.diffuse
    diffuse = tuple(round(float(np.clip(c, 0.0, 1.0)), 3)
                    for c in (r * scale * (1 + warmth), g * scale, b * scale * (1 - warmth)))
    return dataclasses.replace(light, diffuse=diffuse)
