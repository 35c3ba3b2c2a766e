"""splatwear.body: anny's body in our world — posing, part labels, always-visible set, capsules,
tape measurements and a body fitted to a person's measurements."""

from splatwear.body.anny_model import load_anny_model
from splatwear.body.body import ANNY_TO_WORLD, Body, BodyPose
from splatwear.body.capsules import CAPSULE_SPECS, Capsules, capsule_signed_distance
from splatwear.body.fit import BodyFit, fit_body, fit_body_file, load_body_file, read_measurements, resolve_body_config
from splatwear.body.measure import MEASUREMENT_NAMES, landmarks, measure_body
from splatwear.body.parts import PART_NAMES, mirror_part

__all__ = [
    "ANNY_TO_WORLD",
    "Body",
    "BodyFit",
    "BodyPose",
    "CAPSULE_SPECS",
    "Capsules",
    "MEASUREMENT_NAMES",
    "PART_NAMES",
    "capsule_signed_distance",
    "fit_body",
    "fit_body_file",
    "landmarks",
    "load_anny_model",
    "load_body_file",
    "measure_body",
    "mirror_part",
    "read_measurements",
    "resolve_body_config",
]
