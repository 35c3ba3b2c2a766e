"""splatwear.layers: screen-space layer resolution (paper §3.1, Algorithm 1).

Virtual camera rig, exact k-layer triangle rasterizer (Warp), Algorithm 1 over all views,
history filter and the ablation methods; see docs/layers.md.
"""

from splatwear.layers.kbuffer import STRATEGIES, KLayerRasterizer, decode_keys
from splatwear.layers.resolver import METHODS, LayerResolver, gaussian_triangle_index, triangle_layers
from splatwear.layers.rig import LAYOUTS, UserCamera, Views, VirtualCameraRig, rig_rotations

__all__ = [
    "VirtualCameraRig",
    "UserCamera",
    "Views",
    "rig_rotations",
    "LAYOUTS",
    "KLayerRasterizer",
    "decode_keys",
    "STRATEGIES",
    "LayerResolver",
    "METHODS",
    "triangle_layers",
    "gaussian_triangle_index",
]
