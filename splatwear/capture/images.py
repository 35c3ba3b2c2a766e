"""Image files and resampling for posed-image datasets: float32 (H, W, C) tensors in [0, 1]."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Iterable

import numpy as np
import torch

from splatwear.core import Camera
from splatwear.errors import InputError
from splatwear.outputs import atomic_file

__all__ = ["read_image", "write_image", "write_images", "resize_image", "undistort_image"]


def read_image(path: str | Path) -> torch.Tensor:
    """(H, W, C) float32 in [0, 1] with C = 1, 3 or 4 (8- or 16-bit files). Raises
    :class:`InputError` naming the file when it is missing or unreadable."""
    import imageio.v3 as iio

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "image file does not exist")
    try:
        data = np.asarray(iio.imread(path))
    except Exception as exc:  # imageio raises many types for a bad file
        raise InputError(path, f"unreadable image ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
    if data.ndim == 2:
        data = data[:, :, None]
    if data.ndim != 3 or data.shape[2] not in (1, 2, 3, 4):
        raise InputError(path, f"expected a grey, RGB or RGBA image, got shape {data.shape}")
    if data.shape[2] == 2:  # grey + alpha
        data = np.concatenate([np.repeat(data[:, :, :1], 3, 2), data[:, :, 1:]], 2)
    scale = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(data.dtype, 1.0)
    return torch.from_numpy(data.astype(np.float32) / scale)


def write_image(path: str | Path, image: torch.Tensor | np.ndarray, compress_level: int | None = None) -> None:
    """Write an (H, W, C) or (H, W) image in [0, 1] (or already uint8) as 8-bit PNG/JPEG,
    atomically (temp file + rename in the same folder). ``compress_level``: PNG zlib level 0–9
    (None: the writer's default; 1 writes about 4× faster than the default for a third larger
    files)."""
    import imageio.v3 as iio

    path = Path(path)
    if isinstance(image, np.ndarray) and image.dtype == np.uint8:
        data = image
    else:
        data = (torch.as_tensor(image).detach().clamp(0, 1).cpu().numpy() * 255.0 + 0.5).astype(np.uint8)
    if data.ndim == 3 and data.shape[2] == 1:
        data = data[:, :, 0]
    options = {"compress_level": compress_level} if compress_level is not None and path.suffix.lower() == ".png" else {}
    with atomic_file(path) as tmp:
        iio.imwrite(tmp, data, extension=path.suffix, **options)


def write_images(items: Iterable[tuple[str | Path, torch.Tensor | np.ndarray]], compress_level: int | None = None,
                 threads: int = 1) -> None:  # fmt: skip
    """:func:`write_image` of each (path, image) of ``items``, ``threads`` at a time (PNG
    encoding releases the GIL, so 2 threads write about 1.7× as fast on 2 cores)."""
    items = list(items)
    if threads <= 1 or len(items) <= 1:
        for path, image in items:
            write_image(path, image, compress_level)
        return
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for _ in pool.map(lambda item: write_image(item[0], item[1], compress_level), items):
            pass  # re-raises the first failure


def resize_image(image: torch.Tensor, width: int, height: int) -> torch.Tensor:
    """(H, W, C) → (height, width, C): area averaging when shrinking, bilinear when growing."""
    if image.shape[:2] == (height, width):
        return image
    x = image.permute(2, 0, 1)[None]
    shrinking = height <= image.shape[0] and width <= image.shape[1]
    if shrinking:
        out = torch.nn.functional.interpolate(x, size=(height, width), mode="area")
    else:
        out = torch.nn.functional.interpolate(x, size=(height, width), mode="bilinear", align_corners=False)
    return out[0].permute(1, 2, 0).contiguous()


def undistort_image(image: torch.Tensor, camera: Camera) -> torch.Tensor:
    """Resample an image taken by the distorted ``camera`` onto ``camera.undistorted()`` (same
    K and size), bilinear; pixels whose source lies outside the image become 0."""
    if camera.distortion is None:
        return image
    src = camera.undistort_map()  # (H, W, 2) continuous pixel coordinates in the distorted image
    grid = torch.stack([2.0 * src[..., 0] / camera.width - 1.0, 2.0 * src[..., 1] / camera.height - 1.0], -1)
    x = image.permute(2, 0, 1)[None]
    out = torch.nn.functional.grid_sample(x, grid[None].to(x.dtype), mode="bilinear", padding_mode="zeros", align_corners=False)
    return out[0].permute(1, 2, 0).contiguous()
