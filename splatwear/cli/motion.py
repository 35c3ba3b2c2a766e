"""``splatwear motion list``, ``splatwear motion show CLIP --out file.png`` and
``splatwear motion from-video VIDEO --out clip.npz``."""

from __future__ import annotations

from pathlib import Path

from splatwear.parsing import number

__all__ = ["register"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("motion", help="list built-in motion clips, or picture one")
    inner = parser.add_subparsers(dest="motion_command", metavar="ACTION")
    listing = inner.add_parser("list", parents=[common], help="name the built-in clips")
    listing.set_defaults(handler=_list)
    show = inner.add_parser(
        "show",
        parents=[common],
        help="write a PNG strip of posed-body pictures (front and side) of a clip",
        description="Pose the body at evenly spaced frames of CLIP (a built-in name or a .npz/.bvh/.json file) "
        "and write front and side views as one PNG.",
    )
    show.add_argument("clip", metavar="CLIP", help="built-in clip name (see `splatwear motion list`) or motion file")
    show.add_argument("--out", required=True, metavar="FILE.png", help="picture to write")
    show.add_argument("--frames", type=number(int, 1, 64), default=None, help="number of frames shown, 1–64 (default: motion.show_frames)")
    show.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    show.add_argument("--joint-map", default=None, metavar="FILE.json", help="BVH only: JSON file of role → joint name, for joints not recognised by name (e.g. {\"thigh.L\": \"Bone_07\"})")
    show.add_argument("--rest-frame", type=number(int, 0), default=None, metavar="N",
                      help="BVH only: the file frame (from 0) where the person stands at rest (default: retarget.rest_frame; "
                      "the zero pose if a person stands in it, else the most T/A-pose-like frame)")  # fmt: skip
    show.add_argument("--no-ground-contact", action="store_true",
                      help="BVH only: keep the source's root height (one offset for the clip) instead of putting the lowest foot on the floor while the source's feet touch theirs")  # fmt: skip
    show.set_defaults(handler=_show)
    video = inner.add_parser(
        "from-video",
        parents=[common],
        help="track a person in a video into a motion clip (.npz) that any command can play (needs the 'webcam' extra)",
        description="Track the person in VIDEO offline (MediaPipe BlazePose, the webcam try-on's fit), smooth the motion "
        "(zero-phase), take the root from the image, put the feet on the floor and write the clip as .npz "
        "(play it with `splatwear demo --motion clip.npz`). Needs the optional extra: pip install 'splatwear[webcam]'. "
        "Settings: [from_video] and [webcam].",
    )
    video.add_argument("video", metavar="VIDEO", help="video file of one person, whole body in view (MP4/MOV/…)")
    video.add_argument("--out", required=True, metavar="FILE.npz", help="motion clip to write")
    video.add_argument("--preview", default=None, metavar="FILE.png", help="also write a strip of the clip (front and side views, as `motion show`)")
    video.add_argument("--frames", type=number(int, 1, 64), default=None, help="frames shown in --preview, 1–64 (default: motion.show_frames)")
    video.add_argument("--fov", type=number(float, 10.0, 150.0), default=None, help="the camera's vertical field of view in degrees, 10–150 (default: webcam.fov_y_deg = 55)")
    video.add_argument("--overwrite", action="store_true", help="replace existing --out/--preview files")
    video.set_defaults(handler=_from_video)


def _list(args, config) -> int:
    from splatwear.motion.library import FILE_SUFFIXES, builtin_clips, deepmimic_clips, describe

    for name in builtin_clips():
        print(f"{name:12s} {describe(name)}")
    shipped = deepmimic_clips()
    if shipped:
        print("DeepMimic clips from pybullet: " + ", ".join(shipped))
    else:
        print("DeepMimic clips from pybullet: none (optional extra: pip install 'splatwear[deepmimic]')")
    print("files: " + ", ".join(f"{suffix} ({what})" for suffix, what in FILE_SUFFIXES.items()))
    return 0


def _strip_frames(args, config) -> int:
    """Columns of the strip: ``--frames`` or ``motion.show_frames`` (checked ≥ 1)."""
    from splatwear.errors import SplatwearError

    count = args.frames if args.frames is not None else config.motion.show_frames
    if count < 1:
        raise SplatwearError(f"motion.show_frames must be at least 1, got {count}")
    return count


def _show(args, config) -> int:
    import dataclasses

    from splatwear.body import Body
    from splatwear.motion.library import check_clip_name, load_clip
    from splatwear.motion.render import clip_strip
    from splatwear.outputs import check_output_file

    check_clip_name(args.clip)
    out = check_output_file(args.out, args.overwrite, [args.clip] if Path(args.clip).exists() else [], suffixes=(".png",))
    count = _strip_frames(args, config)
    retarget = dataclasses.replace(config.retarget)
    if args.rest_frame is not None:
        retarget.rest_frame = args.rest_frame
    if args.no_ground_contact:
        retarget.ground_contact = False
    body = Body(config.body, device=args.device)
    clip = load_clip(args.clip, body, fps=1.0 / config.sim.dt, joint_map=args.joint_map or config.motion.joint_map, retarget=retarget)
    path, shown = clip_strip(clip, body, out, count, 1.0 / config.sim.dt)
    print(f"wrote {path} ({shown} frames of {clip.name!r}, {clip.num_frames} frames at {clip.fps:g} Hz)")
    return 0


def _from_video(args, config) -> int:
    from splatwear.webcam import require_webcam_extra

    require_webcam_extra()  # first: a missing extra is a one-line error, before anything is built
    from splatwear.body import Body
    from splatwear.capture.frames import IMAGE_SUFFIXES
    from splatwear.errors import InputError
    from splatwear.motion.clip_file import save_clip
    from splatwear.motion.from_video import motion_from_video
    from splatwear.motion.render import clip_strip
    from splatwear.outputs import check_output_file

    video = Path(args.video)
    if not video.is_file():
        raise InputError(video, "video file does not exist")
    if video.suffix.lower() in IMAGE_SUFFIXES:
        raise InputError(video, "a single picture is not a video: give a video file (MP4/MOV)")
    out = check_output_file(args.out, args.overwrite, [video], suffixes=(".npz",))
    preview = check_output_file(args.preview, args.overwrite, [video], "--preview", (".png",)) if args.preview else None
    count = _strip_frames(args, config)
    if args.fov is not None:
        config.webcam.fov_y_deg = args.fov
    body = Body(config.body, device=args.device)
    made = motion_from_video(video, body, config)
    clip, tracked = made.clip, made.track.tracked
    save_clip(clip, out, body)
    filled = f", the other {int((~tracked).sum())} interpolated" if not tracked.all() else ""
    print(f"wrote {out} ({clip.num_frames} frames at {clip.fps:g} Hz, {clip.duration:.1f} s; a person found in {int(tracked.sum())} of {len(tracked)} frames{filled})")
    if preview is not None:
        path, shown = clip_strip(clip, body, preview, count, 1.0 / config.sim.dt)
        print(f"wrote {path} ({shown} frames)")
    return 0
