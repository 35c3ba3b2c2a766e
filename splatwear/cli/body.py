"""``splatwear body fit FILE.toml [--json body.json] [--preview body.png]``: a body fitted to a
person's measurements (docs/body.md), and ``--body FILE.toml`` for the commands that show one."""

from __future__ import annotations

from pathlib import Path

from splatwear.parsing import number

__all__ = ["register", "add_body_option", "apply_body_option"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("body", help="fit the avatar to a person's measurements")
    inner = parser.add_subparsers(dest="body_command", metavar="ACTION")
    fit = inner.add_parser(
        "fit",
        parents=[common],
        help="fit anny's body to a measurements file and report fitted vs requested measurements",
        description="Fit the avatar (anny's phenotype and its bust/waist/hips local changes) to FILE.toml's "
        "[measurements] (height_cm, chest_cm, waist_cm, hips_cm; optional inseam_cm, arm_cm, weight_kg, gender) "
        "and print the fitted measurements beside the requested ones. The fit is cached: "
        "`--body FILE.toml` on demo, view and webcam then uses it at once. Settings: [body_fit].",
    )
    fit.add_argument("measurements", metavar="FILE.toml", help="measurements file ([measurements] table, cm / kg)")
    fit.add_argument("--json", default=None, metavar="FILE.json", help="write {requested, fitted, phenotype, seconds}")
    fit.add_argument("--preview", default=None, metavar="FILE.png", help="write a turntable of the fitted body")
    fit.add_argument("--views", type=number(int, 1, 64), default=6, help="turntable angles of --preview (1–64)")
    fit.add_argument("--overwrite", action="store_true", help="replace existing --json / --preview files")
    fit.set_defaults(handler=_fit)


def add_body_option(parser) -> None:
    """``--body FILE.toml`` on a command that shows the avatar."""
    parser.add_argument("--body", default=None, metavar="FILE.toml",
                        help="a person's measurements (docs/body.md): the avatar is fitted to them (cached); "
                        "also [body] measurements = FILE in --config")  # fmt: skip


def apply_body_option(args, config) -> None:
    """Fit ``--body`` (or ``[body] measurements``) into ``config.body`` before anything is built."""
    from splatwear.body import resolve_body_config

    config.body = resolve_body_config(config, getattr(args, "body", None))


def _fit(args, config) -> int:
    import json

    from splatwear.body import fit_body_file, read_measurements
    from splatwear.outputs import atomic_file, check_output_file
    from splatwear.progress import progress_bar

    source = Path(args.measurements)
    read_measurements(source)  # a bad file is one line before any work
    json_out = check_output_file(args.json, args.overwrite, [source], "--json", (".json",)) if args.json else None
    preview = check_output_file(args.preview, args.overwrite, [source], "--preview", (".png",)) if args.preview else None
    with progress_bar(None, "fitting the body (evaluations)") as bar:
        fit = fit_body_file(source, config.body, config.body_fit, progress=bar.update)
    print(f"{'measurement':<12} {'requested':>10} {'fitted':>10} {'error':>8}")
    for name, value in fit.fitted.items():
        unit = "kg" if name.endswith("_kg") else "cm"
        label = name.rsplit("_", 1)[0]
        if name in fit.requested:
            error = value - fit.requested[name]
            print(f"{label:<12} {fit.requested[name]:>7.1f} {unit} {value:>7.1f} {unit} {error:>+6.1f}")
        else:
            print(f"{label:<12} {'—':>10} {value:>7.1f} {unit}")
    shape = ", ".join(f"{k} {v:.2f}" for k, v in fit.phenotype.items())
    print(f"phenotype: {shape} ({fit.seconds:.1f} s)")
    for miss in fit.misses(config.body_fit):
        print(f"splatwear: note: not reached within tolerance: {miss}")
    if json_out is not None:
        with atomic_file(json_out) as tmp:
            tmp.write_text(json.dumps(fit.to_json(), indent=2) + "\n")
        print(f"wrote {json_out}")
    if preview is not None:
        _preview(fit.config, config, preview, args.views)
    return 0


LANDMARK_COLOURS = {"chest": (220, 40, 40), "waist": (40, 140, 40), "hips": (40, 80, 220)}  # RGB of the level lines


def _preview(body_config, config, out: Path, views: int) -> None:
    """A turntable of the fitted body's Gaussians (the garment previews' renderer) with the
    chest, waist and hips levels drawn across it (red, green, blue)."""
    import numpy as np
    from PIL import Image

    from splatwear.body import Body, landmarks
    from splatwear.garment import body_gaussians
    from splatwear.garment.preview import preview_strip
    from splatwear.outputs import atomic_file

    body = Body(body_config)
    gaussians, _ = body_gaussians(body, "cpu", config.garment, body_config)
    size = 320
    image = preview_strip([], gaussians, [360.0 * i / views for i in range(views)], size)
    # preview_strip frames the scene's centre with a half extent of 0.55 × its largest span
    means = gaussians.means.cpu().numpy()
    lo, hi = means.min(axis=0), means.max(axis=0)
    half = 0.55 * max(hi[1] - lo[1], float(np.hypot(hi[0] - lo[0], hi[2] - lo[2])))
    centre_y = 0.5 * (lo[1] + hi[1])
    marks = landmarks(body)
    for name, colour in LANDMARK_COLOURS.items():
        row = int((centre_y + half - marks[name]) / (2.0 * half) * size)
        if 0 <= row < size:
            dashes = (np.arange(image.shape[1]) // 6) % 2 == 0
            image[row, dashes] = colour
    with atomic_file(out) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    print(f"wrote {out} ({image.shape[1]}×{image.shape[0]})")
