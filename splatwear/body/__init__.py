"""splatwear.body: anny's body in our world — posing, part labels, always-visible set, capsules."""

from splatwear.body.anny_model import load_anny_model
from splatwear.body.body import ANNY_TO_WORLD, Body, BodyPose
from splatwear.body.capsules import CAPSULE_SPECS, Capsules, capsule_signed_distance
from splatwear.body.parts import PART_NAMES, mirror_part

__all__ = [
    "ANNY_TO_WORLD",
    "Body",
    "BodyPose",
    "CAPSULE_SPECS",
    "Capsules",
    "PART_NAMES",
    "capsule_signed_distance",
    "load_anny_model",
    "mirror_part",
]
