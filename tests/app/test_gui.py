"""In-process viewer tests: drive the GUI handles (setting a handle's value fires its callbacks,
as a click in the page does) and check the session behind them. No browser."""

from __future__ import annotations

import math
import time

import pytest


def test_camera_from_viser_inverts_the_orbit_camera():
    from splatwear.app import camera_from_viser
    from splatwear.tryon import OrbitController

    for az, el, dist in ((0.0, 5.0, 3.0), (135.0, -30.0, 1.5), (270.0, 60.0, 4.0)):
        cam = OrbitController(azimuth_deg=az, elevation_deg=el, distance=dist, target=(0.1, 0.9, -0.2))
        view = camera_from_viser(cam.eye().numpy(), cam.target, math.radians(40.0), 16 / 9, 320)
        assert view.azimuth_deg == pytest.approx(az, abs=1e-3)
        assert view.elevation_deg == pytest.approx(el, abs=1e-3)
        assert view.distance == pytest.approx(dist, rel=1e-5)
        assert view.target == pytest.approx((0.1, 0.9, -0.2))
        assert view.fov_y_deg == pytest.approx(40.0)
        assert (view.width, view.height) == (320, 180)
    tall = camera_from_viser((0, 1, 3), (0, 1, 0), 0.7, 0.5, 200)
    assert (tall.width, tall.height) == (100, 200)
    top = camera_from_viser((0, 10, 1e-3), (0, 0, 0), 0.7, 1.0, 64)
    assert top.elevation_deg == 89.0  # clamped: the session camera may not look straight down


def test_wardrobe_panel_adds_orders_and_removes(make_viewer):
    viewer = make_viewer()
    gui, session = viewer.gui, viewer.session
    assert list(gui.available.options) == ["bad_books"]
    gui.available.value = "bad_books"
    gui.add.value = True  # "Add on top": the outermost layer
    assert session.garment_names == ["singlet", "bad_books"] and viewer.outfit == ["singlet", "bad_books"]
    text = gui.layers.content
    assert "inner" in text and text.index("1. singlet") < text.index("2. bad_books (outermost)")
    assert list(gui.available.options) == ["—"] and list(gui.worn.options) == ["singlet", "bad_books"]
    gui.worn.value = "bad_books"
    gui.inward.value = True
    assert session.garment_names == ["bad_books", "singlet"]
    assert gui.layers.content.index("1. bad_books") < gui.layers.content.index("2. singlet")
    gui.inward.value = True  # already innermost: no change, no error
    assert session.garment_names == ["bad_books", "singlet"] and viewer.error is None
    gui.outward.value = True
    assert session.garment_names == ["singlet", "bad_books"]
    gui.worn.value = "singlet"
    gui.remove.value = True
    assert session.garment_names == ["bad_books"] and list(gui.available.options) == ["singlet"]
    gui.remove.value = True  # the selection follows the list: removes bad_books
    assert session.garment_names == [] and "bare avatar" in gui.layers.content


def test_layer_switches_reach_the_session(make_viewer):
    viewer = make_viewer()
    gui, session = viewer.gui, viewer.session
    for method in ("naive", "single_view_visible", "single_view_processed", "ours"):
        gui.method.value = method
        assert session.method == method
    gui.sh.value = False
    assert session.sh is False and session.sh_degree == 0
    gui.sh.value = True
    assert session.sh is True
    gui.history.value = 5
    gui.views.value = "A"
    assert session.config.layers.history == 5 and session.config.layers.views == "A" and session.config.layers.views_ours == "A"
    frame = session.render()
    assert session.num_virtual_views == 5  # layout A: five virtual views
    assert frame.drawn > 0 and viewer.error is None


def test_play_pause_speed_and_frame_slider(make_viewer):
    viewer = make_viewer()
    gui = viewer.gui
    assert not viewer.playing and gui.play.label == "Play"
    viewer.iterate()
    assert viewer.sim_step == -1  # paused: nothing simulated
    gui.play.value = True
    assert viewer.playing and gui.play.label == "Pause"
    for _ in range(3):
        viewer.iterate()
    assert viewer.sim_step == 2
    gui.speed.value = 0.5
    for _ in range(4):
        viewer.iterate()
    assert viewer.sim_step == 4  # half a step per delivered frame
    gui.play.value = True
    assert not viewer.playing
    gui.frame.value = 12
    assert viewer.clip_frame == 12 and viewer.sim_step == 12
    gui.frame.value = 3  # behind: restarts and simulates forward
    assert viewer.clip_frame == 3 and viewer.sim_step == 3
    gui.clip.value = "arm_raise"
    assert viewer.session.clip.name.startswith("arm_raise") and viewer.sim_step == -1
    assert gui.frame.max == viewer.session.clip.num_frames - 1
    viewer.gui.refresh()
    assert "frame 0 / " in gui.stats.content and "particles" in gui.stats.content


def test_snapshot_writes_a_png(make_viewer):
    import imageio.v2 as imageio

    viewer = make_viewer()
    viewer.gui.snapshot.value = True
    path = viewer.last_output
    assert path is not None and path.name == "snapshot-0001.png"
    image = imageio.imread(path)
    assert image.shape == (96, 96, 3) and image.min() < 128  # the avatar on the white background
    viewer.gui.snapshot.value = True
    assert viewer.last_output.name == "snapshot-0002.png"


def test_a_failing_frame_is_shown_and_the_loop_goes_on(make_viewer, monkeypatch):
    viewer = make_viewer(playing=True)
    session = viewer.session
    real_step = session.step

    def broken(render=True):
        raise RuntimeError("simulated blow-up")

    monkeypatch.setattr(session, "step", broken)
    viewer.start()
    deadline = time.time() + 20
    while not (viewer.error and viewer.gui.error.visible and not viewer.playing) and time.time() < deadline:
        time.sleep(0.02)  # wait for the whole state asserted below, not just its first part
    assert "simulated blow-up" in (viewer.error or "")
    assert viewer.gui.error.visible and "simulated blow-up" in viewer.gui.error.content
    assert not viewer.playing  # paused so that the error is not repeated every frame
    monkeypatch.setattr(session, "step", real_step)
    viewer.gui.play.value = True  # the user presses play again
    assert viewer.error is None and not viewer.gui.error.visible
    deadline = time.time() + 20
    while viewer.sim_step < 2 and time.time() < deadline:
        time.sleep(0.02)
    assert viewer.sim_step >= 2 and viewer.loop.thread.is_alive()


def test_bad_actions_show_errors(make_viewer):
    viewer = make_viewer()
    viewer.add_garment("nonexistent")
    assert "not in the wardrobe" in viewer.error and viewer.gui.error.visible
    viewer.set_speed(100.0)
    assert "speed must lie" in viewer.error
    viewer.seek(10_000)
    assert "frame must lie" in viewer.error
    assert viewer.session.garment_names == ["singlet"]


def test_body_panel_shows_the_avatars_measurements(make_viewer):
    from splatwear.body import measure_body

    viewer = make_viewer()
    text = viewer.gui.body.content
    height = measure_body(viewer.session.body)["height_cm"]
    assert f"| height | {height:.1f} cm |" in text and "| hips |" in text and "kg |" in text


def test_fit_map_toggle_colours_the_garments_by_stretch(make_viewer, tmp_path, monkeypatch):
    import numpy as np
    import torch

    from splatwear.garment.drape import drape_garment
    from splatwear.garment.fitmap import fit_map, stretch_colours
    from splatwear.splat import rgb_to_sh0

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))  # the drapes cached here, not in the user's cache
    viewer = make_viewer()
    gui, session = viewer.gui, viewer.session
    session.config.drape.morph_seconds = session.config.drape.settle_seconds = 0.25  # short drapes: test-sized
    own_sh = session.scene.sh[session.scene.gaussian_slices[1]].clone()
    before = session.render().image_uint8()
    assert "Colours the garments" in gui.fit_text.content
    gui.fit_map.value = True
    assert viewer.error is None and viewer.fit_map_on and session.garment_names == ["singlet"] and viewer.outfit == ["singlet"]
    singlet = viewer.wardrobe["singlet"]
    draped, result = drape_garment(singlet, session.body, session.config)  # the viewer's drape, from the cache
    assert result.cached
    fm = fit_map(singlet, draped.vertices.numpy(), session.body, session.config)
    expected = rgb_to_sh0(torch.from_numpy(stretch_colours(fm)[singlet.binding.triangle.numpy()]).float())
    painted = session.scene.sh[session.scene.gaussian_slices[1]]
    assert torch.allclose(painted[:, 0], expected, atol=1e-6) and not torch.allclose(painted[:, 0], own_sh[:, 0])
    assert (painted[:, 1:] == 0).all()  # no view-dependent colour: the map reads the same from every side
    worn = session.garments[0]
    assert worn is not singlet and torch.equal(worn.gaussians.means, singlet.gaussians.means) and torch.equal(worn.vertices, singlet.vertices)  # only the colours change
    after = session.render().image_uint8()
    assert np.abs(after.astype(int) - before.astype(int)).max() > 50  # the picture shows it
    text = gui.fit_text.content
    assert "**singlet**" in text and "stretch" in text and "chest" in text and "red" in text
    gui.available.value = "bad_books"
    gui.add.value = True  # added while the map is on: painted too
    assert session.garment_names == ["singlet", "bad_books"] and "**bad_books**" in gui.fit_text.content
    gui.fit_map.value = False
    assert not viewer.fit_map_on and session.garment_names == ["singlet", "bad_books"]
    assert torch.equal(session.scene.sh[session.scene.gaussian_slices[1]], own_sh)  # its own colours again
    assert "Colours the garments" in gui.fit_text.content
