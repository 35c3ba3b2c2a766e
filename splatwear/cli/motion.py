"""``splatwear motion list`` and ``splatwear motion show CLIP --out file.png``."""

from __future__ import annotations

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


def _show(args, config) -> int:
    import dataclasses

    import numpy as np

    from splatwear.body import Body
    from splatwear.errors import SplatwearError
    from splatwear.motion.library import check_clip_name, load_clip
    from splatwear.motion.render import render_strip

    from pathlib import Path

    from splatwear.outputs import check_output_file

    check_clip_name(args.clip)
    out = check_output_file(args.out, args.overwrite, [args.clip] if Path(args.clip).exists() else [], suffixes=(".png",))
    count = args.frames if args.frames is not None else config.motion.show_frames
    if count < 1:
        raise SplatwearError(f"motion.show_frames must be at least 1, got {count}")
    retarget = dataclasses.replace(config.retarget)
    if args.rest_frame is not None:
        retarget.rest_frame = args.rest_frame
    if args.no_ground_contact:
        retarget.ground_contact = False
    body = Body(config.body, device=args.device)
    clip = load_clip(args.clip, body, fps=1.0 / config.sim.dt, joint_map=args.joint_map or config.motion.joint_map, retarget=retarget)
    clip = clip.resample(1.0 / config.sim.dt)
    span = clip.num_frames if clip.loop else max(clip.num_frames - 1, 1)
    index = np.unique(np.linspace(0, span, count, endpoint=clip.loop is False).round().astype(int).clip(0, clip.num_frames - 1))
    rotations, translation = clip.tensors(body.device)
    pose = body.pose(rotations[index], translation[index])
    labels = [f"{clip.name} t={i / clip.fps:.2f}s" for i in index]
    path = render_strip(
        pose.vertices.cpu().numpy(), body.triangles.cpu().numpy(), pose.triangle_normals.cpu().numpy(), out, labels
    )
    print(f"wrote {path} ({len(index)} frames of {clip.name!r}, {clip.num_frames} frames at {clip.fps:g} Hz)")
    return 0
