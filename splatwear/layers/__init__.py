"""splatwear.layers: screen-space layer resolution (paper §3.1, Algorithm 1).

Virtual camera rig, exact k-layer triangle rasterizer (Warp), Algorithm 1 over all views,
history filter and the ablation methods; see docs/layers.md.
"""

from splatwear.layers.kbuffer import STRATEGIES, KLayerRasterizer, decode_keys
from splatwear.layers.levelset import LEVELSET_METHODS, LevelSetProjector, layer_offsets
from splatwear.layers.resolver import DRAW_ALL_METHODS, METHODS, LayerResolver, edge_neighbours, gaussian_triangle_index, triangle_layers
from splatwear.layers.scene import LayeredScene, ScenePart
from splatwear.layers.rig import LAYOUTS, Views, VirtualCameraRig, rig_rotations, user_projection

__all__ = [
    "LayeredScene",
    "ScenePart",
    "VirtualCameraRig",
    "user_projection",
    "Views",
    "rig_rotations",
    "LAYOUTS",
    "KLayerRasterizer",
    "decode_keys",
    "STRATEGIES",
    "LayerResolver",
    "METHODS",
    "DRAW_ALL_METHODS",
    "edge_neighbours",
    "triangle_layers",
    "gaussian_triangle_index",
    "LevelSetProjector",
    "LEVELSET_METHODS",
    "layer_offsets",
]
