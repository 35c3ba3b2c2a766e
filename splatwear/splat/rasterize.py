"""Tile-based 3DGS rasterizer in Warp: torch tensors in and out, on CPU or CUDA.

:func:`rasterize` is the function API; :class:`Rasterizer` is the object behind it, which keeps
its buffers between frames (regrown only when a frame needs more) and can time its stages.
The maths of each stage is in ``docs/rasterizer.md``; the kernels in
:mod:`splatwear.splat.kernels`; a dense torch reference in
:mod:`splatwear.splat.reference`.

Output of one frame (H, W = height, width):

- ``rgb`` (H, W, 3) float32: Σ_i c_i α_i T_i + T_final · background;
- ``alpha`` (H, W): 1 − T_final;
- ``depth`` (H, W): Σ_i z_i α_i T_i / Σ_i α_i T_i, the alpha-weighted mean camera z (metres;
  orthographic too), 0 where nothing was composited;
- ``dominant_id`` (H, W) int64: the Gaussian with the largest α_i T_i, −1 where empty;
- ``final_T`` (H, W): transmittance left after the last composited Gaussian;
- ``last_id`` (H, W) int64: the last composited Gaussian (front-to-back), −1 where empty.

Differentiable (``docs/rasterizer.md``, "Backward pass"): when an input requires grad,
:func:`rasterize` runs through :class:`RasterizeFunction`, whose backward gives the gradients
of the ``rgb``, ``alpha`` and ``final_T`` outputs w.r.t. means, quats, scales, opacities, SH,
covars, view_dirs and a background tensor; ``depth`` and the ids are not differentiable.
A :class:`ScreenStats` passed as ``stats=`` receives what densification needs.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import torch

from splatwear.config import RenderConfig
from splatwear.core import init_warp, on_torch_stream, warp_device
from splatwear.errors import SplatwearError
from splatwear.splat.camera import CameraModel, resolve_camera
from splatwear.splat.sh import sh_degree_of

__all__ = ["rasterize", "Rasterizer", "RasterizeFunction", "ScreenStats", "FrameRecord", "STAGES", "prepare_inputs"]

STAGES = ("project", "sort_depth", "bin", "sort_tiles", "ranges", "composite")
"""Stage names of :attr:`Rasterizer.timings` (ms): projection + SH; global depth sort; depth
ranks, scan of the tile counts and emission of the tile entries; sort of the entries by
(tile, depth rank); per-tile ranges; compositing."""

_OUTPUTS = ("rgb", "alpha", "depth", "dominant_id", "final_T", "last_id")


@dataclass
class FrameRecord:
    """Copies of what the backward pass needs of one rendered frame (the Rasterizer reuses its
    buffers, so several frames can be rendered before their backward passes)."""

    cam: CameraModel
    background: tuple[float, float, float]
    sh_degree: int
    num_gaussians: int
    num_tiles: int
    splats: object  # wp.array(Splat) (N,)
    tile_start: object  # wp.array(int32) (tiles,)
    tile_end: object
    gaussian_ids: object  # wp.array(int32) (intersections,)
    visible: torch.Tensor  # (N,) bool: touches at least one tile
    last_slot: torch.Tensor  # (H, W) int32
    final_T: torch.Tensor  # (H, W) float32


@dataclass
class ScreenStats:
    """Per-Gaussian screen-space statistics of one differentiable :func:`rasterize` call, for
    adaptive density control. ``visible`` (N,) bool is set by the forward pass; ``means2d_grad``
    (N, 2), the loss gradient w.r.t. the projected centre in pixels, and ``radii`` (N,), the
    footprint radius extent_sigma·√λ_max(Σ₂) in pixels (0 where not drawn), by the backward."""

    visible: torch.Tensor | None = None
    means2d_grad: torch.Tensor | None = None
    radii: torch.Tensor | None = None


def prepare_inputs(
    means, quats, scales, opacities, sh, sh_degree=None, view_dirs=None, covars=None, keep_graph: bool = False
) -> dict:
    """Validate shapes/devices and return float32 contiguous tensors plus the SH degree used.

    ``quats``/``scales`` may be ``None`` when ``covars`` (N, 3, 3) is given. With
    ``keep_graph`` the tensors are returned as given (autograd graph and dtype kept: the
    differentiable reference and the backward pass). Raises :class:`SplatwearError` naming the
    offending argument.
    """
    if not isinstance(means, torch.Tensor) or means.ndim != 2 or means.shape[1] != 3:
        raise SplatwearError(f"means must be a (N, 3) torch tensor, got {_shape(means)}")
    n = means.shape[0]
    device = means.device
    out = {"means": means}
    expected = {"opacities": (n,), "quats": (n, 4), "scales": (n, 3), "view_dirs": (n, 3), "covars": (n, 3, 3)}
    given = {"opacities": opacities, "quats": quats, "scales": scales, "view_dirs": view_dirs, "covars": covars}
    if covars is None and (quats is None or scales is None):
        raise SplatwearError("quats and scales are required unless covars is given")
    for name, value in given.items():
        if value is None:
            out[name] = None
            continue
        if not isinstance(value, torch.Tensor) or tuple(value.shape) != expected[name]:
            raise SplatwearError(f"{name} must be a tensor of shape {expected[name]} for N={n}, got {_shape(value)}")
        out[name] = value
    if not isinstance(sh, torch.Tensor) or sh.ndim != 3 or sh.shape[0] != n or sh.shape[2] != 3:
        raise SplatwearError(f"sh must be a (N, (deg+1)², 3) tensor for N={n}, got {_shape(sh)}")
    try:
        available = sh_degree_of(sh.shape[1])
    except ValueError as exc:
        raise SplatwearError(f"sh: {exc}") from None
    degree = available if sh_degree is None else int(sh_degree)
    if not 0 <= degree <= available:
        raise SplatwearError(
            f"sh_degree={sh_degree} is not in 0..{available}: sh has {sh.shape[1]} coefficients per channel"
        )
    out["sh"] = sh
    for name, value in list(out.items()):
        if value is None:
            continue
        if value.device != device:
            raise SplatwearError(f"{name} is on {value.device} but means is on {device}")
        if not keep_graph:
            out[name] = value.detach().to(torch.float32).contiguous()
    out["sh_degree"] = degree
    return out


def _shape(value) -> str:
    return str(tuple(value.shape)) if isinstance(value, torch.Tensor) else type(value).__name__


def _background(background) -> tuple[float, float, float]:
    values = [float(v) for v in (background.tolist() if isinstance(background, torch.Tensor) else background)]
    if len(values) != 3:
        raise SplatwearError(f"background must be 3 values (RGB), got {background!r}")
    return values[0], values[1], values[2]


class Rasterizer:
    """3DGS rasterizer bound to one device, reusing its buffers across frames.

    ``render`` returns tensors that are the rasterizer's own buffers: they stay valid until the
    next call (clone them to keep). With ``profile=True`` every stage is synchronised and timed
    into :attr:`timings` (wall ms per stage, keys :data:`STAGES`) and :attr:`cpu_timings` (CPU
    ms of the calling thread: all of a stage's work on CPU when it runs on one thread; steadier
    than wall time on a busy machine); :attr:`num_intersections` is the tile-list length.
    One Rasterizer serves one caller thread at a time (it owns its buffers). With
    ``config.backend = "gsplat"`` (CUDA only) the result has rgb, alpha, depth and final_T only
    (see :mod:`splatwear.splat.gsplat_backend`).
    """

    def __init__(self, device: str = "cpu", config: RenderConfig | None = None, profile: bool = False):
        wp = init_warp()
        self.config = config or RenderConfig()
        if self.config.backend not in ("warp", "gsplat"):
            raise SplatwearError(f"render.backend must be 'warp' or 'gsplat', got {self.config.backend!r}")
        if self.config.composite not in ("auto", "tile", "pixel"):
            raise SplatwearError(f"render.composite must be 'auto', 'tile' or 'pixel', got {self.config.composite!r}")
        if not 0 < self.config.tile_size <= 31:
            raise SplatwearError(f"render.tile_size must be in 1..31, got {self.config.tile_size}")
        if self.config.cpu_threads < 0:
            raise SplatwearError(f"render.cpu_threads must be ≥ 0 (0 = all cores), got {self.config.cpu_threads}")
        self.device = str(device)
        self.profile = profile
        self.timings: dict[str, float] = {}
        self.cpu_timings: dict[str, float] = {}
        self.num_intersections = 0
        self._num_tiles = 0
        from splatwear.splat import kernels  # imports Warp: only once a Rasterizer exists

        self._wp, self._kern = wp, kernels
        self._wp_device = warp_device(self.device)
        order = self.config.composite
        self._tile_major = order == "tile" or (order == "auto" and not self.device.startswith("cuda"))
        threads = self.config.cpu_threads or os.cpu_count() or 1
        self._threads = threads if self.device == "cpu" and self._tile_major else 1
        self._pool = ThreadPoolExecutor(self._threads) if self._threads > 1 else None
        self._n_cap = 0
        self._m_cap = 0
        self._tiles_cap = 0
        self._pixels = None
        self._pixel_shape = (0, 0)
        self._count_host = None  # CUDA: pinned host copy of the intersection count
        self._dummy = {
            "vec3": wp.zeros(1, dtype=wp.vec3, device=self._wp_device),
            "vec4": wp.zeros(1, dtype=wp.vec4, device=self._wp_device),
            "mat33": wp.zeros(1, dtype=wp.mat33, device=self._wp_device),
        }

    # ------------------------------------------------------------------ buffers
    def _grow(self, needed: int) -> int:
        return max(int(needed * self.config.capacity_growth), needed, 1024)

    def _ensure_gaussians(self, n: int) -> None:
        if n <= self._n_cap:
            return
        from splatwear.splat.kernels import Splat

        wp, dev = self._wp, self._wp_device
        cap = self._grow(n)
        self._splats = wp.empty(cap, dtype=Splat, device=dev)
        self._touched = wp.empty(cap, dtype=wp.int32, device=dev)
        self._rank = wp.empty(cap, dtype=wp.int32, device=dev)
        self._ends = wp.empty(cap, dtype=wp.int32, device=dev)
        self._depth_keys = wp.empty(2 * cap, dtype=float, device=dev)  # radix sort needs 2× room
        self._order = wp.empty(2 * cap, dtype=wp.int32, device=dev)
        # The scan's scratch (CUDA; none on the CPU), so that frames allocate nothing.
        scan_bytes = wp.utils.array_scan_temp_storage_size(cap, wp.int32, device=dev)
        self._scan_temp = wp.empty(scan_bytes, dtype=wp.uint8, device=dev) if scan_bytes else None
        self._n_cap = cap

    def _ensure_intersections(self, m: int) -> None:
        if m <= self._m_cap:
            return
        wp, dev = self._wp, self._wp_device
        cap = self._grow(m)
        self._tile_keys = wp.empty(2 * cap, dtype=wp.int64, device=dev)
        self._tile_values = wp.empty(2 * cap, dtype=wp.int32, device=dev)
        self._m_cap = cap

    def _ensure_tiles(self, tiles: int) -> None:
        if tiles <= self._tiles_cap:
            return
        wp, dev = self._wp, self._wp_device
        self._tile_start = wp.zeros(tiles, dtype=wp.int32, device=dev)
        self._tile_end = wp.zeros(tiles, dtype=wp.int32, device=dev)
        self._tiles_cap = tiles

    def _ensure_pixels(self, height: int, width: int) -> dict:
        if self._pixel_shape == (height, width):
            return self._pixels
        wp = self._wp
        kw = {"device": self.device}
        torch_out = {
            "rgb": torch.empty(height, width, 3, dtype=torch.float32, **kw),
            "alpha": torch.empty(height, width, dtype=torch.float32, **kw),
            "depth": torch.empty(height, width, dtype=torch.float32, **kw),
            "dominant_id": torch.empty(height, width, dtype=torch.int64, **kw),
            "final_T": torch.empty(height, width, dtype=torch.float32, **kw),
            "last_id": torch.empty(height, width, dtype=torch.int64, **kw),
        }
        self._last_slot_t = torch.empty(height, width, dtype=torch.int32, **kw)
        from splatwear.splat.kernels import PixelState

        self._state = wp.empty((height, width), dtype=PixelState, device=self._wp_device)
        tiles_x = (width + self.config.tile_size - 1) // self.config.tile_size
        self._live = wp.empty((height, tiles_x), dtype=wp.int32, device=self._wp_device)
        self._pixels = torch_out
        self._pixels_wp = [
            wp.from_torch(torch_out["rgb"], dtype=wp.vec3),
            wp.from_torch(torch_out["alpha"]),
            wp.from_torch(torch_out["depth"]),
            wp.from_torch(torch_out["dominant_id"]),
            wp.from_torch(torch_out["final_T"]),
            wp.from_torch(torch_out["last_id"]),
            wp.from_torch(self._last_slot_t),
        ]
        self._pixel_shape = (height, width)
        return torch_out

    @property
    def last_slot(self) -> torch.Tensor | None:
        """(H, W) int32 of the last frame: position, in the tile's sorted list
        (``tile_lists()``), of the last composited Gaussian; −1 where none. For a backward pass."""
        return self._last_slot_t if self._pixels is not None else None

    def tile_lists(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The last frame's binning (views): ``tile_start``, ``tile_end`` (tiles,) int32 and
        ``gaussian_ids`` (intersections,) int32: tile t's Gaussians front to back are
        ``gaussian_ids[tile_start[t]:tile_end[t]]``."""
        wp = self._wp
        return (
            wp.to_torch(self._tile_start)[: self._num_tiles],
            wp.to_torch(self._tile_end)[: self._num_tiles],
            wp.to_torch(self._tile_values)[: self.num_intersections],
        )

    def _read_count(self, n: int) -> int:
        """The intersection total (the scan's last entry): read in place on the CPU; on CUDA one
        4-byte copy into a pinned host buffer — the frame's one host synchronisation, since the
        tile sort takes its length from the host."""
        wp = self._wp
        if not self.device.startswith("cuda"):
            return int(self._ends[n - 1 : n].numpy()[0])
        if self._count_host is None:
            self._count_host = wp.zeros(1, dtype=wp.int32, device="cpu", pinned=True)
        wp.copy(self._count_host, self._ends, 0, n - 1, 1)
        wp.synchronize_stream(wp.get_stream(self._wp_device))
        return int(self._count_host.numpy()[0])

    # ------------------------------------------------------------------ timing
    def _tick(self, stage: str, start: tuple[float, float]) -> tuple[float, float]:
        if not self.profile:
            return start
        self._wp.synchronize_device(self._wp_device)
        now = (time.perf_counter(), time.thread_time())
        self.timings[stage] = (now[0] - start[0]) * 1e3
        self.cpu_timings[stage] = (now[1] - start[1]) * 1e3
        return now

    # ------------------------------------------------------------------ render
    def render(
        self,
        means: torch.Tensor,
        quats: torch.Tensor | None,
        scales: torch.Tensor | None,
        opacities: torch.Tensor,
        sh: torch.Tensor,
        viewmat: torch.Tensor,
        K: torch.Tensor | None,
        width: int,
        height: int,
        sh_degree: int | None = None,
        background: Sequence[float] | torch.Tensor = (0.0, 0.0, 0.0),
        camera: str = "perspective",
        ortho_extent: Sequence[float] | None = None,
        view_dirs: torch.Tensor | None = None,
        covars: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """One frame; arguments as :func:`rasterize` (``RenderConfig.sh = False`` forces degree 0).
        Returns views of this object's buffers."""
        inputs = prepare_inputs(means, quats, scales, opacities, sh, sh_degree if self.config.sh else 0, view_dirs, covars)
        mine = torch.device(self.device)
        if means.device.type != mine.type or (means.device.index or 0) != (mine.index or 0):
            raise SplatwearError(f"this Rasterizer runs on {self.device} but the Gaussians are on {means.device}")
        cam = resolve_camera(viewmat, K, width, height, camera, ortho_extent)
        bg = _background(background)
        if self.config.backend == "gsplat":
            from splatwear.splat.gsplat_backend import render_gsplat

            return render_gsplat(inputs, cam, bg, self.config)
        with on_torch_stream(means.device):  # ordered with the torch ops around (docs: splatwear.core.warp)
            return self._render_warp(inputs, cam, bg)

    def _render_warp(self, inputs: dict, cam: CameraModel, bg: tuple[float, float, float]) -> dict:
        """One frame on the Warp path: project and depth-sort, bin into tiles, composite."""
        n = inputs["means"].shape[0]
        h, w, ts = cam.height, cam.width, self.config.tile_size
        tiles_x = (w + ts - 1) // ts
        num_tiles = tiles_x * ((h + ts - 1) // ts)
        rank_bits = max(1, (n - 1).bit_length())
        pixels = self._ensure_pixels(h, w)
        self._ensure_gaussians(max(n, 1))
        self._ensure_tiles(num_tiles)
        self.timings, self.cpu_timings = {}, {}
        t0 = (time.perf_counter(), time.thread_time())
        m, t0 = self._project(inputs, cam, n, t0) if n > 0 else (0, t0)
        t0 = self._bin(n, m, tiles_x, num_tiles, rank_bits, t0)
        self._composite(bg, w, h, tiles_x, num_tiles, t0)
        self.num_intersections = m
        self._num_tiles = num_tiles
        self._last_frame = (cam, bg, inputs["sh_degree"], n)
        return pixels

    def _project(self, inputs: dict, cam: CameraModel, n: int, t0: tuple[float, float]) -> tuple[int, tuple[float, float]]:
        """Project the n > 0 Gaussians, sort them by depth, scan their tile counts; returns
        (intersection count m, timer)."""
        wp, dev, cfg, kern = self._wp, self._wp_device, self.config, self._kern
        h, w, ts = cam.height, cam.width, cfg.tile_size
        use_cov = inputs["covars"] is not None
        use_dirs = inputs["view_dirs"] is not None
        wp.launch(
            kern.project_gaussians,
            dim=n,
            inputs=[
                wp.from_torch(inputs["means"], dtype=wp.vec3),
                self._dummy["vec4"] if use_cov else wp.from_torch(inputs["quats"], dtype=wp.vec4),
                self._dummy["vec3"] if use_cov else wp.from_torch(inputs["scales"], dtype=wp.vec3),
                wp.from_torch(inputs["covars"], dtype=wp.mat33) if use_cov else self._dummy["mat33"],
                int(use_cov),
                wp.from_torch(inputs["opacities"]),
                wp.from_torch(inputs["sh"], dtype=wp.vec3),
                inputs["sh_degree"],
                wp.from_torch(inputs["view_dirs"], dtype=wp.vec3) if use_dirs else self._dummy["vec3"],
                int(use_dirs),
                wp.mat33(*[v for row in cam.rotation for v in row]),
                wp.vec3(*cam.translation),
                wp.vec3(*cam.centre),
                wp.vec3(*cam.forward),
                int(cam.orthographic),
                cam.fx,
                cam.fy,
                cam.cx,
                cam.cy,
                w,
                h,
                ts,
                cfg.near_plane,
                cfg.eps2d,
                cfg.extent_sigma,
                cfg.alpha_min,
            ],
            outputs=[self._splats, self._touched, self._depth_keys, self._order],
            device=dev,
        )
        t0 = self._tick("project", t0)
        wp.utils.radix_sort_pairs(self._depth_keys, self._order, n)
        t0 = self._tick("sort_depth", t0)
        wp.launch(kern.invert_order, dim=n, inputs=[self._order], outputs=[self._rank], device=dev)
        wp.utils.array_scan(self._touched[:n], self._ends[:n], inclusive=True, temp_storage=self._scan_temp)
        m = self._read_count(n)
        return m, t0

    def _bin(self, n: int, m: int, tiles_x: int, num_tiles: int, rank_bits: int, t0: tuple[float, float]) -> tuple[float, float]:
        """Emit the m (tile, depth rank) keys, sort them and find each tile's range."""
        wp, dev, ts, kern = self._wp, self._wp_device, self.config.tile_size, self._kern
        self._ensure_intersections(max(m, 1))
        if m > 0:
            wp.launch(
                kern.emit_intersections,
                dim=n,
                inputs=[self._splats, self._ends, self._rank, ts, tiles_x, rank_bits],
                outputs=[self._tile_keys, self._tile_values],
                device=dev,
            )
            t0 = self._tick("bin", t0)
            key_bits = rank_bits + max(1, (num_tiles - 1).bit_length())
            wp.utils.radix_sort_pairs(self._tile_keys, self._tile_values, m, 0, key_bits)
            t0 = self._tick("sort_tiles", t0)
        self._tile_start.zero_()
        self._tile_end.zero_()
        if m > 0:
            wp.launch(
                kern.tile_ranges,
                dim=m,
                inputs=[self._tile_keys, m, rank_bits],
                outputs=[self._tile_start, self._tile_end],
                device=dev,
            )
        t0 = self._tick("ranges", t0)
        return t0

    def _composite(self, bg: tuple[float, float, float], w: int, h: int, tiles_x: int, num_tiles: int, t0: tuple[float, float]) -> None:
        """Blend each pixel's tile list front to back into the image buffers."""
        wp, dev, cfg, kern, ts = self._wp, self._wp_device, self.config, self._kern, self.config.tile_size
        gaussians = [self._tile_start, self._tile_end, self._tile_values, self._splats]
        rules = [wp.vec3(*bg), cfg.extent_sigma, cfg.alpha_min, cfg.alpha_max, cfg.transmittance_min]
        if self._tile_major:
            stride = min(self._threads, num_tiles)

            def launch(first: int) -> None:
                wp.launch(
                    kern.composite_tiles,
                    dim=(num_tiles - first + stride - 1) // stride,
                    inputs=[*gaussians, w, h, ts, tiles_x, num_tiles, first, stride, *rules],
                    outputs=[self._state, self._live, *self._pixels_wp],
                    device=dev,
                )

            if stride > 1:  # CPU launches from several Python threads run in parallel
                list(self._pool.map(launch, range(stride)))
            else:
                launch(0)
        else:
            wp.launch(
                kern.composite_pixels,
                dim=(h, w),
                inputs=[*gaussians, ts, tiles_x, *rules],
                outputs=self._pixels_wp,
                device=dev,
            )
        self._tick("composite", t0)

    def rasterize(
        self,
        means: torch.Tensor,
        quats: torch.Tensor | None,
        scales: torch.Tensor | None,
        opacities: torch.Tensor,
        sh: torch.Tensor,
        viewmat: torch.Tensor,
        K: torch.Tensor | None,
        width: int,
        height: int,
        sh_degree: int | None = None,
        background: Sequence[float] | torch.Tensor = (0.0, 0.0, 0.0),
        camera: str = "perspective",
        ortho_extent: Sequence[float] | None = None,
        view_dirs: torch.Tensor | None = None,
        covars: torch.Tensor | None = None,
        stats: ScreenStats | None = None,
    ) -> dict[str, torch.Tensor]:
        """:func:`rasterize` on this Rasterizer: fresh output tensors, differentiable when an
        input requires grad."""
        tensors = (means, quats, scales, opacities, sh, view_dirs, covars, background)
        if torch.is_grad_enabled() and any(isinstance(t, torch.Tensor) and t.requires_grad for t in tensors):
            frame = {"viewmat": viewmat, "K": K, "width": width, "height": height, "sh_degree": sh_degree,
                     "camera": camera, "ortho_extent": ortho_extent}  # fmt: skip
            bg = background if isinstance(background, torch.Tensor) else torch.tensor(_background(background))
            outputs = RasterizeFunction.apply(self, frame, stats, means, quats, scales, opacities, sh, view_dirs, covars, bg)
            return dict(zip(_OUTPUTS, outputs))
        out = self.render(
            means, quats, scales, opacities, sh, viewmat, K, width, height,
            sh_degree=sh_degree, background=background, camera=camera, ortho_extent=ortho_extent,
            view_dirs=view_dirs, covars=covars,
        )  # fmt: skip
        return {name: out[name].clone() for name in _OUTPUTS}

    # ------------------------------------------------------------------ backward
    def projection_backward(self, record: FrameRecord, inputs: dict, grads: dict) -> dict:
        """Carry per-Gaussian gradients of the projected centre, conic and colour (``grads`` as
        :meth:`composite_backward` returns) back to the inputs (``inputs`` as
        :func:`prepare_inputs` returns) of the drawn Gaussians: Warp's adjoint of
        :func:`~splatwear.splat.kernels.project_drawn`. Returns float32 gradients
        ``means``, ``quats``, ``scales``, ``covars``, ``sh``, ``view_dirs`` (zeros where absent
        or not drawn) and the drawn Gaussians' ``conic`` (N, 3)."""
        kern = self._kern

        wp, dev, cfg, cam = self._wp, self._wp_device, self.config, record.cam
        ids = record.visible.nonzero().squeeze(1).to(torch.int32)
        n = record.num_gaussians
        zeros = {name: torch.zeros(n, *shape, dtype=torch.float32, device=self.device)
                 for name, shape in (("means", (3,)), ("quats", (4,)), ("scales", (3,)), ("covars", (3, 3)),
                                     ("view_dirs", (3,)), ("xy", (2,)), ("conic", (3,)), ("colour", (3,)))}  # fmt: skip
        zeros["sh"] = torch.zeros_like(inputs["sh"])
        if ids.numel() == 0:
            return zeros
        use_cov, use_dirs = inputs["covars"] is not None, inputs["view_dirs"] is not None

        def arr(t, dtype, dummy):
            return wp.from_torch(t, dtype=dtype) if t is not None else self._dummy[dummy]

        def adj(name, dtype, present):
            return wp.from_torch(zeros[name], dtype=dtype) if present else None

        args = [
            wp.from_torch(ids), wp.from_torch(inputs["means"], dtype=wp.vec3),
            arr(None if use_cov else inputs["quats"], wp.vec4, "vec4"), arr(None if use_cov else inputs["scales"], wp.vec3, "vec3"),
            arr(inputs["covars"], wp.mat33, "mat33"), int(use_cov), wp.from_torch(inputs["sh"], dtype=wp.vec3),
            inputs["sh_degree"], arr(inputs["view_dirs"], wp.vec3, "vec3"), int(use_dirs),
            wp.mat33(*[v for row in cam.rotation for v in row]), wp.vec3(*cam.translation), wp.vec3(*cam.centre),
            wp.vec3(*cam.forward), int(cam.orthographic), cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height, cfg.eps2d,
        ]  # fmt: skip
        adj_args = [
            None, adj("means", wp.vec3, True), adj("quats", wp.vec4, not use_cov), adj("scales", wp.vec3, not use_cov),
            adj("covars", wp.mat33, use_cov), None, adj("sh", wp.vec3, True), None, adj("view_dirs", wp.vec3, use_dirs),
        ] + [None] * (len(args) - 9)  # fmt: skip
        outs = [wp.from_torch(zeros["xy"], dtype=wp.vec2), wp.from_torch(zeros["conic"], dtype=wp.vec3),
                wp.from_torch(zeros["colour"], dtype=wp.vec3)]  # fmt: skip
        adj_outs = [wp.from_torch(grads["xy"].contiguous(), dtype=wp.vec2), wp.from_torch(grads["conic"].contiguous(), dtype=wp.vec3),
                    wp.from_torch(grads["colour"].contiguous(), dtype=wp.vec3)]  # fmt: skip

        def run() -> None:
            wp.launch(kern.project_drawn, dim=ids.numel(), inputs=args, outputs=outs, device=dev)
            wp.launch(kern.project_drawn, dim=ids.numel(), inputs=args, outputs=outs, adj_inputs=adj_args,
                      adj_outputs=adj_outs, adjoint=True, device=dev)  # fmt: skip

        with on_torch_stream(self.device):
            run()
        return zeros

    def record(self) -> FrameRecord:
        """Copies of the last frame's projected Gaussians, tile lists and per-pixel state, for
        :meth:`composite_backward` (Warp backend only)."""
        if self.config.backend != "warp" or getattr(self, "_last_frame", None) is None:
            raise SplatwearError("the backward pass needs render.backend = 'warp' and a rendered frame")
        wp = self._wp
        cam, bg, degree, n = self._last_frame
        start, end, ids = self.tile_lists()
        return FrameRecord(
            cam=cam, background=bg, sh_degree=degree, num_gaussians=n, num_tiles=self._num_tiles,
            splats=wp.clone(self._splats[: max(n, 1)]),
            tile_start=wp.from_torch(start.clone()), tile_end=wp.from_torch(end.clone()),
            gaussian_ids=wp.from_torch(ids.clone()) if self.num_intersections else wp.zeros(1, dtype=wp.int32, device=self._wp_device),
            visible=wp.to_torch(self._touched)[:n].gt(0).clone() if n else torch.zeros(0, dtype=torch.bool, device=self.device),
            last_slot=self._last_slot_t.clone(), final_T=self._pixels["final_T"].clone(),
        )  # fmt: skip

    def composite_backward(self, record: FrameRecord, grad_rgb: torch.Tensor, grad_alpha: torch.Tensor) -> dict:
        """Gradients of a loss w.r.t. each Gaussian's projected quantities, given its gradients
        w.r.t. the ``rgb`` (H, W, 3) and ``alpha`` (H, W) outputs of the frame ``record``:
        ``xy`` (N, 2) px, ``conic`` (N, 3), ``opacity`` (N,), ``colour`` (N, 3), float32."""
        kern = self._kern

        wp, dev, cfg = self._wp, self._wp_device, self.config
        cam, n = record.cam, record.num_gaussians
        h, w, ts = cam.height, cam.width, cfg.tile_size
        tiles_x = (w + ts - 1) // ts
        rows = min(self._threads, record.num_tiles) if self._tile_major else 1
        kw = {"dtype": torch.float32, "device": self.device}
        out = {"xy": torch.zeros(rows, n, 2, **kw), "conic": torch.zeros(rows, n, 3, **kw),
               "opacity": torch.zeros(rows, n, **kw), "colour": torch.zeros(rows, n, 3, **kw)}  # fmt: skip
        if n == 0 or record.gaussian_ids.shape[0] == 0:
            return {k: v.sum(0) for k, v in out.items()}
        grads_wp = [wp.from_torch(out["xy"], dtype=wp.vec2), wp.from_torch(out["conic"], dtype=wp.vec3),
                    wp.from_torch(out["opacity"]), wp.from_torch(out["colour"], dtype=wp.vec3)]  # fmt: skip
        pixel_in = [
            wp.from_torch(record.last_slot),
            wp.from_torch(record.final_T),
            wp.from_torch(grad_rgb.detach().to(torch.float32).contiguous(), dtype=wp.vec3),
            wp.from_torch(grad_alpha.detach().to(torch.float32).contiguous()),
        ]
        rules = [wp.vec3(*record.background), cfg.extent_sigma, cfg.alpha_min, cfg.alpha_max]
        lists = [record.tile_start, record.tile_end, record.gaussian_ids, record.splats]

        def run() -> None:
            if not self._tile_major:
                wp.launch(kern.composite_pixels_backward, dim=(h, w),
                          inputs=[lists[0], lists[2], lists[3], *pixel_in, ts, tiles_x, *rules],
                          outputs=grads_wp, device=dev)  # fmt: skip
                return
            state = wp.empty((h, w), dtype=kern.BackState, device=dev)

            def launch(first: int) -> None:
                wp.launch(kern.composite_tiles_backward, dim=(record.num_tiles - first + rows - 1) // rows,
                          inputs=[*lists, *pixel_in, w, h, ts, tiles_x, record.num_tiles, first, rows, *rules, state],
                          outputs=grads_wp, device=dev)  # fmt: skip

            if rows > 1:  # each thread adds into its own gradient row
                list(self._pool.map(launch, range(rows)))
            else:
                launch(0)

        with on_torch_stream(self.device):
            run()
        return {k: v.sum(0) for k, v in out.items()}


_RASTERIZERS: dict[str, Rasterizer] = {}


def rasterize(
    means: torch.Tensor,
    quats: torch.Tensor | None,
    scales: torch.Tensor | None,
    opacities: torch.Tensor,
    sh: torch.Tensor,
    viewmat: torch.Tensor,
    K: torch.Tensor | None,
    width: int,
    height: int,
    sh_degree: int | None = None,
    background: Sequence[float] | torch.Tensor = (0.0, 0.0, 0.0),
    camera: str = "perspective",
    ortho_extent: Sequence[float] | None = None,
    view_dirs: torch.Tensor | None = None,
    covars: torch.Tensor | None = None,
    stats: ScreenStats | None = None,
) -> dict[str, torch.Tensor]:
    """Render N Gaussians into a ``height``×``width`` image with 3DGS splatting.

    Args (torch tensors on one device, CPU or CUDA; float32 used inside):
        means (N, 3) world positions, metres. quats (N, 4) rotations (w, x, y, z), normalised
        here. scales (N, 3) linear standard deviations, metres. opacities (N,) in [0, 1].
        sh (N, (deg+1)², 3) SH coefficients (3DGS order); ``sh_degree`` uses the first
        (sh_degree+1)² (default: all). viewmat (4, 4) world→camera, OpenCV axes. K (3, 3)
        intrinsics in pixels (pixel (u, v) centred at (u+0.5, v+0.5)). ``camera`` perspective or
        orthographic; ``ortho_extent`` (half_width, half_height) metres for orthographic views
        (then K is ignored; without it K is pixels per metre). ``view_dirs`` (N, 3) overrides
        the SH direction (default: camera centre → mean; orthographic: the view axis).
        ``covars`` (N, 3, 3) world covariances (m²) override quats/scales.

    Returns a dict of fresh tensors on the input device: rgb (H, W, 3), alpha, depth, final_T
    (H, W) float32, dominant_id and last_id (H, W) int64 (−1 where empty); definitions in the
    module docstring. One cached :class:`Rasterizer` per device does the work. When an input
    requires grad (and grad mode is on), ``rgb``, ``alpha`` and ``final_T`` are differentiable
    (:class:`RasterizeFunction`); ``stats`` then receives the densification statistics.
    """
    device = str(means.device) if isinstance(means, torch.Tensor) else "cpu"
    rasterizer = _RASTERIZERS.get(device)
    if rasterizer is None:
        rasterizer = _RASTERIZERS[device] = Rasterizer(device)
    return rasterizer.rasterize(
        means, quats, scales, opacities, sh, viewmat, K, width, height,
        sh_degree=sh_degree, background=background, camera=camera, ortho_extent=ortho_extent,
        view_dirs=view_dirs, covars=covars, stats=stats,
    )  # fmt: skip


class RasterizeFunction(torch.autograd.Function):
    """Autograd face of the Warp rasterizer. Forward: :meth:`Rasterizer.render` (the same
    outputs as without grad) plus a :class:`FrameRecord`. Backward: the compositing kernels
    give per-Gaussian gradients of the projected centre, conic, opacity and colour
    (:meth:`Rasterizer.composite_backward`); the background's gradient is Σ_pixels ∂L/∂rgb ·
    T_final; the rest is torch autograd through the projection
    (:func:`splatwear.splat.reference.project_gaussians`) of the Gaussians that were drawn."""

    @staticmethod
    def forward(ctx, rasterizer, frame, stats, means, quats, scales, opacities, sh, view_dirs, covars, background):
        if rasterizer.config.backend != "warp":
            raise SplatwearError("gradients need render.backend = 'warp' (the gsplat backend is forward only here)")
        out = rasterizer.render(means, quats, scales, opacities, sh, background=background, view_dirs=view_dirs,
                                covars=covars, **frame)  # fmt: skip
        outputs = tuple(out[name].clone() for name in _OUTPUTS)
        ctx.rasterizer, ctx.record, ctx.stats = rasterizer, rasterizer.record(), stats
        if stats is not None:
            stats.visible, stats.means2d_grad, stats.radii = ctx.record.visible, None, None
        ctx.save_for_backward(means, quats, scales, opacities, sh, view_dirs, covars, background)
        ctx.mark_non_differentiable(outputs[2], outputs[3], outputs[5])
        return outputs

    @staticmethod
    def backward(ctx, g_rgb, g_alpha, _g_depth, _g_dominant, g_final_t, _g_last):
        record, rast = ctx.record, ctx.rasterizer
        saved = ctx.saved_tensors
        means, background = saved[0], saved[7]
        h, w = record.cam.height, record.cam.width
        kw = {"dtype": torch.float32, "device": means.device}
        g_rgb = torch.zeros(h, w, 3, **kw) if g_rgb is None else g_rgb.float()
        g_alpha = torch.zeros(h, w, **kw) if g_alpha is None else g_alpha.float()
        if g_final_t is not None:
            g_alpha = g_alpha - g_final_t.float()
        grads = rast.composite_backward(record, g_rgb, g_alpha)
        inputs = prepare_inputs(*saved[:5], record.sh_degree, saved[5], saved[6])
        projected = rast.projection_backward(record, inputs, grads)
        projected["opacities"] = grads["opacity"]
        needs = ctx.needs_input_grad[3:]
        result: list = [None, None, None]
        for name, orig, need in zip(("means", "quats", "scales", "opacities", "sh", "view_dirs", "covars"), saved[:7], needs):
            result.append(projected[name].to(orig.dtype) if need else None)
        result.append((g_rgb * record.final_T[..., None]).sum((0, 1)).to(background) if needs[7] else None)
        if ctx.stats is not None:
            a, b, c = projected["conic"].unbind(-1)
            lam_min = 0.5 * (a + c) - torch.sqrt((0.5 * (a - c)) ** 2 + b * b)
            radii = rast.config.extent_sigma / torch.sqrt(lam_min.clamp(min=1e-12))
            ctx.stats.means2d_grad = grads["xy"]
            ctx.stats.radii = torch.where(record.visible, radii, torch.zeros_like(radii))
        return tuple(result)
