"""``bench capture --mannequins``: the named phone settings, the mannequin cases and their table
(the runs themselves are the benchmark's: minutes each)."""

from __future__ import annotations

import pytest

from splatwear.bench import capture as bench
from splatwear.config import PHONES, Config, SynthCaptureConfig, with_phone
from splatwear.errors import SplatwearError


def test_the_harsh_phone_turns_on_every_harsher_effect_and_leaves_the_rest():
    plain = SynthCaptureConfig(video_frames=40)
    harsh = with_phone(plain, "harsh")
    assert harsh.video_exposure_jumps > 0 and harsh.video_defocus_runs > 0 and harsh.video_rolling_shutter > 0
    assert harsh.video_rotation_flag and harsh.white_balance_drift > plain.white_balance_drift
    assert harsh.video_frames == 40 and plain.video_exposure_jumps == 0  # a copy: the rest kept, the input untouched
    assert with_phone(plain, "kind") == plain
    assert set(PHONES["harsh"]) <= {f for f in SynthCaptureConfig.__dataclass_fields__}
    with pytest.raises(SplatwearError, match="unknown phone 'potato'"):
        with_phone(plain, "potato")


def test_each_mannequin_case_is_a_valid_synth_mannequin_unlike_the_avatar():
    from splatwear.capture.synth import MANNEQUIN_FORMS, MANNEQUIN_MATERIALS, mannequin_body_config
    from splatwear.config import BodyConfig

    assert set(bench.MANNEQUINS) == {"phenotype", "headless", "dress_form"}
    for name, (_, fields, finish) in bench.MANNEQUINS.items():
        synth = SynthCaptureConfig(**fields)
        assert synth.mannequin_form in MANNEQUIN_FORMS and finish in MANNEQUIN_MATERIALS
        assert mannequin_body_config(synth) != BodyConfig(), name  # another body than the avatar's
    assert bench.MANNEQUINS["dress_form"][1]["mannequin_form"] == "dress_form"
    assert bench.MANNEQUINS["headless"][1]["mannequin_form"] == "torso"  # the torso form has no head


@pytest.mark.parametrize("option, value, message", [("mannequins", "robot", "unknown mannequin 'robot'"),
                                                    ("mannequin_garments", "socks", "unknown sample garment 'socks'"),
                                                    ("phone", "potato", "unknown phone 'potato'")])  # fmt: skip
def test_bad_mannequin_options_are_refused_before_any_work(tmp_path, option, value, message):
    options = bench.CaptureBenchOptions(garments="", work=str(tmp_path / "w"), mannequins="headless")
    setattr(options, option, value)
    with pytest.raises(SplatwearError, match=message):
        bench.run(options, Config())
    assert not any((tmp_path / "w").iterdir())


def test_the_table_shows_a_stopped_build_and_a_finished_one():
    common = {"kind": "tee", "mannequin": "headless: …", "phone": "harsh phone: …", "height_true_m": 1.71}
    done = common | {"name": "bad_books on headless", "build": "ok", "chamfer_avatar_mm": 7.25, "psnr_heldout": 31.5, "fit1_psnr_heldout": 32.0,
                     "height_estimated_m": 1.69, "height_error_cm": -2.0, "mannequin_fit_accepted": True, "masks": "geometry",
                     "mask_iou_mean": 0.9, "mask_iou_min": 0.8, "registered": 240, "frames_prepared": 250, "walk_rollbacks": 0, "minutes": 30.0}  # fmt: skip
    stopped = common | {"name": "longsleeve on headless", "build": "failed: SfM registered only 28 of 80 frames", "wall_minutes_this_run": 0.6}
    table = bench.to_markdown({"device": "cpu", "garments": [done, stopped]})
    assert "| bad_books on headless | headless: … | harsh phone: … | ok | 7.2 | 31.50 (32.00) | 1.710 / 1.690 (-2.0) | yes | geometry (0.900 / 0.800) | 240 / 250 | 0 | 30.0 |" in table
    assert "| longsleeve on headless | headless: … | harsh phone: … | failed: SfM registered only 28 of 80 frames | — |" in table
