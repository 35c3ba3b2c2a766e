"""The layered scene: the body and its garments, inner → outer, as one set of index arrays.

Every stage after the simulation sees the outfit as one scene (docs/architecture.md): the
parts' vertices concatenated in layer order (body first, then the garments inner → outer),
their triangles offset into that vertex list, a layer id per triangle (0 body, 1 innermost
garment, …), and, for parts with Gaussians, a scene triangle, layer, opacity and SH block per
Gaussian. :class:`LayeredScene` builds these once per outfit; the per-part slices address
each part's rows. The try-on session, the layer benchmark and the synthetic test scenes all
build their scene with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from splatwear.errors import SplatwearError
from splatwear.layers.resolver import gaussian_triangle_index, triangle_layers

__all__ = ["ScenePart", "LayeredScene"]


@dataclass(frozen=True)
class ScenePart:
    """One part of a layered scene (the body or a garment).

    ``vertices`` (V, 3) float32 m (the rest / correct state), ``triangles`` (F, 3) int64
    indexing them. Parts with Gaussians also give ``gaussian_triangle`` (G,) int64 (the local
    triangle each Gaussian is bound to, ``Binding.triangle``), ``opacities`` (G,) in [0, 1] and
    ``sh`` (G, C, 3) SH coefficients (C = (degree + 1)²)."""

    name: str
    vertices: torch.Tensor
    triangles: torch.Tensor
    gaussian_triangle: torch.Tensor | None = None
    opacities: torch.Tensor | None = None
    sh: torch.Tensor | None = None

    @classmethod
    def from_asset(cls, name: str, vertices, triangles, binding, gaussians) -> "ScenePart":
        """A part from a mesh, its :class:`~splatwear.skin.Binding` and its
        :class:`~splatwear.splat.GaussianSet`."""
        return cls(name, torch.as_tensor(vertices), torch.as_tensor(triangles), binding.triangle, gaussians.opacities, gaussians.sh)

    @property
    def num_gaussians(self) -> int:
        return 0 if self.opacities is None else int(self.opacities.shape[0])


class LayeredScene:
    """Parts inner → outer (body first) concatenated on ``device``.

    Attributes (all on ``device``):

    - ``vertices`` (Vt, 3) float32 m: the parts' vertices in order (the rest / correct state;
      per-frame states are other (Vt, 3) tensors in the same order);
    - ``triangles`` (Ft, 3) int64 scene vertex indices; ``triangle_layer`` (Ft,) int32 layer
      of each triangle; ``always_visible`` (Ft,) bool (the body's always-visible prefix, the
      rest False) or None; ``garment_shells`` (Vg,) int32 level-set shell of each garment vertex
      in scene order (1 = next to the skin; :func:`splatwear.garment.layering.garment_shells`) or
      None (each garment's place in the list);
    - ``gaussian_triangle`` (N,) int64 scene triangle per Gaussian, ``gaussian_layer`` (N,)
      int64, ``opacities`` (N,) float32, ``sh`` (N, C, 3) float32 zero-padded to the highest
      ``sh_degree`` of the parts;
    - ``vertex_slices`` / ``triangle_slices`` / ``gaussian_slices``: rows of each part.
    """

    def __init__(self, parts: Sequence[ScenePart], always_visible: torch.Tensor | None = None, device: str = "cpu", garment_shells=None):
        parts = list(parts)
        if not parts:
            raise SplatwearError("LayeredScene: at least one part (the body) is needed")
        with_gaussians = [p.opacities is not None for p in parts]
        if any(with_gaussians) and not all(with_gaussians):
            raise SplatwearError("LayeredScene: either every part has Gaussians or none has")
        self.parts = parts
        self.names = [p.name for p in parts]
        self.device = str(device)
        self.vertex_slices, self.triangle_slices, self.gaussian_slices = [], [], []
        verts, tris = [], []
        v0 = f0 = g0 = 0
        for part in parts:
            nv, nf, ng = int(part.vertices.shape[0]), int(part.triangles.shape[0]), part.num_gaussians
            self.vertex_slices.append(slice(v0, v0 + nv))
            self.triangle_slices.append(slice(f0, f0 + nf))
            self.gaussian_slices.append(slice(g0, g0 + ng))
            verts.append(part.vertices.detach().to("cpu", torch.float32))
            tris.append(part.triangles.detach().to("cpu", torch.int64) + v0)
            v0, f0, g0 = v0 + nv, f0 + nf, g0 + ng
        dev = self.device
        self.vertices = torch.cat(verts).to(dev)
        self.triangles = torch.cat(tris).to(dev)
        self.triangle_counts = [int(p.triangles.shape[0]) for p in parts]
        self.vertex_counts = [int(p.vertices.shape[0]) for p in parts]
        self.triangle_layer = triangle_layers(self.triangle_counts, dev)
        self.always_visible = None
        if always_visible is not None:
            mask = torch.as_tensor(always_visible).detach().to("cpu", torch.bool).reshape(-1)
            if mask.shape[0] > f0:
                raise SplatwearError(f"LayeredScene: always_visible has {mask.shape[0]} entries for {f0} triangles")
            full = torch.zeros(f0, dtype=torch.bool)
            full[: mask.shape[0]] = mask
            self.always_visible = full.to(dev)
        self.garment_shells = None
        if garment_shells is not None:
            shells = [torch.as_tensor(sh).to("cpu", torch.int32).reshape(-1) for sh in garment_shells]
            if [int(sh.shape[0]) for sh in shells] != self.vertex_counts[1:]:
                raise SplatwearError(f"LayeredScene: garment_shells must give one shell per garment vertex {self.vertex_counts[1:]}")
            self.garment_shells = torch.cat(shells or [torch.zeros(0, dtype=torch.int32)]).to(dev)
        self.num_gaussians = g0
        if not any(with_gaussians):
            self.gaussian_triangle = self.gaussian_layer = self.opacities = self.sh = None
            self.sh_degree = 0
            return
        bindings = [p.gaussian_triangle.detach().to("cpu", torch.int64) for p in parts]
        self.gaussian_triangle = gaussian_triangle_index(bindings, self.triangle_counts).to(dev)
        self.gaussian_layer = torch.cat([torch.full((p.num_gaussians,), i, dtype=torch.int64) for i, p in enumerate(parts)]).to(dev)
        coeffs = max(int(p.sh.shape[1]) for p in parts)
        self.sh_degree = int(round(coeffs**0.5)) - 1
        self.opacities = torch.cat([p.opacities for p in parts]).to(dev, torch.float32).contiguous()
        sh = torch.zeros((g0, coeffs, 3), dtype=torch.float32, device=dev)
        for part, sl in zip(parts, self.gaussian_slices):
            src = part.sh.to(dev, torch.float32)
            sh[sl, : src.shape[1]] = src
        self.sh = sh

    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])
