"""Order across the waist: the list order says whether a top is tucked into the trousers, and
the rendered picture follows it (issue 31)."""

from __future__ import annotations

import torch


def test_the_order_says_which_garment_is_drawn_at_the_waist(tiny_scene, tiny_jeans, tiny_config):
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    tee = garments["bad_books"]
    camera = OrbitController(width=128, height=128, mode="fixed", distance=2.2, target=(0.0, 0.95, 0.0))
    camera.elevation_deg = 0.0
    session = Session(body, [tiny_jeans, tee], None, tiny_config, "cpu", orbit=camera, body_gaussians=body_gs)  # the tee over the waistband
    untucked = session.dominant_layer(session.render()).clone()
    assert session.garments[1] is tee  # nothing to move: the jeans already lie inside the tee
    assert int(session.scene.always_visible.sum()) < int(body.always_visible.sum()) - 2000  # the legs under the jeans go to the layer rig
    session.set_garments([tee, tiny_jeans])  # the tee tucked in
    tucked = session.dominant_layer(session.render())
    assert session.garments[0] is not tee  # its rest mesh was pushed inside the jeans' waist
    tee_u, jeans_u = untucked == 2, untucked == 1
    tee_t, jeans_t = tucked == 1, tucked == 2
    flipped = tee_u & jeans_t  # the tee's hem over the jeans, inside them once tucked
    reverse = jeans_u & tee_t
    assert int(flipped.sum()) > 150, int(flipped.sum())
    assert int(reverse.sum()) < 0.1 * int(flipped.sum()), (int(reverse.sum()), int(flipped.sum()))
    # Where it flips: between the rows showing only the tee (above) and only the jeans (below).
    rows = torch.arange(128)[:, None].expand(128, 128)
    chest, legs = rows[tee_u & tee_t].float().median(), rows[jeans_u & jeans_t].float().median()
    assert chest < rows[flipped].float().median() < legs, (chest, rows[flipped].float().median(), legs)
