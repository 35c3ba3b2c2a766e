"""splatwear.app: the interactive viewer (``splatwear view``) on viser. See docs/viewer.md."""

from splatwear.app.settings import ViewerSettings
from splatwear.app.viewer import ViewCamera, Viewer, camera_from_viser

__all__ = ["Viewer", "ViewerSettings", "ViewCamera", "camera_from_viser"]
