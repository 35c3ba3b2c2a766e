"""`splatwear bench fps`: SH padding keeps the picture; ours and naive are timed interleaved; the table shows the ratio spread."""

from __future__ import annotations

import torch


def test_sh_padding_keeps_colours(tiny_scene):
    from splatwear.bench.fps import _pad_sh
    from splatwear.splat import eval_sh

    _, garments, _ = tiny_scene
    tee = garments["bad_books"]
    padded = _pad_sh(tee.gaussians, 3)
    assert padded.sh.shape[1] == 16 and padded.sh_degree == 3
    dirs = torch.randn(len(padded), 3)
    assert torch.allclose(eval_sh(padded.sh, dirs), eval_sh(tee.gaussians.sh, dirs), atol=1e-6)


def _session(tiny_scene, config, pipelined: bool, size: int = 48):
    import dataclasses

    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    cfg = dataclasses.replace(config, session=dataclasses.replace(config.session, pipeline=pipelined))
    return Session(body, [garments["singlet"], garments["bad_books"]], None, cfg, "cpu", orbit=OrbitController(width=size, height=size), body_gaussians=body_gs)


def _record_calls(monkeypatch, session, name: str, note) -> list:
    """Wrap ``session.<name>`` so that each call appends ``note(frame, *args, **kwargs)`` to the list returned."""
    real, calls = getattr(session, name), []

    def recording(*args, **kwargs):
        frame = real(*args, **kwargs)
        calls.append(note(frame, *args, **kwargs))
        return frame

    monkeypatch.setattr(session, name, recording)
    return calls


def test_serial_rows_draw_each_frame_with_both_methods_in_alternating_order(tiny_scene, tiny_config, monkeypatch):
    from splatwear.bench.fps import _group_ratios, _interleave_serial

    session = _session(tiny_scene, tiny_config, pipelined=False)
    calls = _record_calls(monkeypatch, session, "render", lambda frame, vertices=None, method=None: (frame.step, method))
    samples = _interleave_serial(session, ("ours", "naive"), frames=4, warmup=1)
    # one simulated frame per step, drawn by both methods; who goes first alternates
    assert calls == [(0, "ours"), (0, "naive"), (1, "naive"), (1, "ours"), (2, "ours"), (2, "naive"),
                     (3, "naive"), (3, "ours"), (4, "ours"), (4, "naive")]  # fmt: skip
    ours, naive = samples["ours"], samples["naive"]
    assert [s.group for s in ours] == [s.group for s in naive] == [0, 1, 2, 3]
    for a, b in zip(ours, naive):
        assert a.timings["sim"] == b.timings["sim"] > 0.0  # the shared simulation step
        for s in (a, b):
            assert s.timings["total"] >= s.timings["sim"] + s.timings["splat"]
    assert b.drawn == session.num_gaussians > a.drawn  # naive draws all, ours culls
    ratios = _group_ratios(ours, naive)
    assert ratios == [b.timings["total"] / a.timings["total"] for a, b in zip(ours, naive)]


def test_pipelined_rows_alternate_method_blocks(tiny_scene, tiny_config, monkeypatch):
    from splatwear.bench.fps import _group_ratios, _interleave_pipelined

    session = _session(tiny_scene, tiny_config, pipelined=True)
    calls = _record_calls(monkeypatch, session, "step", lambda frame, *args, **kwargs: session.method)
    samples = _interleave_pipelined(session, ("ours", "naive"), frames=3, warmup=1, block=2, block_warmup=1)
    session.close()
    o, n = "ours", "naive"
    # warm-up per method, then ⌈3 / 2⌉ = 2 pairs of (1 untimed + 2 timed) blocks: ours naive | naive ours
    assert calls == [o, n] + [o] * 3 + [n] * 3 + [n] * 3 + [o] * 3
    for method in (o, n):
        assert [s.group for s in samples[method]] == [0, 0, 1, 1]
        assert all(set(s.worker) == {"sim", "layers", "sim_cpu", "layers_cpu"} for s in samples[method])  # steps prepared ahead
    assert all(s.drawn == session.num_gaussians for s in samples[n]) and all(s.drawn < session.num_gaussians for s in samples[o])
    assert len(_group_ratios(samples[o], samples[n])) == 2


def test_table_has_the_ratio_spread_of_every_row(tiny_scene, tiny_config):
    from splatwear.bench.fps import FpsBenchOptions, _measure_rows, to_markdown

    session = _session(tiny_scene, tiny_config, pipelined=False)
    options = FpsBenchOptions(frames=3, warmup=1, block=2, block_warmup=1)
    rows = _measure_rows(session, options, tiny_config, "B", True, True) + _measure_rows(session, options, tiny_config, "B", True, False)
    session.close()
    assert [(r["method"], r["pipelined"], r["timed_frames"]) for r in rows] == [("ours", True, 4), ("naive", True, 4), ("ours", False, 3), ("naive", False, 3)]
    piped, serial = rows[0]["ratio_spread"], rows[2]["ratio_spread"]
    assert (piped["n"], piped["over"], serial["n"], serial["over"]) == (2, "block pairs", 3, "frames")
    for spread in (piped, serial):
        assert 0.0 < spread["p10"] <= spread["median"] <= spread["p90"]
    assert "ratio_spread" not in rows[1] and "ratio_spread" not in rows[3]
    result = {"machine": "test", "load_average_1min_after": 0.0, "scale": "cpu", "resolution": [48, 48], "layer_resolution": 128, "layer_views": 10,
              "layer_k": 5, "sh_degree_on": 3, "frames": 3, "warmup": 1, "block": 2, "block_warmup": 1, "motion": "walk",
              "layer_order": "singlet < bad_books", "rows": rows}  # fmt: skip
    page = to_markdown(result)
    table = [line for line in page.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + len(rows)
    assert len({line.count("|") for line in table}) == 1  # every row has the header's columns
    assert f"{serial['median']:.2f} ({serial['p10']:.2f}–{serial['p90']:.2f}) over 3 frames" in table[3]
    assert f"{piped['median']:.2f} ({piped['p10']:.2f}–{piped['p90']:.2f}) over 2 block pairs" in table[1]
    assert "Spread over each row's block pairs, median (p10–p90): B SH on" in page and "Spread over each row's frames, median (p10–p90): B SH on" in page
