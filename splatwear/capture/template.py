"""The template-mesh fit (paper §3.2): a crop of the avatar's body chosen by the garment kind,
remeshed, then moved by Adam onto a point cloud (the fit-#1 Gaussians, or any scan).

Template: the kind's cut of the anny rest surface (:func:`~splatwear.garment.procedural.garment_mesh`:
hem, neckline, sleeve ends or armholes), remeshed to ``template_vertices`` and offset
``template_clearance`` off the skin (``template_drape`` of the torso hanging straight). Its
openings (neck, hem, sleeves) are boundary loops, so they stay open through the fit.

Loss per step, on the vertex positions X (metres):

- **Chamfer**, both directions: each point p (opacity o ≥ ``template_min_opacity``) to its
  closest point on the mesh, opacity-weighted, and ``template_samples`` area-uniform samples of
  the mesh to their nearest point; each distance through √(d² + ε²) (ε = 1 mm) in cm;
- **area**: mean (A / median A − 1)² over triangles;
- **angle**: mean (cos θ − ½)² over the three angles of every triangle (60° is best);
- **normal consistency**: mean 1 − n_a · n_b over interior edges;
- **edge length**: mean (ℓ / median ℓ − 1)²;
- **outside the body**: mean max(0, c − sd)² in cm² with sd the signed distance of a vertex to
  the rest skin (nearest point and smooth normal held per step) and c = ``outside_clearance``.

Adam with the rate decaying exponentially to a tenth. Then the openings are trimmed to the
points (:func:`trim_openings`: the kind's cut may be longer than the garment, a tee's cut on a
cap-sleeve top, and no loss term can remove the surplus). A final sliver pass
(:func:`~splatwear.garment.remesh.improve_slivers`) on the fitted surface keeps every angle above
the remesher's minimum; with a body, the sim-ready pass
(:func:`~splatwear.capture.cleanup.make_sim_ready`) then pushes vertices inside the body out and
relaxes folds that make the surface cross itself. Last, a guard
(:func:`~splatwear.garment.remesh.drop_slivers`) drops any triangle still under the asset
checks' minimum angle (a needle a last push left: its area is near zero, so is the hole), so the
build never refuses the template it made.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

from splatwear.capture.cleanup import make_sim_ready
from splatwear.config import CaptureBuildConfig, GarmentConfig
from splatwear.errors import SplatwearError
from splatwear.garment.kinds import kind_names
from splatwear.garment.geometry import SurfaceProjector, boundary_edges, compact, connected_components, mesh_quality, unique_edges
from splatwear.progress import progress

__all__ = ["template_mesh", "fit_template", "trim_openings", "mesh_losses", "chamfer_mm", "TEMPLATE_KINDS"]

TEMPLATE_KINDS = kind_names(procedural=True)  # a capture's template is the kind's procedural cut


def template_mesh(surface, kind: str, config: CaptureBuildConfig, garment: GarmentConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The template of ``kind`` on a :class:`~splatwear.garment.procedural.BodySurface`:
    vertices (V, 3) m and triangles (F, 3)."""
    from splatwear.garment.procedural import garment_mesh

    if kind not in TEMPLATE_KINDS:
        raise SplatwearError(f"unknown garment kind {kind!r} for a capture (known: {', '.join(TEMPLATE_KINDS)})")
    if not 1000 <= config.template_vertices <= 2500:
        raise SplatwearError(f"capture_build.template_vertices must be in 1000–2500, got {config.template_vertices}")
    v, f, _ = garment_mesh(surface, kind, config.template_clearance, garment or GarmentConfig(), config.template_vertices,
                           drape=config.template_drape)  # fmt: skip
    return v, f


def _interior_edge_pairs(triangles: np.ndarray) -> np.ndarray:
    """(E, 2) the two triangles of every interior edge."""
    _, face_edge, count = unique_edges(triangles)
    flat = face_edge.ravel()
    order = np.argsort(flat, kind="stable")
    faces = order // 3
    keys = flat[order]
    first = np.r_[True, keys[1:] != keys[:-1]]
    start = np.flatnonzero(first)
    pairs = [(faces[s], faces[s + 1]) for s in start if s + 1 < len(keys) and keys[s + 1] == keys[s]]
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


def mesh_losses(x: torch.Tensor, triangles: torch.Tensor, edges: torch.Tensor, pairs: torch.Tensor) -> dict[str, torch.Tensor]:
    """The shape regularisers of the module docstring for vertices ``x`` (V, 3): area, angle,
    normal consistency and edge length (dimensionless)."""
    a, b, c = x[triangles[:, 0]], x[triangles[:, 1]], x[triangles[:, 2]]
    cross = torch.linalg.cross(b - a, c - a)
    area = 0.5 * cross.norm(dim=1)
    normals = cross / (2 * area[:, None]).clamp(min=1e-12)
    cos = []
    for p, q, r in ((a, b, c), (b, c, a), (c, a, b)):
        u, w = q - p, r - p
        cos.append((u * w).sum(1) / (u.norm(dim=1) * w.norm(dim=1)).clamp(min=1e-12))
    cos = torch.stack(cos, 1)
    length = (x[edges[:, 0]] - x[edges[:, 1]]).norm(dim=1)
    return {
        "area": ((area / area.median().clamp(min=1e-12) - 1) ** 2).mean(),
        "angle": ((cos - 0.5) ** 2).mean(),
        "normal": (1 - (normals[pairs[:, 0]] * normals[pairs[:, 1]]).sum(1)).mean() if len(pairs) else x.new_zeros(()),
        "edge": ((length / length.median().clamp(min=1e-12) - 1) ** 2).mean(),
    }


class _SmoothSolve(torch.autograd.Function):
    """x = M⁻¹ u for the symmetric positive definite M = I + λ L (its LU factors given); the
    backward pass is the same solve."""

    @staticmethod
    def forward(ctx, u, factor):
        ctx.factor = factor
        return torch.from_numpy(factor.solve(u.detach().numpy()))

    @staticmethod
    def backward(ctx, grad):
        return torch.from_numpy(ctx.factor.solve(grad.contiguous().numpy())), None


def _smoothing_factor(num_vertices: int, edges: np.ndarray, strength: float):
    """LU factors of I + λ L, L the graph Laplacian (degree − adjacency) of the mesh edges."""
    from scipy.sparse import coo_matrix, diags, identity
    from scipy.sparse.linalg import splu

    i, j = edges[:, 0], edges[:, 1]
    adjacency = coo_matrix((np.ones(2 * len(edges)), (np.r_[i, j], np.r_[j, i])), shape=(num_vertices, num_vertices)).tocsr()
    degree = np.asarray(adjacency.sum(1)).ravel()
    laplacian = diags(degree) - adjacency
    return splu((identity(num_vertices) + strength * laplacian).tocsc())


def _laplacian(x: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """L x (V, 3) for the graph Laplacian of ``edges``: degree · x_i − Σ neighbours."""
    out = np.zeros_like(x)
    np.add.at(out, edges[:, 0], x[edges[:, 0]] - x[edges[:, 1]])
    np.add.at(out, edges[:, 1], x[edges[:, 1]] - x[edges[:, 0]])
    return out


def _face_normals(x: torch.Tensor, triangles: torch.Tensor) -> torch.Tensor:
    a, b, c = x[triangles[:, 0]], x[triangles[:, 1]], x[triangles[:, 2]]
    return torch.nn.functional.normalize(torch.linalg.cross(b - a, c - a), dim=1)


def visible_depth(covariances: torch.Tensor, opacities: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
    """How far (N,) m in front of its centre a Gaussian's visible edge lies along the unit
    ``normals`` (N, 3): where its footprint o·exp(−r²/2σ²) falls to ½, r = σ √(2 ln 2o) with
    σ² = nᵀ Σ n (0 for o ≤ ½). A 3DGS fit puts opaque Gaussians about that far behind the
    silhouettes it reproduces."""
    sigma = torch.sqrt(torch.einsum("ni,nij,nj->n", normals, covariances, normals).clamp(min=0))
    return sigma * torch.sqrt((2 * torch.log(2 * opacities.clamp(min=0.5))).clamp(min=0))


def trim_openings(vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray, max_distance: float,
                  max_rounds: int = 10) -> tuple[np.ndarray, np.ndarray, int]:  # fmt: skip
    """Peel the openings of a mesh (V, 3) / (F, 3) back to the ``points`` (N, 3), in rounds: a
    triangle with an edge on the boundary whose three vertices and centroid are all farther than
    ``max_distance`` (m) from every point is removed. A round stops the peeling instead when it
    would split the mesh into more parts or make a boundary vertex a bow-tie (four boundary
    edges), so a strap the points do not reach stays. Returns the vertices still used, the
    triangles re-indexed, and the number of triangles removed."""
    tree = cKDTree(np.asarray(points, np.float64))
    f = np.asarray(triangles, np.int64)
    far_vertex = tree.query(vertices)[0] > max_distance
    far = far_vertex[f].all(1) & (tree.query(np.asarray(vertices)[f].mean(1))[0] > max_distance)
    keep = np.ones(len(f), bool)
    parts = connected_components(len(vertices), f).max() + 1
    for _ in range(max_rounds):
        current = np.flatnonzero(keep)
        _, face_edge, count = unique_edges(f[current])
        peel = current[(count[face_edge] == 1).any(1) & far[current]]
        if not len(peel):
            break
        trial = keep.copy()
        trial[peel] = False
        rest = f[trial]
        if not len(rest) or connected_components(len(vertices), rest).max() + 1 > parts \
                or np.bincount(boundary_edges(rest).ravel()).max() > 2:  # fmt: skip
            break
        keep = trial
    v_kept, f_kept, _ = compact(np.asarray(vertices), f, keep)
    return v_kept, f_kept, int((~keep).sum())


def _robust_cm(d2: torch.Tensor) -> torch.Tensor:
    return 100.0 * torch.sqrt(d2 + 1e-6)


def fit_template(vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray, opacities: np.ndarray | None,
                 config: CaptureBuildConfig, surface=None, covariances: np.ndarray | None = None,
                 show_progress: bool | None = None) -> tuple[np.ndarray, np.ndarray, dict]:  # fmt: skip
    """Fit the template (V, 3) / (F, 3) to ``points`` (N, 3) with ``opacities`` (N,) (None: all
    1) by the losses of the module docstring; ``surface`` (a ``BodySurface``) enables the
    outside-the-body term. With ``covariances`` (N, 3, 3) the points are Gaussians, whose
    visible edge lies in front of their centre (:func:`visible_depth`): each is compared with
    the mesh moved that far inward along its outward normal. Returns the fitted vertices and
    triangles (a final sliver pass may change the count slightly) and a report (final loss
    terms, mesh quality)."""
    from splatwear.garment.remesh import drop_slivers, improve_slivers, surface_projection

    points = np.asarray(points, dtype=np.float64)
    weights = np.ones(len(points)) if opacities is None else np.asarray(opacities, dtype=np.float64)
    keep = weights >= config.template_min_opacity
    points, weights = points[keep], weights[keep]
    cov = None if covariances is None else torch.from_numpy(np.asarray(covariances, dtype=np.float64)[keep])
    if len(points) < 100:
        raise SplatwearError(f"only {len(points)} points with opacity ≥ {config.template_min_opacity} to fit the template to")
    rng = np.random.default_rng(config.seed)
    f_np = np.asarray(triangles, dtype=np.int64)
    f = torch.from_numpy(f_np)
    edges = torch.from_numpy(unique_edges(f_np)[0])
    pairs = torch.from_numpy(_interior_edge_pairs(f_np))
    # Adam on u = (I + λL) X, X = (I + λL)⁻¹ u: each step moves smooth patches of the surface, so
    # noisy points do not crumple it (Nicolet et al. 2021, "Large steps in inverse rendering").
    factor = _smoothing_factor(len(vertices), edges.numpy(), config.template_smoothing)
    x0 = np.asarray(vertices, dtype=np.float64)
    u = torch.tensor(x0 + config.template_smoothing * _laplacian(x0, edges.numpy()), requires_grad=True)
    optimiser = torch.optim.Adam([u], lr=config.template_lr)
    tree = cKDTree(points)
    pts = torch.from_numpy(points)
    w = torch.from_numpy(weights)
    n_iter = int(config.template_iterations)
    batch = min(len(points), config.template_samples)
    terms: dict[str, float] = {}
    for it in progress(range(n_iter), "template fit", total=n_iter, enabled=show_progress):
        for group in optimiser.param_groups:
            group["lr"] = config.template_lr * 0.1 ** (it / max(1, n_iter - 1))
        x = _SmoothSolve.apply(u, factor)
        xv = x.detach().numpy()
        normals = _face_normals(x.detach(), f)
        pick = rng.choice(len(points), size=batch, replace=False) if batch < len(points) else np.arange(len(points))
        d_pm = _points_to_mesh(x, xv, f, f_np, points, pts, pick, cov, w, normals)
        d_mp = _mesh_to_points(x, xv, f, f_np, tree, pts, config.template_samples, rng, cov, w, normals)
        chamfer = (w[pick] * _robust_cm(d_pm)).sum() / w[pick].sum() + _robust_cm(d_mp).mean()
        shape = mesh_losses(x, f, edges, pairs)
        loss = config.weight_chamfer * chamfer + config.weight_area * shape["area"] + config.weight_angle * shape["angle"] \
            + config.weight_normal * shape["normal"] + config.weight_edge * shape["edge"]  # fmt: skip
        outside = x.new_zeros(())
        if surface is not None and config.weight_outside:
            outside = _outside_penalty(x, xv, surface, config.outside_clearance)
            loss = loss + config.weight_outside * outside
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        terms = {"loss": float(loss.detach()), "chamfer_cm": float(chamfer.detach()) / 2, "outside": float(outside.detach()),
                 **{k: float(v.detach()) for k, v in shape.items()}}  # fmt: skip
    v_out = factor.solve(u.detach().numpy())
    v_out, f_np, trimmed = trim_openings(v_out, f_np, points, config.template_trim_distance)
    min_angle = GarmentConfig().remesh_min_angle_deg
    v_out, f_out = improve_slivers(v_out, f_np, surface_projection(v_out, f_np), min_angle)
    report = {"iterations": n_iter, "points": int(len(points)), "final": terms, "trimmed_triangles": trimmed}
    if surface is not None:  # sim-ready: nothing inside the body, no fold through itself
        v_out, f_out, report["sim_ready"] = make_sim_ready(v_out, f_out, surface, config, min_angle)
    # the guard: whatever the passes above left, no triangle the asset checks call degenerate
    v_out, f_out, report["dropped_degenerate"] = drop_slivers(v_out, f_out, GarmentConfig().min_triangle_angle_deg)
    return v_out, f_out, {**report, "quality": mesh_quality(v_out, f_out)}


def _points_to_mesh(x, xv, f, f_np, points, pts, pick, cov, w, normals) -> torch.Tensor:
    """Squared distances (batch,) from the points ``pick`` to the closest point of their nearest
    triangle (held; the distance is differentiable in ``x``); with ``cov``, to the mesh moved
    inward by each Gaussian's visible depth."""
    _, tri, bary = SurfaceProjector(xv, f_np, k=8).project(points[pick])
    bary_t = torch.from_numpy(bary)
    tri_t = torch.from_numpy(tri)
    on_mesh = (bary_t[:, :, None] * x[f[tri_t]]).sum(1)
    if cov is not None:
        on_mesh = on_mesh - visible_depth(cov[pick], w[pick], normals[tri_t])[:, None] * normals[tri_t]
    return ((on_mesh - pts[pick]) ** 2).sum(1)


def _mesh_to_points(x, xv, f, f_np, tree, pts, count: int, rng, cov, w, normals) -> torch.Tensor:
    """Squared distances (count,) from area-uniform samples of the mesh to their nearest point
    (KD-tree ``tree`` over ``pts``); with ``cov``, the samples moved inward by that point's visible depth."""
    a, b, c = (xv[f_np[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t = rng.choice(len(f_np), size=count, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(len(t))), rng.random(len(t))
    sb = torch.from_numpy(np.stack([1 - r1, r1 * (1 - r2), r1 * r2], 1))
    samples = (sb[:, :, None] * x[f[torch.from_numpy(t)]]).sum(1)
    _, nearest = tree.query(samples.detach().numpy())
    nearest = torch.from_numpy(nearest)
    if cov is not None:
        t_t = torch.from_numpy(t)
        samples = samples - visible_depth(cov[nearest], w[nearest], normals[t_t])[:, None] * normals[t_t]
    return ((samples - pts[nearest]) ** 2).sum(1)


def _outside_penalty(x, xv, surface, clearance: float) -> torch.Tensor:
    """Mean squared shortfall (in cm) of the vertices' signed distance to the body below ``clearance`` m."""
    _, q, n, _ = surface.signed_distance(xv)
    sd = ((x - torch.from_numpy(q)) * torch.from_numpy(n)).sum(1)
    return (100.0 * torch.relu(clearance - sd)).pow(2).mean()


def _surface_samples(vertices: np.ndarray, triangles: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    from splatwear.garment.sampling import uniform_surface_sample

    return uniform_surface_sample(vertices, triangles, n, rng)[0]


def chamfer_mm(a_vertices: np.ndarray, a_triangles: np.ndarray, b_vertices: np.ndarray, b_triangles: np.ndarray,
               samples: int = 20_000, seed: int = 0) -> dict:  # fmt: skip
    """Symmetric surface Chamfer distance between two meshes: the mean distance (mm) of
    ``samples`` area-uniform points of each to the other surface, both directions and their
    mean (``chamfer_mm``), and the 95th percentiles."""
    rng = np.random.default_rng(seed)
    out = {}
    for name, (sv, sf), (tv, tf) in (("a_to_b", (a_vertices, a_triangles), (b_vertices, b_triangles)),
                                     ("b_to_a", (b_vertices, b_triangles), (a_vertices, a_triangles))):  # fmt: skip
        p = _surface_samples(np.asarray(sv, np.float64), np.asarray(sf, np.int64), samples, rng)
        q, _, _ = SurfaceProjector(np.asarray(tv, np.float64), np.asarray(tf, np.int64), k=16).project(p)
        d = 1e3 * np.linalg.norm(p - q, axis=1)
        out[f"{name}_mm"] = float(d.mean())
        out[f"{name}_p95_mm"] = float(np.percentile(d, 95))
    out["chamfer_mm"] = 0.5 * (out["a_to_b_mm"] + out["b_to_a_mm"])
    return out
