"""Camera helpers for the rasterizer: OpenCV axes (x right, y down, z forward), as gsplat.

The camera type is :class:`splatwear.core.Camera` (``Camera.rasterizer_args()`` is what
:func:`splatwear.splat.rasterize` takes); these are its float32 functional forms for callers
that hold a bare ``viewmat`` / ``K``, and :class:`CameraModel`, the rasterizer's host-float
kernel arguments (not a camera to construct). ``camera_centre`` is re-exported from core.

A camera is a 4×4 world→camera ``viewmat`` plus either pinhole intrinsics ``K`` (pixels) or,
for an orthographic view, an extent: ``ortho_extent = (half_width, half_height)`` in metres
of the view at the camera plane. Pixel (u, v) is centred at (u + 0.5, v + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from splatwear.core.camera import camera_centre, fov_intrinsics, look_at_viewmat
from splatwear.errors import SplatwearError

__all__ = ["look_at", "intrinsics_from_fov", "camera_centre", "CameraModel", "resolve_camera"]


def look_at(
    eye: Sequence[float] | torch.Tensor,
    target: Sequence[float] | torch.Tensor,
    up: Sequence[float] | torch.Tensor = (0.0, 1.0, 0.0),
) -> torch.Tensor:
    """World→camera 4×4 (float32) of a camera at ``eye`` looking at ``target`` (metres) with
    world ``up`` pointing up on screen: rows of the rotation are x = f×up (right),
    y = f×x (down), z = f (forward); translation −R·eye."""
    return look_at_viewmat(eye, target, up).float()


def intrinsics_from_fov(width: int, height: int, fov_y_deg: float) -> torch.Tensor:
    """3×3 pinhole K (float32, pixels) with square pixels, vertical field of view ``fov_y_deg``
    and the principal point at the image centre (W/2, H/2)."""
    return fov_intrinsics(width, height, fov_y_deg).float()


@dataclass(frozen=True)
class CameraModel:
    """A camera reduced to what the rasterizer uses (host floats).

    ``rotation`` (3×3 rows) and ``translation`` map world → camera; ``centre`` = −Rᵀt;
    ``forward`` = third row of R (the orthographic SH direction). Projection to pixels:
    perspective (fx·x/z + cx, fy·y/z + cy); orthographic (fx·x + cx, fy·y + cy), fx, fy then in
    pixels per metre.
    """

    rotation: tuple[tuple[float, ...], ...]
    translation: tuple[float, float, float]
    centre: tuple[float, float, float]
    forward: tuple[float, float, float]
    fx: float
    fy: float
    cx: float
    cy: float
    orthographic: bool
    width: int
    height: int


def resolve_camera(
    viewmat: torch.Tensor,
    K: torch.Tensor | None,
    width: int,
    height: int,
    camera: str = "perspective",
    ortho_extent: Sequence[float] | None = None,
) -> CameraModel:
    """Validate a camera and reduce it to a :class:`CameraModel`.

    Orthographic with ``ortho_extent = (hw, hh)``: fx = W / (2 hw), fy = H / (2 hh), principal
    point at the image centre, ``K`` ignored; without an extent, ``K`` is read as pixels per
    metre (gsplat's ``"ortho"`` model). Raises :class:`SplatwearError` on bad input.
    """
    if camera not in ("perspective", "orthographic"):
        raise SplatwearError(f"camera must be 'perspective' or 'orthographic', got {camera!r}")
    if int(width) <= 0 or int(height) <= 0:
        raise SplatwearError(f"image size must be positive, got {width}×{height}")
    view = torch.as_tensor(viewmat).detach().to("cpu", torch.float64)
    if tuple(view.shape) != (4, 4):
        raise SplatwearError(f"viewmat must be 4×4 (world→camera), got {tuple(view.shape)}")
    if not bool(torch.isfinite(view).all()):
        raise SplatwearError("viewmat has non-finite entries")
    rot = view[:3, :3]
    trans = view[:3, 3]
    centre = -(rot.T @ trans)
    orthographic = camera == "orthographic"
    if orthographic and ortho_extent is not None:
        extent = [float(e) for e in ortho_extent]
        if len(extent) != 2 or min(extent) <= 0.0:
            raise SplatwearError(f"ortho_extent must be (half_width, half_height) > 0 in metres, got {ortho_extent!r}")
        fx, fy = width / (2.0 * extent[0]), height / (2.0 * extent[1])
        cx, cy = width / 2.0, height / 2.0
    else:
        if K is None:
            raise SplatwearError("K (3×3 intrinsics in pixels) is required" + (" without ortho_extent" if orthographic else ""))
        k = torch.as_tensor(K).detach().to("cpu", torch.float64)
        if tuple(k.shape) != (3, 3):
            raise SplatwearError(f"K must be 3×3, got {tuple(k.shape)}")
        fx, fy, cx, cy = float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2])
        if not (fx > 0.0 and fy > 0.0):
            raise SplatwearError(f"K must have positive focal lengths, got fx={fx}, fy={fy}")
    return CameraModel(
        rotation=tuple(tuple(float(v) for v in row) for row in rot),
        translation=tuple(float(v) for v in trans),
        centre=tuple(float(v) for v in centre),
        forward=tuple(float(v) for v in rot[2]),
        fx=fx,
        fy=fy,
        cx=cx,
        cy=cy,
        orthographic=orthographic,
        width=int(width),
        height=int(height),
    )
