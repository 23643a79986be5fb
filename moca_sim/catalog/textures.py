"""Procedural, tileable material textures, and the loader for their committed PNGs.

Each generator ``fn(rng, size)`` returns a ``(size, size, 3)`` uint8 RGB image whose base
colours are drawn from ``rng``, so different seeds give visibly different materials. All
noise is made periodic by filtering white noise in the Fourier domain, and every pattern's
period divides ``size``, so the images tile seamlessly.

``tools/build_assets.py`` (``make assets``) writes texture ``i`` of each family, generated
from ``np.random.default_rng([family_index, i])``, to ``assets/textures/<family>_<i>.png``;
scene building reads them with :func:`load_texture`.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

import cv2
import numpy as np

from moca_sim.errors import MocaSimError, UnknownNameError
from moca_sim.paths import ASSETS_DIR

#: Material families, in the order that seeds them.
TEXTURE_FAMILIES = ("wood", "tile", "stone", "fabric", "painted")

#: Committed textures per family.
TEXTURES_PER_FAMILY = 6

#: Edge length of the committed textures, in pixels.
TEXTURE_SIZE = 128


def _noise(rng: np.random.Generator, size: int, beta: float, stretch: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """Periodic 1/f^beta noise (zero mean, unit std); ``stretch`` (y, x) < 1 lengthens features along that axis."""
    white = rng.standard_normal((size, size))
    fy, fx = np.meshgrid(np.fft.fftfreq(size), np.fft.fftfreq(size), indexing="ij")
    freq = np.hypot(fy / stretch[0], fx / stretch[1])
    freq[0, 0] = np.inf
    field = np.fft.ifft2(np.fft.fft2(white) / freq**beta).real
    return (field - field.mean()) / field.std()


def _hsv(hue: float, sat: float, val: float) -> np.ndarray:
    """An RGB colour (floats in 0–1) from hue in turns, saturation and value."""
    h6 = (hue % 1.0) * 6.0
    k = (np.array([5.0, 3.0, 1.0]) + h6) % 6.0
    return val - val * sat * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def _mix(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per-pixel blend of colours ``a`` → ``b`` by weights ``t`` (H, W) in 0–1."""
    t = np.clip(t, 0.0, 1.0)[..., None]
    return a * (1.0 - t) + b * t


def _to_uint8(image: np.ndarray) -> np.ndarray:
    """An image of floats in 0–1 as uint8."""
    return np.clip(np.round(image * 255.0), 0, 255).astype(np.uint8)


def _coords(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel rows and columns as (size, size) arrays, in units of the image size (0 to 1)."""
    v, u = np.meshgrid(np.arange(size) / size, np.arange(size) / size, indexing="ij")
    return v, u


def wood(rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Wood: growth rings running along x, warped by noise, with fine grain streaks."""
    light = _hsv(rng.uniform(0.04, 0.11), rng.uniform(0.35, 0.7), rng.uniform(0.45, 0.9))
    dark = light * rng.uniform(0.5, 0.75)
    v, _ = _coords(size)
    rings = int(rng.integers(4, 10))
    warp = 0.6 * _noise(rng, size, 2.2, (1.0, 0.25))
    ring = 0.5 + 0.5 * np.sin(2 * np.pi * (rings * v + 0.35 * warp))
    streaks = _noise(rng, size, 1.0, (1.0, 0.05))
    t = 0.75 * ring**3 + 0.12 * streaks
    return _to_uint8(_mix(light, dark, t) * (1.0 + 0.04 * _noise(rng, size, 0.8))[..., None])


def tile(rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Ceramic tiles on a square grid with grout lines and a slight colour jitter per tile."""
    base = _hsv(rng.random(), rng.uniform(0.0, 0.45), rng.uniform(0.55, 0.95))
    grout = _hsv(rng.random(), rng.uniform(0.0, 0.15), rng.uniform(0.3, 0.75))
    per_side = int(rng.choice([2, 4]))
    cell = size // per_side
    jitter = 1.0 + rng.uniform(-0.06, 0.06, (per_side, per_side, 3))
    rows, cols = np.arange(size) // cell, np.arange(size) // cell
    image = base * jitter[rows[:, None], cols[None, :]]
    image = image * (1.0 + 0.025 * _noise(rng, size, 1.5))[..., None]
    width = max(1, size // 64)
    offset = np.arange(size) % cell
    line = (offset < width) | (offset >= cell - width)
    image[line, :] = grout
    image[:, line] = grout
    return _to_uint8(image)


def stone(rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Marble or granite: fractal noise between two drawn colours, with warped veins and speckle."""
    pale = _hsv(rng.uniform(0.0, 0.6), rng.uniform(0.0, 0.18), rng.uniform(0.6, 0.95))
    deep = _hsv(rng.uniform(0.0, 0.6), rng.uniform(0.0, 0.25), rng.uniform(0.1, 0.45))
    v, u = _coords(size)
    cloud = 0.5 + 0.25 * _noise(rng, size, 1.8)
    a, b = (int(k) for k in rng.integers(1, 4, 2))
    vein = np.abs(np.sin(np.pi * (a * u + b * v) + 1.2 * _noise(rng, size, 2.0)))
    veins = np.exp(-((vein / rng.uniform(0.04, 0.12)) ** 2))
    speckle = rng.uniform(0.0, 0.3) * _noise(rng, size, 0.2)  # granite grain
    return _to_uint8(_mix(pale, deep, 0.6 * cloud - 0.3 + 0.8 * veins + speckle))


def fabric(rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Woven cloth: warp and weft threads crossing over and under in a plain weave."""
    warp_colour = _hsv(rng.random(), rng.uniform(0.2, 0.8), rng.uniform(0.35, 0.85))
    weft_colour = warp_colour * rng.uniform(0.8, 1.15, 3)
    pitch = int(rng.choice([4, 8]))  # pixels per thread
    rows, cols = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    over = ((rows // pitch + cols // pitch) % 2).astype(bool)
    across = np.sin(np.pi * ((cols % pitch) + 0.5) / pitch)  # shading across a vertical thread
    along = np.sin(np.pi * ((rows % pitch) + 0.5) / pitch)  # across a horizontal thread
    shade = np.where(over, across, along)
    colour = np.where(over[..., None], warp_colour, weft_colour)
    fuzz = 1.0 + 0.06 * _noise(rng, size, 0.5) + 0.05 * _noise(rng, size, 1.8)
    return _to_uint8(np.clip(colour, 0.0, 1.0) * ((0.6 + 0.4 * shade) * fuzz)[..., None])


def painted(rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Painted plaster: a near-flat colour with faint blotches and vertical roller streaks."""
    colour = _hsv(rng.random(), rng.uniform(0.0, 0.5), rng.uniform(0.5, 0.97))
    blotch = 0.02 * _noise(rng, size, 2.0)
    roller = 0.015 * _noise(rng, size, 1.2, (0.1, 1.0))
    grain = 0.01 * _noise(rng, size, 0.3)
    return _to_uint8(colour * (1.0 + blotch + roller + grain)[..., None])


#: The generator of each family.
GENERATORS: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "wood": wood,
    "tile": tile,
    "stone": stone,
    "fabric": fabric,
    "painted": painted,
}


def texture_names() -> list[str]:
    """Names of the committed textures: ``<family>_<i>`` for every family and i < 6."""
    return [f"{family}_{i}" for family in TEXTURE_FAMILIES for i in range(TEXTURES_PER_FAMILY)]


def _split(name: str) -> tuple[str, int]:
    """The family and index of texture ``name``; :class:`UnknownNameError` if there is no such texture."""
    if name not in texture_names():
        raise UnknownNameError("texture", name, texture_names())
    family, index = name.rsplit("_", 1)
    return family, int(index)


def make_texture(name: str, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Generate texture ``name`` (``<family>_<i>``) from its fixed seed ``[family_index, i]``."""
    family, index = _split(name)
    rng = np.random.default_rng([TEXTURE_FAMILIES.index(family), index])
    return GENERATORS[family](rng, size)


def texture_path(name: str) -> Path:
    """Where texture ``name`` is committed."""
    return ASSETS_DIR / "textures" / f"{name}.png"


@cache
def load_texture(name: str) -> np.ndarray:
    """The committed texture ``name`` as a (H, W, 3) uint8 RGB array (read-only)."""
    _split(name)
    path = texture_path(name)
    image = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if image is None:
        raise MocaSimError(f"texture {path} is missing or unreadable; run `make assets` to build it")
    rgb = np.ascontiguousarray(image[..., ::-1])
    rgb.flags.writeable = False
    return rgb
