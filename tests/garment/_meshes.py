"""Small meshes the garment tests build (metres)."""

from __future__ import annotations

import numpy as np


def tube(around: int = 24, along: int = 10, radius: float = 0.15, height: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder about Y from y = 0 to ``height``: vertices (around · along, 3), triangles
    wound outward; a garment-sized surface with two openings."""
    a = np.linspace(0, 2 * np.pi, around, endpoint=False)
    y = np.linspace(0, height, along)
    v = np.stack([np.cos(a)[None].repeat(along, 0), y[:, None].repeat(around, 1), np.sin(a)[None].repeat(along, 0)], axis=-1).reshape(-1, 3)
    v[:, [0, 2]] *= radius
    i = np.arange(along * around).reshape(along, around)
    j = np.roll(i, -1, axis=1)
    p, q, r, s = i[:-1].ravel(), j[:-1].ravel(), j[1:].ravel(), i[1:].ravel()
    return v, np.concatenate([np.stack([p, s, r], 1), np.stack([p, r, q], 1)])
