"""CLI: ``splatwear capture synth`` (synthetic phone captures), ``capture prepare`` (video/photos →
posed, masked frames), ``capture build`` (a capture → a ``.garment``), ``capture run`` (a video →
a ``.garment``), ``capture batch`` (a manifest → a wardrobe, on Ray) and ``splatwear fit`` (train
Gaussians on a posed-image dataset)."""

from __future__ import annotations

from splatwear.parsing import number
from splatwear.config import MANNEQUIN_HEIGHT_M
from splatwear.garment.kinds import kind_names

__all__ = ["register"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("capture", help="posed-image captures: synthesise or prepare one, build a garment from one")
    inner = parser.add_subparsers(dest="capture_command", metavar="ACTION")
    p = inner.add_parser("synth", parents=[common], help="render a synthetic phone capture of a sample garment on a mannequin")
    p.add_argument("--garment", required=True, help="sample garment name (e.g. pigeons, bad_books) or .garment directory")
    p.add_argument("--out", required=True, help="output dataset folder (must not exist or be empty)")
    p.add_argument("--video", action="store_true", help="also write orbit.mp4")
    p.add_argument("--video-frames", type=number(int, 0), default=None,
                   help="orbit.mp4 is a continuous handheld orbit of this many frames (motion blur, H.264) with true masks")
    p.add_argument("--backdrop", choices=("room", "plain", "cluttered"), default=None, help="textured room, a plain studio backdrop, or the room with furniture (cluttered)")
    p.add_argument("--mannequin", default=None, metavar="FORM", help="torso (default: no head, upper arms), head (with a head) or dress_form (armless)")
    p.add_argument("--mannequin-body", default=None, metavar="FIELD=VALUE,...",
                   help="the mannequin's anny shape, [body] fields, e.g. gender=0.1,weight=0.7 (default: the avatar's); the garment is made on, or draped onto, it")
    p.add_argument("--mannequin-material", default=None, metavar="NAME", help="matte (default), white, black, glossy-white or glossy-black")
    p.add_argument("--pole", action="store_true", help="the mannequin stands on a pole and a round base")
    p.add_argument("--phone", default=None, metavar="NAME", help="named phone settings of the clip, config.PHONES: kind (the defaults) or harsh "
                   "(exposure jumps, autofocus hunts, rolling shutter, white-balance drift, rotation flag)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.set_defaults(handler=_synth)

    p = inner.add_parser("prepare", parents=[common], help="a phone video or photo folder -> posed, masked frames for fit")
    p.add_argument("source", help="video file (MP4/MOV), folder of photos, or an existing COLMAP project / transforms.json")
    p.add_argument("--out", required=True, help="output dataset folder (must not exist or be empty)")
    _add_prepare_options(p)
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.set_defaults(handler=_prepare)
    for action, source_help, handler in (
        ("build", "posed, masked dataset (our folder, transforms.json or COLMAP)", _build),
        ("run", "video of the garment on a mannequin, or an already prepared dataset folder", _run),
    ):
        help_text = "a capture of a garment on a mannequin → a wearable .garment (fit, template mesh, conditional fit, cleanup)"
        if action == "run":
            help_text = "prepare → fit → build in one go, resuming finished stages"
        p = inner.add_parser(action, parents=[common], help=help_text)
        p.add_argument("source", help=source_help)
        p.add_argument("--kind", required=True, help=f"{', '.join(kind_names(procedural=True))}: the template body crop and material "
                                                       "(bottoms: a mannequin with legs)")
        p.add_argument("--out", required=True, help="output NAME.garment")
        p.add_argument("--name", default=None, help="garment name (default: from --out)")
        p.add_argument("--work", default=None, help="folder for the stages' results (default: NAME.capture beside --out)")
        p.add_argument("--height", type=number(float, *MANNEQUIN_HEIGHT_M), default=None,
                       help="the mannequin's height span in metres, 0.05–5 (fixes the scale)")
        p.add_argument("--transform", default=None, help="4×4 capture→avatar similarity: 16 numbers (row-major) or a .json/.txt file of them")
        p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
        p.add_argument("--compare-unconditional", action="store_true", help="also train fit #2 without conditional rendering and report both")
        if action == "run":
            _add_prepare_options(p)
        p.set_defaults(handler=handler)

    p = inner.add_parser("batch", parents=[common], help="a manifest of garments → a wardrobe folder, each garment as Ray tasks "
                         "(resumable; needs the batch extra)")  # fmt: skip
    p.add_argument("manifest", nargs="?", help="CSV (header source,kind,name[,height,transform,settings]) or TOML ([[garment]] tables)")
    p.add_argument("--out", default=None, metavar="WARDROBE_DIR", help="the wardrobe folder (new, empty, or one an earlier batch made: resumed)")
    p.add_argument("--status", default=None, metavar="WARDROBE_DIR", help="print the state of the batch writing WARDROBE_DIR and exit")
    p.add_argument("--address", default=None, help="join a running Ray cluster: auto or HOST:PORT (default: start a local Ray)")
    p.add_argument("--workers", type=number(int, 1), default=None, help="CPUs of the local Ray (default batch.workers; 0 there: all cores)")
    p.add_argument("--retry-failed", action="store_true", help="also run again the garments that failed before with the same source and settings")
    p.set_defaults(handler=_batch)

    p = subparsers.add_parser("fit", parents=[common], help="fit 3D Gaussians to a posed-image dataset")
    p.add_argument("data", help="dataset: our folder, transforms.json (or its folder) or a COLMAP project")
    p.add_argument("--out", required=True, help="output folder (PLY, curve, held-out renders, checkpoint)")
    p.add_argument("--iterations", type=number(int, 1), default=None, help="override fit.iterations (≥ 1)")
    p.add_argument("--minutes", type=number(float, 0, low_open=True), default=None, help="stop after this wall time (> 0; override fit.max_minutes)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt (a fit of the same dataset)")
    group.add_argument("--overwrite", action="store_true", help="replace an earlier fit in OUT (kept until the new one is done)")
    p.set_defaults(handler=_fit)


def _add_prepare_options(p) -> None:
    """The options of the prepare step (``capture prepare`` and ``capture run``)."""
    p.add_argument("--frames", type=number(int, 1), default=None, help="frames chosen from a video (default prepare.frames = 250; at least prepare.min_frames = 20)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--masks", default=None, metavar="DIR", help="garment masks made with any tool, named like the frames "
                       "(default: automatic — keyed on a plain backdrop, found from the SfM geometry in a room)")  # fmt: skip
    group.add_argument("--key", default=None, metavar="SPEC",
                       help="key the garment off a plain backdrop and mannequin: auto or backdrop=#RRGGBB,mannequin=#RRGGBB")
    group.add_argument("--no-masks", action="store_true", help="make no masks (a scene capture, not a garment)")
    p.add_argument("--sam2-checkpoint", default=None, metavar="FILE", help="Segment Anything 2 checkpoint (needs the sam2 package)")
    p.add_argument("--sam2-box", default=None, metavar="X0,Y0,X1,Y1",
                   help="SAM2 box prompt in pixels of the first frame (default: the box of the auto key's garment there)")
    p.add_argument("--sam2-config", default=None, metavar="NAME",
                   help="SAM2 model config, e.g. configs/sam2.1/sam2.1_hiera_s.yaml (default: from the checkpoint's file name)")


def _prepare_options(args) -> dict:
    return {"masks": args.masks, "key": args.key, "frames": args.frames, "sam2_checkpoint": args.sam2_checkpoint,
            "sam2_box": args.sam2_box, "sam2_config": args.sam2_config, "no_masks": args.no_masks}  # fmt: skip


def _synth(args, config) -> int:
    from splatwear.capture.synth import synth_capture

    if args.phone is not None:
        from splatwear.config import with_phone

        config.synth = with_phone(config.synth, args.phone)
    if args.video_frames is not None:
        config.synth.video_frames = args.video_frames
    if args.backdrop is not None:
        config.synth.backdrop = args.backdrop
    if args.mannequin is not None:
        config.synth.mannequin_form = args.mannequin
    if args.mannequin_body is not None:
        config.synth.mannequin_body = args.mannequin_body
    if args.mannequin_material is not None:
        from splatwear.capture.synth import MANNEQUIN_MATERIALS
        from splatwear.errors import SplatwearError

        if args.mannequin_material not in MANNEQUIN_MATERIALS:
            raise SplatwearError(f"--mannequin-material must be one of {', '.join(MANNEQUIN_MATERIALS)}, got {args.mannequin_material!r}")
        config.synth.mannequin_colour, config.synth.mannequin_gloss = MANNEQUIN_MATERIALS[args.mannequin_material]
    config.synth.mannequin_pole |= args.pole
    folder = synth_capture(args.garment, args.out, config.synth, video=args.video, overwrite=args.overwrite)
    print(f"wrote {folder} ({len(config.synth.rings) * config.synth.views_per_ring} views)")
    return 0


def _prepare(args, config) -> int:
    import json

    from splatwear.capture import prepare_capture

    folder = prepare_capture(args.source, args.out, config.prepare, overwrite=args.overwrite, capture=config.capture,
                             report_config=config.report, **_prepare_options(args))  # fmt: skip
    report = json.loads((folder / "prepare.json").read_text())
    sfm = report["sfm"]
    line = f"wrote {folder}: {sfm['registered']} of {sfm['total']} frames posed"
    if "reprojection_error_px" in sfm:
        line += f" (reprojection error {sfm['reprojection_error_px']:.2f} px)"
    if report["masks"]["method"] != "none":
        line += f", masks by {report['masks']['method']}"
    print(line + f" in {report['timings']['total']:.0f} s; the capture report: {folder / 'report.png'}")
    return 0


def _transform(text: str | None):
    """16 numbers from the option's text or from the file it names (JSON or whitespace-separated)."""
    import json
    from pathlib import Path

    from splatwear.errors import InputError, SplatwearError

    if text is None:
        return None
    raw = text
    path = Path(text)
    if path.suffix in (".json", ".txt") or path.is_file():
        if not path.is_file():
            raise InputError(path, "transform file does not exist")
        raw = path.read_text()
    try:
        values = json.loads(raw) if raw.strip().startswith("[") else [float(x) for x in raw.replace(",", " ").split()]
    except ValueError:
        raise SplatwearError(f"--transform: cannot read 16 numbers from {text!r}") from None
    flat = [float(x) for row in values for x in (row if isinstance(row, list) else [row])]
    if len(flat) != 16:
        raise SplatwearError(f"--transform needs 16 numbers (a 4×4 matrix), got {len(flat)}")
    return [flat[i : i + 4] for i in range(0, 16, 4)]


def _build_options(args) -> dict:
    return {"name": args.name, "work": args.work, "height": args.height, "transform": _transform(args.transform),
            "overwrite": args.overwrite, "compare_unconditional": args.compare_unconditional, "device": args.device}  # fmt: skip


def _print_build(result: dict) -> None:
    mesh = result["mesh"]
    print(f"wrote {result['garment']}: {mesh['vertices']} vertices, {mesh['triangles']} triangles (min angle "
          f"{mesh['min_angle_deg']:.1f}°), {result['gaussians']} Gaussians, held-out PSNR {result['psnr_heldout']:.2f} dB, "
          f"{result['minutes']:.1f} min")  # fmt: skip
    reused = [name for name, stage in result.get("stages", {}).items() if stage.get("skipped")]
    if reused:
        print(f"  reused the finished stages {', '.join(reused)} (same dataset, kind and settings)")


def _build(args, config) -> int:
    from splatwear.capture import build_garment

    _print_build(build_garment(args.source, args.kind, args.out, config, **_build_options(args)))
    return 0


def _run(args, config) -> int:
    from splatwear.capture import run_capture

    _print_build(run_capture(args.source, args.kind, args.out, config, prepare_options=_prepare_options(args), **_build_options(args)))
    return 0


def _batch(args, config) -> int:
    from splatwear.errors import SplatwearError

    if args.status is not None:
        if args.manifest or args.out:
            raise SplatwearError("--status WARDROBE_DIR takes no manifest and no --out")
        from splatwear.capture.batch import batch_status

        print("\n".join(batch_status(args.status)))
        return 0
    if not args.manifest or not args.out:
        raise SplatwearError("capture batch needs a MANIFEST and --out WARDROBE_DIR (or --status WARDROBE_DIR)")
    from splatwear.capture.batch import run_batch

    summary = run_batch(args.manifest, args.out, config, address=args.address, workers=args.workers, retry_failed=args.retry_failed)
    for r in summary["garments"]:
        detail = f" ({r['reason']})" if r.get("reason") else ""
        print(f"  {r['name']}: {r['status']}{detail}")
    ray = summary["ray"]
    where = "Ray not started: nothing to do" if ray is None else f"Ray {ray['address']}, {ray['cpus']:g} CPUs, {ray['gpus']:g} GPUs"
    print(f"wrote {summary['wardrobe']}: {summary['done']} done, {summary['skipped']} skipped, {summary['failed']} failed "
          f"in {summary['seconds']:.0f} s ({where})")  # fmt: skip
    return 1 if summary["failed"] else 0


def _fit(args, config) -> int:
    from splatwear.capture.trainer import fit

    fit_config = config.fit
    if args.iterations is not None:
        fit_config.iterations = args.iterations
    if args.minutes is not None:
        fit_config.max_minutes = args.minutes
    result = fit(args.data, args.out, fit_config, capture=config.capture, render=config.render, device=args.device,
                 resume=args.resume, overwrite=args.overwrite)  # fmt: skip
    print(f"{result['iterations']} iterations in {result['minutes']:.1f} min: held-out PSNR {result['psnr_heldout']:.2f} dB, "
          f"SSIM {result['ssim_heldout']:.4f}, {result['gaussians']} Gaussians -> {args.out}")  # fmt: skip
    return 0
