"""``splatwear bench NAME``: run one benchmark of :data:`splatwear.bench.registry.BENCHMARKS`;
``--json PATH`` and ``--md PATH`` write its result (only when given)."""

from __future__ import annotations

import importlib
import importlib.util
import json
from pathlib import Path

from splatwear.bench.registry import BENCHMARKS

__all__ = ["register"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("bench", help="run a benchmark (numbers go to benchmarks/*.md)")
    inner = parser.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    for name in BENCHMARKS:
        module_name = f"splatwear.bench.{name}"
        if importlib.util.find_spec(module_name) is None:
            continue
        module = importlib.import_module(module_name)
        sub = inner.add_parser(name, parents=[common], help=module.DESCRIPTION, description=module.DESCRIPTION,
                               aliases=[name.replace("_", "-")] if "_" in name else [])  # fmt: skip
        sub.add_argument("--json", metavar="PATH", default=None, help="write the result as JSON")
        sub.add_argument("--md", metavar="PATH", default=None, help="write the result as a markdown table")
        if hasattr(module, "add_arguments"):
            module.add_arguments(sub)
        sub.set_defaults(handler=_runner(module))


def _runner(module):
    def handler(args, config) -> int:
        options = module.options_from_args(args) if hasattr(module, "options_from_args") else args
        result = module.run(options, config)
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
