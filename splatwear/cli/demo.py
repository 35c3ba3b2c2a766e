"""``splatwear demo``: dress the default avatar in a full outfit, play a motion, write the videos."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from splatwear.cli.body import add_body_option, apply_body_option
from splatwear.parsing import number
from splatwear.errors import SplatwearError
from splatwear.outputs import atomic_file, check_output_file
from splatwear.parsing import parse_garments, parse_resolution

__all__ = ["register", "run_demo"]

OUTPUTS = ("demo.mp4", "compare.mp4", "contact.png")


def register(subparsers, common) -> None:
    parser = subparsers.add_parser(
        "demo",
        parents=[common],
        help="dress the default avatar in a full outfit and write demo.mp4, compare.mp4 (naive | ours), contact.png",
        description="Dress the default avatar in layered sample garments, play a motion while the camera orbits, "
        "and write OUT/demo.mp4, OUT/compare.mp4 (naive | ours side by side) and OUT/contact.png. "
        "Defaults come from the [session] settings (session.demo_*).",
    )
    parser.add_argument("--garments", default=None, help="comma-separated garments, inner → outer: sample names or .garment paths (default: singlet,jeans,bad_books,fur_vest: the tee over the jeans' waistband)")
    parser.add_argument("--motion", default=None, help="built-in clip or motion file; join clips with '+' (default: walk+arm_raise)")
    parser.add_argument("--joint-map", default=None, metavar="FILE.json", help="BVH only: JSON file of role → joint name, for joints not recognised by name (e.g. {\"thigh.L\": \"Bone_07\"})")
    parser.add_argument("--frames", type=number(int, 1), default=None, help="rendered video frames (default: one pass of the motion)")
    parser.add_argument("--resolution", default=None, metavar="WxH", help="video size in pixels (default: 512x512)")
    parser.add_argument("--method", default=None, choices=["ours", "ours_paper", "naive", "single_view_visible", "single_view_processed", "levelset_inside", "levelset_exact"], help="layer method of demo.mp4 (default: ours)")
    parser.add_argument("--out", default="splatwear-demo", help="output folder (default: splatwear-demo)")
    parser.add_argument("--overwrite", action="store_true", help="replace the files of an earlier demo in --out")
    parser.add_argument("--scale", default=None, choices=["cpu", "paper"], help="Gaussian counts: cpu (default) or paper (slow to build on a CPU)")
    parser.add_argument("--wardrobe", action="append", default=[], metavar="DIR", help="also let --garments name every *.garment directory in DIR by its stem, or the garments of its wardrobe.json (repeatable)")
    add_body_option(parser)
    parser.set_defaults(handler=_demo)


def _median(values) -> float:
    return float(statistics.median(values)) if values else 0.0


def run_demo(config, device: str, out: Path, garments, motion: str, frames: int | None, width: int, height: int,
             method: str = "ours", progress_bar: bool | None = None, overwrite: bool = False) -> dict:  # fmt: skip
    """Run the demo and write :data:`OUTPUTS` into ``out`` (each refused when it exists unless
    ``overwrite``, and written beside its name until the demo is done); returns the summary numbers."""
    from splatwear.core import torch_threads  # torch: imported when the command runs

    import imageio.v2 as imageio

    from splatwear.body import Body
    from splatwear.progress import progress
    from splatwear.tryon import OrbitController, session_clip, STAGES, Session, VideoWriter, contact_sheet, label_image, side_by_side

    sc = config.session
    if frames is not None and frames < 1:
        raise SplatwearError(f"--frames must be ≥ 1, got {frames}")
    if sc.render_every < 1:
        raise SplatwearError(f"session.render_every must be ≥ 1, got {sc.render_every}")
    if out.exists() and not out.is_dir():
        raise SplatwearError(f"--out {out} is a file: give a folder")
    for name in OUTPUTS:
        check_output_file(out / name, overwrite)
    start = time.perf_counter()
    body = Body(config.body, device="cpu")
    clip = session_clip(motion, body, config.motion, 1.0 / config.sim.dt, sc.transition_seconds)
    camera = OrbitController.from_config(sc, config.render, width, height)
    session = Session(body, garments, clip, config, device, orbit=camera)
    steps_per_pass = clip.num_frames
    frames = frames or max(1, -(-steps_per_pass // sc.render_every))
    setup_s = time.perf_counter() - start
    compare_methods = ("naive", "ours")
    shown = list(dict.fromkeys([method, *compare_methods]))
    stats = {m: {k: [] for k in STAGES} | {"drawn": []} for m in shown}
    contact_every = max(1, frames // max(1, sc.contact_frames))
    contact, captions = [], []
    loop_start = time.perf_counter()
    with (torch_threads(sc.torch_threads), atomic_file(out / "demo.mp4") as demo_path, atomic_file(out / "compare.mp4") as compare_path,
          VideoWriter(demo_path, sc.video_fps) as demo_video, VideoWriter(compare_path, sc.video_fps) as compare_video):  # fmt: skip
        for index in progress(range(frames), desc="demo", enabled=progress_bar):
            for _ in range(sc.render_every - 1):
                session.step(render=False)
            sim_ms = session.step(render=False).timings["sim"]
            images = {}
            for m in shown:
                frame = session.render(method=m)
                images[m] = frame.image_uint8()
                for key in STAGES:
                    stats[m][key].append(frame.timings[key] + (sim_ms if key in ("sim", "total") else 0.0))
                stats[m]["drawn"].append(frame.drawn)
            demo_video.write(images[method])
            compare_video.write(side_by_side(label_image(images["naive"], "naive"), label_image(images["ours"], "ours")))
            if index % contact_every == 0 and len(contact) < sc.contact_frames:
                contact.append(images[method])
                captions.append(f"{method}  t = {(index + 1) * sc.render_every * config.sim.dt:.2f} s")
    loop_s = time.perf_counter() - loop_start
    with atomic_file(out / "contact.png") as tmp:
        imageio.imwrite(tmp, contact_sheet(contact, columns=4, captions=captions))
    summary = {
        "frames": frames,
        "simulation_steps": frames * sc.render_every,
        "resolution": [width, height],
        "garments": session.garment_names,
        "motion": clip.name,
        "device": device,
        "gaussians_total": session.num_gaussians,
        "setup_seconds": round(setup_s, 1),
        "loop_seconds": round(loop_s, 1),
        "wall_seconds": round(time.perf_counter() - start, 1),
        "rollbacks": session.solver.rollbacks if session.solver is not None else 0,
        "methods": {
            m: {
                "ms": {k: round(_median(stats[m][k]), 1) for k in STAGES},
                "fps": round(1e3 / _median(stats[m]["total"]), 2) if stats[m]["total"] else 0.0,
                "gaussians_drawn": int(_median(stats[m]["drawn"])),
            }
            for m in shown
        },
        "outputs": [str(out / name) for name in OUTPUTS],
    }
    return summary


def _print_summary(s: dict) -> None:
    w, h = s["resolution"]
    print(
        f"splatwear demo: {s['frames']} frames ({s['simulation_steps']} simulation steps of 1/40 s) at {w}×{h}, "
        f"{' < '.join(s['garments']) or 'no garments'} (inner → outer), motion {s['motion']}, device {s['device']}"
    )
    width = max(len(m) for m in s["methods"])
    for m, r in s["methods"].items():
        ms = r["ms"]
        print(
            f"  {m:>{width}}: {r['fps']:5.2f} fps  (median ms: sim {ms['sim']:.1f} · layers {ms['layers']:.1f} · skin {ms['skin']:.1f} "
            f"· splat {ms['splat']:.1f} · total {ms['total']:.1f})  Gaussians drawn {r['gaussians_drawn']:,} of {s['gaussians_total']:,} "
            f"({100.0 * r['gaussians_drawn'] / max(1, s['gaussians_total']):.0f} %)"
        )
    print(f"  wall time {s['wall_seconds']:.1f} s (setup {s['setup_seconds']:.1f} s, frames {s['loop_seconds']:.1f} s); cloth rollbacks: {s['rollbacks']}")
    print(f"  fps = one simulation step + one render of that method per frame; the demo renders {len(s['methods'])} methods per frame")
    print("  wrote " + ", ".join(s["outputs"]))


def _demo(args, config) -> int:
    apply_body_option(args, config)  # before the body and the sample garments are built
    sc = config.session
    if args.scale:
        sc.scale = args.scale
    if args.joint_map:
        config.motion.joint_map = args.joint_map
    garments = parse_garments(args.garments if args.garments is not None else sc.demo_garments)
    if args.wardrobe:
        from splatwear.cli.view import wardrobe_items

        items = wardrobe_items(sc.scale, args.wardrobe)
        garments = [items.get(name, name) for name in garments]
    width, height = parse_resolution(args.resolution) if args.resolution else tuple(sc.demo_resolution)
    summary = run_demo(
        config, args.device, Path(args.out), garments, args.motion or sc.demo_motion,
        args.frames if args.frames is not None else (sc.demo_frames or None), width, height, args.method or config.layers.method,
        overwrite=args.overwrite,
    )  # fmt: skip
    _print_summary(summary)
    return 0
