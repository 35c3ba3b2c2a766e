"""Procedural textures: colour (N, 3) in [0, 1] as a function of rest-pose surface points.

Patterns are evaluated in garment-independent coordinates of our world (metres, Y up):
``y`` (height), ``u`` = arc length around the vertical body axis at a 0.15 m radius (so stripes
and checks wrap round the torso), and, for prints, the front/back projection (x, y).

- ``solid``: the first colour with value noise;
- ``stripes``: horizontal bands of the colours in turn (``period`` m per colour pair);
- ``plaid``: a tartan: horizontal and vertical bands of the second and third colours over
  the first, with the crossings darker;
- ``print``: the first colour with a motif: ``motif="text"`` writes ``text`` (e.g. "BAD BOOKS")
  across the chest in the second colour, inside a frame; ``motif="birds"`` repeats a bird
  silhouette (pigeons) over the whole garment in the second and third colours;
- ``fur``: the first colour with coarse and fine noise (the strand shading comes from the
  fur Gaussians themselves);
- ``denim``: a twill: the first colour (indigo) crossed by diagonal bands of the second (the
  light weft showing through), ``period`` m apart, over vertical streaks of noise (a worn fade).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from splatwear.errors import SplatwearError

__all__ = ["Pattern", "PATTERNS", "texture", "value_noise"]

PATTERNS = ("solid", "stripes", "plaid", "print", "fur", "denim")
_ARC_RADIUS = 0.15  # m: u = θ · this


@dataclass(frozen=True)
class Pattern:
    """A texture: ``kind`` in :data:`PATTERNS`, up to three RGB colours (0–1), a length scale
    ``period`` (m), noise amplitude, and for prints ``motif`` ("text" | "birds") and ``text``."""

    kind: str = "solid"
    colours: tuple[tuple[float, float, float], ...] = ((0.5, 0.5, 0.5),)
    period: float = 0.06
    noise: float = 0.06
    motif: str = ""
    text: str = ""

    def __post_init__(self):
        if self.kind not in PATTERNS:
            raise SplatwearError(f"unknown pattern {self.kind!r} (known: {', '.join(PATTERNS)})")
        if self.kind == "print" and self.motif not in ("text", "birds"):
            raise SplatwearError(f"print pattern needs motif 'text' or 'birds', got {self.motif!r}")
        if not self.colours or any(len(c) != 3 or not all(0.0 <= x <= 1.0 for x in c) for c in self.colours):
            raise SplatwearError(f"pattern colours must be RGB triples in [0, 1], got {self.colours}")
        if self.period <= 0:
            raise SplatwearError(f"pattern period must be > 0 m, got {self.period}")

    def colour(self, i: int) -> np.ndarray:
        return np.asarray(self.colours[min(i, len(self.colours) - 1)], dtype=np.float64)

    @staticmethod
    def from_dict(values: dict) -> "Pattern":
        return Pattern(
            kind=values.get("kind", "solid"),
            colours=tuple(tuple(float(x) for x in c) for c in values.get("colors", ((0.5, 0.5, 0.5),))),
            period=float(values.get("period", 0.06)),
            noise=float(values.get("noise", 0.06)),
            motif=values.get("motif", ""),
            text=values.get("text", ""),
        )

    def to_dict(self) -> dict:
        return {"kind": self.kind, "colors": [list(c) for c in self.colours], "period": self.period, "noise": self.noise, "motif": self.motif, "text": self.text}


def value_noise(points: np.ndarray, frequency: float, seed: int = 0) -> np.ndarray:
    """Smooth 3D value noise in [-1, 1] (N,): random values on a lattice of spacing
    1/``frequency`` m, interpolated with smoothstep weights."""
    p = points * frequency
    base = np.floor(p).astype(np.int64)
    t = p - base
    w = t * t * (3.0 - 2.0 * t)
    out = np.zeros(len(points))
    for corner in range(8):
        offset = np.array([(corner >> k) & 1 for k in range(3)])
        c = base + offset
        h = (c[:, 0] * 73856093) ^ (c[:, 1] * 19349663) ^ (c[:, 2] * 83492791) ^ (seed * 2654435761)
        h = (h ^ (h >> 13)) * 1274126177
        value = ((h ^ (h >> 16)) & 0xFFFF) / 32767.5 - 1.0
        weight = np.prod(np.where(offset == 1, w, 1.0 - w), axis=1)
        out += weight * value
    return out


def _arc(points: np.ndarray) -> np.ndarray:
    return np.arctan2(points[:, 0], points[:, 2]) * _ARC_RADIUS


def _bands(coord: np.ndarray, period: float, width: float) -> np.ndarray:
    """1 inside bands of ``width`` (fraction of the period) repeating every ``period``, soft-edged."""
    phase = np.mod(coord / period, 1.0)
    d = np.abs(phase - 0.5) - 0.5 * width  # < 0 inside
    return np.clip(0.5 - d * period / 0.002, 0.0, 1.0)  # ~2 mm soft edge


@functools.lru_cache(maxsize=8)
def _text_mask(text: str) -> np.ndarray:
    """A white-on-black bitmap (H, W) float of ``text`` inside a frame, drawn with Pillow."""
    from PIL import Image, ImageDraw, ImageFont

    try:
        font = ImageFont.load_default(size=96)
    except TypeError:  # Pillow < 10.1: bitmap font only
        font = ImageFont.load_default()
    probe = ImageDraw.Draw(Image.new("L", (8, 8)))
    lines = text.split("\n") if "\n" in text else text.split(" ") if len(text) > 6 else [text]
    boxes = [probe.textbbox((0, 0), line, font=font) for line in lines]
    width = max(b[2] - b[0] for b in boxes) + 80
    line_h = max(b[3] - b[1] for b in boxes) + 24
    height = line_h * len(lines) + 80
    image = Image.new("L", (width, height), 0)
    draw = ImageDraw.Draw(image)
    draw.rectangle([8, 8, width - 9, height - 9], outline=255, width=10)
    for i, (line, box) in enumerate(zip(lines, boxes)):
        x = (width - (box[2] - box[0])) // 2 - box[0]
        draw.text((x, 40 + i * line_h - box[1]), line, fill=255, font=font, stroke_width=6, stroke_fill=255)
    return np.asarray(image, dtype=np.float64) / 255.0


@functools.lru_cache(maxsize=2)
def _bird_mask() -> tuple[np.ndarray, np.ndarray]:
    """Two (H, W) masks of a pigeon silhouette (body, and the head/neck detail)."""
    from PIL import Image, ImageDraw

    size = 128
    body = Image.new("L", (size, size), 0)
    head = Image.new("L", (size, size), 0)
    d = ImageDraw.Draw(body)
    d.ellipse([28, 52, 92, 88], fill=255)  # body
    d.polygon([(30, 70), (6, 60), (8, 80)], fill=255)  # tail
    d.polygon([(50, 60), (78, 40), (84, 62)], fill=255)  # folded wing
    d.line([(58, 86), (56, 104)], fill=255, width=4)  # legs
    d.line([(70, 86), (72, 104)], fill=255, width=4)
    h = ImageDraw.Draw(head)
    h.ellipse([80, 34, 104, 58], fill=255)  # head
    h.polygon([(102, 44), (116, 48), (102, 52)], fill=255)  # beak
    h.ellipse([82, 54, 96, 70], fill=255)  # neck
    return np.asarray(body, dtype=np.float64) / 255.0, np.asarray(head, dtype=np.float64) / 255.0


def _sample(mask: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Nearest-pixel lookup of ``mask`` at (u, v) ∈ [0, 1)² (v down); 0 outside."""
    h, w = mask.shape
    inside = (u >= 0) & (u < 1) & (v >= 0) & (v < 1)
    out = np.zeros(len(u))
    out[inside] = mask[(v[inside] * h).astype(int), (u[inside] * w).astype(int)]
    return out


def texture(pattern: Pattern, points: np.ndarray, normals: np.ndarray, chest: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
    """Colours (N, 3) of ``pattern`` at rest-pose ``points`` (N, 3) with unit ``normals``.

    ``chest`` (3,) places a text print (its centre; default: the points' upper-front middle)."""
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    base = np.broadcast_to(pattern.colour(0), (n, 3)).copy()
    y = points[:, 1]
    u = _arc(points)
    if pattern.kind == "stripes":
        stripe = _bands(y, pattern.period, 0.5)
        base = base * (1 - stripe[:, None]) + pattern.colour(1) * stripe[:, None]
    elif pattern.kind == "plaid":
        p = pattern.period
        h1, v1 = _bands(y, p, 0.35), _bands(u, p, 0.35)
        h2, v2 = _bands(y + 0.5 * p, p, 0.08), _bands(u + 0.5 * p, p, 0.08)
        wide = np.clip(h1 + v1, 0, 1) * 0.6 + h1 * v1 * 0.25
        base = base * (1 - wide[:, None]) + pattern.colour(1) * wide[:, None]
        thin = np.clip(h2 + v2, 0, 1)
        base = base * (1 - thin[:, None]) + pattern.colour(2) * thin[:, None]
    elif pattern.kind == "print" and pattern.motif == "text":
        mask = _text_mask(pattern.text or "SPLATWEAR")
        if chest is None:
            top = np.percentile(y, 90)
            chest = np.array([0.0, top - 0.16, 0.0])
        width = 0.26  # m across the chest
        height = width * mask.shape[0] / mask.shape[1]
        front = normals[:, 2] > 0.2
        mu = (points[:, 0] - chest[0]) / width + 0.5
        mv = (chest[1] - y) / height + 0.5
        ink = _sample(mask, mu, mv) * front
        base = base * (1 - ink[:, None]) + pattern.colour(1) * ink[:, None]
    elif pattern.kind == "print" and pattern.motif == "birds":
        body, head = _bird_mask()
        tile = pattern.period
        row = np.floor(y / tile)
        shift = np.where(np.mod(row, 2) == 0, 0.0, 0.5)  # brick layout
        tu = np.mod(u / tile + shift, 1.0)
        tv = np.mod(-y / tile, 1.0)
        flip = np.mod(np.floor(u / tile + shift) + row, 3) == 0  # some birds face the other way
        tu = np.where(flip, 1.0 - tu, tu)
        b, h = _sample(body, tu, tv), _sample(head, tu, tv)
        base = base * (1 - b[:, None]) + pattern.colour(1) * b[:, None]
        base = base * (1 - h[:, None]) + pattern.colour(2) * h[:, None]
    elif pattern.kind == "denim":
        twill = 0.5 * _bands(y + u, pattern.period, 0.35)
        fade = 0.5 + 0.5 * value_noise(points * np.array([25.0, 2.0, 25.0]), 1.0, seed + 2)  # streaks along the legs
        weft = np.clip(twill + 0.35 * fade, 0.0, 1.0)
        base = base * (1 - weft[:, None]) + pattern.colour(1) * weft[:, None]
    if pattern.noise > 0:
        coarse = value_noise(points, 12.0, seed)
        fine = value_noise(points, 90.0 if pattern.kind == "fur" else 60.0, seed + 1)
        amount = pattern.noise * (0.6 * coarse + 0.4 * fine)
        base = base * (1.0 + amount[:, None])
    return np.clip(base, 0.0, 1.0)
