"""Automatic masks (``prepare.masks = auto``, as ``capture prepare`` with no mask option) of an
already prepared synthetic clip, made again by the current code from the dataset's frames, poses and
SfM points (no SfM rerun), scored against the clip's true masks (IoU at alpha 0.5):

    python benchmarks/capture_masks_rescore.py PREPARED_DATASET SYNTH_FOLDER [--write DIR]

``SYNTH_FOLDER`` is the ``capture synth --video`` output the dataset was prepared from (its
``truth.json`` and ``video_masks/``); ``--write`` keeps the masks as DIR/<view name>.png.
BENCHMARKS.md quotes its output."""
import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from splatwear.capture import load_dataset, read_image, resize_image
from splatwear.capture.images import write_image
from splatwear.capture.metrics import mask_iou
from splatwear.capture.prepare import automatic_masks
from splatwear.config import PrepareConfig

parser = argparse.ArgumentParser()
parser.add_argument("prepared", type=Path)
parser.add_argument("synth", type=Path)
parser.add_argument("--write", type=Path, default=None)
args = parser.parse_args()
data = load_dataset(args.prepared)
t0 = time.time()
found, report = automatic_masks(data, PrepareConfig(), "auto", show_progress=False)
truth = json.loads((args.synth / "truth.json").read_text())["video"]
ious = []
for view, mask in zip(data.views, found):
    if args.write is not None:
        args.write.mkdir(parents=True, exist_ok=True)
        write_image(args.write / f"{view.name}.png", torch.as_tensor(mask, dtype=torch.float32)[..., None].expand(-1, -1, 3).contiguous())
    true = read_image(args.synth / truth["masks"] / f"{int(view.name):05d}.png")[..., :1]
    ious.append(mask_iou(mask, resize_image(true, view.camera.width, view.camera.height)[..., 0], 0.5))
ious = np.array(ious)
worst = [(data.views[j].name, round(float(ious[j]), 3)) for j in np.argsort(ious)[:5]]
print(f"{report.get('method')} masks, {len(ious)} views: IoU mean {ious.mean():.4f} min {ious.min():.4f} median {np.median(ious):.4f}; "
      f"worst {worst} ({time.time() - t0:.0f} s)")
