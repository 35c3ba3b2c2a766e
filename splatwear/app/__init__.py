"""splatwear.app: the interactive viewer (``splatwear view``) on viser. See docs/viewer.md."""

from splatwear.app.settings import ViewerSettings
from splatwear.app.viewer import Viewer, camera_from_viser

__all__ = ["Viewer", "ViewerSettings", "camera_from_viser"]
