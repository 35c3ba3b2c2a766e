"""A lower-body garment captured end to end: synthetic shorts on a mannequin with legs → ``capture build --kind shorts``.

Test-sized (48-px views, a few dozen fit iterations): the point is that a bottom goes through every
stage (the template is the kind's procedural cut from the hips and legs, the world alignment, fit #2,
cleanup) and comes out a wearable garment held by the waist, where the truth is.
"""

from __future__ import annotations

import numpy as np

from splatwear.config import Config, SynthCaptureConfig


def test_captured_shorts_are_a_waist_held_garment_where_the_truth_is(tmp_path):
    from splatwear.bench.capture_batch import small_stages
    from splatwear.capture import chamfer_mm
    from splatwear.capture.build import build_garment
    from splatwear.capture.synth import synth_capture
    from splatwear.garment import load_garment
    from splatwear.garment.geometry import boundary_loops

    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=400, seed=1)
    capture = synth_capture("shorts", tmp_path / "cap", synth, show_progress=False)
    config, full = small_stages(Config()), Config().capture_build
    for name in ("world_iterations", "world_yaw_starts", "world_scale_steps", "world_scale_refinements"):
        setattr(config.capture_build, name, getattr(full, name))  # the full placement search: the Chamfer below measures where it puts them
    report = build_garment(capture, "shorts", tmp_path / "mine.garment", config, show_progress=False)

    garment = load_garment(tmp_path / "mine.garment")  # validates mesh, binding, material
    assert garment.kind == "shorts" and garment.held_by == "waist" and garment.source == "captured"
    assert report["mesh"]["vertices_inside_body"] == 0 and report["mesh"]["self_intersections"] == 0
    # a waistband and two leg openings, the waistband on top
    v, f = garment.vertices.double().numpy(), garment.triangles.numpy()
    loops = boundary_loops(f)
    assert len(loops) == 3
    heights = sorted(float(v[np.asarray(loop), 1].mean()) for loop in loops)
    assert heights[2] - heights[1] > 0.15  # the waistband well above both hems
    with np.load(capture / "truth_mesh.npz") as m:  # the truth, in the avatar's world
        worn = chamfer_mm(v, f, m["vertices"].astype(np.float64), m["triangles"])
    assert worn["chamfer_mm"] < 10.0, worn  # measured 5.4 mm at this size
