"""argparse types shared by several commands (the value parsers benchmarks use too live in
:mod:`splatwear.parsing`: nothing outside the CLI imports ``splatwear.cli``)."""

from __future__ import annotations

import argparse
import math

from splatwear.errors import SplatwearError

__all__ = ["number"]


def number(kind=int, low=None, high=None, low_open: bool = False):
    """An argparse ``type`` for a number of ``kind`` (int or float) in [``low``, ``high``]
    (``low`` excluded when ``low_open``): out-of-range values are refused by the parser with the
    allowed range (exit 2)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'an integer' if kind is int else 'a number'}, got {text!r}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        below = low is not None and (value <= low if low_open else value < low)
        if below or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must {_range(low, high, low_open)}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


def _range(low, high, low_open: bool) -> str:
    """The allowed values in words: "be ≥ 1", "be > 0", "lie in [10.0, 150.0]"."""
    if high is None:
        return f"be {'>' if low_open else '≥'} {low}"
    if low is None:
        return f"be ≤ {high}"
    return f"lie in {'(' if low_open else '['}{low}, {high}]"
