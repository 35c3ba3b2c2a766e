"""Layer springs in an outfit with a bottom between two tops: each outer particle is held against
the garment just inside it *there* (issue 31).

singlet < jeans < tee: the jeans lie under the tee only at the hips. Before, the tee's springs read
the jeans everywhere (garment g − 1), so over its chest nothing held the singlet inside it and the
singlet came through; now the tee's chest is held against the singlet and its hips against the jeans.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree


def outside_share(inner: np.ndarray, outer: np.ndarray, outer_triangles: np.ndarray, reach: float = 0.03) -> float:
    """Share of the ``inner`` vertices within ``reach`` (m) of an ``outer`` triangle centroid that lie
    on its outer side (by that triangle's normal; the garments' triangles face away from the body)."""
    tri = outer[outer_triangles]
    centroids = tri.mean(axis=1)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    d, t = cKDTree(centroids).query(inner, distance_upper_bound=reach)
    near = np.isfinite(d)
    side = np.einsum("ij,ij->i", inner[near] - centroids[t[near]], normals[t[near]])
    return float(np.mean(side > 0.0)) if near.any() else 0.0


def test_a_top_over_a_bottom_is_held_against_the_garment_just_inside_it(tiny_scene, tiny_jeans, tiny_config):
    from splatwear.tryon import Session

    body, garments, body_gs = tiny_scene
    singlet, tee = garments["singlet"], garments["bad_books"]
    session = Session(body, [singlet, tiny_jeans, tee], "walk", tiny_config, "cpu", body_gaussians=body_gs)
    solver = session.solver
    model = solver.model
    layers = model.layer_topology(tiny_config.sim.layer_search_radius)
    tee_slots = layers["slot"][model.garment_slices[2].start - model.garment_slices[1].start :]
    tee_rest, radius = model.meshes[2][0], tiny_config.sim.layer_search_radius
    over_singlet = np.isfinite(cKDTree(model.meshes[0][0]).query(tee_rest, distance_upper_bound=radius)[0])
    over_jeans = np.isfinite(cKDTree(model.meshes[1][0]).query(tee_rest, distance_upper_bound=radius)[0])
    assert (over_singlet & ~over_jeans).sum() > 500 and over_jeans.sum() > 200
    assert (tee_slots[over_singlet & ~over_jeans] == 0).all()  # the chest: against the singlet
    assert (tee_slots[over_jeans] == 1).all()  # the hips: against the jeans' waistband
    assert (tee_slots[~over_singlet & ~over_jeans] == 1).all()  # the sleeves: nothing under them (g − 1 finds no triangle)

    worst = 0.0
    slices = session.scene.vertex_slices
    for step in range(80):  # 2 s of the walk
        session.step(render=False)
        if step % 10 == 9:
            v = session.scene_vertices.detach().cpu().numpy().astype(np.float64)
            inner, outer = v[slices[1]], v[slices[3]]  # the singlet and the tee, in the scene's garment order
            worst = max(worst, outside_share(inner, outer, tee.triangles.numpy()))
    assert solver.rollbacks == 0
    # measured: 1.0 % with the tee's chest held against the singlet, 29 % when the tee read the jeans only (before)
    assert worst < 0.03, worst
