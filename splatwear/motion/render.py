"""A strip of posed-body pictures for people to look at (``splatwear motion show``).

Each panel is an orthographic view of the skinned mesh drawn with the painter's algorithm
(triangles sorted far→near, PIL polygon fill, grey shaded by the normal's facing ratio):
front view (looking along −Z at the avatar's face) above, side view (from the avatar's
left, looking along −X) below, one column per sampled frame, with the floor line y = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatwear.errors import SplatwearError
from splatwear.outputs import atomic_file

__all__ = ["render_strip", "clip_strip"]

_VIEWS = {
    # name: (screen-right axis, depth axis towards the viewer)
    "front": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "side": (np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])),
}


def _panel(draw, vertices, triangles, normals, right, toward, origin, scale, box) -> None:
    up = np.array([0.0, 1.0, 0.0])
    x0, y0, size = box
    u = (vertices @ right - origin[0]) * scale + x0 + size / 2
    v = y0 + size - 8 - (vertices @ up - origin[1]) * scale
    facing = normals @ toward
    keep = np.nonzero(facing > 0.0)[0]
    depth = (vertices @ toward)[triangles[keep]].mean(axis=1)
    order = keep[np.argsort(depth)]
    shade = (60 + 170 * facing[order]).astype(int)
    for tri, g in zip(triangles[order], shade):
        draw.polygon([(u[i], v[i]) for i in tri], fill=(g, g, int(g * 0.9) + 20))
    floor = y0 + size - 8 - (0.0 - origin[1]) * scale
    draw.line([(x0 + 4, floor), (x0 + size - 4, floor)], fill=(180, 60, 60), width=1)


def render_strip(vertices, triangles, normals, path, frame_labels=None, panel: int = 220) -> Path:
    """Write a PNG strip of ``vertices`` (K,V,3) over ``triangles`` (F,3) with unit ``normals`` (K,F,3).

    Two rows (front, side) × K columns of ``panel``² pixels, all at one scale so that heights
    compare across frames. Returns the path written.
    """
    from PIL import Image, ImageDraw

    vertices = np.asarray(vertices, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    k = len(vertices)
    height = max(float(vertices[..., 1].max()), 1.0) + 0.1
    horizontal = np.abs(vertices[..., [0, 2]] - vertices[:, :1, [0, 2]].mean(axis=1, keepdims=True)).max()
    scale = (panel - 16) / max(height, 2.0 * horizontal + 0.2)
    image = Image.new("RGB", (panel * k, panel * 2), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    for col in range(k):
        for row, (right, toward) in enumerate(_VIEWS.values()):
            centre = vertices[col].mean(axis=0)
            origin = (float(centre @ right), 0.0)
            _panel(draw, vertices[col], triangles, normals[col], right, toward, origin, scale, (col * panel, row * panel, panel))
        if frame_labels is not None:
            draw.text((col * panel + 4, 2), str(frame_labels[col]), fill=(0, 0, 0))
    path = Path(path)
    try:
        with atomic_file(path) as tmp:
            image.save(tmp, format="PNG")
    except OSError as exc:
        raise SplatwearError(f"{path}: cannot write the picture ({exc.strerror or exc})") from None
    return path


def clip_strip(clip, body, path, count: int, fps: float) -> tuple[Path, int]:
    """:func:`render_strip` of ``count`` (≥ 1) evenly spaced frames of ``clip`` resampled to
    ``fps`` Hz, posed on ``body`` (a :class:`splatwear.body.Body`); returns the path and the
    number of frames shown (fewer when the clip is shorter)."""
    clip = clip.resample(fps)
    span = clip.num_frames if clip.loop else max(clip.num_frames - 1, 1)
    index = np.unique(np.linspace(0, span, count, endpoint=clip.loop is False).round().astype(int).clip(0, clip.num_frames - 1))
    rotations, translation = clip.tensors(body.device)
    pose = body.pose(rotations[index], translation[index])
    labels = [f"{clip.name} t={i / clip.fps:.2f}s" for i in index]
    written = render_strip(pose.vertices.cpu().numpy(), body.triangles.cpu().numpy(), pose.triangle_normals.cpu().numpy(), path, labels)
    return written, len(index)
