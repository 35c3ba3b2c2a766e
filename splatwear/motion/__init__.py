"""splatwear.motion: clips → per-frame body pose (procedural, MPFB walk, AMASS, BVH, DeepMimic)."""

from splatwear.motion.clip import MotionClip
from splatwear.motion.library import builtin_clips, load_clip, playback_clip
from splatwear.motion.skeleton import Skeleton, skeleton_for

__all__ = ["MotionClip", "Skeleton", "builtin_clips", "load_clip", "playback_clip", "skeleton_for"]
