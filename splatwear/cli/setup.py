"""``splatwear setup``: build the caches a fresh machine needs (anny's model, ~1 min once)."""

from __future__ import annotations

import time

__all__ = ["register"]


def register(subparsers, common) -> None:
    parser = subparsers.add_parser("setup", parents=[common], help="build caches (anny body model) once per machine")
    parser.set_defaults(handler=_setup)


def _setup(args, config) -> int:
    from splatwear.body import load_anny_model
    from splatwear.paths import cache_dir

    start = time.perf_counter()
    print(f"building the anny body model cache under {cache_dir()} (about a minute the first time) ...", flush=True)
    model = load_anny_model()
    print(f"anny ready: {model.template_vertices.shape[0]} vertices, {len(model.bone_labels)} bones "
          f"({time.perf_counter() - start:.1f} s)")
    return 0
