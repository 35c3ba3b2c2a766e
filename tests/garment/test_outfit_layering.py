"""Outfits across the waist (garment/layering.py): the rest meshes nest in the list order, and
the legs a bottom covers stop being always visible."""

from __future__ import annotations

import numpy as np
import pytest

from splatwear.garment.layering import covered_always_visible, nest_outfit, nesting_report


@pytest.fixture(scope="module")
def surface():
    from splatwear.body import Body
    from splatwear.garment.procedural import BodySurface

    body = Body()
    return body, BodySurface(body)


def band(surface, parts, low: float, high: float, offset: float):
    """(vertices, triangles): the body's skin on ``parts`` between heights ``low`` and ``high``
    (m) moved ``offset`` m out along the smooth normals — a stand-in garment."""
    s = surface
    names = [s.part_names.index(p) for p in parts]
    centre_y = s.vertices[s.outer_triangles].mean(axis=1)[:, 1]
    keep = np.isin(s.outer_triangle_part, names) & (centre_y > low) & (centre_y < high)
    tris = s.outer_triangles[keep]
    used, inverse = np.unique(tris, return_inverse=True)
    return s.vertices[used] + offset * s.normals[used], inverse.reshape(-1, 3)


def waist_bands(surface):
    """A top's hem band (2 cm out) and a bottom's waist band (1 cm out) overlapping at the hips."""
    y = surface.crotch_y
    top = band(surface, ["torso"], y + 0.12, y + 0.40, 0.020)
    bottom = band(surface, ["torso", "thigh_l", "thigh_r"], y - 0.10, y + 0.22, 0.010)
    return top, bottom


def test_the_order_says_which_garment_is_pushed_inside(surface):
    body, s = surface
    top, bottom = waist_bands(s)
    y = s.crotch_y
    # The top over the bottom (untucked): the bottom is already inside where the top covers it.
    assert nesting_report(bottom[0], top[0], top[1], s.vertices, s.outer_triangles)["penetrating"] == 0
    assert nest_outfit([bottom, top], body, 0.004, 0.15, 0.002) == [None, None]
    # The top tucked into the bottom: its hem starts outside and ends inside it, ≥ the gap.
    before = nesting_report(top[0], bottom[0], bottom[1], s.vertices, s.outer_triangles)
    assert before["penetrating"] > 100
    moved_top, moved_bottom = nest_outfit([top, bottom], body, 0.004, 0.15, 0.002)
    assert moved_bottom is None and moved_top is not None
    after = nesting_report(moved_top, bottom[0], bottom[1], s.vertices, s.outer_triangles)
    # (the check re-projects the moved vertices onto the skin: a few rays change)
    assert abs(after["covered"] - before["covered"]) <= 0.02 * before["covered"] and after["penetrating"] == 0
    assert after["min_gap_m"] > 0.003
    # covered_by: the same coverage as the check (the moved hem lies under the bottom, the rest not)
    from splatwear.garment.layering import covered_by

    under = covered_by(moved_top, bottom[0], bottom[1], body, 0.05)
    assert abs(int(under.sum()) - after["covered"]) <= 0.02 * after["covered"]
    assert not covered_by(bottom[0], top[0], top[1], body, 0.05)[bottom[0][:, 1] < y - 0.02].any()  # legs below the top's hem
    # Only the covered part moved, inwards, and no nearer the skin than the clearance.
    changed = np.linalg.norm(moved_top - top[0], axis=1) > 1e-9
    assert 0 < changed.sum() < len(top[0])
    distance = s.signed_distance(moved_top[changed])[0]
    assert distance.min() > 0.002 - 1e-4 and distance.max() < 0.010
    # With a taper the uncovered hem just above the bottom's rim follows part of the way, still nested.
    tapered = nest_outfit([top, bottom], body, 0.004, 0.15, 0.002, taper=0.03)[0]
    more = np.linalg.norm(tapered - top[0], axis=1) > 1e-9
    assert (more >= changed).all() and more.sum() > changed.sum()
    assert np.allclose(tapered[changed], moved_top[changed])
    assert nesting_report(tapered, bottom[0], bottom[1], s.vertices, s.outer_triangles)["penetrating"] == 0
    assert (s.signed_distance(tapered)[0] <= s.signed_distance(top[0])[0] + 1e-9).all()  # only inwards


def test_a_bottom_over_the_thighs_leaves_them_to_the_layer_rig(surface):
    body, s = surface
    _, bottom = waist_bands(s)
    always = body.always_visible.numpy()
    kept = covered_always_visible(body, [bottom], 0.06)
    lost = always & ~kept
    parts = {s.part_names[p] for p in s.triangle_part[lost]}
    assert parts == {"thigh_l", "thigh_r"}
    assert lost.sum() > 200
    assert not (kept & ~always).any()  # nothing becomes always visible
    shin = np.isin(s.triangle_part, [s.part_names.index("shin_l"), s.part_names.index("shin_r")])
    assert kept[shin].all() and kept[np.isin(s.triangle_part, [s.part_names.index("head")])].all()
    assert (covered_always_visible(body, [], 0.06) == always).all()


def test_level_set_shells_count_the_garments_under_each_vertex(surface):
    import torch

    from splatwear.garment.layering import garment_shells
    from splatwear.layers import LevelSetProjector

    body, s = surface
    top, bottom = waist_bands(s)
    y = s.crotch_y
    inner = band(s, ["torso", "thigh_l", "thigh_r"], y - 0.12, y + 0.45, 0.005)  # a band under both
    shells = garment_shells([inner, bottom, top], body, 0.15)
    assert (shells[0] == 1).all()
    assert (shells[1] == 2).mean() > 0.9  # the bottom over the inner band
    assert (garment_shells([bottom], body, 0.15)[0] == 1).all()  # on the skin
    # the top: 3 where the bottom is under it (the hips), 2 above (the singlet only)
    assert (shells[2][top[0][:, 1] < y + 0.18] == 3).mean() > 0.9
    assert (shells[2][top[0][:, 1] > y + 0.30] == 2).mean() > 0.9
    counts = [len(body.rest_vertices), len(inner[0]), len(bottom[0]), len(top[0])]
    projector = LevelSetProjector(body.triangles, counts, (0.004, 0.012), "exact", shells=torch.from_numpy(np.concatenate(shells)))
    assert projector.offsets == pytest.approx([0.004, 0.012, 0.020])
    expected = np.array([0.004, 0.012, 0.020])[np.concatenate(shells) - 1]
    assert np.allclose(projector._level.numpy(), expected)
