"""The body a smaller garment was made for, from its girth ratios (splatwear.garment.made_for)."""

from types import SimpleNamespace

import pytest

from splatwear.garment.made_for import torso_region, wearer_measurements

SURFACE = SimpleNamespace(crotch_y=0.8, shoulder_y=1.4)  # m: hips below 0.98, waist below 1.10, chest above
AVATAR = {"height_cm": 162.0, "chest_cm": 90.0, "waist_cm": 75.0, "hips_cm": 95.0}


def test_regions_follow_the_crotch_to_shoulder_fraction():
    assert [torso_region(SURFACE, y) for y in (0.85, 1.0, 1.2)] == ["hips", "waist", "chest"]


def test_wearer_is_smaller_where_the_garment_is_tight_and_the_avatar_where_it_is_loose():
    ratios = {0.9: 1.3, 1.0: 1.2, 1.05: 0.95, 1.2: 0.84, 1.3: 0.9}  # tight at the chest, loose at the hips
    factors, m = wearer_measurements(ratios, SURFACE, AVATAR, ease=1.12)
    assert factors["chest"] == pytest.approx(0.84 / 1.12) and factors["waist"] == pytest.approx(0.95 / 1.12)
    assert factors["hips"] == 1.0  # looser than the ease: the avatar's
    assert m["chest_cm"] == pytest.approx(90.0 * 0.84 / 1.12) and m["hips_cm"] == 95.0 and m["height_cm"] == 162.0


def test_regions_the_garment_does_not_cover_take_the_mean_factor():
    factors, m = wearer_measurements({1.2: 0.84, 1.3: 1.0}, SURFACE, AVATAR, ease=1.12)  # a crop top: chest only
    assert factors["waist"] == factors["hips"] == pytest.approx(0.75)
    assert m["hips_cm"] == pytest.approx(95.0 * 0.75)
    with pytest.raises(ValueError):
        wearer_measurements({}, SURFACE, AVATAR, ease=1.12)
