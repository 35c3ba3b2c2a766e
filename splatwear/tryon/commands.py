"""``splatwear demo``: the product's main job on the built-in default."""

from __future__ import annotations

__all__ = ["register"]

_PLAN = """\
splatwear demo — the try-on session is not wired up yet (it arrives with the try-on issue).
When it is, this command will:
  1. build (or reuse from $SPLATWEAR_CACHE) the sample wardrobe,
  2. dress the default anny avatar in three layers (singlet < printed tee < fur vest),
  3. play a built-in walk with an arm raise while the camera orbits, simulating the cloth
     with XPBD and hiding poking-through inner layers by screen-space layer resolution,
  4. write {out}/demo.mp4, {out}/compare.mp4 (naive | ours) and {out}/contact.png.
Today, try: splatwear motion list, splatwear bench body."""


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("demo", parents=[common], help="dress the default avatar and write a video")
    parser.add_argument("--out", default="splatwear-demo", help="output folder (default: splatwear-demo)")
    parser.set_defaults(handler=_demo)


def _demo(args, config) -> int:
    print(_PLAN.format(out=args.out))
    return 0
