"""The motion clip handed to the body: per-frame per-bone delta rotations and root translation.

Rotations are anny ``local-ref`` deltas (world-aligned axes at each bone head, composed as
``G_child = G_parent · D_child`` where ``G`` is a bone's world rotation away from the rest pose)
expressed in splatwear's world axes (Y-up, the avatar faces +Z, its left is +X). Identity
everywhere is the rest pose; ``root_translation`` (metres) displaces the root in our world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from splatwear.errors import SplatwearError
from splatwear.core import slerp

__all__ = ["MotionClip", "MAX_ROOT_TRANSLATION"]

MAX_ROOT_TRANSLATION = 100.0  # m: anything farther from the origin is a unit or data error


@dataclass
class MotionClip:
    """A motion: ``rotations`` (T,B,3,3) float32, ``root_translation`` (T,3) float32 m, ``fps`` Hz.

    ``loop`` says the clip repeats; playback then wraps from the last frame back to frame
    ``loop_start`` (0 unless a blend-in was prepended, see :meth:`with_blend_in`). A looping
    clip's last frame is *not* a copy of its first: the seam is one ordinary frame step.
    """

    name: str
    fps: float
    rotations: torch.Tensor
    root_translation: torch.Tensor
    loop: bool = False
    loop_start: int = 0

    def __post_init__(self) -> None:
        self.rotations = torch.as_tensor(self.rotations, dtype=torch.float32)
        self.root_translation = torch.as_tensor(self.root_translation, dtype=torch.float32)
        self.validate()

    # -- checks ---------------------------------------------------------------------------
    def validate(self) -> None:
        """Raise :class:`SplatwearError` on wrong shapes, NaN, non-rotations or absurd values."""
        rot, trans = self.rotations, self.root_translation
        where = f"motion clip {self.name!r}"
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and 0.0 < self.fps <= 10_000.0):
            raise SplatwearError(f"{where}: frame rate must be a positive number of frames per second, got {self.fps!r}")
        if rot.ndim != 4 or rot.shape[-2:] != (3, 3) or rot.shape[0] < 1:
            raise SplatwearError(f"{where}: rotations must have shape (T,B,3,3), got {tuple(rot.shape)}")
        if trans.shape != (rot.shape[0], 3):
            raise SplatwearError(f"{where}: root_translation must have shape ({rot.shape[0]},3), got {tuple(trans.shape)}")
        if not bool(torch.isfinite(rot).all()) or not bool(torch.isfinite(trans).all()):
            raise SplatwearError(f"{where}: contains NaN or infinite values")
        far = float(trans.norm(dim=-1).max())
        if far > MAX_ROOT_TRANSLATION:
            raise SplatwearError(
                f"{where}: root translation reaches {far:.3g} m (> {MAX_ROOT_TRANSLATION:g} m): wrong units or corrupt data"
            )
        eye = torch.eye(3)
        err = float((rot.transpose(-1, -2) @ rot - eye).abs().max())
        det = torch.linalg.det(rot)
        if err > 1e-3 or bool((det <= 0).any()):
            raise SplatwearError(f"{where}: rotations are not proper rotation matrices (orthogonality error {err:.2g})")
        if not 0 <= self.loop_start < rot.shape[0]:
            raise SplatwearError(f"{where}: loop_start {self.loop_start} outside 0..{rot.shape[0] - 1}")

    # -- properties -------------------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def num_bones(self) -> int:
        return int(self.rotations.shape[1])

    @property
    def duration(self) -> float:
        """Seconds: a loop lasts T/fps (the seam is a step), a one-shot (T−1)/fps."""
        return (self.num_frames if self.loop else self.num_frames - 1) / self.fps

    def frame_index(self, step: int) -> int:
        """The clip frame shown at playback step ``step`` (wrapping loops, holding one-shots)."""
        if step < self.num_frames:
            return max(step, 0)
        if not self.loop:
            return self.num_frames - 1
        period = self.num_frames - self.loop_start
        return self.loop_start + (step - self.loop_start) % period

    def frames(self, count: int, start: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        """Rotations (count,B,3,3) and root translations (count,3) of playback steps start…start+count−1."""
        idx = torch.tensor([self.frame_index(s) for s in range(start, start + count)], dtype=torch.long)
        return self.rotations[idx], self.root_translation[idx]

    # -- transforms -------------------------------------------------------------------------
    def resample(self, fps: float = 40.0) -> "MotionClip":
        """The clip at ``fps``: rotations slerped per bone, translation lerped, between neighbours.

        A loop keeps its period (T_new = round(duration·fps) frames) and interpolates across the
        seam from the last frame to ``loop_start``; a one-shot keeps its first and last instant.
        """
        if not (math.isfinite(fps) and fps > 0):
            raise SplatwearError(f"resample: fps must be positive, got {fps!r}")
        rot = self.rotations.double().numpy()
        trans = self.root_translation.double().numpy()
        head = self.loop_start
        # Positions of the new frames in old-frame units; a prepended blend-in keeps its own time line.
        if self.loop:
            body_frames = self.num_frames - head
            n_head = int(round(head * fps / self.fps))
            n_body = max(1, int(round(body_frames * fps / self.fps)))
            pos_head = np.arange(n_head) * (self.fps / fps)
            pos_body = head + np.arange(n_body) * (body_frames / n_body)
            pos = np.concatenate([pos_head, pos_body])
            lo = np.floor(pos).astype(int)
            hi = np.where(lo + 1 >= self.num_frames, head, lo + 1)
            new_loop_start = n_head
        else:
            n = int(math.floor((self.num_frames - 1) * fps / self.fps + 1e-9)) + 1
            pos = np.arange(n) * (self.fps / fps)
            lo = np.minimum(np.floor(pos).astype(int), self.num_frames - 1)
            hi = np.minimum(lo + 1, self.num_frames - 1)
            new_loop_start = 0
        w = pos - lo
        new_rot = slerp(rot[lo], rot[hi], w[:, None])
        new_trans = trans[lo] * (1.0 - w[:, None]) + trans[hi] * w[:, None]
        return MotionClip(self.name, float(fps), new_rot, new_trans, self.loop, new_loop_start)

    def with_blend_in(self, seconds: float) -> "MotionClip":
        """Prepend ``round(seconds·fps)`` frames that ease (smoothstep) from the rest pose to frame 0.

        The rest pose is identity rotations and zero root translation. Loops keep looping over the
        original frames only (``loop_start`` moves past the blend).
        """
        n = int(round(max(seconds, 0.0) * self.fps))
        if n == 0:
            return self
        s = np.arange(n) / n
        weight = s * s * (3.0 - 2.0 * s)  # smoothstep: zero slope at the rest pose
        first_rot = self.rotations[0].double().numpy()
        first_trans = self.root_translation[0].double().numpy()
        eye = np.broadcast_to(np.eye(3), first_rot.shape)
        blend_rot = slerp(eye[None], first_rot[None], weight[:, None])
        blend_trans = weight[:, None] * first_trans[None]
        rot = np.concatenate([blend_rot, self.rotations.double().numpy()])
        trans = np.concatenate([blend_trans, self.root_translation.double().numpy()])
        return MotionClip(self.name, self.fps, rot, trans, self.loop, self.loop_start + n)

    def tensors(self, device) -> tuple[torch.Tensor, torch.Tensor]:
        """(rotations, root_translation) on ``device``."""
        return self.rotations.to(device), self.root_translation.to(device)
