"""splatwear.tryon: the try-on session (per-frame orchestration, stage timings), its camera,
motion sequences and video outputs; ``splatwear demo``. See docs/tryon.md."""

from splatwear.tryon.camera import CAMERA_MODES, OrbitCamera
from splatwear.tryon.motion import join_clips, session_clip
from splatwear.tryon.session import STAGES, Frame, Session
from splatwear.tryon.video import VideoWriter, contact_sheet, label_image, side_by_side

__all__ = [
    "Session",
    "Frame",
    "STAGES",
    "OrbitCamera",
    "CAMERA_MODES",
    "session_clip",
    "join_clips",
    "VideoWriter",
    "contact_sheet",
    "side_by_side",
    "label_image",
]
