"""``splatwear webcam``: a tracked person (webcam or video) wears the layered garments live."""

from __future__ import annotations

from pathlib import Path

from splatwear.cli.body import add_body_option, apply_body_option
from splatwear.parsing import number
from splatwear.errors import SplatwearError
from splatwear.outputs import check_output_file

__all__ = ["register"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser(
        "webcam",
        parents=[common],
        help="live try-on: a person on a webcam or in a video wears the garments (needs the 'webcam' extra)",
        description="Track a person (MediaPipe BlazePose) on a webcam or in a video file, pose the avatar to match, "
        "simulate and layer the garments and composite them onto the video. Needs the optional extra: "
        "pip install 'splatwear[webcam]'. Settings: the [webcam] table (splatwear/config.py).",
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--camera", type=number(int, 0), default=None, metavar="N", help="webcam index for cv2.VideoCapture (default 0 when no --video)")
    source.add_argument("--video", default=None, metavar="FILE", help="a video file instead of a webcam")
    parser.add_argument("--garments", default=None, help="comma-separated garments, inner → outer (default: webcam.garments = bad_books)")
    parser.add_argument("--out", default=None, metavar="FILE.mp4", help="write the composited video here")
    parser.add_argument("--debug-out", default=None, metavar="FILE.mp4", help="write the side-by-side debug view (frame | landmarks + avatar | composite)")
    parser.add_argument("--overwrite", action="store_true", help="replace existing --out/--debug-out files")
    parser.add_argument("--view", action="store_true", help="stream the composite to the viser viewer (http://127.0.0.1:8080)")
    parser.add_argument("--port", type=number(int, 1, 65535), default=8080, help="viewer port (default 8080)")
    parser.add_argument("--offline", action="store_true", help="video files: process every frame as fast as possible (default: play in real time, dropping frames)")
    parser.add_argument("--frames", type=number(int, 0), default=0, help="stop after this many input frames (default 0: all)")
    parser.add_argument("--height", type=number(float, 0.5, 2.5), default=None, help="the person's height in m, 0.5–2.5 (default: from the tracked limb lengths)")
    parser.add_argument("--fov", type=number(float, 10.0, 150.0), default=None, help="the camera's vertical field of view in degrees, 10–150 (default: webcam.fov_y_deg = 55)")
    add_body_option(parser)
    parser.set_defaults(handler=_webcam)


def _output(path, overwrite: bool, option: str, video) -> Path | None:
    if path is None:
        return None
    path = check_output_file(path, overwrite, [video] if video else [], option, (".mp4",))
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _webcam(args, config) -> int:
    from splatwear.webcam import require_webcam_extra

    require_webcam_extra()  # first: a missing extra is a one-line error, before anything is built
    from splatwear.body import Body
    from splatwear.parsing import parse_garments
    from splatwear.console import quiet_native_output
    from splatwear.core import torch_threads
    from splatwear.webcam.capture import FrameSource
    from splatwear.webcam.live import WebcamTryOn
    from splatwear.webcam.run import run_webcam

    apply_body_option(args, config)  # before the body and the garments are built
    wc = config.webcam
    if args.fov is not None:
        wc.fov_y_deg = args.fov
    if args.height is not None:
        wc.height = args.height
    out, debug_out = _output(args.out, args.overwrite, "--out", args.video), _output(args.debug_out, args.overwrite, "--debug-out", args.video)
    if out is not None and debug_out is not None and out.resolve() == debug_out.resolve():
        raise SplatwearError("--out and --debug-out name the same file")
    garments = parse_garments(args.garments if args.garments is not None else wc.garments)
    camera = args.camera if args.camera is not None or args.video is not None else 0
    source = FrameSource(camera=camera if args.video is None else None, video=args.video, realtime=not args.offline, max_frames=args.frames)
    if not (out or debug_out or args.view):
        print("note: no --out, --debug-out or --view given: frames are processed and only the statistics printed")
    viewer = None
    if args.view:
        from splatwear.webcam.stream import VideoStream

        viewer = VideoStream(port=args.port)
        print(f"viewer: http://127.0.0.1:{args.port}")
    try:
        body = Body(config.body)
        with quiet_native_output():  # MediaPipe/TF Lite, OpenCV and FFmpeg log natively while the session runs
            tryon = WebcamTryOn(body, garments, config, args.device, (source.width, source.height))
            with torch_threads(config.session.torch_threads):
                stats = run_webcam(tryon, source, tryon.config, out, debug_out, viewer)
    finally:
        if viewer is not None:
            viewer.close()
    ms = stats["ms"]
    print(
        f"splatwear webcam: {stats['frames_composited']} frames composited ({stats['frames_tracked']} with a person) of "
        f"{stats['frames_read']} read, {stats['fps']:.1f} fps, latency {stats['latency_ms']:.0f} ms (capture → composite)\n"
        f"  median ms: track {ms['track']:.1f} (own thread) · ik {ms['ik']:.1f} · sim {ms['sim']:.1f} · layers {ms['layers']:.1f} · "
        f"skin {ms['skin']:.1f} · splat {ms['splat']:.1f} · composite {ms['composite']:.1f}"
    )
    for path in stats["outputs"]:
        print(f"  wrote {path}")
    return 0
