"""The live try-on: tracking thread, landmarks → pose, cloth + layers + splatting, compositing.

Four threads (docs/webcam.md): the capture thread (:class:`~splatwear.webcam.capture.FrameSource`)
keeps the newest frame; the tracking thread (:class:`TrackingThread`) runs BlazePose, the
landmark smoother and the fit of the anny pose on it; the session's sim thread simulates the
cloth and resolves the layers of frame k + 1 (:meth:`WebcamTryOn.push`, ``webcam.pipeline``)
while the caller's thread skins, splats and composites frame k. While the caller renders frame
k the tracker already works on frame k + 2.

Rendering follows the paper: the garments are drawn from the webcam's camera together with the
avatar's body drawn **black** (its Gaussians' colour is 0) on a black background, so the body
occludes what lies behind it; only pixels whose dominant Gaussian belongs to a garment (and whose
alpha ≥ ``garment_alpha_min``) are composited onto the frame, through a soft mask (the garment
mask box-blurred by ``edge_blur_px``): out = frame · (1 − m α) + m · rgb, where rgb is the
render (premultiplied: the black body and background add nothing).
"""

from __future__ import annotations

import copy
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from splatwear.config import Config
from splatwear.errors import SplatwearError
from splatwear.webcam.capture import CapturedFrame, Handoff
from splatwear.webcam.fit import CAMERA_ROTATION, FittedPose, LandmarkFitter
from splatwear.webcam.landmarks import PoseLandmarks

__all__ = ["TrackedFrame", "TrackingThread", "WebcamTryOn", "WebcamFrame", "LIVE_STAGES", "composite", "occluder_gaussians"]

LIVE_STAGES = ("track", "ik", "sim", "layers", "skin", "splat", "composite")
"""Per-frame ms of :attr:`WebcamFrame.timings`: BlazePose + smoothing and landmarks → pose
(the tracking thread), the session's stages and compositing (the caller's thread)."""


@dataclass
class TrackedFrame:
    """A captured frame with its (smoothed) landmarks (None when nobody was found), the fitted
    pose when the tracking thread fitted it, and the ms of tracking and fitting."""

    frame: CapturedFrame
    landmarks: PoseLandmarks | None
    raw: PoseLandmarks | None
    track_ms: float
    fitted: FittedPose | None = None
    fit_ms: float = 0.0
    cpu_ms: float = 0.0  # CPU time of the tracking thread for this frame (track + fit)


class TrackingThread:
    """BlazePose + :class:`~splatwear.webcam.tracker.LandmarkSmoother` on frames from ``source``
    (a :class:`Handoff`), results into :attr:`output` (a one-slot handoff: newest-only when
    ``keep_latest``, else blocking until the caller takes the last result).
    ``timeline(frame)`` gives the time (s) a frame's landmarks are smoothed at (default its
    capture time; offline runs pass the video's own clock). With a ``fitter``
    (:class:`~splatwear.webcam.fit.LandmarkFitter`) the pose is fitted here too, so that the
    Python-heavy IK overlaps the caller's rendering."""

    def __init__(self, source: Handoff, config: Config, keep_latest: bool, timeline=None, fitter=None):
        from splatwear.webcam.tracker import BlazePose, LandmarkSmoother

        self._source = source
        self._pose = BlazePose(config.webcam, video=True)
        self._smoother = LandmarkSmoother(config.webcam)
        self._timeline = timeline or (lambda frame: frame.time)
        self._fitter = fitter
        self.output = Handoff(keep_latest=keep_latest, capacity=1)
        self.error: BaseException | None = None
        self.frames = 0  # frames tracked (handed on or dropped)
        self._thread = threading.Thread(target=self._run, name="splatwear-tracking", daemon=True)

    def start(self) -> "TrackingThread":
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            while True:
                frame = self._source.get()
                if frame is None:
                    break
                t0, c0 = time.perf_counter(), time.thread_time()
                raw = self._pose(frame.rgb, self._timeline(frame))
                smooth = self._smoother(raw) if raw is not None else None
                t1 = time.perf_counter()
                fitted = self._fitter.fit(smooth) if self._fitter is not None and smooth is not None else None
                t2 = time.perf_counter()
                cpu = 1e3 * (time.thread_time() - c0)
                self.frames += 1
                if not self.output.put(TrackedFrame(frame, smooth, raw, 1e3 * (t1 - t0), fitted, 1e3 * (t2 - t1), cpu)):
                    break
        except BaseException as exc:  # handed to the caller's thread, which re-raises it
            self.error = exc
        finally:
            self._pose.close()
            self.output.close()

    def stop(self) -> None:
        self.output.close()
        self._source.close()
        self._thread.join(timeout=10.0)


def occluder_gaussians(body, config: Config):
    """The avatar's Gaussians for the occluder: ``webcam.body_gaussians`` of them (cached like the
    coloured set), all black (degree-0 SH giving colour 0)."""
    from splatwear.garment import body_gaussians
    from splatwear.splat import GaussianSet, rgb_to_sh0

    garment_config = copy.deepcopy(config.garment)
    garment_config.body_gaussians_cpu = config.webcam.body_gaussians
    gaussians, binding = body_gaussians(body, "cpu", garment_config, config.body)
    black = torch.zeros_like(gaussians.sh)
    black[:, 0] = rgb_to_sh0(torch.zeros(len(gaussians), 3))
    return GaussianSet(gaussians.means, gaussians.quats, gaussians.log_scales, gaussians.logit_opacities, black), binding


def _box_blur(mask: torch.Tensor, radius: int) -> torch.Tensor:
    if radius <= 0:
        return mask
    k = 2 * radius + 1
    return torch.nn.functional.avg_pool2d(mask[None, None], k, stride=1, padding=radius, count_include_pad=False)[0, 0]


def composite(frame: torch.Tensor, rgb: torch.Tensor, alpha: torch.Tensor, garment: torch.Tensor, blur_px: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Garment pixels over ``frame`` (H,W,3) float in [0, 1]: ``rgb`` (h,w,3) premultiplied render,
    ``alpha`` (h,w), ``garment`` (h,w) bool mask, resized to H×W (bilinear), mask blurred by
    ``blur_px`` output pixels. Returns the (H,W,3) float image (``frame`` itself, changed in
    place) and the (H,W) soft garment mask. Only the garment's bounding box (plus a margin) is
    resized and blended."""
    H, W = frame.shape[:2]
    h, w = garment.shape
    mask_full = torch.zeros((H, W), dtype=torch.float32)
    rows, cols = torch.nonzero(garment.any(1)).squeeze(1), torch.nonzero(garment.any(0)).squeeze(1)
    if rows.numel() == 0:
        return frame, mask_full
    sy, sx = H / h, W / w
    margin = 2 + int(np.ceil(blur_px / min(sy, sx)))
    y0, y1 = max(0, int(rows[0]) - margin), min(h, int(rows[-1]) + 1 + margin)
    x0, x1 = max(0, int(cols[0]) - margin), min(w, int(cols[-1]) + 1 + margin)
    Y0, Y1, X0, X1 = round(y0 * sy), round(y1 * sy), round(x0 * sx), round(x1 * sx)
    crop = torch.cat([rgb[y0:y1, x0:x1].float(), alpha[y0:y1, x0:x1, None].float(), garment[y0:y1, x0:x1, None].float()], dim=-1)
    stack = crop.permute(2, 0, 1)[None]
    if (Y1 - Y0, X1 - X0) != (y1 - y0, x1 - x0):
        stack = torch.nn.functional.interpolate(stack, size=(Y1 - Y0, X1 - X0), mode="bilinear", align_corners=False)
    rgb_up, alpha_up, mask = stack[0, :3].permute(1, 2, 0), stack[0, 3], _box_blur(stack[0, 4], blur_px)
    region = frame[Y0:Y1, X0:X1]
    region.mul_((1.0 - mask * alpha_up)[..., None]).add_(mask[..., None] * rgb_up)
    mask_full[Y0:Y1, X0:X1] = mask
    return frame, mask_full


@dataclass
class WebcamFrame:
    """One composited frame: ``image`` (H,W,3) uint8, the ``tracked`` frame it came from, the
    ``fitted`` pose (None when nobody was tracked), ``garment_mask`` (H,W) float soft mask,
    ``timings`` ms per :data:`LIVE_STAGES`, ``latency_ms`` from capture to composite,
    ``sim_steps`` simulation steps taken for it, ``alpha`` (h,w) the render's coverage (the
    avatar and garments, render size), ``cpu_ms`` the caller's thread CPU time spent on it,
    ``wait_ms`` (pipelined) how long the caller waited for its simulation and layers."""

    image: np.ndarray
    tracked: TrackedFrame
    fitted: FittedPose | None
    garment_mask: np.ndarray | None
    timings: dict[str, float] = field(default_factory=dict)
    latency_ms: float = 0.0
    sim_steps: int = 0
    alpha: np.ndarray | None = None
    cpu_ms: float = 0.0  # CPU time of the caller's thread in process()
    wait_ms: float = 0.0  # pipelined: ms the caller waited for the sim thread's simulation and layers


@dataclass
class _Begun:
    """A tracked frame whose poses are known (:meth:`WebcamTryOn._begin`)."""

    tracked: TrackedFrame
    fitted: FittedPose
    timings: dict[str, float]
    poses: list


class WebcamTryOn:
    """The try-on scene for frames of ``size`` = (width, height) px.

    World: the camera is level, looking along −Z (OpenCV axes x = +X, y = −Y), at the place
    that puts the first tracked frame's avatar root at its rest position, so the cloth starts
    where it was built; later frames move the avatar by the tracked root displacement, smoothed
    by a slow One-Euro filter (``root_min_cutoff``, ``root_beta``) and limited to
    ``max_root_speed`` per simulation step, and every bone turns at most ``max_bone_speed_deg``
    per simulation step (a depth glitch or an IK twist flip must not tear the cloth).
    """

    def __init__(self, body, garments, config: Config, device: str, size: tuple[int, int]):
        from splatwear.motion import MotionClip
        from splatwear.tryon import OrbitController, Session

        wc = config.webcam
        cfg = copy.deepcopy(config)
        cfg.layers.resolution_cpu = wc.layer_resolution
        cfg.layers.views = wc.layer_views
        cfg.render.background = (0.0, 0.0, 0.0)
        cfg.render.sh = False  # the sample garments' colours are degree 0
        cfg.render.cpu_threads = 1  # splat on the caller's thread: the other core is the tracker's
        cfg.session.pipeline = wc.pipeline  # push(): simulate and resolve frame k + 1 while frame k is drawn
        self.config = cfg
        self.body = body
        self.fitter = LandmarkFitter(body, wc)
        width, height = int(size[0]), int(size[1])
        if width < 16 or height < 16:
            raise SplatwearError(f"webcam frames must be at least 16×16 px, got {width}×{height}")
        if not 0.05 <= wc.render_scale <= 1.0:
            raise SplatwearError(f"webcam.render_scale must lie in [0.05, 1], got {wc.render_scale}")
        self.size = (width, height)
        rw, rh = max(16, round(width * wc.render_scale)), max(16, round(height * wc.render_scale))
        self.orbit = OrbitController(width=rw, height=rh, azimuth_deg=0.0, elevation_deg=0.0, distance=1.0,
                                  target=(0.0, 0.0, -1.0), fov_y_deg=wc.fov_y_deg, mode="fixed")  # fmt: skip
        rest = MotionClip("rest", 1.0 / cfg.sim.dt, body.identity_rotations(1).cpu(), torch.zeros(1, 3), loop=True)
        self.session = Session(body, garments, rest, cfg, device, orbit=self.orbit, body_gaussians=occluder_gaussians(body, cfg))
        self.restart()

    def restart(self) -> None:
        """Forget the person: the next tracked frame places the camera again and the cloth restarts."""
        self.session.restart()
        from splatwear.webcam.filters import OneEuroFilter

        self._waiting = None  # push(): the frame started but not drawn yet

        self._origin = None
        self._last = None  # (rotations, translation, time) of the last simulated target
        wc = self.config.webcam
        self._root_filter = OneEuroFilter(wc.root_min_cutoff, wc.root_beta, wc.one_euro_d_cutoff)
        self._sim_time = 0.0

    def _target(self, fitted: FittedPose, now: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        from splatwear.core import angle_between_rotations, slerp

        if self._origin is None:
            self._origin = fitted.root_translation.copy()
            eye = -self._origin  # the camera centre in the session world
            self.orbit.target = tuple(float(v) for v in eye + np.array([0.0, 0.0, -1.0]))
        rotations, translation = fitted.rotations, self._root_filter(fitted.root_translation - self._origin, now)
        if self._last is not None:  # the cloth cannot follow a root that jumps (a depth glitch of the fit)
            step = translation - self._last[1]
            limit = self.config.webcam.max_root_speed * self.config.sim.dt * steps
            if np.linalg.norm(step) > limit:
                translation = self._last[1] + step * (limit / np.linalg.norm(step))
            turn = angle_between_rotations(self._last[0], rotations)  # (B,) radians per bone
            most = np.radians(self.config.webcam.max_bone_speed_deg) * self.config.sim.dt * steps
            fast = turn > most
            if fast.any():  # an IK flip (a limb's twist jumping) would drag and tear the cloth
                rotations = rotations.copy()
                rotations[fast] = slerp(self._last[0][fast], rotations[fast], most / turn[fast])
        blend = self.config.webcam.blend_in_seconds
        w = 1.0 if blend <= 0.0 else min(1.0, self._sim_time / blend)
        if w < 1.0:
            rotations = slerp(np.broadcast_to(np.eye(3), rotations.shape), rotations, w)
            translation = w * translation
        return rotations, translation

    def process(self, tracked: TrackedFrame, frame_time: float | None = None) -> WebcamFrame:
        """Fit, simulate, render and composite one tracked frame; ``frame_time`` (s) is the
        frame's place on the timeline the cloth follows (default its capture time)."""
        if self._waiting is not None:
            raise RuntimeError("process: a pushed frame is waiting; flush() it first")
        c0 = time.thread_time()
        begun = self._begin(tracked, frame_time)
        if isinstance(begun, WebcamFrame):
            return begun
        return self._finish(begun, self.session.prepare(begun.poses), 1e3 * (time.thread_time() - c0))

    def push(self, tracked: TrackedFrame, frame_time: float | None = None) -> list[WebcamFrame]:
        """:meth:`process` one frame later: this frame's simulation and layers start (on the
        session's sim thread when ``webcam.pipeline`` is on: :meth:`Session.prepare`) and the
        frame pushed before is skinned, splatted and composited here meanwhile. Returns the
        frames finished by this call, in order: none for the first, the previous one after
        that, and also this one when nobody was tracked in it (nothing to simulate). Each
        equals what :meth:`process` would have made of it; :meth:`flush` finishes the last."""
        c0 = time.thread_time()
        begun = self._begin(tracked, frame_time)
        if isinstance(begun, WebcamFrame):
            return self.flush() + [begun]
        prepared = self.session.prepare(begun.poses)
        begin_cpu = 1e3 * (time.thread_time() - c0)
        done = self.flush()
        self._waiting = (begun, prepared, begin_cpu)
        return done

    def flush(self) -> list[WebcamFrame]:
        """The frame :meth:`push` left waiting, finished (an empty list when there is none)."""
        if self._waiting is None:
            return []
        waiting, self._waiting = self._waiting, None
        return [self._finish(*waiting)]

    def _begin(self, tracked: TrackedFrame, frame_time: float | None) -> "_Begun | WebcamFrame":
        """The fit and this frame's poses (one per simulation step), or — with nobody tracked —
        the finished frame (the input unchanged)."""
        from splatwear.core import slerp

        t0 = time.perf_counter()
        frame = tracked.frame
        if (frame.rgb.shape[1], frame.rgb.shape[0]) != self.size:
            raise SplatwearError(f"frame {frame.index} is {frame.rgb.shape[1]}×{frame.rgb.shape[0]} px, the session was set up for {self.size[0]}×{self.size[1]}")
        timings = {k: 0.0 for k in LIVE_STAGES}
        timings["track"] = tracked.track_ms
        if tracked.landmarks is None:
            return WebcamFrame(frame.rgb.copy(), tracked, None, None, timings, 1e3 * (time.perf_counter() - frame.time), 0)
        if tracked.fitted is not None:
            fitted, timings["ik"] = tracked.fitted, tracked.fit_ms
        else:
            fitted = self.fitter.fit(tracked.landmarks)
            timings["ik"] = 1e3 * (time.perf_counter() - t0)
        now = frame.time if frame_time is None else frame_time
        dt = self.config.sim.dt
        steps = 1 if self._last is None else int(np.clip(round((now - self._last[2]) / dt), 1, max(1, self.config.webcam.max_sim_steps)))
        rotations, translation = self._target(fitted, now, steps)
        previous = self._last or (rotations, translation, now)
        poses = []
        for i in range(1, steps + 1):
            w = i / steps
            rot = rotations if w >= 1.0 else slerp(previous[0], rotations, w)
            trans = previous[1] + w * (translation - previous[1])
            poses.append((torch.from_numpy(np.asarray(rot, dtype=np.float32)), torch.from_numpy(np.asarray(trans, dtype=np.float32))))
            self._sim_time += dt
        self._last = (rotations, translation, now)
        return _Begun(tracked, fitted, timings, poses)

    def _finish(self, begun: "_Begun", prepared, cpu_ms: float) -> WebcamFrame:
        """Draw ``prepared`` (the session's frame of ``begun``) and composite it onto its frame;
        ``cpu_ms``: the caller's CPU time spent on it before."""
        from splatwear.device import synchronize

        c0 = time.thread_time()
        out = self.session.draw(prepared)
        timings = begun.timings
        for key in ("sim", "layers", "skin", "splat"):
            timings[key] = out.timings[key]
        synchronize(self.session.device)
        t_comp = time.perf_counter()
        wc = self.config.webcam
        garment = self.session.dominant_layer(out, wc.garment_alpha_min) >= 1
        frame = begun.tracked.frame
        picture = torch.from_numpy(frame.rgb).float() / 255.0
        result, mask = composite(picture, out.image.cpu(), out.alpha.cpu(), garment.cpu(), wc.edge_blur_px)
        image = (result.clamp(0.0, 1.0) * 255.0 + 0.5).to(torch.uint8).numpy()
        done = time.perf_counter()
        timings["composite"] = 1e3 * (done - t_comp)
        cpu = cpu_ms + 1e3 * (time.thread_time() - c0)
        wait = out.worker_timings["wait"] if out.worker_timings else 0.0
        return WebcamFrame(image, begun.tracked, begun.fitted, mask.numpy(), timings, 1e3 * (done - frame.time), len(begun.poses), out.alpha.cpu().numpy(), cpu, wait)

    def camera_joints_to_pixels(self, joints: np.ndarray) -> np.ndarray:
        """Project camera-centred joints (…,3) (as :attr:`FittedPose.joints`) to input pixels (…,2)."""
        K = self.fitter.intrinsics(*self.size)
        c = np.asarray(joints) @ CAMERA_ROTATION.T
        return np.stack([K[0, 0] * c[..., 0] / c[..., 2] + K[0, 2], K[1, 1] * c[..., 1] / c[..., 2] + K[1, 2]], -1)
