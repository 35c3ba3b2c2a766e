"""The benchmarks of ``splatwear bench NAME``, whose output is committed under ``benchmarks/``.

A benchmark is a module ``splatwear.bench.<name>`` listed in :data:`BENCHMARKS`, with

- ``DESCRIPTION``: one line for ``--help``;
- ``add_arguments(parser)``: its own options (optional);
- ``options_from_args(args)``: the parsed options as the benchmark's typed options dataclass
  (build it with :func:`fill_options`);
- ``run(options, config) -> dict``: measures and returns a JSON-serialisable result;
- ``to_markdown(result) -> str``: the table committed as ``benchmarks/<name>.md``.

The command itself (``--json PATH``, ``--md PATH``) is :mod:`splatwear.cli.bench`.
"""

from __future__ import annotations

import dataclasses
import os
import platform
from datetime import date

__all__ = ["BENCHMARKS", "machine_summary", "fill_options"]

BENCHMARKS = ("body", "sim", "render", "layers", "fps", "garment_import", "fit", "webcam", "capture_prepare", "capture", "soak", "retarget", "motion_from_video", "drape", "body_fit", "capture_batch")


def machine_summary(device: str) -> str:
    """One line naming the machine, device and date, for benchmark reports."""
    line = f"{platform.machine()} · {os.cpu_count()} cores · Python {platform.python_version()} · device {device}"
    if device.startswith("cuda"):
        import torch

        line += f" ({torch.cuda.get_device_name(0)})"
    return f"{line} · {date.today().isoformat()}"


def fill_options(options_type, args):
    """``options_type`` (a benchmark's options dataclass) from the parsed ``args``: each field
    takes the value of the command-line option of the same name (defaults where absent)."""
    return options_type(**{f.name: getattr(args, f.name) for f in dataclasses.fields(options_type) if hasattr(args, f.name)})
