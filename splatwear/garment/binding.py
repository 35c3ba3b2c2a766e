"""Binding of Gaussians to the triangles of a simulation mesh (paper §3.3).

Gaussian i is bound to its nearest rest triangle t_i, anchored at the vertex a_i of t_i
nearest to its mean μ_i, with the rest offset r_i = μ_i − X_{a_i}. Skinned, its mean is
x_{a_i} + F_{t_i} r_i (:mod:`splatwear.skin`); under the identity deformation (F = I) this
gives back μ_i. Any vertex of t_i gives the same skinned mean because F maps the triangle's
edges exactly; the nearest one keeps |r| small.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from splatwear.core import closest_points_on_triangles
from splatwear.errors import SplatwearError
from splatwear.skin import closest_triangles
from splatwear.splat import GaussianSet

__all__ = ["Binding", "bind_gaussians"]


@dataclass
class Binding:
    """Per Gaussian: ``triangle`` (N,) int64, ``anchor`` (N,) int64 vertex index (a vertex of
    that triangle) and ``offset`` (N,3) float32, the rest-space r in metres."""

    triangle: torch.Tensor
    anchor: torch.Tensor
    offset: torch.Tensor

    def __post_init__(self):
        self.triangle = torch.as_tensor(self.triangle)
        self.anchor = torch.as_tensor(self.anchor, device=self.triangle.device)
        self.offset = torch.as_tensor(self.offset, device=self.triangle.device)
        n = self.triangle.shape[0] if self.triangle.ndim == 1 else -1
        for name, value, shape in (("triangle", self.triangle, (n,)), ("anchor", self.anchor, (n,)), ("offset", self.offset, (n, 3))):
            if n < 0 or tuple(value.shape) != shape:
                raise SplatwearError(f"Binding.{name} must have shape {shape if n >= 0 else '(N,)'}, got {tuple(value.shape)}")
        if self.triangle.is_floating_point() or self.anchor.is_floating_point():
            raise SplatwearError("Binding.triangle and Binding.anchor must be integer indices")
        if not self.offset.is_floating_point():
            raise SplatwearError("Binding.offset must be floating point")
        self.triangle = self.triangle.long()
        self.anchor = self.anchor.long()
        self.offset = self.offset.float()

    def __len__(self) -> int:
        return self.triangle.shape[0]

    @property
    def device(self) -> torch.device:
        return self.triangle.device

    def to(self, device: str | torch.device) -> "Binding":
        return Binding(self.triangle.to(device), self.anchor.to(device), self.offset.to(device))

    def __getitem__(self, index) -> "Binding":
        """The entries of a slice, index list or boolean mask (matching ``GaussianSet[index]``)."""
        if isinstance(index, int):
            index = slice(index, index + 1 if index != -1 else None)
        elif not isinstance(index, slice):
            index = torch.as_tensor(index, device=self.device)
        return Binding(self.triangle[index], self.anchor[index], self.offset[index])

    @staticmethod
    def cat(bindings, vertex_offsets, triangle_offsets) -> "Binding":
        """Concatenate bindings of meshes that are concatenated with these vertex/triangle offsets."""
        return Binding(
            torch.cat([b.triangle + t for b, t in zip(bindings, triangle_offsets)]),
            torch.cat([b.anchor + v for b, v in zip(bindings, vertex_offsets)]),
            torch.cat([b.offset for b in bindings]),
        )

    def check(self, num_vertices: int, triangles: torch.Tensor) -> None:
        """Raise :class:`SplatwearError` unless every triangle index is in range and every
        anchor is a vertex of its triangle."""
        if not len(self):
            return
        num_triangles = triangles.shape[0]
        if int(self.triangle.min()) < 0 or int(self.triangle.max()) >= num_triangles:
            raise SplatwearError(
                f"binding triangle indices span [{int(self.triangle.min())}, {int(self.triangle.max())}], the mesh has {num_triangles} triangles"
            )
        if int(self.anchor.min()) < 0 or int(self.anchor.max()) >= num_vertices:
            raise SplatwearError(
                f"binding anchor indices span [{int(self.anchor.min())}, {int(self.anchor.max())}], the mesh has {num_vertices} vertices"
            )
        corners = triangles.to(self.device).long()[self.triangle]
        outside = ~(corners == self.anchor[:, None]).any(dim=1)
        if bool(outside.any()):
            first = int(torch.nonzero(outside)[0, 0])
            raise SplatwearError(f"{int(outside.sum())} binding anchors are not vertices of their triangle (first: Gaussian {first})")

    def rest_means(self, vertices: torch.Tensor) -> torch.Tensor:
        """X_anchor + r (N,3): the means reproduced by the identity deformation."""
        return vertices.to(self.device)[self.anchor] + self.offset

    def distances(self, vertices: torch.Tensor, triangles: torch.Tensor, means: torch.Tensor) -> torch.Tensor:
        """Distance (N,) in metres of each mean to its bound rest triangle (for validation)."""
        x = vertices.to(self.device).double()[triangles.to(self.device).long()[self.triangle]]
        p = means.to(self.device).double()
        return torch.linalg.norm(closest_points_on_triangles(p, x[:, 0], x[:, 1], x[:, 2])[0] - p, dim=1).float()


def bind_gaussians(vertices: torch.Tensor, triangles: torch.Tensor, gaussians: GaussianSet | torch.Tensor) -> Binding:
    """Bind each Gaussian (a :class:`GaussianSet` or means (N,3)) to its nearest triangle of the
    rest mesh ``vertices`` (V,3), ``triangles`` (F,3), by a Warp BVH query (O(N log F)).
    Returns a :class:`Binding` on the device of ``vertices``."""

    means = gaussians.means if isinstance(gaussians, GaussianSet) else torch.as_tensor(gaussians)
    vertices = torch.as_tensor(vertices).float()
    device = vertices.device
    means = means.to(device=device, dtype=torch.float32)
    triangles = torch.as_tensor(triangles).to(device)
    face, _ = closest_triangles(vertices, triangles, means)
    corners = triangles.long()[face]  # (N, 3)
    gaps = torch.linalg.norm(vertices[corners] - means[:, None, :], dim=2)
    anchor = corners.gather(1, gaps.argmin(dim=1, keepdim=True)).squeeze(1)
    return Binding(face, anchor, means - vertices[anchor])
