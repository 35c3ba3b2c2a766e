"""CLI commands of splatwear.motion (filled in by the motion work)."""

from __future__ import annotations

__all__ = ["register"]


def register(subparsers, common) -> None:
    return None
