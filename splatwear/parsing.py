"""Parsers of the text values that commands and benchmarks share (``--resolution``,
``--garments``): user mistakes raise :class:`~splatwear.errors.SplatwearError`."""

from __future__ import annotations

from splatwear.errors import SplatwearError

__all__ = ["parse_resolution", "parse_garments"]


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
