"""Retargeting by rest frames: the same known motion written by many kinds of rig comes out the
same on the avatar (bench retarget's test rigs, measured against the files' own FK)."""

from __future__ import annotations

import numpy as np
import pytest

from _realdata import DATA
from motion_testutils import write_bvh
from splatwear.bench.retarget import CANONICAL, ROLES, TEST_RIGS, _Y_UP_TO_Z_UP, canonical_motion, measure_clip, source_fk, write_rig_bvh
from splatwear.cli import main
from splatwear.config import RetargetConfig
from splatwear.errors import InputError
from splatwear.motion import load_clip
from splatwear.motion.bvh import _standing_error, parse_bvh

RIGS = {rig.name: rig for rig in TEST_RIGS}
CMU_BVH = DATA / "bvh" / "cmu_01_01_first480.bvh"


def _canonical_positions(motion: str) -> np.ndarray:
    """(T,J,3) joint positions of the known motion, by the canonical chain (metres, Y-up)."""
    local, root = canonical_motion(motion)
    parents = [ROLES.index(p) if p else -1 for _, p, _ in CANONICAL]
    world, out = np.empty_like(local), np.empty(local.shape[:2] + (3,))
    for j, p in enumerate(parents):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
        out[:, j] = root if p < 0 else out[:, p] + world[:, p] @ np.array(CANONICAL[j][2])
    return out


@pytest.mark.parametrize("name", sorted(RIGS))
def test_each_rig_file_holds_the_known_motion(tmp_path, name):
    """The files' own FK puts every joint where the canonical motion does (so the expected world
    directions are known), whatever the rig's axes, rest pose, channels and units."""
    rig = RIGS[name]
    path = write_rig_bvh(rig, "walk", tmp_path / "walk.bvh")
    fk = source_fk(parse_bvh(path))
    expected = _canonical_positions("walk")
    file_to_ours = _Y_UP_TO_Z_UP.T if rig.up == "Z" else np.eye(3)
    got = fk.positions[-len(expected):] * rig.unit @ file_to_ours.T
    order = [parse_bvh(path).index(rig.names[r]) for r in ROLES]
    assert np.abs(got[:, order] - expected).max() < 1e-4  # m
    if rig.frames != "world":  # the zero pose is no person standing: the rest pose is frame 0
        motion = parse_bvh(path)
        roles = {r: order[k] for k, r in enumerate(ROLES) if not r.startswith("spine")}
        zero = source_fk(motion, zero_pose=True).positions
        assert _standing_error(zero, roles)[0] > 60.0
        assert _standing_error(fk.positions[:1], roles)[0] < 1.0


@pytest.mark.parametrize("name", sorted(RIGS))
@pytest.mark.parametrize("motion", ["wave", "walk"])
def test_every_rig_retargets_within_the_targets(tmp_path, body, skeleton, name, motion):
    rig = RIGS[name]
    path = write_rig_bvh(rig, motion, tmp_path / f"{motion}.bvh")
    errors = measure_clip(path, load_clip(path, body), skeleton, rig.up, rig.reference_frame)
    direction, twist, ankle = errors["direction"], errors["twist"], errors["ankle_cm"]
    assert np.median(direction) <= 3.0 and np.percentile(direction, 90) <= 8.0, errors["by_part"]
    assert np.median(twist) <= 10.0 and np.percentile(twist, 90) <= 20.0, errors["by_part"]
    assert np.median(ankle) <= 2.0


def test_a_wrong_rest_frame_shows_in_the_errors(tmp_path, body, skeleton):
    """The measure can fail: a mid-stride frame taken as the rest pose (a foot not flat) tilts the
    avatar's feet against the source's."""
    rig = RIGS["bones_along_x"]
    path = write_rig_bvh(rig, "walk", tmp_path / "walk.bvh")
    wrong = load_clip(path, body, retarget=RetargetConfig(rest_frame=20))
    errors = measure_clip(path, wrong, skeleton, rig.up, rig.reference_frame)
    assert np.percentile(errors["direction"], 90) > 8.0 and np.percentile(errors["twist"], 90) > 20.0
    assert max(errors["by_part"]["sole.L"], errors["by_part"]["sole.R"]) > 10.0


def test_rest_frame_is_found_or_taken_as_given(tmp_path, body):
    path = write_rig_bvh(RIGS["bones_along_x"], "wave", tmp_path / "wave.bvh")
    found = load_clip(path, body)
    given = load_clip(path, body, retarget=RetargetConfig(rest_frame=0))
    # The given frame is kept (frame 0 is not dropped as a reference frame): one frame more.
    assert given.num_frames == found.num_frames + 1
    assert np.allclose(given.rotations[1:].numpy(), found.rotations.numpy(), atol=1e-4)
    with pytest.raises(InputError, match=r"rest frame 500 is past the clip's last frame \(60\)"):
        load_clip(path, body, retarget=RetargetConfig(rest_frame=500))


def test_left_and_right_need_a_margin(tmp_path, body):
    """Thighs resting at the same place (to rounding) cannot tell left from right: an error, not a guess."""
    from motion_testutils import _BVH_HIERARCHY

    hierarchy = _BVH_HIERARCHY.replace("OFFSET 9 -5 0", "OFFSET 0.00003 -5 0").replace("OFFSET -9 -5 0", "OFFSET 0 -5 0")
    path = write_bvh(tmp_path / "same.bvh", hierarchy=hierarchy)
    with pytest.raises(InputError, match="cannot tell left from right"):
        load_clip(path, body)


def test_ground_contact_keeps_a_foot_on_the_floor(tmp_path, body, skeleton):
    rig = RIGS["zup_apose"]
    path = write_rig_bvh(rig, "walk", tmp_path / "walk.bvh")

    def lowest(clip):
        world, joints = skeleton.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())
        return skeleton.soles(world, joints)[..., 1].min(axis=1)

    on = lowest(load_clip(path, body))
    off_clip = load_clip(path, body, retarget=RetargetConfig(ground_contact=False))
    off = lowest(off_clip)
    assert np.abs(on).max() < 0.005  # m: the source always has a foot on its floor
    assert off.min() == pytest.approx(0.0, abs=1e-6)  # one offset: the clip's lowest sole on the floor
    assert np.ptp(off) > np.ptp(on)  # and the feet float by the avatar's other foot shape


def test_cmu_file_stays_as_good_as_before(body, skeleton):
    """CMU 01_01 (zero pose = rest): errors no worse than with the swing-only calibration
    (measured before the change: direction median 1.07°, twist 8.12°, ankle 2.87 cm)."""
    errors = measure_clip(CMU_BVH, load_clip(CMU_BVH, body), skeleton)
    assert np.median(errors["direction"]) <= 1.07
    assert np.median(errors["twist"]) <= 8.12
    assert np.median(errors["ankle_cm"]) <= 2.87


def test_motion_show_rest_frame_errors_are_one_line(tmp_path, capsys):
    path = write_rig_bvh(RIGS["bones_along_x"], "wave", tmp_path / "wave.bvh")
    with pytest.raises(SystemExit) as info:
        main(["motion", "show", str(path), "--out", str(tmp_path / "a.png"), "--rest-frame", "-2"])
    assert info.value.code == 2 and "must be ≥ 0" in capsys.readouterr().err
    assert main(["motion", "show", str(path), "--out", str(tmp_path / "b.png"), "--rest-frame", "999"]) == 2
    err = capsys.readouterr().err.strip()
    assert "rest frame 999 is past the clip's last frame" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "b.png").exists()


def test_zero_length_end_sites_keep_the_hand_with_the_forearm(tmp_path, body, skeleton):
    rig = RIGS["smpl_zero_end_sites"]
    path = write_rig_bvh(rig, "wave", tmp_path / "wave.bvh")
    errors = measure_clip(path, load_clip(path, body), skeleton, rig.up, rig.reference_frame)
    assert errors["by_part"]["hand.R"] < 8.0 and errors["by_part"]["hand.L"] < 8.0
