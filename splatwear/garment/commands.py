"""CLI commands of splatwear.garment (filled in by the garment work)."""

from __future__ import annotations

__all__ = ["register"]


def register(subparsers, common) -> None:
    return None
