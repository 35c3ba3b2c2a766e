"""``splatwear bench NAME``: benchmark commands whose output is committed under ``benchmarks/``.

A benchmark is a module ``splatwear.bench.<name>`` with

- ``DESCRIPTION``: one line for ``--help``;
- ``add_arguments(parser)``: its own options (optional);
- ``run(args, config) -> dict``: measures and returns a JSON-serialisable result;
- ``to_markdown(result) -> str``: the table committed as ``benchmarks/<name>.md``.

Every benchmark takes ``--json PATH`` and ``--md PATH``; both are written only when given.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import platform
from datetime import date
from pathlib import Path

__all__ = ["register", "BENCHMARKS", "machine_summary"]

BENCHMARKS = ("body", "sim", "render", "layers", "fps", "garment_import", "fit", "webcam", "capture")


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("bench", help="run a benchmark (numbers go to benchmarks/*.md)")
    inner = parser.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    for name in BENCHMARKS:
        module_name = f"splatwear.bench.{name}"
        if importlib.util.find_spec(module_name) is None:
            continue
        module = importlib.import_module(module_name)
        sub = inner.add_parser(name, parents=[common], help=module.DESCRIPTION, description=module.DESCRIPTION)
        sub.add_argument("--json", metavar="PATH", default=None, help="write the result as JSON")
        sub.add_argument("--md", metavar="PATH", default=None, help="write the result as a markdown table")
        if hasattr(module, "add_arguments"):
            module.add_arguments(sub)
        sub.set_defaults(handler=_runner(module))


def machine_summary(device: str) -> str:
    """One line naming the machine, device and date, for benchmark reports."""
    import os

    line = f"{platform.machine()} · {os.cpu_count()} cores · Python {platform.python_version()} · device {device}"
    if device.startswith("cuda"):
        import torch

        line += f" ({torch.cuda.get_device_name(0)})"
    return f"{line} · {date.today().isoformat()}"


def _runner(module):
    def handler(args, config) -> int:
        result = module.run(args, config)
        if args.json:
            path = Path(args.json)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(result, indent=2) + "\n")
            print(f"wrote {path}")
        if args.md:
            path = Path(args.md)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(module.to_markdown(result))
            print(f"wrote {path}")
        if not args.json and not args.md:
            print(json.dumps(result, indent=2))
        return 0

    return handler
