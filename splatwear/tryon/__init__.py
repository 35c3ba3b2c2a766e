"""splatwear.tryon: the try-on session (per-frame orchestration, stage timings) on a
:class:`LayeredScene`, its camera controller,
motion sequences and video outputs; ``splatwear demo``. See docs/tryon.md."""

from splatwear.layers import LayeredScene, ScenePart
from splatwear.tryon.orbit import CAMERA_MODES, OrbitController
from splatwear.tryon.motion import join_clips, session_clip
from splatwear.tryon.session import STAGES, Frame, Session
from splatwear.tryon.video import VideoWriter, contact_sheet, label_image, side_by_side

__all__ = [
    "Session",
    "Frame",
    "STAGES",
    "OrbitController",
    "LayeredScene",
    "ScenePart",
    "CAMERA_MODES",
    "session_clip",
    "join_clips",
    "VideoWriter",
    "contact_sheet",
    "side_by_side",
    "label_image",
]
