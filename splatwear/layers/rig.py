"""Virtual cameras of the layer resolution (paper §3.1, §4 and Fig. 13).

All views of one frame are rasterized at the same square resolution R × R and described by
batched tensors (:class:`Views`): a world→camera ``viewmat`` per view (OpenCV axes: x right,
y down, z forward), ``proj = (fx, fy, cx, cy)`` in pixels and an ``ortho`` flag:

    perspective   u = fx · x_c / z_c + cx,   v = fy · y_c / z_c + cy,   depth = z_c
    orthographic  u = fx · x_c + cx,         v = fy · y_c + cy,         depth = z_c

(pixel (u, v) is centred at (u + 0.5, v + 0.5), as in docs/conventions.md).

The virtual cameras are orthographic and framed on the avatar's bounding sphere: the
head-on camera looks along −Z at the avatar (which faces +Z), image right = world +X, image
down = world −Y; every other camera is the head-on one rotated about the sphere's centre.
The user's camera (a :class:`splatwear.core.Camera`, pinhole or orthographic, undistorted) is
appended last; a non-square user image is squeezed into R × R by scaling
fx, cx by R / W and fy, cy by R / H (same frustum, non-square pixels), so visibility is
unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import torch

from splatwear.core import Camera
from splatwear.errors import SplatwearError

__all__ = ["VirtualCameraRig", "Views", "rig_rotations", "user_projection", "LAYOUTS"]

# Fig. 13: angles (radians) of the rotations about Y and X, besides the head-on view.
_ANGLES_D = (math.pi / 8, math.pi / 4, math.pi / 2, 3 * math.pi / 4)
LAYOUTS = ("A", "B", "C", "D", "E", "17")

# World→camera rotation of the head-on camera (rows: camera x, y, z in world coordinates).
_HEAD_ON = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))


def _axis_angle(axis: Sequence[float], angle: float) -> torch.Tensor:
    """3×3 rotation (float64) by ``angle`` radians about the unit ``axis`` (Rodrigues)."""
    a = torch.as_tensor(axis, dtype=torch.float64)
    a = a / a.norm()
    k = torch.tensor([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]], dtype=torch.float64)
    return torch.eye(3, dtype=torch.float64) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _rotate_to(direction: torch.Tensor) -> torch.Tensor:
    """The smallest rotation (float64) taking +Z to the unit ``direction``."""
    z = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    axis = torch.linalg.cross(z, direction)
    s, c = float(axis.norm()), float(direction @ z)
    if s < 1e-12:
        return torch.eye(3, dtype=torch.float64) if c > 0 else _axis_angle((1.0, 0.0, 0.0), math.pi)
    return _axis_angle(axis / s, math.atan2(s, c))


def _orbit_rotations(layout: str) -> list[torch.Tensor]:
    """World rotations Q that carry the head-on camera around the avatar, head-on first."""
    head_on = [torch.eye(3, dtype=torch.float64)]
    if layout.isdigit() and layout != "17":
        count = int(layout)
        if count < 1:
            raise SplatwearError(f"layers.views: a camera count must be ≥ 1, got {layout!r}")
        # Fibonacci sphere through +Z (index 0 is the head-on view).
        golden = math.pi * (3.0 - math.sqrt(5.0))
        out = []
        for i in range(count):
            zc = 1.0 - 2.0 * i / max(count - 1, 1) if count > 1 else 1.0
            r = math.sqrt(max(0.0, 1.0 - zc * zc))
            direction = torch.tensor([r * math.sin(golden * i), r * math.cos(golden * i), zc], dtype=torch.float64)
            out.append(_rotate_to(direction))
        return out
    if layout == "A":
        angles, axes = (math.pi / 2,), ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
    elif layout == "B":
        angles, axes = (math.pi / 4, 3 * math.pi / 4), ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
    elif layout == "C":
        angles, axes = _ANGLES_D, ((0.0, 1.0, 0.0),)
    elif layout in ("D", "17"):
        angles, axes = _ANGLES_D, ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
    elif layout == "E":
        angles, axes = _ANGLES_D, ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (1.0, -1.0, 0.0))
    else:
        raise SplatwearError(f"layers.views: unknown layout {layout!r} (known: {', '.join(LAYOUTS)} or a camera count)")
    return head_on + [_axis_angle(axis, sign * angle) for axis in axes for angle in angles for sign in (1.0, -1.0)]


def rig_rotations(layout: str = "17") -> torch.Tensor:
    """World→camera rotations (V, 3, 3) float64 of a layout's virtual cameras, head-on first.

    ``"17"`` / ``"D"``: head-on plus ±π/8, ±π/4, ±π/2, ±3π/4 about Y and about X (17 views);
    ``"A"``: ±π/2 only (5); ``"B"``: ±π/4, ±3π/4 (9); ``"C"``: D without the X rotations (9);
    ``"E"``: D plus the same angles about the diagonal axes (X ± Y)/√2 (33); any other integer
    string ``"n"``: n cameras on a Fibonacci sphere, the first head-on.
    """
    head_on = torch.tensor(_HEAD_ON, dtype=torch.float64)
    return torch.stack([head_on @ q.T for q in _orbit_rotations(str(layout).strip())])


def user_projection(camera: Camera, resolution: int) -> tuple[torch.Tensor, int]:
    """``(fx, fy, cx, cy)`` (4,) float32 of the user's :class:`~splatwear.core.Camera` rescaled
    to a ``resolution``² image (fx, cx by R / W, fy, cy by R / H), and its ortho flag (0/1)."""
    if camera.distortion is not None:
        raise SplatwearError("layers: the user camera must be undistorted (Camera.undistorted)")
    sx, sy = resolution / float(camera.width), resolution / float(camera.height)
    k = camera.K
    return torch.stack([k[0, 0] * sx, k[1, 1] * sy, k[0, 2] * sx, k[1, 2] * sy]), int(camera.orthographic)


@dataclass
class Views:
    """A batch of V views at ``resolution``²: ``viewmats`` (V, 4, 4) float32 world→camera,
    ``proj`` (V, 4) float32 (fx, fy, cx, cy) in pixels, ``ortho`` (V,) int32 (1 = orthographic).
    ``user_index`` is the index of the user's view (the last one) or −1 when there is none."""

    viewmats: torch.Tensor
    proj: torch.Tensor
    ortho: torch.Tensor
    resolution: int
    user_index: int

    @property
    def count(self) -> int:
        return int(self.viewmats.shape[0])


class VirtualCameraRig:
    """The virtual orthographic cameras (plus the user's view), framed on the avatar each frame.

    ``layout``: see :func:`rig_rotations` (``"17"`` is the paper's); ``None`` or ``"none"`` gives
    no virtual cameras (the single-view ablations). ``margin`` scales the framed half-extent over
    the bounding sphere's radius. Buffers are allocated once; :meth:`views` refills them on the
    device without reading anything back to the host.
    """

    def __init__(self, layout: str | None = "17", resolution: int = 128, margin: float = 1.05, device: str = "cpu"):
        if int(resolution) < 1:
            raise SplatwearError(f"layers: resolution must be ≥ 1, got {resolution}")
        if margin < 1.0:
            raise SplatwearError(f"layers: frame margin must be ≥ 1 (got {margin}); smaller would crop the avatar")
        self.layout = layout
        self.resolution = int(resolution)
        self.margin = float(margin)
        self.device = device
        if layout is None or str(layout).lower() == "none":
            self.rotations = torch.zeros((0, 3, 3), dtype=torch.float32, device=device)
        else:
            self.rotations = rig_rotations(str(layout)).to(device=device, dtype=torch.float32)
        self.num_virtual = int(self.rotations.shape[0])
        n = self.num_virtual + 1
        self._viewmats = torch.zeros((n, 4, 4), dtype=torch.float32, device=device)
        self._viewmats[:, 3, 3] = 1.0
        self._proj = torch.zeros((n, 4), dtype=torch.float32, device=device)
        self._ortho = torch.ones((n,), dtype=torch.int32, device=device)
        # Camera positions relative to the centre, in units of the radius: −2·(forward row of R).
        self._back = -2.0 * self.rotations[:, 2, :]

    def views(self, center: torch.Tensor, radius: torch.Tensor, user: Camera | None = None) -> Views:
        """Views framed on the sphere (``center`` (3,), ``radius`` () in metres), the user's last.

        Each virtual camera sits 2·radius·margin from the centre (so every depth lies in
        [radius·margin, 3·radius·margin]) with a half-extent of radius·margin.
        """
        n = self.num_virtual
        if n:
            half = radius.to(torch.float32) * self.margin
            rot = self.rotations
            eye = center.to(torch.float32)[None, :] + self._back * half
            self._viewmats[:n, :3, :3] = rot
            self._viewmats[:n, :3, 3] = -torch.einsum("vij,vj->vi", rot, eye)
            focal = (self.resolution / 2.0) / half
            self._proj[:n, 0] = focal
            self._proj[:n, 1] = focal
            self._proj[:n, 2:] = self.resolution / 2.0
        if user is None:
            return Views(self._viewmats[:n], self._proj[:n], self._ortho[:n], self.resolution, -1)
        self._viewmats[n].copy_(user.viewmat)
        proj, ortho = user_projection(user, self.resolution)
        self._proj[n].copy_(proj)
        self._ortho[n] = ortho
        return Views(self._viewmats, self._proj, self._ortho, self.resolution, n)
