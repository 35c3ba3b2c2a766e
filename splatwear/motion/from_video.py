"""Motion clips from a video of a person (``splatwear motion from-video``), offline.

The webcam extra's tracking and fit (docs/webcam.md) run over every frame of the file in order,
then, because the whole clip is known, smoothing is zero-phase (no lag) instead of the live
One-Euro filter:

1. **Track** (:func:`track_video`): frames from :class:`~splatwear.webcam.capture.FrameSource`
   (offline: every frame), BlazePose in video mode, the live tracker's side-swap check and
   visibility hold (``webcam.min_visibility``).
2. **Smooth the landmarks** (:func:`smooth_landmarks`): frames without a person are filled by
   linear interpolation of the tracked ones (held before the first and after the last); every
   world and image landmark coordinate is then low-passed over time by a Gaussian of σ =
   ``from_video.smooth_seconds`` (run over the whole track, so zero-phase; its gain is
   exp(−2π²σ²f²), −3 dB at f = 0.1325 / σ: 3.3 Hz at σ = 0.04 s; the ends are padded by
   repeating the end values).
3. **Fit** each frame with :class:`~splatwear.webcam.fit.LandmarkFitter` (torso frames, two-bone
   IK of the limbs, head, joint limits, placement under the pinhole camera of ``webcam.fov_y_deg``).
4. **Smooth the rotations**: every bone's delta as a quaternion (signs made continuous), the
   same Gaussian, renormalised — this removes what the IK adds frame to frame (a pole or
   cone-limit switch).
5. **Root from the image**: the fit's placement puts the avatar's hip and shoulder joints on
   their image landmarks, i.e. it is the torso centre's image track scaled to metres by the
   torso's size in the image (at the avatar's size). Its change from frame 0 (sideways, up and
   down, and towards or away from the camera) is smoothed with σ = ``from_video.root_smooth_seconds``
   (monocular depth is noisy), and the feet are put on the floor: the lowest sole point within
   a sliding ``from_video.ground_window_seconds`` window touches y = 0 (a min filter, then a box
   filter, as for AMASS clips), so short hops survive.

The clip keeps the camera's view: a person facing the camera faces +Z (the avatar's rest
heading), frame 0's root is above the origin; ``loop`` is False and ``fps`` is the video's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.errors import InputError, SplatwearError
from splatwear.motion.clip import MotionClip

__all__ = ["VideoTrack", "VideoMotion", "track_video", "smooth_landmarks", "clip_from_landmarks", "motion_from_video"]


@dataclass
class VideoTrack:
    """BlazePose's landmarks of a video: ``landmarks`` per frame (None where nobody was found),
    ``fps`` Hz, ``size`` (width, height) px, ``swaps`` side swaps undone."""

    landmarks: list
    fps: float
    size: tuple[int, int]
    swaps: int

    @property
    def tracked(self) -> np.ndarray:
        """(T,) bool: frames where a person was found."""
        return np.array([lm is not None for lm in self.landmarks], dtype=bool)


@dataclass
class VideoMotion:
    """What :func:`motion_from_video` made: the ``clip`` and the ``track`` it came from."""

    clip: MotionClip
    track: VideoTrack


def track_video(path, config, progress_bar: bool | None = None) -> VideoTrack:
    """BlazePose landmarks of every frame of the video ``path`` (step 1 of the module docstring);
    ``config`` a :class:`splatwear.config.Config` (its ``webcam`` section)."""
    from splatwear.progress import progress
    from splatwear.webcam.capture import FrameSource
    from splatwear.webcam.filters import VisibilityHold
    from splatwear.webcam.landmarks import PoseLandmarks
    from splatwear.webcam.tracker import BlazePose, SideSwapCheck, require_webcam_extra

    require_webcam_extra()
    source = FrameSource(video=path, realtime=False)
    fps = source.fps or float(config.webcam.video_fps)
    sides = SideSwapCheck()
    hold_world, hold_image = VisibilityHold(config.webcam.min_visibility), VisibilityHold(config.webcam.min_visibility)
    landmarks = []
    frames = iter(source.output.get, None)
    with BlazePose(config.webcam, video=True) as pose:
        source.start()
        try:
            for frame in progress(frames, desc="track", enabled=progress_bar):
                lm = pose(frame.rgb, frame.index / fps)
                if lm is not None:
                    lm = sides(lm)
                    lm = PoseLandmarks(hold_world(lm.world, lm.visibility), hold_image(lm.image, lm.visibility), lm.visibility, lm.size, lm.time)
                landmarks.append(lm)
        finally:
            source.stop()
    if not landmarks:
        raise InputError(path, "no frames could be read from the video")
    return VideoTrack(landmarks, fps, (source.width, source.height), sides.swaps)


def _gaussian(values: np.ndarray, sigma_frames: float) -> np.ndarray:
    """``values`` (T,…) low-passed along time by a Gaussian of ``sigma_frames`` (ends repeated)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_frames <= 0.0 or len(values) < 2:
        return values
    return gaussian_filter1d(values, sigma_frames, axis=0, mode="nearest")


def smooth_landmarks(track: VideoTrack, seconds: float, min_tracked: float = 0.0) -> list:
    """Every frame's :class:`~splatwear.webcam.landmarks.PoseLandmarks`, gaps filled and
    zero-phase smoothed by a Gaussian of σ = ``seconds`` (step 2); visibility is the tracked one
    (0 in filled frames). Fewer than ``min_tracked`` (a fraction) of the frames tracked is an error."""
    from splatwear.webcam.landmarks import PoseLandmarks

    seen = track.tracked
    if seen.sum() == 0 or seen.mean() < min_tracked:
        raise SplatwearError(f"a person was found in {seen.sum()} of the {len(seen)} frames (at least {min_tracked:.0%} needed): "
                             "film the whole body (head to feet), facing the camera, in even light")  # fmt: skip
    known = np.flatnonzero(seen)
    t = np.arange(len(seen))
    first = track.landmarks[known[0]]

    def filled(values: np.ndarray) -> np.ndarray:  # (K,…) at the tracked frames → (T,…)
        flat = values.reshape(len(values), -1)
        return np.stack([np.interp(t, known, flat[:, k]) for k in range(flat.shape[1])], -1).reshape((len(t),) + values.shape[1:])

    world = filled(np.stack([track.landmarks[k].world for k in known]))
    image = filled(np.stack([track.landmarks[k].image for k in known]))
    sigma = seconds * track.fps
    world, image = _gaussian(world, sigma), _gaussian(image, sigma)
    visibility = [lm.visibility if lm is not None else np.zeros_like(first.visibility) for lm in track.landmarks]
    return [PoseLandmarks(world[i], image[i], visibility[i], track.size, i / track.fps) for i in range(len(t))]


def _smooth_rotations(rotations: np.ndarray, sigma_frames: float) -> np.ndarray:
    """(T,B,3,3) rotations low-passed per bone as unit quaternions (signs made continuous first)."""
    from scipy.spatial.transform import Rotation

    T, B = rotations.shape[:2]
    q = Rotation.from_matrix(rotations.reshape(-1, 3, 3)).as_quat().reshape(T, B, 4)
    flip = np.sign(np.sum(q[1:] * q[:-1], axis=-1))
    flip[flip == 0] = 1.0
    q[1:] *= np.cumprod(flip, axis=0)[..., None]
    q = _gaussian(q, sigma_frames)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(T, B, 3, 3)


def clip_from_landmarks(landmarks, fitter, fps: float, config, name: str, progress_bar: bool | None = None) -> MotionClip:
    """The clip of smoothed ``landmarks`` (one per frame) fitted by ``fitter`` (a
    :class:`~splatwear.webcam.fit.LandmarkFitter`), steps 3–5; ``config`` a
    :class:`splatwear.config.Config`."""
    from splatwear.motion.posing import Poser
    from splatwear.progress import progress

    cfg = config.from_video
    fits = [fitter.fit(lm) for lm in progress(landmarks, desc="fit", enabled=progress_bar)]
    pose = Poser(fitter.skeleton, len(fits))
    pose.deltas = _smooth_rotations(np.stack([f.rotations for f in fits]), cfg.smooth_seconds * fps)
    root = np.stack([f.root_translation for f in fits])
    pose.translation = _gaussian(root - root[0], cfg.root_smooth_seconds * fps)
    pose.ground(window=max(1, round(cfg.ground_window_seconds * fps)))
    return pose.clip(name, fps, loop=False)


def motion_from_video(path, body, config, progress_bar: bool | None = None) -> VideoMotion:
    """The :class:`MotionClip` of the person in the video ``path`` on ``body`` (a
    :class:`splatwear.body.Body`), with the track it came from; see the module docstring."""
    from splatwear.webcam.fit import LandmarkFitter

    track = track_video(path, config, progress_bar)
    landmarks = smooth_landmarks(track, config.from_video.smooth_seconds, config.from_video.min_tracked)
    clip = clip_from_landmarks(landmarks, LandmarkFitter(body, config.webcam), track.fps, config, Path(path).stem, progress_bar)
    return VideoMotion(clip, track)
