"""The ``splatwear`` command.

Each command group is a module of this package (``splatwear/cli/<command>.py``), which
exposes ``register(subparsers, common)``: it adds its parser(s) with ``common`` as a parent
and ``set_defaults(handler=fn)``, where ``fn(args, config) -> int``. Heavy imports happen
inside handlers so that ``--help`` is instant.

User mistakes (:class:`~splatwear.errors.SplatwearError`, missing files) print one line and
exit 2; anything else prints one line and exits 1 unless ``--verbose`` asks for the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from splatwear.errors import SplatwearError

__all__ = ["main", "build_parser"]

COMMAND_MODULES = (
    "splatwear.cli.demo",  # demo
    "splatwear.cli.setup",  # setup
    "splatwear.cli.motion",  # motion list|show
    "splatwear.cli.garment",  # garment list|build-samples|make|import|show, export
    "splatwear.cli.bench",  # bench NAME
    "splatwear.cli.view",  # view
    "splatwear.cli.capture",  # capture synth|prepare, fit
    "splatwear.cli.webcam",  # webcam
)


def _common_options() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_argument_group("common options")
    group.add_argument("--device", choices=["cpu", "cuda"], default=None, help="compute device (default: cuda when available)")
    group.add_argument("--verbose", "-v", action="store_true", help="log details and show tracebacks of internal errors")
    group.add_argument("--config", metavar="FILE", default=None, help="TOML or JSON file of settings ([sim], [layers], [render], ...)")
    group.add_argument(
        "--set",
        metavar="SECTION.FIELD=VALUE",
        action="append",
        default=[],
        dest="overrides",
        help="override one setting, e.g. --set sim.substeps=20 (repeatable)",
    )
    return common


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="splatwear",
        description="Interactive mix-and-match try-on of multilayer Gaussian-splat garments.",
    )
    from splatwear import __version__

    parser.add_argument("--version", action="version", version=f"splatwear {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = _common_options()
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers, common)
    return parser


def _fail(message: str, code: int) -> int:
    print(f"splatwear: error: {message}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2 if args.command is None else 0
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s" if args.verbose else "%(message)s",
    )
    if not args.verbose:
        logging.getLogger("anny").setLevel(logging.WARNING)  # its cache-loading chatter
    # Warp stays quiet (banner, module loads, the CPU-only CUDA note) unless --verbose puts
    # splatwear's logger at DEBUG: see splatwear.device.init_warp.
    try:
        from splatwear.config import load_config
        from splatwear.device import resolve_device

        config = load_config(args.config, args.overrides)
        args.device = resolve_device(args.device)
        return int(args.handler(args, config) or 0)
    except SplatwearError as exc:
        if args.verbose:
            raise
        return _fail(str(exc), 2)
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        if args.verbose:
            raise
        return _fail(f"{exc.strerror or exc}: {exc.filename}" if exc.filename else str(exc), 2)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
    except Exception as exc:  # noqa: BLE001 - the one place that turns crashes into a line
        if args.verbose:
            raise
        return _fail(f"internal error: {type(exc).__name__}: {exc} (rerun with --verbose for the traceback)", 1)


if __name__ == "__main__":
    sys.exit(main())
