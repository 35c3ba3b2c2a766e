"""Close-ups of what ``ours`` leaks on the lower-body bump scenes of ``splatwear bench layers
--part lower``, with and without the flood: ``python benchmarks/layers_lower_pictures.py OUT.png``.
One row per frame (the untucked back view seed 10 / 150°, the tucked side view seed 11 / 270°):
the truth (unbumped state), the bumped state drawn whole (naive), ours with ``flood_rings = 0``,
ours as configured. Leaking pixels (docs/design.md: an inner layer shown where the truth shows an
outer one) are yellow where the mesh of the drawn triangles shows the truth's layer there (a drawn
inner triangle's Gaussians reaching past it), red elsewhere (the drawn triangles themselves). ``benchmarks/layers_lower_flood.png`` was made this way (docs/layers.md,
"Across the waist")."""

import argparse
import dataclasses

import imageio.v3 as iio
import numpy as np
import torch

from splatwear.bench.layers.scenes import HELD_OUT_SEEDS, LOWER_BODY, SampleScene, bump_frames
from splatwear.bench.layers.scoring import LabelRender, Methods
from splatwear.body import Body
from splatwear.config import load_config

FRAMES = ((0, "seed10_cam150"), (1, "seed11_cam270"))  # (LOWER_BODY index, frame name)
CROP = (slice(150, 400), slice(80, 432))  # rows, columns of the 512² render: the waist
RED, YELLOW = (1.0, 0.0, 0.0), (1.0, 0.9, 0.0)


def _marked(rgb, truth, label, mesh_label):
    """The render with leaking pixels yellow where the drawn mesh shows the truth's layer, else red."""
    leak = (truth >= 1) & (label >= 0) & (label < truth)
    img = rgb.clamp(0.0, 1.0).clone()
    img[leak & (mesh_label != truth)] = torch.tensor(RED)
    img[leak & (mesh_label == truth)] = torch.tensor(YELLOW)
    return img


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="PNG to write")
    out = parser.parse_args().out
    torch.set_num_threads(1)
    config = load_config()
    body = Body(config.body)
    rows = []
    for index, frame_name in FRAMES:
        _, _, garments, _, azimuth = LOWER_BODY[index]
        scene = SampleScene(garments, 512, "cpu", config, body)
        frame = next(f for f in bump_frames(scene, HELD_OUT_SEEDS, 6, azimuth, 512, 256) if f.name == frame_name)
        mesh = LabelRender(scene.triangles, scene.triangle_layer, 512, "cpu")
        truth, truth_rgb = scene.splat(frame.correct, frame.user)
        tiles = [truth_rgb.clamp(0.0, 1.0), scene.splat(frame.state, frame.user)[1].clamp(0.0, 1.0)]
        for rings in (0, config.layers.flood_rings):
            methods = Methods(scene, dataclasses.replace(config.layers, flood_rings=rings), "cpu", 256, {}, ["ours"])
            label, rgb, _, visible = methods.render("ours", frame.state, frame.user)
            tiles.append(_marked(rgb, truth, label, mesh(frame.state, frame.user, visible)))
            leak = (truth >= 1) & (label >= 0) & (label < truth)
            print(f"{scene.garments} {frame_name} flood_rings {rings}: {int(leak.sum())} leaking pixels of {int((truth >= 1).sum())}")
        rows.append(np.concatenate([(t[CROP].numpy() * 255.0 + 0.5).astype(np.uint8) for t in tiles], axis=1))
    iio.imwrite(out, np.concatenate(rows, axis=0))


if __name__ == "__main__":
    main()
