"""One camera type: pinhole (optionally with OpenCV distortion) or orthographic.

Conventions (``docs/capture.md``): world→camera 4×4 ``viewmat`` in the OpenCV axes (x right,
y down, z forward); intrinsics ``K`` (3×3) in pixels, pixel (u, v) centred at (u + 0.5, v + 0.5);
for an orthographic camera ``K`` holds pixels per metre (u = fx·x + cx). Distortion is OpenCV's
``k1 k2 p1 p2 k3`` on normalised coordinates (x/z, y/z):

    r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
    x_d = x·radial + 2 p1 x y + p2 (r² + 2x²),  y_d = y·radial + p1 (r² + 2y²) + 2 p2 x y
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import torch

from splatwear.errors import SplatwearError

__all__ = ["Camera", "CAMERA_MODELS", "OPENGL_TO_OPENCV", "look_at_viewmat", "fov_intrinsics", "camera_centre"]

CAMERA_MODELS = ("pinhole", "orthographic")

OPENGL_TO_OPENCV = torch.diag(torch.tensor([1.0, -1.0, -1.0, 1.0], dtype=torch.float64))
"""Flips OpenGL camera axes (x right, y up, z backward) into OpenCV ones: c2w_cv = c2w_gl · this."""


def _matrix(name: str, value, shape: tuple[int, ...]) -> torch.Tensor:
    t = torch.as_tensor(value, dtype=torch.float64) if not isinstance(value, torch.Tensor) else value.detach()
    if tuple(t.shape) != shape:
        raise SplatwearError(f"Camera.{name} must have shape {shape}, got {tuple(t.shape)}")
    t = t.to("cpu", torch.float64)
    if not bool(torch.isfinite(t).all()):
        raise SplatwearError(f"Camera.{name} has non-finite entries")
    return t


def look_at_viewmat(eye, target, up=(0.0, 1.0, 0.0), roll_deg: float = 0.0) -> torch.Tensor:
    """World→camera 4×4 (float64, OpenCV axes) of a camera at ``eye`` looking at ``target``
    (metres) with world ``up`` up on screen: rotation rows x = f×up (right), y = f×x (down),
    z = f (forward), then rolled by ``roll_deg`` about z (clockwise on screen for positive
    values); translation −R·eye."""
    eye_t = torch.as_tensor(eye, dtype=torch.float64)
    forward = torch.as_tensor(target, dtype=torch.float64) - eye_t
    if float(forward.norm()) == 0.0:
        raise SplatwearError("look_at: eye and target coincide")
    z = forward / forward.norm()
    x = torch.linalg.cross(z, torch.as_tensor(up, dtype=torch.float64))
    if float(x.norm()) < 1e-9:
        raise SplatwearError("look_at: the view direction is parallel to 'up'")
    x = x / x.norm()
    y = torch.linalg.cross(z, x)
    if roll_deg:
        a = math.radians(roll_deg)
        x, y = math.cos(a) * x + math.sin(a) * y, -math.sin(a) * x + math.cos(a) * y
    view = torch.eye(4, dtype=torch.float64)
    view[:3, :3] = torch.stack([x, y, z])
    view[:3, 3] = -view[:3, :3] @ eye_t
    return view


def fov_intrinsics(width: int, height: int, fov_y_deg: float) -> torch.Tensor:
    """3×3 pinhole K (float64, pixels) with square pixels, vertical field of view ``fov_y_deg``
    and the principal point at the image centre (W/2, H/2)."""
    if not 0.0 < fov_y_deg < 180.0:
        raise SplatwearError(f"fov_y_deg must be in (0, 180), got {fov_y_deg}")
    f = 0.5 * height / math.tan(math.radians(fov_y_deg) / 2.0)
    return _pinhole_k(f, f, width / 2.0, height / 2.0)


def camera_centre(viewmat: torch.Tensor) -> torch.Tensor:
    """World position (3,) of the camera of a world→camera ``viewmat`` (4, 4): c = −Rᵀt, on the
    same device and dtype."""
    return -(viewmat[:3, :3].transpose(0, 1) @ viewmat[:3, 3])


@dataclass(frozen=True, eq=False)
class Camera:
    """A camera of ``width``×``height`` pixels.

    ``viewmat`` (4, 4) and ``K`` (3, 3) are float32 tensors on :attr:`device`; ``distortion``
    (5,) = (k1, k2, p1, p2, k3) or ``None`` (pinhole only). Construct with :meth:`look_at`,
    :meth:`from_colmap`, :meth:`from_opengl` (transforms.json) or directly; :meth:`to` moves it.
    """

    viewmat: torch.Tensor
    K: torch.Tensor
    width: int
    height: int
    model: str = "pinhole"
    distortion: torch.Tensor | None = None

    def __post_init__(self) -> None:
        if self.model not in CAMERA_MODELS:
            raise SplatwearError(f"Camera.model must be one of {CAMERA_MODELS}, got {self.model!r}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise SplatwearError(f"Camera size must be positive, got {self.width}×{self.height}")
        device = self.viewmat.device if isinstance(self.viewmat, torch.Tensor) else torch.device("cpu")
        view = _matrix("viewmat", self.viewmat, (4, 4))
        k = _matrix("K", self.K, (3, 3))
        if not (k[0, 0] > 0 and k[1, 1] > 0):
            raise SplatwearError(f"Camera.K must have positive focal lengths, got fx={float(k[0, 0])}, fy={float(k[1, 1])}")
        rot = view[:3, :3]
        if float((rot @ rot.T - torch.eye(3, dtype=torch.float64)).abs().max()) > 1e-4 or float(torch.linalg.det(rot)) <= 0:
            raise SplatwearError("Camera.viewmat's 3×3 block must be a rotation (orthonormal, det +1)")
        dist = None
        if self.distortion is not None:
            if self.model != "pinhole":
                raise SplatwearError("Camera.distortion applies to pinhole cameras only")
            d = torch.as_tensor(self.distortion, dtype=torch.float64).detach().reshape(-1)
            if d.numel() == 4:
                d = torch.cat([d, torch.zeros(1, dtype=torch.float64)])
            if d.numel() != 5:
                raise SplatwearError(f"Camera.distortion must be (k1, k2, p1, p2[, k3]), got {d.numel()} values")
            dist = d.to(device, torch.float32)
        object.__setattr__(self, "viewmat", view.to(device, torch.float32))
        object.__setattr__(self, "K", k.to(device, torch.float32))
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        object.__setattr__(self, "distortion", dist)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def look_at(
        cls,
        eye: Sequence[float],
        target: Sequence[float],
        width: int,
        height: int,
        fov_y_deg: float = 40.0,
        up: Sequence[float] = (0.0, 1.0, 0.0),
        roll_deg: float = 0.0,
        ortho_half_height: float | None = None,
    ) -> "Camera":
        """A camera at ``eye`` looking at ``target`` (metres), world ``up`` up on screen, rolled by
        ``roll_deg`` about its view axis (clockwise on screen for positive values). Pinhole with
        vertical field of view ``fov_y_deg`` and the principal point at the image centre, or,
        with ``ortho_half_height`` (m), orthographic with square pixels."""
        view = look_at_viewmat(eye, target, up, roll_deg)
        if ortho_half_height is not None:
            if ortho_half_height <= 0:
                raise SplatwearError(f"ortho_half_height must be > 0 m, got {ortho_half_height}")
            f = 0.5 * height / ortho_half_height
            return cls(view, _pinhole_k(f, f, width / 2.0, height / 2.0), width, height, "orthographic")
        return cls(view, fov_intrinsics(width, height, fov_y_deg), width, height)

    @classmethod
    def from_colmap(
        cls,
        qvec: Sequence[float],
        tvec: Sequence[float],
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        distortion: Sequence[float] | None = None,
    ) -> "Camera":
        """COLMAP's image pose: ``qvec`` (w, x, y, z) and ``tvec`` map world → camera (COLMAP's
        camera axes are OpenCV's); intrinsics in pixels with COLMAP's pixel-centre convention
        (the same as ours)."""
        q = torch.as_tensor(qvec, dtype=torch.float64)
        if q.shape != (4,) or float(q.norm()) == 0.0:
            raise SplatwearError(f"COLMAP qvec must be 4 non-zero values (w, x, y, z), got {list(q.tolist())}")
        from splatwear.core import quat_to_matrix as quat_to_rotmat

        view = torch.eye(4, dtype=torch.float64)
        view[:3, :3] = quat_to_rotmat(q)
        view[:3, 3] = _matrix("tvec", tvec, (3,))
        return cls(view, _pinhole_k(fx, fy, cx, cy), width, height, distortion=_optional_distortion(distortion))

    @classmethod
    def from_opengl(
        cls,
        camera_to_world: Sequence[Sequence[float]] | torch.Tensor,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        distortion: Sequence[float] | None = None,
    ) -> "Camera":
        """A camera from an OpenGL camera→world 4×4 (x right, y up, z backward, as
        instant-ngp / nerfstudio ``transforms.json`` store it); intrinsics in pixels."""
        c2w = _matrix("camera_to_world", camera_to_world, (4, 4)) @ OPENGL_TO_OPENCV
        view = _rigid_inverse(c2w)
        return cls(view, _pinhole_k(fx, fy, cx, cy), width, height, distortion=_optional_distortion(distortion))

    from_transforms_json = from_opengl

    # ------------------------------------------------------------------ properties
    @property
    def device(self) -> torch.device:
        return self.viewmat.device

    @property
    def orthographic(self) -> bool:
        return self.model == "orthographic"

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def rotation(self) -> torch.Tensor:
        """(3, 3) world→camera rotation (rows: camera x, y, z axes in world coordinates)."""
        return self.viewmat[:3, :3]

    @property
    def centre(self) -> torch.Tensor:
        """(3,) camera position in the world, m: −Rᵀt."""
        return camera_centre(self.viewmat)

    @property
    def camera_to_world(self) -> torch.Tensor:
        """(4, 4) OpenCV camera→world (the inverse of ``viewmat``)."""
        return _rigid_inverse(self.viewmat.double()).to(self.viewmat)

    @property
    def fov_y_deg(self) -> float:
        """Vertical field of view of a pinhole camera, degrees."""
        return math.degrees(2.0 * math.atan(0.5 * self.height / self.fy))

    # ------------------------------------------------------------------ derived cameras
    def to(self, device: str | torch.device) -> "Camera":
        return Camera(self.viewmat.to(device), self.K.to(device), self.width, self.height, self.model,
                      None if self.distortion is None else self.distortion.to(device))  # fmt: skip

    def scaled(self, factor: float) -> "Camera":
        """The same camera for an image resized by ``factor`` (width, height rounded): pixel
        coordinates scale by the exact ratio of the new to the old size along each axis."""
        if not factor > 0:
            raise SplatwearError(f"scale factor must be > 0, got {factor}")
        w, h = max(1, round(self.width * factor)), max(1, round(self.height * factor))
        k = self.K.clone()
        k[0] *= w / self.width
        k[1] *= h / self.height
        return replace(self, K=k, width=w, height=h)

    def undistorted(self) -> "Camera":
        """The same pose and K without distortion (for images undistorted onto this K)."""
        return replace(self, distortion=None)

    def rasterizer_args(self) -> dict:
        """Keyword arguments of :func:`splatwear.splat.rasterize` (viewmat, K, width, height,
        camera). Raises for a distorted camera: undistort its image first."""
        if self.distortion is not None and bool(self.distortion.ne(0).any()):
            raise SplatwearError("the rasterizer draws undistorted pinhole views: undistort the image first (Camera.undistorted)")
        camera = "orthographic" if self.orthographic else "perspective"
        return {"viewmat": self.viewmat, "K": self.K, "width": self.width, "height": self.height, "camera": camera}

    # ------------------------------------------------------------------ projection
    def world_to_camera(self, points: torch.Tensor) -> torch.Tensor:
        """(N, 3) world points → camera coordinates (N, 3), m."""
        view = self.viewmat.to(points.device, points.dtype)
        return points @ view[:3, :3].T + view[:3, 3]

    def project(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Pixel coordinates (N, 2) of world points (N, 3) with distortion applied, and camera z
        (N,) (points with z ≤ 0 get meaningless pixels; test z)."""
        p = self.world_to_camera(points)
        z = p[:, 2]
        xy = p[:, :2] if self.orthographic else p[:, :2] / torch.where(z.abs() > 1e-12, z, torch.full_like(z, 1e-12))[:, None]
        if self.distortion is not None:
            xy = self.distort(xy)
        k = self.K.to(points.device, points.dtype)
        return torch.stack([k[0, 0] * xy[:, 0] + k[0, 2], k[1, 1] * xy[:, 1] + k[1, 2]], -1), z

    def distort(self, xy: torch.Tensor) -> torch.Tensor:
        """Apply the OpenCV distortion to normalised coordinates (N, 2) (module docstring)."""
        if self.distortion is None:
            return xy
        k1, k2, p1, p2, k3 = (float(v) for v in self.distortion)
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return torch.stack([xd, yd], -1)

    def pixel_rays(self) -> torch.Tensor:
        """Normalised coordinates (H, W, 2) of every pixel centre of the undistorted image."""
        rows, cols = torch.meshgrid(torch.arange(self.height, dtype=torch.float64),
                                    torch.arange(self.width, dtype=torch.float64), indexing="ij")  # fmt: skip
        k = self.K.double().cpu()
        return torch.stack([(cols + 0.5 - k[0, 2]) / k[0, 0], (rows + 0.5 - k[1, 2]) / k[1, 1]], -1)

    def undistort_map(self) -> torch.Tensor:
        """Where each pixel centre of the undistorted image (same K and size) lies in the distorted
        one: (H, W, 2) continuous pixel coordinates (x, y), for resampling with
        :func:`torch.nn.functional.grid_sample`."""
        xy = self.pixel_rays().reshape(-1, 2)
        k = self.K.double().cpu()
        xy = self.distort(xy) if self.distortion is not None else xy
        return torch.stack([xy[:, 0] * k[0, 0] + k[0, 2], xy[:, 1] * k[1, 1] + k[1, 2]], -1).reshape(self.height, self.width, 2)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """JSON-ready dict (lists of floats); :meth:`from_dict` inverts it."""
        out = {"model": self.model, "width": self.width, "height": self.height,
               "viewmat": self.viewmat.double().cpu().tolist(), "K": self.K.double().cpu().tolist()}  # fmt: skip
        if self.distortion is not None:
            out["distortion"] = self.distortion.double().cpu().tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "Camera":
        """A camera from :meth:`to_dict`'s dict; :class:`SplatwearError` on missing or bad fields."""
        try:
            return cls(torch.tensor(data["viewmat"], dtype=torch.float64), torch.tensor(data["K"], dtype=torch.float64),
                       int(data["width"]), int(data["height"]), data.get("model", "pinhole"), data.get("distortion"))  # fmt: skip
        except (KeyError, TypeError, ValueError) as exc:
            raise SplatwearError(f"bad camera record ({type(exc).__name__}: {exc})") from None

    def __repr__(self) -> str:
        extra = "" if self.distortion is None else f", distortion={[round(float(v), 5) for v in self.distortion]}"
        return (f"Camera({self.model}, {self.width}×{self.height}, fx={self.fx:.2f}, fy={self.fy:.2f}, "
                f"cx={self.cx:.2f}, cy={self.cy:.2f}, centre={[round(float(v), 4) for v in self.centre]}{extra})")  # fmt: skip


def _pinhole_k(fx: float, fy: float, cx: float, cy: float) -> torch.Tensor:
    return torch.tensor([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)


def _optional_distortion(values) -> torch.Tensor | None:
    if values is None:
        return None
    d = torch.as_tensor(values, dtype=torch.float64).reshape(-1)
    return None if bool(d.eq(0).all()) else d


def _rigid_inverse(m: torch.Tensor) -> torch.Tensor:
    out = torch.eye(4, dtype=m.dtype, device=m.device)
    out[:3, :3] = m[:3, :3].T
    out[:3, 3] = -m[:3, :3].T @ m[:3, 3]
    return out
