"""The paper's Fig. 8 baselines: garments on level sets of the body's signed distance.

Each garment layer l (1 = innermost) is given one offset o_l (m) from the body surface.
Per frame, before skinning and drawing *every* Gaussian, the garment vertices are moved
(render only: the simulation keeps its own state):

- ``levelset_inside`` (Fig. 8 A): a vertex inside its level set (φ < o_l) is projected onto it;
- ``levelset_exact`` (Fig. 8 B): every vertex is projected onto its level set (φ = o_l).

φ is the signed distance to the posed body mesh (a closed triangle mesh; a Warp BVH refitted
each frame). Projection: x' = p + o_l · n with p the closest body point and n the outward unit
direction (x − p)/|x − p| · sign. Offsets beyond those given continue with the last spacing
(:func:`layer_offsets`); the defaults (``LayerConfig.levelset_offsets``) were tuned on the
benchmark's tuning scenes (docs/layers.md).
"""

from __future__ import annotations

from typing import Sequence

import torch

from splatwear.core import launches_on_torch_stream, warp_device
from splatwear.errors import SplatwearError

__all__ = ["LevelSetProjector", "LEVELSET_METHODS", "layer_offsets"]

LEVELSET_METHODS = {"levelset_inside": "inside", "levelset_exact": "exact"}
"""Method name → projection mode (Fig. 8 A, B)."""


def layer_offsets(offsets: Sequence[float], garments: int) -> list[float]:
    """Offsets (m) of ``garments`` layers, innermost first: ``offsets`` extended by repeating its
    last spacing (or its single value's spacing from 0)."""
    given = [float(o) for o in offsets]
    if not given:
        raise SplatwearError("layers.levelset_offsets: give at least one offset (m)")
    if any(b <= a for a, b in zip(given, given[1:])):
        raise SplatwearError(f"layers.levelset_offsets must increase outwards, got {given}")
    step = given[-1] - given[-2] if len(given) > 1 else given[0]
    while len(given) < garments:
        given.append(given[-1] + step)
    return given[:garments]


class LevelSetProjector:
    """Render-only level-set projection of the garment vertices of one scene.

    ``body_triangles`` (Fb, 3) int index the first ``vertex_counts[0]`` scene vertices (the
    body); ``vertex_counts`` = [body, innermost garment, …] vertices per part in scene order;
    ``offsets`` (m) per garment layer (see :func:`layer_offsets`); ``mode`` "inside" or "exact";
    ``shells`` (Vg,) int ≥ 1 per garment vertex puts each vertex on the level of its shell
    instead of its garment's place in the list (:attr:`LayeredScene.garment_shells`).
    :meth:`project` returns an internal (Vt, 3) buffer, overwritten by the next call.
    """

    def __init__(self, body_triangles: torch.Tensor, vertex_counts: Sequence[int], offsets: Sequence[float], mode: str, device: str = "cpu",
                 max_distance: float = 1.0, shells: torch.Tensor | None = None):  # fmt: skip
        import warp as wp

        wp.init()
        from splatwear.layers import kernels

        if mode not in ("inside", "exact"):
            raise SplatwearError(f"level-set mode must be 'inside' or 'exact', got {mode!r}")
        counts = [int(c) for c in vertex_counts]
        if not counts or min(counts) < 0 or counts[0] < 3:
            raise SplatwearError(f"LevelSetProjector: vertex_counts must start with the body's (≥ 3), got {counts}")
        tris = torch.as_tensor(body_triangles)
        if tris.ndim != 2 or tris.shape[1] != 3 or tris.shape[0] == 0 or int(tris.min()) < 0 or int(tris.max()) >= counts[0]:
            raise SplatwearError(f"LevelSetProjector: body_triangles must be (F, 3) indices into the {counts[0]} body vertices")
        self._wp, self._kern, self._wdev = wp, kernels, warp_device(device)
        self.device = device
        self.mode = mode
        self.exact = int(mode == "exact")
        self.max_distance = float(max_distance)
        self.num_body = counts[0]
        if shells is None:  # each garment on the shell of its place in the list
            self.offsets = layer_offsets(offsets, len(counts) - 1) if len(counts) > 1 else []
            self._level = torch.cat([torch.full((c,), o, dtype=torch.float32) for c, o in zip(counts[1:], self.offsets)] or [torch.zeros(0)]).to(device)
        else:  # per vertex (an outfit with a bottom: the garments under each vertex at rest)
            shells = torch.as_tensor(shells).to("cpu", torch.int64).reshape(-1)
            if shells.shape[0] != sum(counts[1:]) or (shells.numel() and int(shells.min()) < 1):
                raise SplatwearError(f"LevelSetProjector: shells must be one int ≥ 1 per garment vertex ({sum(counts[1:])})")
            self.offsets = layer_offsets(offsets, int(shells.max())) if shells.numel() else []
            self._level = torch.tensor(self.offsets, dtype=torch.float32)[shells - 1].to(device) if shells.numel() else torch.zeros(0, device=device)
        self._body = torch.zeros((counts[0], 3), dtype=torch.float32, device=device)
        self._indices = tris.to(device=device, dtype=torch.int32).reshape(-1).contiguous()
        self._mesh = wp.Mesh(points=wp.from_torch(self._body, dtype=wp.vec3), indices=wp.from_torch(self._indices))
        self._out = torch.zeros((sum(counts), 3), dtype=torch.float32, device=device)

    @launches_on_torch_stream
    def project(self, vertices: torch.Tensor) -> torch.Tensor:
        """(Vt, 3) scene vertices with the garments' moved onto / outside their level sets."""
        wp = self._wp
        if tuple(vertices.shape) != tuple(self._out.shape):
            raise SplatwearError(f"LevelSetProjector: vertices must be {tuple(self._out.shape)}, got {tuple(vertices.shape)}")
        verts = vertices.to(self.device, torch.float32)
        self._body.copy_(verts[: self.num_body])
        self._mesh.refit()
        self._out[: self.num_body] = self._body
        garments = verts[self.num_body :].contiguous()
        if garments.shape[0]:
            wp.launch(
                self._kern.levelset_project_kernel,
                dim=garments.shape[0],
                inputs=[self._mesh.id, wp.from_torch(garments, dtype=wp.vec3), wp.from_torch(self._level), self.exact, self.max_distance],
                outputs=[wp.from_torch(self._out[self.num_body :], dtype=wp.vec3)],
                device=self._wdev,
            )
        return self._out
