"""splatwear.capture: posed-image datasets (transforms.json, COLMAP, our folder format), preparing
them from a phone video or photos (``prepare_capture``) and the dual reconstruction of a captured
garment (``build_garment``, ``run_capture``)."""

from splatwear.capture import dataset
from splatwear.capture.dataset import (
    COLMAP_MODELS,
    DATASET_FORMAT,
    CaptureWarning,
    PosedImages,
    View,
    load_colmap,
    load_dataset,
    load_splatwear_dataset,
    load_transforms_json,
    save_dataset,
)
from splatwear.capture.build import build_garment
from splatwear.capture.images import read_image, resize_image, undistort_image, write_image
from splatwear.capture.prepare import prepare_capture
from splatwear.capture.pipeline import run_capture
from splatwear.capture.report import capture_findings, write_report
from splatwear.capture.template import chamfer_mm, fit_template, template_mesh
from splatwear.capture.world import Similarity, align_to_avatar

__all__ = [
    *dataset.__all__,
    "read_image",
    "write_image",
    "resize_image",
    "undistort_image",
    "prepare_capture",
    "build_garment",
    "run_capture",
    "capture_findings",
    "write_report",
    "fit_template",
    "template_mesh",
    "chamfer_mm",
    "Similarity",
    "align_to_avatar",
]
