"""Device selection shared by every entry point: ``"cpu"`` or ``"cuda"`` (default: cuda when available)."""

from __future__ import annotations

from splatwear.errors import SplatwearError

__all__ = ["resolve_device", "cuda_available", "warp_device", "synchronize"]


def cuda_available() -> bool:
    import torch

    return torch.cuda.is_available()


def resolve_device(device: str | None = None) -> str:
    """Return ``"cpu"`` or ``"cuda"``; ``None``/``"auto"`` picks cuda when available."""
    if device in (None, "auto"):
        return "cuda" if cuda_available() else "cpu"
    name = str(device)
    if name.startswith("cuda"):
        if not cuda_available():
            raise SplatwearError(f"device {name!r} requested but CUDA is not available (use --device cpu)")
        return name
    if name != "cpu":
        raise SplatwearError(f"unknown device {name!r}: expected 'cpu' or 'cuda'")
    return name


def warp_device(device: str) -> str:
    """Warp's name for a torch device string (``"cuda"`` → ``"cuda:0"``)."""
    return "cuda:0" if device == "cuda" else device


def synchronize(device: str) -> None:
    """Wait for queued work on ``device`` (torch and Warp), so timings are true."""
    if str(device).startswith("cuda"):
        import torch
        import warp as wp

        wp.synchronize_device(warp_device(device))
        torch.cuda.synchronize()
