"""k-layer triangle rasterizer: per view and pixel, the first k triangles a ray meets.

The output of :meth:`KLayerRasterizer.rasterize` is one tensor ``keys`` (V, k, R, R) int64
holding uint64 bit patterns ``(q << 32) | triangle`` sorted front to back per pixel
(q = round(depth · 2²⁰), depth = camera z in metres); an empty slot is −1 (all bits set).
:func:`decode_keys` turns it into triangle ids (−1 empty) and depths (+inf empty). A pixel's
normal is its triangle's face normal (flat shading), gathered by id where needed, so no normal
map is stored. Coverage and depth are defined exactly in :mod:`splatwear.layers.kernels`.

Two strategies fill the slots (``LayerConfig.raster_strategy``):

- ``"kbuffer"`` (default, measured faster, see docs/layers.md): one pass; each fragment is
  inserted with a chain of 64-bit ``atomic_min`` over the k slots;
- ``"peel"``: k passes of depth peeling with packed keys, pass L keeping the smallest key
  above slot L−1's.

Both give identical keys. On the CPU, Warp runs a launch on one thread; ``threads > 1``
rasterizes disjoint groups of views from that many Python threads at once.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Sequence

import torch

from splatwear.core import init_warp, launches_on_torch_stream, warp_device
from splatwear.errors import SplatwearError
from splatwear.layers.rig import Views

__all__ = ["KLayerRasterizer", "decode_keys", "STRATEGIES"]

STRATEGIES = ("kbuffer", "peel")


def decode_keys(keys: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``keys`` (…) int64 → (triangle ids (…) int64, −1 where empty; depths (…) float32 in
    metres, +inf where empty)."""
    from splatwear.layers.kernels import DEPTH_SCALE, ID_MASK

    empty = keys == -1
    ids = torch.where(empty, torch.full_like(keys, -1), keys & ID_MASK)
    depth = (keys >> 32).to(torch.float64) / DEPTH_SCALE
    depth = torch.where(empty, torch.full_like(depth, float("inf")), depth)
    return ids, depth.to(torch.float32)


class KLayerRasterizer:
    """Rasterizes triangle meshes into k sorted layers for a batch of views.

    Buffers are allocated on first use and reused while the sizes stay the same (no per-frame
    allocation); the returned ``keys`` tensor is overwritten by the next call.
    """

    def __init__(self, layers: int = 5, strategy: str = "kbuffer", near: float = 0.01, threads: int = 1, device: str = "cpu"):
        if int(layers) < 1:
            raise SplatwearError(f"layers.layers must be ≥ 1, got {layers}")
        if strategy not in STRATEGIES:
            raise SplatwearError(f"layers.raster_strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
        if not near > 0.0:
            raise SplatwearError(f"layers.near must be > 0 m, got {near}")
        if int(threads) < 1:
            raise SplatwearError(f"layers.cpu_threads must be ≥ 1, got {threads}")
        from splatwear.layers import kernels

        wp = init_warp()

        self._wp = wp
        self._kernels = kernels
        self.layers = int(layers)
        self.strategy = strategy
        self.near = float(near)
        self.device = device
        self.threads = int(threads) if device == "cpu" else 1
        self._wdev = warp_device(device)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._keys: torch.Tensor | None = None
        self._keys_wp = None
        self._proj_buffers: tuple | None = None
        self._empty_mask = None
        self._empty_ids = None
        self._id_arrays: dict = {}  # view-index tuple → (tensor, Warp array)

    def _buffers(self, views: int, vertices: int, resolution: int):
        shape = (views, self.layers, resolution, resolution)
        if self._keys is None or tuple(self._keys.shape) != shape:
            self._keys = torch.empty(shape, dtype=torch.int64, device=self.device)
            self._keys_wp = self._wp.from_torch(self._keys, dtype=self._wp.uint64)
            self._flat_wp = self._wp.from_torch(self._keys.view(-1), dtype=self._wp.uint64)
            tiles = -(-resolution // self._kernels.TILE_WIDTH)
            self._touched = torch.zeros((views, resolution, tiles), dtype=torch.uint8, device=self.device)
            self._touched_wp = self._wp.from_torch(self._touched)
        if self._proj_buffers is None or self._proj_buffers[0].shape != (views, vertices):
            sx = torch.empty((views, vertices), dtype=torch.int64, device=self.device)
            sy = torch.empty_like(sx)
            sz = torch.empty((views, vertices), dtype=torch.float64, device=self.device)
            wp = self._wp
            self._proj_buffers = (sx, sy, sz, wp.from_torch(sx), wp.from_torch(sy), wp.from_torch(sz, dtype=wp.float64))
        return self._keys, self._proj_buffers[3:]

    @property
    def keys_warp(self):
        """The last :meth:`rasterize` output as a Warp (V, k, R, R) uint64 array (shared memory;
        None before the first call)."""
        return self._keys_wp

    @property
    def touched_warp(self):
        """Warp (V, R, ⌈R / TILE_WIDTH⌉) uint8: 1 for each (view, row, tile of TILE_WIDTH pixels)
        the drawn triangles covered; every pixel outside these tiles is empty (None before the
        first call)."""
        return self._touched_wp if self._keys is not None else None

    @launches_on_torch_stream
    def project(self, vertices: torch.Tensor, views: Views) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per (view, vertex): fixed-point screen x, y (V, N) int64 (256 per pixel) and camera
        depth (V, N) float64, −1 where the vertex is unusable (see the kernels module)."""
        self._buffers(views.count, int(vertices.shape[0]), views.resolution)
        self._project(vertices, views)
        return self._proj_buffers[:3]

    def _project(self, vertices: torch.Tensor, views: Views, view_ids=None, vertex_ids: torch.Tensor | None = None) -> None:
        """Project the vertices ``vertex_ids`` (int32 tensor; default all) into the views
        ``view_ids`` (a Warp int32 array; default all)."""
        wp = self._wp
        ids = self._all_views(views.count) if view_ids is None else view_ids
        sx, sy, sz = self._proj_buffers[3:]
        listed = self._no_ids() if vertex_ids is None else wp.from_torch(vertex_ids)
        wp.launch(
            self._kernels.project_vertices_kernel,
            dim=(ids.shape[0], int(vertices.shape[0]) if vertex_ids is None else int(vertex_ids.shape[0])),
            inputs=[
                wp.from_torch(vertices.contiguous(), dtype=wp.vec3),
                wp.from_torch(views.viewmats.contiguous(), dtype=wp.mat44),
                wp.from_torch(views.proj.contiguous(), dtype=wp.vec4),
                wp.from_torch(views.ortho),
                self.near,
                ids,
                listed,
                sx,
                sy,
                sz,
            ],
            device=self._wdev,
        )

    def _all_views(self, count: int):
        """Warp int32 array 0 … count − 1 (cached)."""
        return self._view_ids(tuple(range(count)))

    def _view_ids(self, ids: tuple[int, ...]):
        """The view indices ``ids`` as a Warp int32 array on the device (cached per tuple)."""
        if ids not in self._id_arrays:
            tensor = torch.tensor(ids, dtype=torch.int32, device=self.device)
            self._id_arrays[ids] = (tensor, self._wp.from_torch(tensor))
        return self._id_arrays[ids][1]

    @launches_on_torch_stream
    def rasterize(
        self,
        vertices: torch.Tensor,
        triangles: torch.Tensor,
        views: Views,
        active: torch.Tensor | None = None,
        split: int = 0,
        redraw: Sequence[int] | None = None,
        triangle_ids: torch.Tensor | None = None,
        vertex_ids: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``vertices`` (N, 3) float32, ``triangles`` (F, 3) int32 (contiguous, on the device),
        ``views`` (V views at R²) → ``keys`` (V, k, R, R) int64 as described in the module.
        Triangle indices must lie in [0, N) (not checked here: that would read the device).

        ``active`` (F,) uint8 bit field: views with index < ``split`` draw only the triangles
        with bit 1 set, the others only those with bit 2 (None: every view draws every triangle). ``redraw``: the indices of the views to clear and draw (default
        all); the other views' keys stay as the previous call left them (on a change of sizes
        every view is drawn). ``triangle_ids`` (int32): draw only these triangles, whose vertices
        are all in ``vertex_ids`` (int32; only those are projected); None: every triangle, every
        vertex (not checked: that would read the device).
        """
        wp = self._wp
        kern = self._kernels
        if triangles.dtype != torch.int32 or triangles.ndim != 2 or triangles.shape[1] != 3:
            raise SplatwearError("KLayerRasterizer.rasterize: triangles must be (F, 3) int32 (convert once, outside the frame loop)")
        n_views, res = views.count, views.resolution
        resized = self._keys is None or tuple(self._keys.shape) != (n_views, self.layers, res, res)
        keys, (sx, sy, sz) = self._buffers(n_views, int(vertices.shape[0]), res)
        if redraw is None or resized:
            keys.fill_(-1)
            self._touched.zero_()
            ids = self._all_views(n_views)
        else:  # only the touched tiles of the listed views hold keys: clear those
            ids = self._view_ids(tuple(int(v) for v in redraw))
            if ids.shape[0]:
                wp.launch(kern.clear_tiles_kernel, dim=(ids.shape[0], res), inputs=[self._keys_wp, self._touched_wp, ids], device=self._wdev)
        if n_views == 0 or triangles.shape[0] == 0 or (triangle_ids is not None and triangle_ids.shape[0] == 0):
            return keys
        self._project(vertices, views, ids, vertex_ids)
        tris_wp = wp.from_torch(triangles)
        listed = self._no_ids() if triangle_ids is None else wp.from_torch(triangle_ids)
        n_tris = int(triangles.shape[0]) if triangle_ids is None else int(triangle_ids.shape[0])
        ortho = wp.from_torch(views.ortho)
        active_wp = self._no_mask() if active is None else wp.from_torch(active, dtype=wp.uint8)
        passes = [-1] if self.strategy == "kbuffer" else list(range(self.layers))

        def launch(view_ids) -> None:
            for layer in passes:
                wp.launch(
                    kern.rasterize_kernel,
                    dim=(view_ids.shape[0], n_tris),
                    inputs=[tris_wp, sx, sy, sz, ortho, view_ids, layer, self._flat_wp, self.layers, res, res, active_wp, int(split), self._touched_wp, listed],
                    device=self._wdev,
                )

        count = ids.shape[0]
        if self._pool is None or count < 2:
            launch(ids)
        else:  # disjoint groups of the listed views, one Python thread each
            groups = min(self.threads, count)
            bounds = [round(g * count / groups) for g in range(groups + 1)]
            futures = [self._pool.submit(launch, ids[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
            for future in futures:
                future.result()
        return keys

    def _no_ids(self):
        """An empty Warp int32 array: every vertex / triangle."""
        if self._empty_ids is None:
            self._empty_ids = self._wp.zeros(0, dtype=self._wp.int32, device=self._wdev)
        return self._empty_ids

    def _no_mask(self):
        if self._empty_mask is None:
            self._empty_mask = self._wp.zeros(0, dtype=self._wp.uint8, device=self._wdev)
        return self._empty_mask

