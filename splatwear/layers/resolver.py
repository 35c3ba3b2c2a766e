"""Screen-space layer resolution (paper §3.1, Algorithm 1 as docs/design.md reads it).

Per frame: rasterize the scene (body + garments, one triangle list, layer per triangle) into
k layers from every view, run Algorithm 1 over all views for k − 1 iterations, read the
visible triangles off the user view's processed top-id map, OR the last m frames (history
filter) and the always-visible triangles, and hand out a triangle mask and a Gaussian mask.
Everything stays on the device: no host read-back in :meth:`LayerResolver.resolve`.

Methods (``LayerConfig.method``, the paper's ablation of Fig. 10):

- ``naive``: every triangle (and so every Gaussian) is visible;
- ``single_view_visible``: the user view's raw top ids, no Algorithm 1;
- ``single_view_processed``: Algorithm 1 with only the user view;
- ``ours_paper``: Algorithm 1 over the virtual rig plus the user view (docs/design.md's reading);
- ``ours``: ``ours_paper`` with the extensions of :class:`~splatwear.config.LayerConfig`
  (chosen by measurement, docs/layers.md): ``fall_through_bad`` (a user-view pixel whose processed
  top is still in ``bad`` — nothing of a higher layer behind it, e.g. a protrusion outside the
  outer garment's silhouette — shows the first triangle behind it that is not in ``bad``),
  ``history_drops_bad`` (the history filter does not keep a triangle that is in ``bad`` now),
  ``bad_hold`` (a triangle stays in ``bad`` for that many frames after it was last marked) and
  ``grow_visible`` (rings of same-layer, non-bad edge neighbours of visible triangles shown too),
  ``flood_rings`` (``bad`` spreads over rings of same-layer edge neighbours lying in front of an
  outer layer in the user view, less than ``flood_reach`` before it: a protrusion's top farther
  out than ε_d), ``bad_ring`` (then every same-layer edge neighbour of a bad triangle counts as
  bad too, that many rings: a drawn triangle's Gaussians reach over its hidden neighbour),
  and two savings of the rig's cost: ``rig_proximity`` (the virtual views draw only the garments
  and the body triangles near them) and ``rig_refresh`` (the virtual views are redrawn in turn,
  the others keep their last keys; Algorithm 1 still runs over every view each frame);
- ``levelset_inside`` / ``levelset_exact``: the paper's Fig. 8 baselines; they move vertices
  (:class:`~splatwear.layers.levelset.LevelSetProjector`) and draw everything, so the resolver
  treats them as ``naive``.

The history filter and the always-visible set apply to all but ``naive`` and the level-set
baselines, so the ablation methods differ only in the views and in Algorithm 1.
"""

from __future__ import annotations

import time
from typing import Sequence

import torch

from splatwear.config import LayerConfig
from splatwear.core import Camera, launches_on_torch_stream, synchronize, warp_device
from splatwear.errors import SplatwearError
from splatwear.layers.kbuffer import KLayerRasterizer, decode_keys
from splatwear.layers.levelset import LEVELSET_METHODS
from splatwear.layers.rig import VirtualCameraRig

__all__ = ["LayerResolver", "METHODS", "DRAW_ALL_METHODS", "triangle_layers", "gaussian_triangle_index", "edge_neighbours"]

METHODS = ("naive", "single_view_visible", "single_view_processed", "ours_paper", "ours") + tuple(LEVELSET_METHODS)
DRAW_ALL_METHODS = ("naive",) + tuple(LEVELSET_METHODS)
"""Methods that draw every Gaussian (no layer resolution)."""
RIG_METHODS = ("ours_paper", "ours")
PROXIMITY_GRID = 64  # cells per axis of the grid of LayerConfig.rig_proximity (64 × 8 cm ≈ 5 m)


def edge_neighbours(triangles) -> torch.Tensor:
    """(F, 3) int32: for each edge (v0v1, v1v2, v2v0) of each triangle another triangle sharing
    it (−1 on a boundary; on an edge of more than two triangles, one of them)."""
    import numpy as np

    tris = np.asarray(torch.as_tensor(triangles).cpu(), dtype=np.int64).reshape(-1, 3)
    edges = np.stack([tris, np.roll(tris, -1, axis=1)], axis=-1).reshape(-1, 2)  # edge j of t at 3t + j
    edges.sort(axis=1)
    key = edges[:, 0] * (int(tris.max(initial=0)) + 1) + edges[:, 1]
    order = np.argsort(key, kind="stable")
    out = np.full(len(key), -1, dtype=np.int64)
    same = key[order[1:]] == key[order[:-1]]
    a, b = order[:-1][same], order[1:][same]
    out[a] = b // 3
    out[b] = a // 3
    return torch.from_numpy(out.reshape(-1, 3).astype(np.int32))


def triangle_layers(counts: Sequence[int], device: str = "cpu") -> torch.Tensor:
    """Layer of every scene triangle (Ft,) int32 from per-layer triangle counts
    ``[body, innermost garment, …, outermost]``: 0 for the body, 1, 2, … outwards."""
    return torch.repeat_interleave(torch.arange(len(counts), dtype=torch.int32), torch.as_tensor(list(counts), dtype=torch.int64)).to(device)


def gaussian_triangle_index(bindings: Sequence[torch.Tensor], counts: Sequence[int]) -> torch.Tensor:
    """Scene triangle of every Gaussian (N,) int64: ``bindings[g]`` is part g's per-Gaussian
    local triangle index (``Binding.triangle``), ``counts[g]`` its triangle count; parts in
    scene order (body first, then garments inner → outer). Local index + the part's offset."""
    if len(bindings) != len(counts):
        raise SplatwearError(f"gaussian_triangle_index: {len(bindings)} bindings but {len(counts)} triangle counts")
    offsets = [0]
    for c in counts[:-1]:
        offsets.append(offsets[-1] + int(c))
    return torch.cat([b.to(torch.int64) + off for b, off in zip(bindings, offsets)]) if bindings else torch.zeros(0, dtype=torch.int64)


def _check_config(cfg: LayerConfig, method: str) -> None:
    if method not in METHODS:
        raise SplatwearError(f"layers.method must be one of {', '.join(METHODS)}, got {method!r}")
    if cfg.layers < 2:
        raise SplatwearError(f"layers.layers must be ≥ 2 for Algorithm 1, got {cfg.layers}")
    if cfg.history < 1:
        raise SplatwearError(f"layers.history must be ≥ 1 frame, got {cfg.history}")
    if not cfg.depth_tolerance > 0.0 or not 0.0 <= cfg.normal_angle_deg <= 180.0:
        raise SplatwearError(f"layers: depth_tolerance must be > 0 m and normal_angle_deg in [0, 180], got {cfg.depth_tolerance}, {cfg.normal_angle_deg}")
    if min(cfg.bad_hold, cfg.grow_visible, cfg.flood_rings, cfg.bad_ring) < 0:
        raise SplatwearError("layers.bad_hold, grow_visible, flood_rings and bad_ring must be ≥ 0, got "
                             f"{cfg.bad_hold}, {cfg.grow_visible}, {cfg.flood_rings}, {cfg.bad_ring}")
    if not cfg.flood_reach > 0.0:
        raise SplatwearError(f"layers.flood_reach must be > 0 m, got {cfg.flood_reach}")
    if not cfg.rig_proximity >= 0.0 or cfg.rig_refresh < 1:
        raise SplatwearError(f"layers.rig_proximity must be ≥ 0 m and layers.rig_refresh ≥ 1 frame, got {cfg.rig_proximity}, {cfg.rig_refresh}")


class LayerResolver:
    """Visible-triangle and Gaussian masks for one scene (fixed triangles and layers).

    ``triangles`` (Ft, 3) int, ``triangle_layer`` (Ft,) int (0 body, 1 innermost garment, …),
    ``always_visible`` (Ft,) bool, or a shorter prefix mask (the body's) padded with False;
    ``gaussian_triangle`` (N,) int64 scene triangle per Gaussian (:func:`gaussian_triangle_index`).
    Returned masks are internal buffers, overwritten by the next call.
    """

    def __init__(
        self,
        triangles: torch.Tensor,
        triangle_layer: torch.Tensor,
        always_visible: torch.Tensor | None = None,
        gaussian_triangle: torch.Tensor | None = None,
        config: LayerConfig | None = None,
        device: str = "cpu",
        method: str | None = None,
        resolution: int | None = None,
        layout: str | None = None,
    ):
        from splatwear.device import init_warp
        from splatwear.layers import kernels as resolver_kernels

        wp = init_warp()

        self.config = config or LayerConfig()
        cfg = self.config
        self.method = method or cfg.method
        _check_config(cfg, self.method)
        self.device = device
        self._wp = wp
        self._kern = resolver_kernels
        self._wdev = warp_device(device)
        tris = self._set_scene(triangles, triangle_layer, always_visible, gaussian_triangle)
        self.resolution = int(resolution or (cfg.resolution_cpu if device == "cpu" else cfg.resolution_paper))
        rig_layout = (layout or (cfg.views_ours if self.method == "ours" else cfg.views)) if self.method in RIG_METHODS else None
        extended = self.method == "ours"
        self.fall_through = extended and cfg.fall_through_bad
        self.history_drops_bad = extended and cfg.history_drops_bad
        self.bad_hold = int(cfg.bad_hold) if extended else 0
        self.grow_rings = int(cfg.grow_visible) if extended else 0
        self.flood_rings = int(cfg.flood_rings) if extended else 0
        self.bad_rings = int(cfg.bad_ring) if extended else 0
        self.skip_always = extended and cfg.skip_always_visible and bool(self.always_visible.any())
        self.rig = VirtualCameraRig(rig_layout, self.resolution, cfg.frame_margin, device)
        has_rig = extended and self.rig.num_virtual > 0
        self.rig_cell = float(cfg.rig_proximity) if has_rig else 0.0
        self.rig_refresh = int(cfg.rig_refresh) if has_rig else 1
        self.rasterizer = KLayerRasterizer(cfg.layers, cfg.raster_strategy, cfg.near, cfg.cpu_threads, device)
        self._eps_q = int(round(cfg.depth_tolerance * float(1 << 20)))
        self._allocate(tris)
        self._frame = 0
        self._launches: dict = {}  # recorded launches (see _launch)
        self._launches_keys = None
        self.keys: torch.Tensor | None = None  # last frame's processed maps (V, k, R, R)
        self._shown_bad = None  # the Warp array of bad_iter entries the visibility stages read last frame
        self.views = None
        self.timings = {"rasterize": 0.0, "resolve": 0.0, "total": 0.0}

    def _set_scene(self, triangles, triangle_layer, always_visible, gaussian_triangle) -> torch.Tensor:
        """Check the scene arrays and keep them on the device; returns the triangles as given."""
        device = self.device
        tris = torch.as_tensor(triangles)
        if tris.ndim != 2 or tris.shape[1] != 3:
            raise SplatwearError(f"LayerResolver: triangles must be (F, 3), got {tuple(tris.shape)}")
        self.num_triangles = int(tris.shape[0])
        layer = torch.as_tensor(triangle_layer)
        if tuple(layer.shape) != (self.num_triangles,):
            raise SplatwearError(f"LayerResolver: triangle_layer must be ({self.num_triangles},), got {tuple(layer.shape)}")
        if self.num_triangles and int(layer.min()) < 0:
            raise SplatwearError("LayerResolver: triangle_layer must be ≥ 0 (0 = body, 1 = innermost garment, …)")
        if self.num_triangles and int(tris.min()) < 0:
            raise SplatwearError("LayerResolver: triangles has negative vertex indices")
        self._vertices_needed = int(tris.max()) + 1 if self.num_triangles else 0
        self.triangles = tris.to(device=device, dtype=torch.int32).contiguous()
        self.triangle_layer = layer.to(device=device, dtype=torch.int32).contiguous()
        self.always_visible = torch.zeros(self.num_triangles, dtype=torch.bool, device=device)
        if always_visible is not None:
            av = torch.as_tensor(always_visible).to(device=device, dtype=torch.bool)
            if av.ndim != 1 or av.shape[0] > self.num_triangles:
                raise SplatwearError(f"LayerResolver: always_visible must be (≤{self.num_triangles},) bool, got {tuple(av.shape)}")
            self.always_visible[: av.shape[0]] = av
        self.gaussian_triangle = None
        if gaussian_triangle is not None:
            gt = torch.as_tensor(gaussian_triangle).to(device=device, dtype=torch.int64)
            if gt.numel() and (int(gt.min()) < 0 or int(gt.max()) >= self.num_triangles):
                raise SplatwearError(f"LayerResolver: gaussian_triangle indices must lie in [0, {self.num_triangles})")
            self.gaussian_triangle = gt
        return tris

    def _allocate(self, tris: torch.Tensor) -> None:
        """The per-frame buffers (device tensors and their Warp views), allocated once."""
        wp, cfg, device = self._wp, self.config, self.device
        self._normals = torch.zeros((self.num_triangles, 3), dtype=torch.float32, device=device)
        self._bad_iter = torch.full((self.num_triangles,), cfg.layers, dtype=torch.int32, device=device)
        self._now = torch.zeros(self.num_triangles, dtype=torch.uint8, device=device)
        self._hold = torch.zeros(self.num_triangles, dtype=torch.int32, device=device)  # frames left in `bad`
        self._bad_shown = torch.zeros(self.num_triangles, dtype=torch.int32, device=device)
        self._neighbours = edge_neighbours(tris).to(device) if self.grow_rings or self.flood_rings or self.bad_rings else None
        self._front = torch.zeros(self.num_triangles, dtype=torch.uint8, device=device)  # in front of an outer layer in the user view (flood)
        self._every = torch.ones(self.num_triangles, dtype=torch.uint8, device=device)  # bad_ring: every neighbour may join
        self._flooded = [torch.zeros(self.num_triangles, dtype=torch.int32, device=device) for _ in range(2 if self.flood_rings or self.bad_rings else 0)]
        self._reach_q = int(round(cfg.flood_reach * float(1 << 20)))
        self._active = None  # per triangle: bit 1 drawn in the virtual views, bit 2 in the user view (None: every triangle in every view)
        self._drawn_ids = self._drawn_vertex_ids = None  # None: every triangle and vertex
        self._drawn_ids_wp = wp.zeros(0, dtype=wp.int32, device=self._wdev)
        if self.skip_always:  # only these are drawn, need normals, and get visibility from the user view (the others stay visible)
            self._drawn_ids = torch.nonzero(~self.always_visible)[:, 0].to(torch.int32)
            self._drawn_vertex_ids = torch.unique(self.triangles[self._drawn_ids.to(torch.int64)]).to(torch.int32)
            self._drawn_ids_wp = wp.from_torch(self._drawn_ids)
        if self.rig_cell:
            self._active = torch.full((self.num_triangles,), 2, dtype=torch.uint8, device=device)
            self._garment_vertices = torch.unique(self.triangles[self.triangle_layer > 0]).to(torch.int32)
            self._grid = torch.zeros((PROXIMITY_GRID,) * 3, dtype=torch.uint8, device=device)
        n_rig = self.rig.num_virtual
        if self.rig_refresh > 1:  # per group g: the views drawn (virtual v ≡ g mod rig_refresh, and the user view), the views kept
            self._redraw = [list(range(g, n_rig, self.rig_refresh)) + [n_rig] for g in range(self.rig_refresh)]
            self._redraw_ids = [torch.tensor(d, dtype=torch.int32, device=device) for d in self._redraw]
            self._redraw_index = [ids.to(torch.int64) for ids in self._redraw_ids]  # index_fill_ takes int64: made once, not per frame
            self._kept_ids = [torch.tensor([v for v in range(n_rig) if v % self.rig_refresh != g], dtype=torch.int32, device=device) for g in range(self.rig_refresh)]
        self._all_ids = torch.arange(n_rig + 1, dtype=torch.int32, device=device)
        self._grown = self.always_visible.to(torch.uint8) if self.grow_rings else None  # (always-visible entries are never written)
        self._history = torch.zeros((cfg.history, self.num_triangles), dtype=torch.uint8, device=device)
        self._visible = torch.ones(self.num_triangles, dtype=torch.bool, device=device)
        self._now_wp = wp.from_torch(self._now)
        self._always_wp = wp.from_torch(self.always_visible.view(torch.uint8))
        self._history_wp = wp.from_torch(self._history)
        self._visible_wp = wp.from_torch(self._visible.view(torch.uint8))
        self._gauss = None if self.gaussian_triangle is None else torch.ones(self.gaussian_triangle.shape[0], dtype=torch.bool, device=device)
        n_views = self.rig.num_virtual + 1
        # Algorithm 1's kept pixels per view (y · R + x) and, when views are kept across frames, their raw top keys.
        self._count = torch.zeros(n_views, dtype=torch.int32, device=device)
        self._pixels = torch.empty((n_views, self.resolution * self.resolution), dtype=torch.int32, device=device)
        self._raw_top = torch.empty((n_views, self.resolution * self.resolution) if self.rig_refresh > 1 else (1, 1), dtype=torch.int64, device=device)
        # Threads of the grid-stride launches: the CPU runs a launch serially anyway.
        self._stride = 1 if device == "cpu" else 1 << 16

    @property
    def _listed_triangles(self) -> int:
        """Threads of the per-triangle launches: the drawn triangles (all unless skip_always_visible)."""
        return self.num_triangles if self._drawn_ids is None else int(self._drawn_ids.shape[0])

    def reset(self) -> None:
        """Forget the history (a new sequence or camera jump)."""
        self._history.zero_()
        self._hold.zero_()
        self._frame = 0

    @launches_on_torch_stream
    def resolve(self, vertices: torch.Tensor, user_view: Camera | None = None, profile: bool = False) -> torch.Tensor:
        """Visible triangles (Ft,) bool for this frame's ``vertices`` (Vt, 3) (scene order).

        ``profile=True`` synchronizes the device between stages and fills :attr:`timings` (ms).
        """
        if self.method in DRAW_ALL_METHODS:
            self._visible.fill_(True)
            return self._visible
        if user_view is None:
            raise SplatwearError(f"layers: method {self.method!r} needs the user's camera")
        if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] < self._vertices_needed:
            raise SplatwearError(f"layers: vertices must be (≥{self._vertices_needed}, 3) for these triangles, got {tuple(vertices.shape)}")
        wp = self._wp
        start = time.perf_counter()
        verts = vertices.to(self.device, torch.float32).contiguous()
        lo, hi = torch.aminmax(verts, dim=0)
        views = self.rig.views((lo + hi) * 0.5, torch.linalg.vector_norm(hi - lo) * 0.5, user_view)
        active = self._active
        if self.rig_cell:  # the virtual views draw the triangles near another layer
            self._mark_rig_triangles(verts, lo)
        group = self._frame % self.rig_refresh if self._frame and self.rig_refresh > 1 else None  # None: redraw every view
        redraw = None if group is None else self._redraw[group]
        keys = self.rasterizer.rasterize(verts, self.triangles, views, active, self.rig.num_virtual, redraw, self._drawn_ids, self._drawn_vertex_ids)
        if profile:
            synchronize(self.device)
        mid = time.perf_counter()
        keys_wp = self.rasterizer.keys_warp
        k = self.config.layers
        if self.method == "single_view_visible":
            self._bad_iter.fill_(k)
        else:
            self._run_algorithm1(verts, views, keys_wp, group)
        bad_wp = wp.from_torch(self._bad_iter)
        if self.bad_hold:  # the visibility stages treat triangles marked in the last bad_hold frames as bad too
            torch.mul(self._bad_iter, (self._hold == 0).to(torch.int32), out=self._bad_shown)  # held → 0 (in `bad` from the start)
            self._hold.sub_(1).clamp_(min=0).masked_fill_(self._bad_iter < k, self.bad_hold)
            bad_wp = wp.from_torch(self._bad_shown)
        if self.flood_rings or self.bad_rings:
            bad_wp = self._flood(keys_wp, views, bad_wp)
        self._shown_bad = bad_wp
        if self.skip_always:  # not drawn, so never a top: they count as seen (growth starts from them too)
            self._now.copy_(self.always_visible)
        else:
            self._now.zero_()
        res = views.resolution
        run = res if self.device == "cpu" else 1  # pixels per thread, as Algorithm 1's first pass
        self._launch("mark", self._kern.mark_visible_kernel, (res, res // run),
                     lambda: [keys_wp, views.user_index, bad_wp, k, int(self.fall_through), self._now_wp, run, self.rasterizer.touched_warp])  # fmt: skip
        now_wp = self._now_wp
        if self.grow_rings:
            buffers = [self._now_wp, wp.from_torch(self._grown)]
            for ring in range(self.grow_rings):
                src, dst = buffers[ring % 2], buffers[(ring + 1) % 2]
                self._launch(("grow", ring), self._kern.grow_kernel, self._listed_triangles,
                             lambda: [src, wp.from_torch(self._neighbours), wp.from_torch(self.triangle_layer), bad_wp, k, dst, self._drawn_ids_wp])  # fmt: skip
            now_wp = buffers[self.grow_rings % 2]
        slot = self._frame % self.config.history
        self._launch(("history", slot), self._kern.history_kernel, self._listed_triangles,
                     lambda: [now_wp, self._always_wp, slot, bad_wp, k, int(self.history_drops_bad), self._history_wp, self._visible_wp, self._drawn_ids_wp])  # fmt: skip
        self._frame += 1
        if profile:
            synchronize(self.device)
            end = time.perf_counter()
            self.timings = {"rasterize": 1e3 * (mid - start), "resolve": 1e3 * (end - mid), "total": 1e3 * (end - start)}
        self.keys = keys
        self.views = views
        return self._visible

    def _flood(self, keys_wp, views, bad_wp):
        """``bad`` (``bad_wp``) spread over ``flood_rings`` rings of edge neighbours that lie in
        front of an outer layer in the user view, less than ``flood_reach`` m before it (a
        protrusion standing out farther than ε_d, whose rim Algorithm 1 caught), then over
        ``bad_rings`` rings of every edge neighbour; the Warp array the visibility stages read."""
        wp, k = self._wp, self.config.layers
        if self.flood_rings:
            self._front.zero_()
            res = views.resolution
            run = res if self.device == "cpu" else 1
            self._launch("front", self._kern.in_front_kernel, (res, res // run),
                         lambda: [keys_wp, views.user_index, wp.from_torch(views.viewmats, dtype=wp.mat44), wp.from_torch(views.proj, dtype=wp.vec4),
                                  wp.from_torch(views.ortho), wp.from_torch(self.triangle_layer), wp.from_torch(self._normals, dtype=wp.vec3),
                                  wp.int64(self._reach_q), float(self.config.normal_cos), wp.from_torch(self._front), run, self.rasterizer.touched_warp])  # fmt: skip
        buffers = [bad_wp] + [wp.from_torch(b) for b in self._flooded]
        rings = self.flood_rings + self.bad_rings
        for ring in range(rings):
            front = self._front if ring < self.flood_rings else self._every
            src, dst = buffers[0 if ring == 0 else 1 + (ring + 1) % 2], buffers[1 + ring % 2]
            if ring < 2 and self._drawn_ids is not None:  # the triangles no launch lists keep their entry in both buffers
                wp.copy(dst, bad_wp)
            self._launch(("flood", ring), self._kern.flood_kernel, self._listed_triangles,
                         lambda: [src, wp.from_torch(self._neighbours), wp.from_torch(self.triangle_layer), wp.from_torch(front), k, dst, self._drawn_ids_wp])  # fmt: skip
        return buffers[1 + (rings - 1) % 2]

    def _mark_rig_triangles(self, verts: torch.Tensor, lo: torch.Tensor) -> None:
        """Fill ``_active``: bit 1 (the virtual views draw it) for every garment triangle and the body
        triangles with a vertex in a grid cell (``rig_cell`` m, origin ``lo``) next to or holding a
        garment vertex — so every body vertex within ``rig_cell`` of a garment vertex (beyond the
        grid's PROXIMITY_GRID cells per axis cells merge, which only adds triangles); bit 2 (the
        user view) for all."""
        wp = self._wp
        self._grid.zero_()
        lo_wp = wp.from_torch(lo.reshape(1, 3).contiguous(), dtype=wp.vec3)
        verts_wp = wp.from_torch(verts, dtype=wp.vec3)
        grid_wp = wp.from_torch(self._grid)
        if self._garment_vertices.shape[0]:
            wp.launch(self._kern.mark_cells_kernel, dim=self._garment_vertices.shape[0], device=self._wdev,
                      inputs=[verts_wp, wp.from_torch(self._garment_vertices), lo_wp, self.rig_cell, grid_wp])  # fmt: skip
        wp.launch(self._kern.rig_triangles_kernel, dim=self._listed_triangles, device=self._wdev,
                  inputs=[verts_wp, wp.from_torch(self.triangles), wp.from_torch(self.triangle_layer), lo_wp, self.rig_cell, grid_wp,
                          self._drawn_ids_wp, wp.from_torch(self._active)])  # fmt: skip

    def _run_algorithm1(self, verts: torch.Tensor, views, keys_wp, group: int | None) -> None:
        """Algorithm 1 over every view; ``group``: the refresh group drawn this frame (None: all
        views were drawn), the other virtual views keep their kept-pixel lists and get their raw
        tops back first."""
        wp = self._wp
        k = self.config.layers
        wp.launch(
            self._kern.face_normals_kernel,
            dim=self._listed_triangles,
            inputs=[wp.from_torch(verts, dtype=wp.vec3), wp.from_torch(self.triangles), self._drawn_ids_wp, wp.from_torch(self._normals, dtype=wp.vec3)],
            device=self._wdev,
        )
        self._bad_iter.fill_(k)

        def args():  # the same buffers every frame (the launches are recorded once, see _launch)
            return [keys_wp, wp.from_torch(views.viewmats, dtype=wp.mat44), wp.from_torch(views.proj, dtype=wp.vec4), wp.from_torch(views.ortho),
                    wp.from_torch(self.triangle_layer), wp.from_torch(self._normals, dtype=wp.vec3), wp.int64(self._eps_q), float(self.config.normal_cos),
                    wp.from_torch(self._bad_iter), wp.from_torch(self._count), wp.from_torch(self._pixels), wp.from_torch(self._raw_top, dtype=wp.uint64)]  # fmt: skip

        drawn = self._all_ids if group is None else self._redraw_ids[group]
        if group is None:
            self._count.zero_()
        else:
            self._count.index_fill_(0, self._redraw_index[group], 0)
        res = views.resolution
        run = res if self.device == "cpu" else 1  # pixels per thread
        touched = self.rasterizer.touched_warp
        self._launch(("first", group), self._kern.algorithm1_first_kernel, (drawn.shape[0], res, res // run), lambda: args() + [wp.from_torch(drawn), run, touched])
        if group is not None and self._kept_ids[group].shape[0]:  # kept views: raw tops back, intra pass of iteration 1
            kept = self._kept_ids[group]
            self._launch(("restore", group), self._kern.algorithm1_step_kernel, self._stride, lambda: args() + [wp.from_torch(kept), 0, 1, self._stride])
        for inter in range(1, k):  # inter pass of iteration `inter`, intra pass of the next one
            intra = inter + 1 if inter + 1 < k else 0
            self._launch(("step", inter), self._kern.algorithm1_step_kernel, self._stride, lambda: args() + [wp.from_torch(self._all_ids), inter, intra, self._stride])

    def _launch(self, key, kernel, dim, inputs) -> None:
        """``wp.launch`` of ``kernel`` over ``dim`` with the arguments ``inputs()``, recorded the first
        time under ``key`` and replayed after that (a replay costs a fraction of a launch's Python
        work on the CPU): the arguments of a key must be the same buffers every frame. The record
        is dropped when the rasterizer reallocates its keys."""
        if self._launches_keys is not self.rasterizer.keys_warp:
            self._launches.clear()
            self._launches_keys = self.rasterizer.keys_warp
        cmd = self._launches.get(key)
        if cmd is None:
            cmd = self._launches[key] = self._wp.launch(kernel, dim=dim, inputs=inputs(), device=self._wdev, record_cmd=True)
        cmd.launch()

    def maps(self) -> dict[str, torch.Tensor]:
        """The last frame's maps for inspection: ``id`` (V, k, R, R) int64 (−1 empty), ``depth``
        (V, k, R, R) float32 m (+inf empty), ``normal`` (V, k, R, R, 3) world face normals (flat,
        zero where empty; only filled by methods that run Algorithm 1). Slot 0 is the processed
        top layer. Allocates: not for the frame loop."""
        if self.keys is None:
            raise SplatwearError("LayerResolver.maps: call resolve() first")
        ids, depth = decode_keys(self.keys)
        normal = self._normals[ids.clamp(min=0)] * (ids >= 0)[..., None]
        return {"id": ids, "depth": depth, "normal": normal}

    def bad_triangles(self) -> torch.Tensor:
        """(Ft,) bool: the set ``bad`` of the last :meth:`resolve` (after all iterations)."""
        return self._bad_iter < self.config.layers

    def shown_bad(self) -> torch.Tensor:
        """(Ft,) bool: the set the visibility stages of the last :meth:`resolve` took as ``bad`` —
        Algorithm 1's, with the hold (``bad_hold``), the flood and ``bad_ring``."""
        if self._shown_bad is None:
            raise SplatwearError("LayerResolver.shown_bad: call resolve() first")
        return self._wp.to_torch(self._shown_bad) < self.config.layers

    def gaussian_mask(self, visible: torch.Tensor | None = None) -> torch.Tensor:
        """(N,) bool: a Gaussian is drawn when its triangle is visible (default: the last mask)."""
        if self.gaussian_triangle is None:
            raise SplatwearError("LayerResolver: no gaussian_triangle index was given")
        torch.index_select(self._visible if visible is None else visible, 0, self.gaussian_triangle, out=self._gauss)
        return self._gauss
