"""Parsers of the command-line values that commands and benchmarks share: :func:`number`, an
argparse type that refuses out-of-range values with the allowed range (exit 2), and the
``--resolution`` / ``--garments`` texts (user mistakes raise
:class:`~splatwear.errors.SplatwearError`). Nothing outside the CLI imports ``splatwear.cli``."""

from __future__ import annotations

import argparse
import math

from splatwear.errors import SplatwearError

__all__ = ["number", "parse_resolution", "parse_garments"]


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


def parse_resolution(text: str) -> tuple[int, int]:
    """``"WxH"`` → (W, H) pixels, each 16…4096."""
    parts = str(text).lower().replace("×", "x").split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise SplatwearError(f"--resolution {text!r}: expected WxH in pixels, e.g. 512x512") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise SplatwearError(f"--resolution {text!r}: width and height must lie in 16…4096 pixels")
    return w, h


def parse_garments(text: str) -> list[str]:
    """``"a,b,c"`` → ["a", "b", "c"] (inner → outer); an empty string is the bare avatar."""
    names = [n.strip() for n in str(text).split(",")]
    if names == [""]:
        return []
    if any(not n for n in names):
        raise SplatwearError(f"--garments {text!r}: empty name in the list (expected e.g. singlet,bad_books,fur_vest)")
    return names
