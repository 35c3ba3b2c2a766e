"""splatwear.capture: posed-image datasets (transforms.json, COLMAP, our folder format) and preparing
them from a phone video or photos (``prepare_capture``)."""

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
from splatwear.capture.images import read_image, resize_image, undistort_image, write_image
from splatwear.capture.prepare import prepare_capture

__all__ = [
    "View",
    "PosedImages",
    "CaptureWarning",
    "load_dataset",
    "load_transforms_json",
    "load_colmap",
    "load_splatwear_dataset",
    "save_dataset",
    "DATASET_FORMAT",
    "COLMAP_MODELS",
    "read_image",
    "write_image",
    "resize_image",
    "undistort_image",
    "prepare_capture",
]
