"""Devices and Warp interop: a re-export of :mod:`splatwear.core.warp` (the entry points and
stages import it from here)."""

from splatwear.core.warp import cuda_available, init_warp, on_torch_stream, resolve_device, synchronize, torch_stream, warp_device, warp_view

__all__ = ["resolve_device", "cuda_available", "warp_device", "synchronize", "init_warp", "torch_stream", "on_torch_stream", "warp_view"]
