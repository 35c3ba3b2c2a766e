"""splatwear.core: the base layer every stage may use — the one :class:`Camera` and exact
mesh geometry (normals, areas, closest points), rotations; Warp interop in
:mod:`splatwear.core.warp` and the kernels' shared Warp functions in :mod:`splatwear.core.kernels`."""

from splatwear.core.camera import CAMERA_MODELS, OPENGL_TO_OPENCV, Camera
from splatwear.core.geometry import closest_points_on_triangles, cross3, triangle_areas, triangle_normals, vertex_normals
from splatwear.core.rotations import (
    angle_between_rotations,
    axis_angle,
    matrix_to_quat,
    quat_to_matrix,
    rot_x,
    rot_y,
    rot_z,
    rotation_between,
    rotvec_to_matrix,
    slerp,
)
from splatwear.core.warp import cuda_available, init_warp, launches_on_torch_stream, on_torch_stream, resolve_device, synchronize, torch_stream, torch_threads, warp_device, warp_view

__all__ = ["Camera", "CAMERA_MODELS", "OPENGL_TO_OPENCV", "closest_points_on_triangles", "cross3", "triangle_normals", "triangle_areas", "vertex_normals", "quat_to_matrix",
           "matrix_to_quat", "axis_angle", "rotvec_to_matrix", "slerp", "rotation_between", "angle_between_rotations", "rot_x", "rot_y", "rot_z",
           "resolve_device", "cuda_available", "warp_device", "synchronize", "init_warp", "torch_stream", "on_torch_stream", "launches_on_torch_stream", "warp_view", "torch_threads"]
