"""`splatwear bench sim` on two small garments: both solver thread counts, the same positions."""

from __future__ import annotations

import dataclasses


def test_bench_sim_times_one_and_two_threads_to_the_same_positions(tiny_scene):
    from splatwear.bench import sim as bench
    from splatwear.config import Config

    config = Config()
    config.motion.blend_in_seconds = 0.05

    body, garments, _ = tiny_scene
    outfit = [(name, g.vertices, g.triangles, g.material) for name, g in garments.items()]  # singlet < bad_books
    options = bench.SimBenchOptions(frames=4, warmup=2, sample_every=2, repeats=1)
    joints = bench._walk_joints(body, options.warmup + options.frames, config)
    case = bench._run_case(body, outfit, joints, config.sim, "cpu", options)
    assert case["cpu_threads"] == 2 and case["one_thread_same_positions"] is True
    assert case["ms_per_frame_median"] > 0 and case["one_thread_ms_per_frame_median"] > 0 and case["rollbacks"] == 0
    single = bench._run_case(body, outfit, joints, config.sim, "cpu", dataclasses.replace(options, one_thread=False))
    assert "one_thread_ms_per_frame_median" not in single and single["layer_penetration_fraction"] == case["layer_penetration_fraction"]
    result = {"machine": "test", "substeps": 30, "dt": 0.025, "frames": 4, "repeats": 1, "motion": "walk", "garment_source": "tiny scene",
              "load_average_1min_after": 0.0, "cases": [case, single]}
    table = bench.to_markdown(result)
    assert "| one thread: ms/frame (median) | two threads / one | same positions |" in table
    assert f"| {case['one_thread_ms_per_frame_median']:.2f} | " in table and "| yes |" in table
