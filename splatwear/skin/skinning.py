"""Gaussian skinning to a deforming triangle mesh (paper §3.3), torch tensors in and out.

For each triangle, F = D · D_rest⁻¹ from its implicit tetrahedron (see
:mod:`splatwear.skin.kernels` for the maths) and R, the polar rotation of F. A Gaussian
bound to triangle t with anchor vertex a and rest offset r (:class:`splatwear.garment.Binding`)
moves to mean x_a + F_t r with covariance F_t Σ F_tᵀ; its SH colour is looked up along
d_rest = R_tᵀ d, d the world view direction. Everything runs in Warp kernels on the device of
the inputs (CPU or CUDA, one code path) over preallocated buffers, and only over the Gaussians
asked for (and the triangles they sit on).
"""

from __future__ import annotations

import torch

from splatwear.errors import SplatwearError
from splatwear.core import init_warp, quat_to_matrix, torch_stream, warp_device
from splatwear.splat import GaussianSet

__all__ = ["TriangleGradients", "GaussianSkinner", "deformation_gradients", "skin_gaussians", "closest_triangles"]

_MIN_REST_AREA = 1e-10  # m²: rest triangles smaller than this have no deformation gradient


def _check_vertices(name: str, vertices: torch.Tensor, count: int | None = None) -> None:
    if not isinstance(vertices, torch.Tensor) or vertices.ndim != 2 or vertices.shape[1] != 3:
        shape = tuple(vertices.shape) if isinstance(vertices, torch.Tensor) else type(vertices).__name__
        raise SplatwearError(f"{name} must be a (V, 3) tensor, got {shape}")
    if count is not None and vertices.shape[0] != count:
        raise SplatwearError(f"{name} has {vertices.shape[0]} vertices, the rest mesh has {count}")


def _check_triangles(triangles: torch.Tensor, num_vertices: int) -> torch.Tensor:
    triangles = torch.as_tensor(triangles)
    if triangles.ndim != 2 or triangles.shape[1] != 3 or triangles.is_floating_point():
        raise SplatwearError(f"triangles must be an (F, 3) integer tensor, got {tuple(triangles.shape)} {triangles.dtype}")
    if triangles.numel() and (int(triangles.min()) < 0 or int(triangles.max()) >= num_vertices):
        raise SplatwearError(f"triangle vertex indices must lie in [0, {num_vertices}), got [{int(triangles.min())}, {int(triangles.max())}]")
    return triangles


class TriangleGradients:
    """Deformation gradients F (F,3,3) and polar rotations R (F,3,3) of one mesh topology.

    ``rest_vertices`` (V,3) metres, ``triangles`` (F,3) integer. D_rest⁻¹ is computed once, in
    float64. Rest triangles with area below 1e-10 m² are marked in :attr:`degenerate` and get
    F = 0. The F/R buffers are owned and overwritten by each :meth:`compute`.
    """

    def __init__(self, rest_vertices: torch.Tensor, triangles: torch.Tensor, device: str | torch.device | None = None):
        wp = init_warp()

        _check_vertices("rest_vertices", rest_vertices)
        self.device = torch.device(device) if device is not None else rest_vertices.device
        triangles = _check_triangles(triangles, rest_vertices.shape[0])
        self.num_vertices = rest_vertices.shape[0]
        self.num_triangles = triangles.shape[0]
        x = rest_vertices.detach().double().cpu()[triangles.long().cpu()]
        e1, e2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
        n = torch.linalg.cross(e1, e2)
        twice_area = torch.linalg.norm(n, dim=1)
        self.degenerate = (twice_area < 2 * _MIN_REST_AREA).to(self.device)
        n = n / torch.sqrt(twice_area.clamp_min(1e-300))[:, None]
        frames = torch.stack([e1, e2, n], dim=2)
        frames[self.degenerate.cpu()] = torch.eye(3, dtype=torch.float64)
        inverse = torch.linalg.inv(frames)
        inverse[self.degenerate.cpu()] = 0.0
        self.rest_inverse = inverse.float().to(self.device).contiguous()
        self.triangles = triangles.to(device=self.device, dtype=torch.int32).contiguous()
        self.f = torch.zeros(self.num_triangles, 3, 3, device=self.device)
        self.r = torch.zeros(self.num_triangles, 3, 3, device=self.device)
        self.stamp = torch.zeros(self.num_triangles, dtype=torch.int32, device=self.device)
        self._wp = {
            "triangles": wp.from_torch(self.triangles),
            "rest_inverse": wp.from_torch(self.rest_inverse, dtype=wp.mat33),
            "stamp": wp.from_torch(self.stamp),
            "f": wp.from_torch(self.f, dtype=wp.mat33),
            "r": wp.from_torch(self.r, dtype=wp.mat33),
        }

    def compute(self, vertices: torch.Tensor, current: int = -1, rotations: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """F and R for the deformed ``vertices`` (V,3): for every triangle when ``current`` < 0,
        else only where :attr:`stamp` equals ``current`` (other rows keep stale values). With
        ``rotations=False`` the SVDs are skipped and R keeps stale values."""
        wp = init_warp()

        from splatwear.skin.kernels import triangle_gradients_kernel

        _check_vertices("vertices", vertices, self.num_vertices)
        vertices = vertices.detach().to(device=self.device, dtype=torch.float32).contiguous()
        if self.num_triangles:
            w = self._wp
            wp.launch(
                triangle_gradients_kernel,
                dim=self.num_triangles,
                inputs=[wp.from_torch(vertices, dtype=wp.vec3), w["triangles"], w["rest_inverse"], w["stamp"], int(current), int(rotations)],
                outputs=[w["f"], w["r"]],
                device=warp_device(self.device),
                stream=torch_stream(self.device),
            )
        return self.f, self.r


class GaussianSkinner:
    """Skins the Gaussians of one garment (or the body) to its deforming mesh.

    ``rest_vertices`` (V,3) and ``triangles`` (F,3): the rest mesh the ``binding`` refers to;
    ``gaussians``: the rest-pose :class:`GaussianSet` (N). Buffers for N outputs are allocated
    once; :meth:`deform` fills the first M rows and returns views of them, valid until the next
    call (clone to keep them).
    """

    def __init__(self, rest_vertices, triangles, binding, gaussians: GaussianSet, device: str | torch.device | None = None):
        wp = init_warp()

        self.device = torch.device(device) if device is not None else gaussians.device
        self.gradients = TriangleGradients(rest_vertices, triangles, self.device)
        n = len(gaussians)
        if len(binding) != n:
            raise SplatwearError(f"binding has {len(binding)} entries for {n} Gaussians")
        binding = binding.to(self.device)
        binding.check(self.gradients.num_vertices, self.gradients.triangles)
        on_degenerate = self.gradients.degenerate[binding.triangle]
        if bool(on_degenerate.any()):
            first = int(binding.triangle[on_degenerate][0])
            raise SplatwearError(
                f"{int(on_degenerate.sum())} Gaussians are bound to degenerate rest triangles (area < {_MIN_REST_AREA} m², "
                f"e.g. triangle {first})"
            )
        self.num_gaussians = n
        self.triangle = binding.triangle.to(torch.int32).contiguous()
        self.anchor = binding.anchor.to(torch.int32).contiguous()
        self.offset = binding.offset.to(torch.float32).contiguous()
        gaussians = gaussians.to(self.device)
        # M = R(q) S, so Σ = M Mᵀ and the deformed covariance (F M)(F M)ᵀ is symmetric PSD by construction
        self.rest_sqrt_cov = (quat_to_matrix(gaussians.quats) * gaussians.scales[:, None, :]).contiguous()
        self.all_ids = torch.arange(n, dtype=torch.int64, device=self.device)
        self.means = torch.zeros(n, 3, device=self.device)
        self.covars = torch.zeros(n, 3, 3, device=self.device)
        self.rotations = torch.zeros(n, 3, 3, device=self.device)
        self.view_dirs = torch.zeros(n, 3, device=self.device)
        self._count = 0
        self._stamp = 0
        self.selected = self.all_ids  # Gaussian ids of the last deform's rows
        self._wp = {
            "triangle": wp.from_torch(self.triangle),
            "anchor": wp.from_torch(self.anchor),
            "offset": wp.from_torch(self.offset, dtype=wp.vec3),
            "rest_sqrt_cov": wp.from_torch(self.rest_sqrt_cov, dtype=wp.mat33),
            "means": wp.from_torch(self.means, dtype=wp.vec3),
            "covars": wp.from_torch(self.covars, dtype=wp.mat33),
            "rotations": wp.from_torch(self.rotations, dtype=wp.mat33),
            "view_dirs": wp.from_torch(self.view_dirs, dtype=wp.vec3),
        }

    @classmethod
    def from_garment(cls, garment, device: str | torch.device | None = None) -> "GaussianSkinner":
        """From anything with ``vertices``, ``triangles``, ``binding`` and ``gaussians`` (a Garment)."""
        return cls(garment.vertices, garment.triangles, garment.binding, garment.gaussians, device)

    def select(self, mask=None) -> torch.Tensor:
        """Gaussian ids (M,) int64 on the device: all for None, ``nonzero(mask)`` (ascending) for a
        boolean (N,) mask, or the given index list (any order, repeats allowed)."""
        if mask is None:
            return self.all_ids
        mask = torch.as_tensor(mask, device=self.device)
        if mask.dtype == torch.bool:
            if mask.shape != (self.num_gaussians,):
                raise SplatwearError(f"Gaussian mask must have shape ({self.num_gaussians},), got {tuple(mask.shape)}")
            return torch.nonzero(mask).squeeze(1)
        if mask.is_floating_point() or mask.ndim != 1:
            raise SplatwearError(f"Gaussian selection must be a boolean mask or a 1-D index list, got {tuple(mask.shape)} {mask.dtype}")
        ids = mask.to(torch.int64).contiguous()
        if ids.numel() and (int(ids.min()) < 0 or int(ids.max()) >= self.num_gaussians):
            raise SplatwearError(f"Gaussian indices must lie in [0, {self.num_gaussians})")
        return ids

    def gaussians_on(self, triangle_mask: torch.Tensor) -> torch.Tensor:
        """Ids (ascending) of the Gaussians bound to triangles where ``triangle_mask`` (F,) is true."""
        return torch.nonzero(triangle_mask.to(self.device)[self.triangle.long()]).squeeze(1)

    def deform(self, vertices: torch.Tensor, mask=None, rotations: bool = True, out=None, view_from=None):
        """Skin the selected Gaussians (see :meth:`select`) to the deformed ``vertices`` (V,3).

        Returns ``(means (M,3), covars (M,3,3), rotations (M,3,3) or None)``: row m belongs to
        Gaussian ``select(mask)[m]`` (kept as :attr:`selected` until the next call; a boolean
        mask costs one ``nonzero`` and no range check, an index list is range-checked). With a selection, F and R are computed only for the
        triangles those Gaussians sit on; ``rotations=False`` also skips the polar rotations (degree-0 SH
        needs no view rotation).

        ``view_from`` (3,), a camera centre (needs ``rotations``): the same launch also writes the
        rest-frame view directions that :meth:`rest_view_dirs` gives. ``out``: optional
        ``(means, covars, view_dirs)`` float32 tensors of at least M rows on this device (e.g.
        slices of a scene's buffers) to write instead of this skinner's own buffers; the returned
        means and covars are then their first M rows.
        """
        wp = init_warp()

        from splatwear.skin.kernels import mark_triangles_kernel, skin_gaussians_kernel

        if view_from is not None and not rotations:
            raise SplatwearError("deform: view_from needs rotations=True (the view directions are rotated into the rest frame)")
        ids = self.selected = self.select(mask)
        m = ids.shape[0]
        wdevice, stream = warp_device(self.device), torch_stream(self.device)
        vertices = vertices.detach().to(device=self.device, dtype=torch.float32).contiguous()
        grads = self.gradients
        if mask is None:
            current = -1
        else:
            self._stamp = self._stamp + 1 if self._stamp < 2**31 - 2 else 1
            if self._stamp == 1:
                grads.stamp.zero_()
            current = self._stamp
        w = self._wp
        targets = (w["means"], w["covars"], w["view_dirs"])
        if out is not None:
            targets = tuple(_out_rows(t, m, shape, self.device) for t, shape in zip(out, ((3,), (3, 3), (3,))))
            targets = tuple(wp.from_torch(t, dtype=d) for t, d in zip(targets, (wp.vec3, wp.mat33, wp.vec3)))
        centre = (0.0, 0.0, 0.0) if view_from is None else torch.as_tensor(view_from, dtype=torch.float32).reshape(3).tolist()
        wp_ids = wp.from_torch(ids, dtype=wp.int64)
        if current >= 0 and m:
            wp.launch(mark_triangles_kernel, dim=m, inputs=[wp_ids, w["triangle"], grads._wp["stamp"], current],
                      device=wdevice, stream=stream)  # fmt: skip
        grads.compute(vertices, current, rotations)
        if m:
            wp.launch(
                skin_gaussians_kernel,
                dim=m,
                inputs=[wp_ids, w["triangle"], w["anchor"], w["offset"], w["rest_sqrt_cov"],
                        wp.from_torch(vertices, dtype=wp.vec3), grads._wp["f"], grads._wp["r"], int(rotations),
                        int(view_from is not None), wp.vec3(*centre)],  # fmt: skip
                outputs=[targets[0], targets[1], w["rotations"], targets[2]],
                device=wdevice,
                stream=stream,
            )
        self._count = m if rotations else -1
        means, covars = (self.means, self.covars) if out is None else out[:2]
        return means[:m], covars[:m], (self.rotations[:m] if rotations else None)

    def rest_view_dirs(self, camera_centre) -> torch.Tensor:
        """d_rest = Rᵀ (mean − camera centre) (M,3), not unit, for the Gaussians of the last
        :meth:`deform` (which must have computed rotations): the rasterizer's ``view_dirs``."""
        wp = init_warp()

        from splatwear.skin.kernels import rest_view_dirs_kernel

        if self._count < 0:
            raise SplatwearError("rest_view_dirs needs the rotations: call deform(..., rotations=True) first")
        centre = torch.as_tensor(camera_centre, dtype=torch.float32).reshape(3).tolist()
        if self._count:
            w = self._wp
            wp.launch(rest_view_dirs_kernel, dim=self._count, inputs=[w["means"], w["rotations"], wp.vec3(*centre)],
                      outputs=[w["view_dirs"]], device=warp_device(self.device), stream=torch_stream(self.device))  # fmt: skip
        return self.view_dirs[: self._count]


def _out_rows(tensor, rows: int, shape: tuple, device) -> torch.Tensor:
    """``tensor``[:rows], checked as an ``out`` buffer of :meth:`GaussianSkinner.deform`."""
    if (not isinstance(tensor, torch.Tensor) or tensor.dtype != torch.float32 or tensor.device.type != device.type or (tensor.device.index or 0) != (device.index or 0)
            or tuple(tensor.shape[1:]) != shape or tensor.shape[0] < rows or not tensor.is_contiguous()):
        raise SplatwearError(f"deform: out buffers must be contiguous float32 ({rows}+, {', '.join(map(str, shape))}) tensors on {device}, "
                             f"got {tuple(getattr(tensor, 'shape', ()))} {getattr(tensor, 'dtype', type(tensor).__name__)}")  # fmt: skip
    return tensor[:rows]


def deformation_gradients(rest_vertices, triangles, vertices) -> tuple[torch.Tensor, torch.Tensor]:
    """F (F,3,3) and its polar rotation R (F,3,3) per triangle (new tensors, device of ``vertices``).
    For repeated calls keep a :class:`TriangleGradients` instead."""
    f, r = TriangleGradients(rest_vertices, triangles, vertices.device).compute(vertices)
    return f.clone(), r.clone()


def skin_gaussians(garment, vertices, mask=None):
    """One-off skinning of ``garment`` (``vertices``, ``triangles``, ``binding``, ``gaussians``
    attributes) to deformed ``vertices``: ``(means, covars, rotations)`` as in
    :meth:`GaussianSkinner.deform`. For a frame loop keep a :class:`GaussianSkinner`."""
    return GaussianSkinner.from_garment(garment, vertices.device).deform(vertices, mask)


def closest_triangles(vertices: torch.Tensor, triangles: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest triangle (N,) int64 of each point (N,3) and the closest point on it (N,3), by a
    Warp BVH query (``wp.mesh_query_point_no_sign``). Degenerate triangles are never returned."""
    wp = init_warp()

    from splatwear.skin.kernels import closest_triangle_kernel

    _check_vertices("vertices", vertices)
    _check_vertices("points", points)
    triangles = _check_triangles(triangles, vertices.shape[0])
    device = vertices.device
    n = points.shape[0]
    face = torch.full((n,), -1, dtype=torch.int32, device=device)
    closest = torch.zeros(n, 3, device=device)
    if n and triangles.shape[0]:
        wdevice = warp_device(device)
        verts = wp.from_torch(vertices.detach().float().contiguous(), dtype=wp.vec3)
        indices = wp.from_torch(triangles.to(device=device, dtype=torch.int32).reshape(-1).contiguous())
        mesh = wp.Mesh(points=verts, indices=indices)
        pts = points.detach().to(device=device, dtype=torch.float32).contiguous()
        wp.launch(closest_triangle_kernel, dim=n, inputs=[mesh.id, wp.from_torch(pts, dtype=wp.vec3), 1.0e10],
                  outputs=[wp.from_torch(face), wp.from_torch(closest, dtype=wp.vec3)], device=wdevice,
                  stream=torch_stream(device))  # fmt: skip
        wp.synchronize_device(wdevice)
    if n and bool((face < 0).any()):
        raise SplatwearError(f"{int((face < 0).sum())} points found no triangle (the mesh has no non-degenerate triangle)")
    return face.long(), closest
