"""``splatwear bench webcam``: the live try-on end to end on a video file (paper §4.3: 12–16 fps).

The input plays in real time, as a webcam would deliver it (the capture thread keeps only the
newest frame; frames the pipeline cannot take are dropped). Tracking (BlazePose Full + the
landmark filters + the pose fit) runs on its own thread; the caller's thread simulates,
resolves the layers, skins, splats and composites. Reported: fps = composited frames / wall
time from the first composite to the last; latency = capture → composite done (median);
per-stage medians. Without ``--video`` a synthetic clip of the avatar (arm raise, 640×480,
30 fps, 15 s, the avatar's own Gaussians over a textured backdrop) is rendered once into the cache.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "live webcam try-on on a video file: fps, latency (capture → composite), per-stage ms"
FPS_TARGET_CPU = 12.0


@dataclass
class WebcamBenchOptions:
    """What ``splatwear bench webcam`` runs (the command-line options; see ``--help``)."""

    device: str = "cpu"
    video: str | None = None  # input video (None: a synthetic 640×480 avatar clip, built once)
    garments: str = "bad_books"  # comma-separated garments, inner → outer
    offline: bool = False  # every frame as fast as possible instead of real-time playback
    fov: float = 55.0  # camera vertical field of view, degrees (the synthetic clip's)


def add_arguments(parser) -> None:
    d = WebcamBenchOptions()
    parser.add_argument("--video", default=d.video, metavar="FILE", help="input video (default: a synthetic 640×480 avatar clip, built once)")
    parser.add_argument("--garments", default=d.garments, help="comma-separated garments, inner → outer (default: bad_books)")
    parser.add_argument("--offline", action="store_true", help="process every frame as fast as possible instead of real-time playback")
    parser.add_argument("--fov", type=number(float, 10.0, 150.0), default=d.fov, help="camera vertical field of view, degrees (the synthetic clip's is 55)")


def options_from_args(args) -> WebcamBenchOptions:
    """The parsed command line as :class:`WebcamBenchOptions`."""
    return fill_options(WebcamBenchOptions, args)



def bench_video(config) -> str:
    """The default input: the avatar doing an arm raise at 640×480, 30 fps, five times (15 s), cached."""
    from splatwear.body import Body
    from splatwear.motion import load_clip
    from splatwear.outputs import atomic_file
    from splatwear.paths import assets_dir
    from splatwear.tryon import VideoWriter
    from splatwear.webcam.synthetic import render_avatar_video

    path = assets_dir() / "webcam-bench-arm_raise-640x480-v2.mp4"
    if path.is_file():
        return str(path)
    body = Body(config.body)
    clip = load_clip("arm_raise", body)  # 3 s at 40 fps
    video = render_avatar_video(body, clip, [round(i * 40 / 30) for i in range(90)], width=640, height=480, fov_y_deg=55.0, distance=3.0, config=config)
    with atomic_file(path) as tmp, VideoWriter(tmp, 30) as writer:
        for _ in range(5):
            for frame in video.frames:
                writer.write(frame)
    return str(path)


def run(options: WebcamBenchOptions, config) -> dict:
    from splatwear.body import Body
    from splatwear.parsing import parse_garments
    from splatwear.core import torch_threads
    from splatwear.webcam.capture import FrameSource
    from splatwear.webcam.live import WebcamTryOn
    from splatwear.webcam.run import run_webcam
    from splatwear.webcam import require_webcam_extra

    require_webcam_extra()
    config = copy.deepcopy(config)
    config.webcam.fov_y_deg = options.fov
    video = options.video or bench_video(config)
    source = FrameSource(video=video, realtime=not options.offline)
    body = Body(config.body)
    garments = parse_garments(options.garments)
    tryon = WebcamTryOn(body, garments, config, options.device, (source.width, source.height))
    with torch_threads(config.session.torch_threads):
        stats = run_webcam(tryon, source, tryon.config, progress_bar=False)
    wc = tryon.config.webcam
    ms = stats["ms"]
    pipelined = tryon.session.pipelined
    # Pipelined: sim + layers on the session's sim thread; the caller skins, splats, composites (and waits for it).
    worker = ms["sim"] + ms["layers"] if pipelined else 0.0
    main_thread = sum(ms[k] for k in ("skin", "splat", "composite")) + (0.0 if pipelined else ms["sim"] + ms["layers"])
    return {
        "device": options.device,
        "machine": machine_summary(options.device),
        "video": video if options.video else "synthetic avatar arm raise (640×480, 30 fps, 15 s)",
        "input": [source.width, source.height],
        "input_fps": source.fps,
        "mode": "offline" if options.offline else "real time",
        "garments": tryon.session.garment_names,
        "render": [tryon.orbit.width, tryon.orbit.height],
        "layer_rig": f"{tryon.session.num_virtual_views} views × {tryon.session.layer_resolution}²",
        "gaussians": tryon.session.num_gaussians,
        "sim_steps_max": wc.max_sim_steps,
        **stats,
        "pipelined": pipelined,
        "main_thread_ms": round(main_thread, 2),
        "sim_thread_ms": round(worker, 2),
        "tracking_thread_ms": round(ms["track"] + ms["ik"], 2),
        "target_fps": FPS_TARGET_CPU,
        "load_average_1min": round(os.getloadavg()[0], 2),
        # Two cores to itself: bound by the caller's thread alone, or by all the CPU work shared over both cores.
        "cpu_bound_fps": round(min(1e3 / max(stats["cpu_ms_main_thread"], stats["cpu_ms_other_per_tracked"], 1e-3),
                                   2e3 / max(stats["cpu_ms_main_thread"] + stats["cpu_ms_other_per_tracked"], 1e-3)), 1),
    }


def to_markdown(r: dict) -> str:
    ms = r["ms"]
    pipelined = r.get("pipelined", False)
    caller = "skin + splat + composite" if pipelined else "sim + layers + skin + splat + composite"
    threads = {f"the caller's thread ({caller})": r["main_thread_ms"], "the tracking thread (BlazePose + fit)": r["tracking_thread_ms"]}
    if pipelined:
        threads["the session's sim thread (sim + layers of the next frame)"] = r["sim_thread_ms"]
    limit = max(threads, key=threads.get)
    sums = ", ".join(f"{name.split(' (')[0].removeprefix('the ')} {value:.0f} ms" for name, value in threads.items())
    lines = [
        "# Webcam try-on (paper §4.3)",
        "",
        f"`splatwear bench webcam{' --offline' if r['mode'] == 'offline' else ''}` · {r['machine']}",
        "",
        f"Input: {r['video']}, {r['input'][0]}×{r['input'][1]}, played {r['mode']}; garments {' < '.join(r['garments'])} (inner → outer); "
        f"garments rendered at {r['render'][0]}×{r['render'][1]} and upsampled; layer rig {r['layer_rig']}; {r['gaussians']:,} Gaussians "
        f"(black occluder body + garments); at most {r['sim_steps_max']} simulation step(s) of 1/40 s per frame; "
        + ("pipelined (`webcam.pipeline`: frame k + 1 simulated and resolved on a second thread while frame k is drawn)." if pipelined else "serial (`webcam.pipeline` off)."),
        "",
        "| fps | latency ms | frames composited / read | dropped (capture, tracking) | track | ik | sim | layers | skin | splat | composite | caller's wait |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| {r['fps']:.1f} | {r['latency_ms']:.0f} | {r['frames_composited']} / {r['frames_read']} | {r['frames_dropped_capture']}, {r['frames_dropped_tracking']} "
        f"| {ms['track']:.1f} | {ms['ik']:.1f} | {ms['sim']:.1f} | {ms['layers']:.1f} | {ms['skin']:.1f} | {ms['splat']:.1f} | {ms['composite']:.1f} | {r.get('wait_ms', 0.0):.1f} |",
        "",
        f"Per-thread sums of the stage medians (wall ms): {sums}; the slowest bounds the frame rate: {limit}.",
        "",
        f"CPU time per frame: caller's thread {r['cpu_ms_main_thread']:.0f} ms (median, `time.thread_time`); everything else "
        f"(capture decoding, BlazePose with its worker threads, the fit{', the sim thread' if pipelined else ''}) {r['cpu_ms_other_per_tracked']:.0f} ms per tracked frame "
        f"(process CPU time minus the caller's, over the frames tracked; the tracking thread itself: {r['cpu_ms_tracking_thread']:.0f} ms). "
        f"The machine's 1-minute load average at the end was {r['load_average_1min']:.1f} on {os.cpu_count()} cores: wall times are "
        f"stretched by the other jobs. With both cores to itself the pipeline would be bound by the larger of the two CPU times, or by "
        f"their sum over two cores: ≈ {r['cpu_bound_fps']:.0f} fps (an estimate from CPU time, not a measurement).",
        "",
        f"Target ≥ {r['target_fps']:g} fps end to end on the CPU: **{'met' if r['fps'] >= r['target_fps'] else 'missed'}** ({r['fps']:.1f} fps measured).",
    ]
    return "\n".join(lines) + "\n"
