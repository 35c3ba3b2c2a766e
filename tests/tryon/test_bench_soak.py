"""`splatwear bench soak`: a few seconds of the soak loop on the tiny scene; injected NaNs and a
corrupted cloth state are counted and fail their targets; the page and the RSS plot."""

from __future__ import annotations

import dataclasses

import pytest


def _session(tiny_scene, config, pipelined: bool):
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    cfg = dataclasses.replace(config, session=dataclasses.replace(config.session, pipeline=pipelined))
    return Session(body, [garments["singlet"], garments["bad_books"]], "run+wave", cfg, "cpu", orbit=OrbitController(width=48, height=48), body_gaussians=body_gs)


def test_soak_runs_for_its_minutes_and_samples_memory(tiny_scene, tiny_config, tmp_path):
    from splatwear.bench.soak import SoakBenchOptions, soak, to_markdown, write_plot

    session = _session(tiny_scene, tiny_config, pipelined=True)
    options = SoakBenchOptions(minutes=0.05, sample_seconds=0.5, resolution=(48, 48))
    result = soak(session, options)
    session.close()
    assert 3.0 <= result["seconds"] < 8.0  # the wall time asked for (3 s), plus the last step (slow on a loaded machine)
    assert result["pipelined"] and result["frames"] > 10 and result["fps"] > 0
    assert result["garments"] == ["singlet", "bad_books"] and result["motion"] == "run+wave"
    assert (result["non_finite_images"], result["non_finite_vertices"], result["rollbacks"]) == (0, 0, 0)
    times = [s[0] for s in result["rss_samples"]]
    assert len(times) >= 5 and times == sorted(times) and times[0] < 0.5 and times[-1] >= 3.0
    assert result["rss_samples"][-1][2] == result["frames"]
    assert result["rss_baseline_s"] == pytest.approx(min(t for t in times if t >= 0.1 * result["seconds"]), abs=0.05)  # the first after 10 %
    growth = 100.0 * (result["rss_end_mb"] - result["rss_baseline_mb"]) / result["rss_baseline_mb"]
    assert result["rss_growth_pct"] == pytest.approx(growth, abs=0.1)
    assert result["rss_max_mb"] >= max(result["rss_end_mb"], result["rss_baseline_mb"]) and result["rss_peak_hwm_mb"] >= result["rss_max_mb"]
    assert result["passed"] == {"non_finite": True, "rollbacks": True, "rss_growth": result["rss_growth_pct"] <= 5.0}
    result.update(machine="test", load_average_1min_after=0.0, plot="soak.png")
    page = to_markdown(result)
    assert "| no cloth rollback (the solver's health flag) | 0 | **met** |" in page and "![RSS over the soak](soak.png)" in page
    write_plot(result, tmp_path / "soak.png")
    from PIL import Image

    with Image.open(tmp_path / "soak.png") as image:
        assert image.size == (720, 360)
        assert len(image.getcolors(1 << 16)) > 3  # axes, lines and text, not a blank canvas


def test_soak_counts_injected_nans_and_rollbacks(tiny_scene, tiny_config, monkeypatch):
    import warp as wp

    from splatwear.bench.soak import SoakBenchOptions, soak, to_markdown
    from splatwear.sim import SimulationWarning

    session = _session(tiny_scene, tiny_config, pipelined=False)  # serial: the solver's state is the caller's to corrupt
    step = session.step
    count = [0]

    def faulty_step(render=True, pose=None):
        count[0] += 1
        if count[0] == 6:  # white-box: a non-finite particle before the cloth frame, which the health flag rolls back
            wp.to_torch(session.solver._x)[4] = float("nan")
        frame = step(render, pose)
        if count[0] == 2:
            frame.image[3, 5, 1] = float("nan")
        if count[0] == 4:
            session.scene_vertices[7, 0] = float("inf")
        return frame

    monkeypatch.setattr(session, "step", faulty_step)
    with pytest.warns(SimulationWarning, match="rolled back"):
        result = soak(session, SoakBenchOptions(minutes=1.0, max_frames=8, sample_seconds=0.2, resolution=(48, 48)))
    assert result["frames"] == 8 and result["seconds"] < 60.0
    assert (result["non_finite_images"], result["non_finite_vertices"], result["rollbacks"]) == (1, 1, 1)
    assert result["passed"]["non_finite"] is False and result["passed"]["rollbacks"] is False
    result.update(machine="test", load_average_1min_after=0.0)
    page = to_markdown(result)
    assert "1 frames with a non-finite image, 1 with non-finite vertices | **missed** |" in page
    assert "| no cloth rollback (the solver's health flag) | 1 | **missed** |" in page


def test_rss_growth_against_the_baseline_after_the_warmup():
    from splatwear.bench.soak import rss_mb, rss_summary

    samples = [[0.0, 100.0], [30.0, 900.0], [60.0, 1000.0], [120.0, 1020.0], [180.0, 1040.0], [240.0, 1060.0]]
    summary = rss_summary(samples, warmup_s=60.0)  # the setup's rise before the baseline does not count
    assert (summary["rss_baseline_mb"], summary["rss_baseline_s"], summary["rss_end_mb"], summary["rss_max_mb"]) == (1000.0, 60.0, 1060.0, 1060.0)
    assert summary["rss_growth_pct"] == 6.0 and summary["rss_slope_mb_per_min"] == pytest.approx(20.0)
    assert 10.0 < rss_mb() <= rss_mb("VmHWM")


def test_soak_measures_the_cloth_against_the_body(tiny_scene, tiny_jeans, tiny_config):
    """--cloth-every on the tiny singlet < jeans outfit, steps not drawn: the waistband's slip, the
    tunnel fraction per garment and the pair's layer penetration are sampled, summarised against
    their targets and put on the page; a pipelined session is refused before any work."""
    from splatwear.bench.soak import SoakBenchOptions, run, soak, to_markdown
    from splatwear.errors import SplatwearError
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    cfg = dataclasses.replace(tiny_config, session=dataclasses.replace(tiny_config.session, pipeline=False))
    session = Session(body, [garments["singlet"], tiny_jeans], "squat", cfg, "cpu", orbit=OrbitController(width=48, height=48), body_gaussians=body_gs)
    result = soak(session, SoakBenchOptions(minutes=5.0, max_frames=24, sample_seconds=1.0, render="off", cloth_every=4, pipeline="off"))
    session.close()
    cloth = result["cloth"]
    assert result["frames"] == 24 and not result["rendered"] and cloth["samples"] == 6
    assert list(cloth["waist_slip_max_cm"]) == ["jeans"] and 0.0 < cloth["waist_slip_max_cm"]["jeans"] < 10.0
    assert set(cloth["tunnel_by_garment"]) == {"singlet", "jeans"} and list(cloth["layer_penetration"]) == ["singlet < jeans"]
    assert result["passed"]["waist_slip"] == (cloth["waist_slip_max_cm"]["jeans"] <= 3.0)
    assert result["passed"]["tunnel"] == (cloth["tunnel_mean_pct"] <= 0.1) and cloth["tunnel_max_pct"] >= cloth["tunnel_mean_pct"]
    result.update(machine="test", load_average_1min_after=0.0)
    page = to_markdown(result)
    assert "| waistband slip along the body surface ≤ 3 cm (max over the soak) | jeans " in page and "| singlet < jeans |" in page
    assert "cloth simulated only (no drawing)" in page and "--pipeline off --cloth-every 4 --render off`" in page
    with pytest.raises(SplatwearError, match="needs --pipeline off"):
        run(SoakBenchOptions(cloth_every=4, pipeline="on"), cfg)
