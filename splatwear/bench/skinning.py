"""Skinning timing on a synthetic scene, for ``splatwear bench render`` (a helper, not a benchmark command).

A square sheet (1 m, about ``num_triangles`` triangles) carries ``num_gaussians`` Gaussians at
random points of random triangles; each timed frame bends and rotates the sheet and skins the
Gaussians (means, covariances, rotations). Medians after one warm-up call.
"""

from __future__ import annotations

import math
import statistics
import time

import torch

from splatwear.core import synchronize
from splatwear.garment import Binding
from splatwear.skin import GaussianSkinner
from splatwear.splat import GaussianSet

__all__ = ["sheet_mesh", "time_skinning"]


def sheet_mesh(num_triangles: int, device="cpu") -> tuple[torch.Tensor, torch.Tensor]:
    """A 1 m × 1 m grid in the XY plane with about ``num_triangles`` triangles: (V,3), (F,3) int64."""
    side = max(2, round(math.sqrt(num_triangles / 2)) + 1)
    u = torch.linspace(0.0, 1.0, side)
    grid_y, grid_x = torch.meshgrid(u, u, indexing="ij")
    vertices = torch.stack([grid_x, grid_y, torch.zeros_like(grid_x)], dim=-1).reshape(-1, 3)
    i = torch.arange(side - 1)
    corner = (i[:, None] * side + i[None, :]).reshape(-1)
    triangles = torch.cat(
        [torch.stack([corner, corner + 1, corner + side + 1], 1), torch.stack([corner, corner + side + 1, corner + side], 1)]
    )
    return vertices.to(device), triangles.to(device)


def time_skinning(
    num_gaussians: int = 1_000_000,
    num_triangles: int = 30_000,
    device: str = "cpu",
    repeats: int = 10,
    subset_fraction: float = 0.3,
    seed: int = 0,
) -> dict:
    """Median wall ms of :meth:`GaussianSkinner.deform` for all Gaussians (``all_ms``; without
    the SVDs: ``all_without_rotations_ms``; of which F and R of every triangle:
    ``triangles_only_ms``) and for the Gaussians on a random ``subset_fraction`` of the triangles
    (``subset_ms``, the layer resolver's visible set). ``*_thread_cpu_ms``: the same as CPU time
    of the calling thread, which is where Warp runs CPU kernels (steadier than wall time on a
    shared machine; meaningless for CUDA)."""
    g = torch.Generator().manual_seed(seed)
    rest, triangles = sheet_mesh(num_triangles)
    f = triangles.shape[0]
    tri = torch.randint(0, f, (num_gaussians,), generator=g)
    bary = torch.rand(num_gaussians, 2, generator=g)
    flip = bary.sum(1) > 1
    bary[flip] = 1 - bary[flip]
    corners = rest[triangles[tri]]
    means = corners[:, 0] + bary[:, :1] * (corners[:, 1] - corners[:, 0]) + bary[:, 1:] * (corners[:, 2] - corners[:, 0])
    means[:, 2] += 0.002 * torch.randn(num_gaussians, generator=g)
    gaussians = GaussianSet(
        means,
        torch.nn.functional.normalize(torch.randn(num_gaussians, 4, generator=g), dim=1),
        torch.full((num_gaussians, 3), math.log(0.004)),
        torch.zeros(num_gaussians),
        torch.zeros(num_gaussians, 1, 3),
        device=device,
    )
    anchor = triangles[tri, 0]
    binding = Binding(tri, anchor, means - rest[anchor])
    skinner = GaussianSkinner(rest, triangles, binding, gaussians, device)
    subset = skinner.gaussians_on(torch.rand(f, generator=g).to(device) < subset_fraction)

    def frame(k: int) -> torch.Tensor:
        angle = 0.1 * k
        bent = rest.clone()
        bent[:, 2] = 0.1 * torch.sin(3.0 * rest[:, 0] + angle)
        c, s = math.cos(angle), math.sin(angle)
        rot = torch.tensor([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        return (bent @ rot.T).to(device)

    def timed(step) -> dict:
        wall, cpu = [], []
        for k in range(repeats + 1):
            vertices = frame(k)
            synchronize(device)
            start, start_cpu = time.perf_counter(), time.thread_time()
            step(vertices)
            synchronize(device)
            wall.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.thread_time() - start_cpu) * 1e3)
        return {"ms": statistics.median(wall[1:]), "thread_cpu_ms": statistics.median(cpu[1:])}

    cases = {
        "all": timed(lambda v: skinner.deform(v)),
        "all_without_rotations": timed(lambda v: skinner.deform(v, rotations=False)),
        "triangles_only": timed(lambda v: skinner.gradients.compute(v)),
        "subset": timed(lambda v: skinner.deform(v, subset)),
    }

    return {
        "device": device,
        "gaussians": num_gaussians,
        "triangles": f,
        "subset_fraction": subset_fraction,
        "subset_gaussians": int(subset.shape[0]),
        **{f"{name}_ms": case["ms"] for name, case in cases.items()},
        **{f"{name}_thread_cpu_ms": case["thread_cpu_ms"] for name, case in cases.items()},
        "repeats": repeats,
    }
