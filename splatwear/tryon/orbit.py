"""The controller of a try-on session's camera: it orbits a target (or stays put) and produces
the :class:`splatwear.core.Camera` each frame is drawn from.

World axes (docs/design.md): Y up, the avatar faces +Z. The eye of an orbit camera at azimuth a,
elevation e and distance d from the target t is

    eye = t + d · (cos e · sin a, sin e, cos e · cos a)

so azimuth 0 looks at the avatar's front (the eye on +Z) and positive azimuths move towards
its left (+X). :meth:`OrbitController.camera` is ``Camera.look_at(eye, t)`` with world +Y up
on screen (OpenCV axes) through a pinhole of vertical field of view ``fov_y_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from splatwear.config import RenderConfig, SessionConfig
from splatwear.core import Camera
from splatwear.errors import SplatwearError

__all__ = ["OrbitController", "CAMERA_MODES"]

_SESSION, _RENDER = SessionConfig(), RenderConfig()  # defaults (config.py holds the values)

CAMERA_MODES = ("orbit", "fixed")


@dataclass
class OrbitController:
    """Orbit/fixed camera controller. Angles in degrees, distances in metres, image size in pixels;
    defaults from :class:`~splatwear.config.SessionConfig` and :class:`~splatwear.config.RenderConfig`.

    ``mode = "orbit"``: :meth:`advance` turns the azimuth by ``degrees_per_second · dt``;
    ``"fixed"``: :meth:`advance` does nothing (the camera stays where it is put).
    """

    width: int = _RENDER.width
    height: int = _RENDER.height
    azimuth_deg: float = _SESSION.camera_azimuth_deg
    elevation_deg: float = _SESSION.camera_elevation_deg
    distance: float = _SESSION.camera_distance
    target: tuple[float, float, float] = _SESSION.camera_target
    fov_y_deg: float = _RENDER.fov_y_deg
    mode: str = _SESSION.camera_mode
    degrees_per_second: float = _SESSION.orbit_degrees_per_second

    def __post_init__(self) -> None:
        if self.mode not in CAMERA_MODES:
            raise SplatwearError(f"camera mode must be one of {', '.join(CAMERA_MODES)}, got {self.mode!r}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise SplatwearError(f"camera image size must be positive, got {self.width}×{self.height}")
        if not self.distance > 0.0:
            raise SplatwearError(f"camera distance must be > 0 m, got {self.distance}")
        if not -89.0 <= self.elevation_deg <= 89.0:
            raise SplatwearError(f"camera elevation must lie in [-89°, 89°] (the view may not be vertical), got {self.elevation_deg}")
        if len(tuple(self.target)) != 3:
            raise SplatwearError(f"camera target must be 3 numbers (x, y, z) in metres, got {self.target!r}")
        self.width, self.height = int(self.width), int(self.height)

    @classmethod
    def from_config(cls, session_config, render_config, width: int | None = None, height: int | None = None) -> "OrbitController":
        """The camera a :class:`~splatwear.config.SessionConfig` describes, at ``width`` × ``height``
        (default: the render config's size)."""
        return cls(
            width=width or render_config.width,
            height=height or render_config.height,
            azimuth_deg=session_config.camera_azimuth_deg,
            elevation_deg=session_config.camera_elevation_deg,
            distance=session_config.camera_distance,
            target=tuple(session_config.camera_target),
            fov_y_deg=render_config.fov_y_deg,
            mode=session_config.camera_mode,
            degrees_per_second=session_config.orbit_degrees_per_second,
        )

    def eye(self) -> torch.Tensor:
        """Camera centre (3,) float32, metres."""
        a, e = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        t = torch.as_tensor(self.target, dtype=torch.float32)
        return t + self.distance * torch.tensor([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])

    def camera(self) -> Camera:
        """The current :class:`~splatwear.core.Camera` (host tensors): at :meth:`eye`, looking at
        the target, ``width`` × ``height`` pixels, vertical field of view ``fov_y_deg``."""
        return Camera.look_at(self.eye(), self.target, self.width, self.height, self.fov_y_deg)

    def advance(self, dt: float) -> None:
        """Move on by ``dt`` seconds (orbit mode turns the azimuth; fixed mode stays)."""
        if self.mode == "orbit":
            self.azimuth_deg = (self.azimuth_deg + self.degrees_per_second * dt) % 360.0
