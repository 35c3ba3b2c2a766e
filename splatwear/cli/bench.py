"""``splatwear bench NAME``: run one benchmark of :data:`splatwear.bench.registry.BENCHMARKS`;
``--json PATH`` and ``--md PATH`` write its result (only when given; an existing file is
replaced only with ``--overwrite``, checked before the benchmark runs)."""

from __future__ import annotations

import importlib
import importlib.util
import json

from splatwear.bench.registry import BENCHMARKS
from splatwear.errors import SplatwearError
from splatwear.outputs import atomic_file, check_output_file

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
        sub.add_argument("--overwrite", action="store_true", help="replace existing --json/--md files")
        if hasattr(module, "add_arguments"):
            module.add_arguments(sub)
        sub.set_defaults(handler=_runner(module))


def _runner(module):
    def handler(args, config) -> int:
        outputs = {option: check_output_file(path, args.overwrite, option=option, suffixes=(suffix,))
                   for option, path, suffix in (("--json", args.json, ".json"), ("--md", args.md, ".md")) if path}  # fmt: skip
        if len({p.resolve() for p in outputs.values()}) < len(outputs):
            raise SplatwearError("--json and --md name the same file")
        options = module.options_from_args(args) if hasattr(module, "options_from_args") else args
        result = module.run(options, config)
        texts = {"--json": lambda: json.dumps(result, indent=2) + "\n", "--md": lambda: module.to_markdown(result)}
        for option, path in outputs.items():
            with atomic_file(path) as tmp:
                tmp.write_text(texts[option]())
            print(f"wrote {path}")
        if not args.json and not args.md:
            print(json.dumps(result, indent=2))
        return 0

    return handler
