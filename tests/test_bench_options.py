"""Every benchmark's typed options: the command line's defaults are the dataclass's, and every
option reaches its field."""

from __future__ import annotations

import argparse
import dataclasses
import importlib

import pytest

from splatwear.bench.registry import BENCHMARKS


@pytest.mark.parametrize("name", BENCHMARKS)
def test_bench_options_come_from_the_command_line(name):
    module = importlib.import_module(f"splatwear.bench.{name}")
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--json", default=None)
    parser.add_argument("--md", default=None)
    module.add_arguments(parser)
    options = module.options_from_args(parser.parse_args([]))
    assert dataclasses.is_dataclass(options)
    defaults = dataclasses.replace(type(options)(), device="cpu")  # the CLI resolves the device
    assert options == defaults
    dests = {a.dest for a in parser._actions} - {"help", "json", "md"}  # --json/--md: the runner writes those
    fields = {f.name for f in dataclasses.fields(options)}
    assert dests <= fields, dests - fields  # no option of the benchmark is dropped on the way to run()
