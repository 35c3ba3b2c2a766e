"""The ``splatwear`` command.

Each command group is a module of this package (``splatwear/cli/<command>.py``), which
exposes ``register(subparsers, common)``: it adds its parser(s) with ``common`` as a parent
and ``set_defaults(handler=fn)``, where ``fn(args, config) -> int``. Heavy imports happen
inside handlers so that ``--help`` is instant.

User mistakes (:class:`~splatwear.errors.SplatwearError`, missing files) print one line and
exit 2; anything else prints one line and exits 1. ``--verbose`` prints the traceback before
that line and keeps the exit code.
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
    "splatwear.cli.body",  # body fit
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


def _fail(message: str, code: int, traceback: bool) -> int:
    """Print the one error line (after the traceback when ``traceback``: ``--verbose``) and
    return the exit code, which ``--verbose`` does not change."""
    if traceback:
        import traceback as tb

        tb.print_exc()
    print(f"splatwear: error: {message}", file=sys.stderr)
    return code


def _setup_output(verbose: bool) -> None:
    """Logging and warnings for a command: splatwear's own lines (INFO, or DEBUG with
    ``--verbose``), its warnings as one-line notes; other packages' log records and warnings
    only with ``--verbose`` (:mod:`splatwear.console`)."""
    from splatwear.console import show_warnings_as_notes

    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s" if verbose else "%(message)s"))
    if not verbose:
        handler.addFilter(lambda record: record.name == "splatwear" or record.name.startswith("splatwear."))
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO, handlers=[handler])
    logging.getLogger("splatwear").setLevel(logging.DEBUG if verbose else logging.INFO)
    show_warnings_as_notes(show_others=verbose)
    # Warp stays quiet (banner, module loads, the CPU-only CUDA note) unless --verbose puts
    # splatwear's logger at DEBUG: see splatwear.device.init_warp.


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2 if args.command is None else 0
    _setup_output(args.verbose)
    try:
        from splatwear.config import load_config
        from splatwear.device import resolve_device

        config = load_config(args.config, args.overrides)
        args.device = resolve_device(args.device)
        return int(args.handler(args, config) or 0)
    except SplatwearError as exc:
        return _fail(str(exc), 2, args.verbose)
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        return _fail(f"{exc.strerror or exc}: {exc.filename}" if exc.filename else str(exc), 2, args.verbose)
    except KeyboardInterrupt:
        return _fail("interrupted", 130, False)
    except Exception as exc:  # noqa: BLE001 - the one place that turns crashes into a line
        hint = "" if args.verbose else " (rerun with --verbose for the traceback)"
        return _fail(f"internal error: {type(exc).__name__}: {exc}{hint}", 1, args.verbose)


if __name__ == "__main__":
    sys.exit(main())
