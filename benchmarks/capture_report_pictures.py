"""Write the capture report of a prepared dataset (and optionally its build) and keep a small copy
of its picture: ``python benchmarks/capture_report_pictures.py DATA OUT.png [--garment G.garment
--work G.capture] [--spoil]``. ``--spoil`` first makes the capture bad in the three ways the report
looks for: only the first half of the orbit is kept, 12 consecutive frames are blurred (Gaussian,
σ 1.5 px) and every other frame is zoomed in 1.6× (camera intrinsics to match) so that the garment
crosses the frame edge. The copies in benchmarks/ (``capture_report_good.png``,
``capture_report_bad.png``) were made this way; docs/capture.md, "The capture report", says from
which capture."""

import argparse
import json
import tempfile
from dataclasses import replace
from pathlib import Path

import torch
from PIL import Image

from splatwear.capture import PosedImages, View, load_dataset, write_report
from splatwear.config import CaptureReportConfig


def _zoomed(view: View, zoom: float) -> View:
    """``view`` with its centre ``1 / zoom`` of the frame enlarged to the full size (K to match)."""
    cam = view.camera
    w, h = cam.width, cam.height
    x0, y0 = round(w * (1 - 1 / zoom) / 2), round(h * (1 - 1 / zoom) / 2)

    def crop(a: torch.Tensor) -> torch.Tensor:
        part = a[y0:h - y0, x0:w - x0].reshape(h - 2 * y0, w - 2 * x0, -1).permute(2, 0, 1)[None]
        return torch.nn.functional.interpolate(part, size=(h, w), mode="bilinear", align_corners=False)[0].permute(1, 2, 0)

    sx, sy = w / (w - 2 * x0), h / (h - 2 * y0)
    k = cam.K.clone()
    k[0, 0], k[0, 2], k[1, 1], k[1, 2] = k[0, 0] * sx, (k[0, 2] - x0) * sx, k[1, 1] * sy, (k[1, 2] - y0) * sy
    mask = None if view.mask is None else crop(view.mask[..., None])[..., 0]
    return View(view.name, crop(view.image), replace(cam, K=k), mask)


def _blurred(view: View, sigma: float) -> View:
    radius = int(3 * sigma)
    g = torch.exp(-torch.arange(-radius, radius + 1.0) ** 2 / (2 * sigma**2))
    g /= g.sum()
    x = view.image.permute(2, 0, 1)[:, None]
    x = torch.nn.functional.conv2d(torch.nn.functional.pad(x, (radius, radius, 0, 0), mode="replicate"), g.view(1, 1, 1, -1))
    x = torch.nn.functional.conv2d(torch.nn.functional.pad(x, (0, 0, radius, radius), mode="replicate"), g.view(1, 1, -1, 1))
    return View(view.name, x[:, 0].permute(1, 2, 0), view.camera, view.mask)


def spoil(data: PosedImages, prepare: dict | None) -> tuple[PosedImages, dict | None]:
    """The first half of the capture, frames n/4 … n/4 + 11 blurred, every other frame zoomed."""
    views = data.views[: len(data.views) // 2]
    start = len(views) // 2
    views = [_blurred(v, 1.5) if start <= i < start + 12 else v for i, v in enumerate(views)]
    views = [_zoomed(v, 1.6) if i % 2 else v for i, v in enumerate(views)]
    if prepare is not None:
        names = [v.name for v in views]
        prepare = {**prepare, "frames": {**prepare.get("frames", {}), "names": names},
                   "sfm": {**prepare.get("sfm", {}), "registered": len(names), "total": len(names), "dropped": []}}  # fmt: skip
    return PosedImages(views, data.points, data.point_colours, data.source, data.metadata), prepare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path, help="a prepared dataset folder (with prepare.json)")
    parser.add_argument("out", type=Path, help="the picture's copy (PNG, palette: a few hundred kB)")
    parser.add_argument("--garment", type=Path, help="the built .garment (its capture.json)")
    parser.add_argument("--work", type=Path, help="the build's work folder")
    parser.add_argument("--spoil", action="store_true", help="half the orbit, a blurred run, the garment cut off")
    args = parser.parse_args()
    prepare_json = args.data / "prepare.json"
    prepare = json.loads(prepare_json.read_text()) if prepare_json.is_file() else None
    build = json.loads((args.garment / "capture.json").read_text()) if args.garment else None
    data = load_dataset(args.data)
    if args.spoil:
        data, prepare = spoil(data, prepare)
    with tempfile.TemporaryDirectory() as folder:
        report = write_report(folder, data, prepare, CaptureReportConfig(), build=build, work=args.work)
        with Image.open(Path(folder) / "report.png") as picture:
            small = picture.convert("RGB").resize((1200, round(picture.height * 1200 / picture.width)), Image.LANCZOS)
            small.quantize(256).save(args.out, optimize=True)
    print(f"{args.out}: {args.out.stat().st_size // 1024} kB, warnings: {report['warnings'] or 'none'}")


if __name__ == "__main__":
    main()
