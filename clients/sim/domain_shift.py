"""A shifted test domain: nuisances that no training image of the simulated cell uses.

The paper's detector is trained on synthetic images and tested on real ones (Detector Protocol);
PI-TwinSwap's gain shows where test images differ from training images. A test split drawn with the
training renderer settings cannot show that, so a dataset export with ``domain="shifted"`` draws
every image's lighting, table, backdrop and camera pipeline from the ranges below, each chosen
outside what a training (``domain="same"``) image ever gets. Scenes (parts, states, camera, pose
jitter, occluders, distractors, swap pairs) are drawn exactly as in the same-domain export with the
same seed, from the same generator; the shift is drawn from a separate generator
(``SeedSequence([seed, scene, SHIFT_STREAM])``), so a same-domain and a shifted export with one seed
hold the same scenes with the same labels and differ only in the nuisances listed here.

| factor | training (``domain="same"``) | shifted | why it is outside |
|---|---|---|---|
| sun elevation (deg) | 25-85 | 12-22 | grazing light: long shadows, dark part tops |
| colour cast ``abs(c)`` | 0-0.08 | 0.2-0.35, either sign | one channel drops 2.5-4x more |
| ambient | 0.35-0.6 | 0.22-0.32 | darker room |
| diffuse | 0.3-0.6 | 0.65-0.9 | harsh directional light, high contrast |
| shadows | on in 70 % | always on | (not outside; goes with the low sun) |
| specular | 0.05-0.45 | 0.05-0.45 | (not shifted) |
| table colour | the world's table (gearbox: a grey of HSV saturation 0.12) | HSV saturation 0.45-0.8, value 0.25-0.75, any hue, >= 0.2 RGB away from the world's table | coloured mats and benches |
| backdrop (empty pixels) | white (1.0) | a smooth two-colour field, HSV saturation 0.1-0.6, value 0.15-0.7 | a wall or floor behind the table |
| blur (px) | none | Gaussian sigma 0.8-1.6 or motion blur 4-9 long (50 / 50) | defocus and head motion |
| exposure gain | 1 | 0.75-0.88 or 1.2-1.45 (50 / 50) | auto-exposure misses |
| sensor noise (DN) | none | Gaussian sigma 3-8 per channel | small sensor, high gain |
| gamma | 1 | 0.7-0.85 or 1.15-1.35 (50 / 50) | other tone curve |
| JPEG quality | 92 | 25-45 | a bandwidth-starved stream |

Blur sizes are for a 320 px wide image and scale with the width. Degradations run after rendering in
camera order (table recolour and backdrop are the scene; then blur, gain, noise, gamma, JPEG) and
touch pixels only: labels and masks come from the rendered segmentation, unchanged.

Choices where nothing dictates one: the table is recoloured in the image (rendered pixel times
new / old albedo per channel, exact for TinyRenderer's ambient + diffuse shading; specular highlights
are tinted too) rather than in the renderer, so the renderer and the ``Nuisance`` model stay as the
training data uses them; every shifted image gets every shifted factor (one blur kind), so no shifted
image is a training image with one small change.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from clients.sim.nuisance import TRAINING_LIGHTING, LightingRanges, cast_color
from clients.sim.renderer import FIXTURE_ID
from clients.sim.state import Lighting

__all__ = [
    "REFERENCE_WIDTH",
    "SHIFT_STREAM",
    "DomainShiftConfig",
    "ShiftParams",
    "apply_shift",
    "backdrop",
    "sample_shift",
]

SHIFT_STREAM = 1  # third SeedSequence word of the shift generator (the scene generator has two)
REFERENCE_WIDTH = 320  # blur sizes are given at this image width
BACKGROUND_ID = 0  # segmentation id of empty pixels

Range = tuple[float, float]
Vec3 = tuple[float, float, float]


def _check_range(name: str, r: Range, lo: float = -math.inf, hi: float = math.inf) -> None:
    if not lo <= r[0] <= r[1] <= hi:
        raise ValueError(f"shift range {name}={r} must be ordered and within [{lo}, {hi}]")


def _overlaps(a: Range, b: Range) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


@dataclass(frozen=True)
class DomainShiftConfig:
    """The shifted ranges (see the module table). Construction fails if one overlaps training."""

    light_elevation_deg: Range = (12.0, 22.0)
    cast_magnitude: Range = (0.20, 0.35)
    ambient: Range = (0.22, 0.32)
    diffuse: Range = (0.65, 0.90)
    table_saturation: Range = (0.45, 0.80)
    table_value: Range = (0.25, 0.75)
    table_min_distance: float = 0.2  # RGB distance from the world's own table colour
    backdrop_saturation: Range = (0.10, 0.60)
    backdrop_value: Range = (0.15, 0.70)
    gaussian_sigma_px: Range = (0.8, 1.6)
    motion_length_px: Range = (4.0, 9.0)
    motion_blur_prob: float = 0.5
    gain_low: Range = (0.75, 0.88)
    gain_high: Range = (1.20, 1.45)
    noise_sigma_dn: Range = (3.0, 8.0)
    gamma_low: Range = (0.70, 0.85)
    gamma_high: Range = (1.15, 1.35)
    jpeg_quality: tuple[int, int] = (25, 45)
    training: LightingRanges = field(default=TRAINING_LIGHTING)

    def __post_init__(self) -> None:
        _check_range("light_elevation_deg", self.light_elevation_deg, 0.0, 90.0)
        _check_range("cast_magnitude", self.cast_magnitude, 0.0, 1.0)
        for name in ("ambient", "diffuse", "table_saturation", "table_value", "backdrop_saturation"):
            _check_range(name, getattr(self, name), 0.0, 1.0)
        _check_range("backdrop_value", self.backdrop_value, 0.0, 0.95)  # white is the training backdrop
        _check_range("gaussian_sigma_px", self.gaussian_sigma_px, 0.3)
        _check_range("motion_length_px", self.motion_length_px, 2.0)
        _check_range("gain_low", self.gain_low, 0.05, 1.0 - 1e-6)
        _check_range("gain_high", self.gain_high, 1.0 + 1e-6)
        _check_range("noise_sigma_dn", self.noise_sigma_dn, 1.0, 128.0)
        _check_range("gamma_low", self.gamma_low, 0.1, 1.0 - 1e-6)
        _check_range("gamma_high", self.gamma_high, 1.0 + 1e-6, 10.0)
        _check_range("jpeg_quality", self.jpeg_quality, 1, 100)  # type: ignore[arg-type]
        if not 0.0 <= self.motion_blur_prob <= 1.0:
            raise ValueError("motion_blur_prob must lie in [0, 1]")
        train_cast = max(abs(c) for c in self.training.cast)
        clashes = [
            name
            for name, shifted, train in (
                ("light_elevation_deg", self.light_elevation_deg, self.training.elevation_deg),
                ("cast_magnitude", self.cast_magnitude, (0.0, train_cast)),
                ("ambient", self.ambient, self.training.ambient),
                ("diffuse", self.diffuse, self.training.diffuse),
            )
            if _overlaps(shifted, train)
        ]
        if clashes:
            raise ValueError(f"shifted ranges overlap the training ranges: {', '.join(clashes)}")


class ShiftParams(BaseModel):
    """One scene's draw from the shifted domain (stored in the image's metadata; reproduces it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    light: Lighting
    cast: float  # the signed colour cast behind ``light.color``
    table_color: Vec3
    backdrop_colors: tuple[Vec3, Vec3]
    backdrop_seed: int = Field(ge=0)
    blur: str = Field(pattern="^(gaussian|motion)$")
    blur_px: float = Field(gt=0.0)  # sigma (gaussian) or length (motion), at this image's width
    blur_angle_deg: float = 0.0
    gain: float = Field(gt=0.0)
    noise_sigma_dn: float = Field(ge=0.0)
    noise_seed: int = Field(ge=0)
    gamma: float = Field(gt=0.0)
    jpeg_quality: int = Field(ge=1, le=100)


def _hsv(h: float, s: float, v: float) -> Vec3:
    r, g, b = colorsys.hsv_to_rgb(h, s, v)
    return (float(r), float(g), float(b))


def _band(rng: np.random.Generator, low: Range, high: Range) -> float:
    return float(rng.uniform(*(low if rng.random() < 0.5 else high)))


def _table_color(rng: np.random.Generator, cfg: DomainShiftConfig, training: Vec3) -> Vec3:
    for _ in range(64):
        c = _hsv(
            float(rng.random()),
            float(rng.uniform(*cfg.table_saturation)),
            float(rng.uniform(*cfg.table_value)),
        )
        if math.dist(c, training) >= cfg.table_min_distance:
            return c
    raise ValueError(f"no shifted table colour lies {cfg.table_min_distance} away from {training}")


def sample_shift(
    rng: np.random.Generator, cfg: DomainShiftConfig, training_table: Vec3, width: int
) -> ShiftParams:
    """Draw one scene's shifted nuisances; ``training_table`` is the world's table colour."""
    az = rng.uniform(0, 2 * math.pi)
    el = math.radians(float(rng.uniform(*cfg.light_elevation_deg)))
    cast = float(rng.uniform(*cfg.cast_magnitude)) * (1.0 if rng.random() < 0.5 else -1.0)
    light = Lighting(
        direction=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)),
        color=cast_color(cast),
        ambient=float(rng.uniform(*cfg.ambient)),
        diffuse=float(rng.uniform(*cfg.diffuse)),
        specular=float(rng.uniform(*cfg.training.specular)),
        shadows=True,
    )
    table = _table_color(rng, cfg, training_table)
    backdrop_colors = tuple(
        _hsv(
            float(rng.random()),
            float(rng.uniform(*cfg.backdrop_saturation)),
            float(rng.uniform(*cfg.backdrop_value)),
        )
        for _ in range(2)
    )
    scale = width / REFERENCE_WIDTH
    motion = bool(rng.random() < cfg.motion_blur_prob)
    blur_px = float(rng.uniform(*(cfg.motion_length_px if motion else cfg.gaussian_sigma_px))) * scale
    return ShiftParams(
        light=light,
        cast=cast,
        table_color=table,
        backdrop_colors=backdrop_colors,  # type: ignore[arg-type]
        backdrop_seed=int(rng.integers(2**31)),
        blur="motion" if motion else "gaussian",
        blur_px=blur_px,
        blur_angle_deg=float(rng.uniform(0.0, 180.0)),
        gain=_band(rng, cfg.gain_low, cfg.gain_high),
        noise_sigma_dn=float(rng.uniform(*cfg.noise_sigma_dn)),
        noise_seed=int(rng.integers(2**31)),
        gamma=_band(rng, cfg.gamma_low, cfg.gamma_high),
        jpeg_quality=int(rng.integers(cfg.jpeg_quality[0], cfg.jpeg_quality[1] + 1)),
    )


def backdrop(height: int, width: int, params: ShiftParams, max_value: float) -> np.ndarray:
    """The (H, W, 3) float backdrop: two colours blended by a smooth random field, capped at ``max_value``."""
    rng = np.random.default_rng(params.backdrop_seed)
    coarse = cv2.resize(rng.random((3, 4)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC)
    fine = cv2.resize(rng.random((12, 16)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC)
    f = np.clip(coarse, 0.0, 1.0)[..., None]
    a, b = (np.asarray(c, dtype=np.float32) for c in params.backdrop_colors)
    img = a * (1.0 - f) + b * f + 0.06 * (fine[..., None] - 0.5)
    return np.clip(img, 0.0, max_value)


def _motion_kernel(length: float, angle_deg: float) -> np.ndarray:
    size = max(3, math.ceil(length) | 1)
    k = np.zeros((size, size), np.float32)
    c = (size - 1) / 2
    dx, dy = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    for t in np.linspace(-(length - 1) / 2, (length - 1) / 2, max(2, round(length) * 4)):
        k[round(float(c + t * dy)), round(float(c + t * dx))] = 1.0
    return k / k.sum()


def apply_shift(
    rgb: np.ndarray, seg: np.ndarray, params: ShiftParams, training_table: Vec3, max_backdrop: float = 0.70
) -> np.ndarray:
    """The shifted image of a render: table recolour, backdrop, blur, gain, noise, gamma (JPEG at write)."""
    h, w = rgb.shape[:2]
    img = rgb.astype(np.float32) / 255.0
    table = seg == FIXTURE_ID
    ratio = np.asarray(params.table_color, np.float32) / np.maximum(
        np.asarray(training_table, np.float32), 1e-3
    )
    img[table] = img[table] * ratio
    empty = seg == BACKGROUND_ID
    img[empty] = backdrop(h, w, params, max_backdrop)[empty]
    if params.blur == "gaussian":
        img = cv2.GaussianBlur(img, (0, 0), params.blur_px)
    else:
        img = cv2.filter2D(img, -1, _motion_kernel(params.blur_px, params.blur_angle_deg))
    img = img * params.gain
    noise = np.random.default_rng(params.noise_seed).normal(0.0, params.noise_sigma_dn / 255.0, img.shape)
    img = np.clip(img + noise.astype(np.float32), 0.0, 1.0) ** params.gamma
    return np.round(img * 255.0).astype(np.uint8)
