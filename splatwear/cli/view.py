"""``splatwear view``: the interactive try-on viewer in the browser (viser)."""

from __future__ import annotations

import time
from pathlib import Path

from splatwear.cli.body import add_body_option, apply_body_option
from splatwear.parsing import number
from splatwear.errors import SplatwearError

__all__ = ["register", "wardrobe_items", "build_viewer"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser(
        "view",
        parents=[common],
        help="interactive viewer in the browser: pick and order garments, play motion, orbit the camera",
        description="Serve the try-on session as a web page (viser): the avatar is simulated and rendered here "
        "and streamed to the browser. Listens on 127.0.0.1 unless --host says otherwise. Ctrl-C stops it.",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (default: 127.0.0.1, this machine only)")
    parser.add_argument("--port", type=number(int, 1, 65535), default=8080, help="port (default: 8080)")
    parser.add_argument("--garments", default=None, help="starting outfit, comma-separated, inner → outer (default: singlet,jeans,bad_books,fur_vest)")
    parser.add_argument("--motion", default=None, help="starting clip; join clips with '+' (default: walk+arm_raise)")
    parser.add_argument("--wardrobe", action="append", default=[], metavar="DIR", help="also offer every *.garment directory in DIR, or the garments of its wardrobe.json (repeatable)")
    parser.add_argument("--out", default="splatwear-view", help="folder for snapshots and recordings (default: splatwear-view)")
    parser.add_argument("--resolution", type=number(int, 16, 4096), default=None, metavar="PX", help="longer image side when the camera is still (default: 512)")
    parser.add_argument("--paused", action="store_true", help="start with the motion paused")
    parser.add_argument("--scale", default=None, choices=["cpu", "paper"], help="Gaussian counts of the sample wardrobe (default: cpu)")
    add_body_option(parser)
    parser.set_defaults(handler=_view)


def wardrobe_items(scale: str, dirs=()) -> dict[str, str]:
    """Display name → item for :meth:`Session.set_garments`: the sample wardrobe's names, then
    every ``*.garment`` directory in ``dirs`` (named by its stem; a clash with an earlier name
    gets the folder's name prefixed) — in a wardrobe with an index (``wardrobe.json``, written
    by ``capture batch``) the finished garments it lists, by their names."""
    from splatwear.garment import WARDROBE
    from splatwear.garment.wardrobe_index import index_garments

    items = {w.name: w.name for w in WARDROBE}
    for folder in dirs:
        folder = Path(folder)
        if not folder.is_dir():
            raise SplatwearError(f"--wardrobe {folder}: not a folder")
        indexed = index_garments(folder)
        found = indexed if indexed is not None else {p.stem: p for p in sorted(folder.glob("*.garment")) if p.is_dir()}
        if not found:
            what = "no finished garments in its wardrobe.json" if indexed is not None else "no *.garment directories in it"
            raise SplatwearError(f"--wardrobe {folder}: {what}")
        for stem, path in found.items():
            name = stem if stem not in items else f"{folder.name}/{stem}"
            items[name] = str(path)
    return items


def build_viewer(args, config):
    """The Viewer for parsed ``args`` (not started)."""
    from splatwear.app import ViewerSettings, Viewer
    from splatwear.body import Body
    from splatwear.parsing import parse_garments
    from splatwear.tryon import session_clip, Session

    apply_body_option(args, config)  # before the body and the sample garments are built
    if args.scale:
        config.session.scale = args.scale
    sc = config.session
    if not 1 <= args.port <= 65535:
        raise SplatwearError(f"--port must lie in 1…65535, got {args.port}")
    settings = ViewerSettings(full_resolution=args.resolution) if args.resolution else ViewerSettings()
    wardrobe = wardrobe_items(sc.scale, args.wardrobe)
    outfit = parse_garments(args.garments if args.garments is not None else sc.demo_garments)
    by_path = {v: k for k, v in wardrobe.items()}
    names = []
    for item in outfit:
        if item in wardrobe:
            names.append(item)
        else:  # a .garment path given directly
            key = by_path.get(item) or item
            wardrobe.setdefault(key, item)
            names.append(key)
    motion = args.motion or sc.demo_motion
    body = Body(config.body, device="cpu")
    clip = session_clip(motion, body, config.motion, 1.0 / config.sim.dt, sc.transition_seconds)
    session = Session(body, [wardrobe[n] for n in names], clip, config, args.device)
    return Viewer(session, wardrobe, motion, outfit=names, out_dir=Path(args.out), settings=settings, host=args.host, port=args.port, playing=not args.paused)


def _view(args, config) -> int:
    viewer = build_viewer(args, config)
    with viewer:
        print(f"splatwear view: serving {viewer.url} (Ctrl-C stops)")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            print("splatwear view: stopping")
    return 0
