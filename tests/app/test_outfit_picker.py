"""The viewer's wardrobe picker with a bottom: the jeans are listed with the tops, the order is
editable and the panel says which top is tucked in (issue 31). No browser."""

from __future__ import annotations


def test_bottoms_are_listed_with_the_tops_and_the_order_says_what_is_tucked(tiny_scene, tiny_jeans, tmp_path):
    from splatwear.app import Viewer, ViewerSettings
    from splatwear.config import Config
    from splatwear.tryon import Session, session_clip

    from tests.app.conftest import free_port

    body, garments, body_gaussians = tiny_scene
    wardrobe = {"bad_books": garments["bad_books"], "singlet": garments["singlet"], "jeans": tiny_jeans}
    config = Config()
    config.layers.resolution_cpu = 64
    config.motion.blend_in_seconds = 0.1
    clip = session_clip("walk", body, config.motion, 1.0 / config.sim.dt)
    session = Session(body, [wardrobe["bad_books"]], clip, config, "cpu", body_gaussians=body_gaussians)
    viewer = Viewer(session, wardrobe, "walk", out_dir=tmp_path / "out", clips=["walk"], outfit=["bad_books"],
                    settings=ViewerSettings(full_resolution=64, still_after_s=0.2), port=free_port(), playing=False)  # fmt: skip
    try:
        gui = viewer.gui
        assert list(gui.available.options) == ["singlet", "jeans"]  # the bottom beside the tops
        gui.available.value = "jeans"
        gui.add.value = True  # on top: the tee tucked into the jeans
        assert session.garment_names == ["bad_books", "jeans"] and viewer.error is None
        text = gui.layers.content
        assert "1. bad_books (innermost) — tucked into jeans" in text and "2. jeans (outermost) — held at the waist" in text
        gui.worn.value = "jeans"
        gui.inward.value = True  # the jeans under the tee: the tee over the waistband
        assert session.garment_names == ["jeans", "bad_books"]
        assert "2. bad_books (outermost) — over jeans" in gui.layers.content
        frame = session.step()
        assert frame.image is not None and viewer.error is None
    finally:
        viewer.stop()
