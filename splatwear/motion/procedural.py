"""Procedural, parameterised, seamlessly looping clips on the anny skeleton.

Each generator samples one period at ``fps`` (the seam is one frame step) and returns a
:class:`MotionClip`. Angles are radians, lengths metres, periods seconds. Axes (our world):
+X the avatar's left, +Y up, +Z forward; a rotation about +X by a positive angle pitches a
vertical bone forward, a hanging one backward.

Legs are placed by two-bone IK: feet follow prescribed ankle paths with the soles kept flat
on the floor (y = 0) while in stance, so nothing slides through the floor; the walk and run
are "in place" (treadmill-style: feet travel backward under a root that does not advance).
"""

from __future__ import annotations

import numpy as np

from splatwear.motion.clip import MotionClip
from splatwear.motion.posing import Poser
from splatwear.core import axis_angle, rot_x, rot_y, rot_z, rotation_between
from splatwear.motion.skeleton import Skeleton

__all__ = ["PROCEDURAL_CLIPS", "walk", "run", "arm_raise", "wave", "torso_twist", "squat", "deep_squat", "leg_raise", "bend", "idle"]

_SPINE = ("spine05", "spine04", "spine03", "spine02", "spine01")
_FORWARD = np.array([0.0, 0.0, 1.0])


def _phase(period: float, fps: float) -> tuple[np.ndarray, int]:
    frames = max(2, int(round(period * fps)))
    return np.arange(frames) / frames, frames


def _smooth_cycle(phase) -> np.ndarray:
    """0 → 1 → 0 over one period, with zero slope at both ends: (1 − cos 2πφ)/2."""
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * phase))


def _arms_down(pose: Poser, angle_from_vertical: float, sides: str = "LR") -> None:
    """Bring the upper arms of ``sides`` from the A-pose to ``angle_from_vertical`` out from the sides."""
    for side, sign in (("L", 1.0), ("R", -1.0)):
        if side not in sides:
            continue
        rest = pose.rest_direction(f"upperarm01.{side}", f"lowerarm01.{side}")
        goal = np.array([sign * np.sin(angle_from_vertical), -np.cos(angle_from_vertical), 0.0])
        pose.rotate(f"upperarm01.{side}", rotation_between(rest, goal))


def _elbow_hinge(pose: Poser, side: str) -> np.ndarray:
    """Rest-frame elbow flexion axis: perpendicular to the upper arm and the forward direction."""
    arm = pose.rest_direction(f"upperarm01.{side}", f"lowerarm01.{side}")
    axis = np.cross(arm, _FORWARD)
    return axis / np.linalg.norm(axis)


def _rest_ankle(pose: Poser, side: str) -> np.ndarray:
    return pose.skeleton.rest_joints[pose.skeleton.index(f"foot.{side}")]


def _plant_feet(pose: Poser, offsets: dict[str, np.ndarray], foot_world=None) -> None:
    """IK both legs so each ankle sits at its rest position plus ``offsets[side]`` (T,3)."""
    for side in ("L", "R"):
        target = _rest_ankle(pose, side) + offsets[side]
        world = None if foot_world is None else foot_world[side]
        if world is None:
            world = np.broadcast_to(np.eye(3), (len(target), 3, 3)).copy()
        pose.solve_limb("leg", side, target, end_world=world)


def _leg_reach(pose: Poser, reach: float) -> tuple[float, float, float]:
    """(usable leg length, rest hip−ankle height, rest hip−ankle lateral offset), metres."""
    sk = pose.skeleton
    hip, knee, ankle = (sk.rest_joints[sk.index(n)] for n in ("upperleg01.L", "lowerleg01.L", "foot.L"))
    length = reach * (np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))
    return length, hip[1] - ankle[1], abs(hip[0] - ankle[0])


def _rest_elbow_angle(pose: Poser, side: str) -> float:
    """The rest pose's elbow flexion (radians) between upper arm and forearm."""
    a = pose.rest_direction(f"upperarm01.{side}", f"lowerarm01.{side}")
    b = pose.rest_direction(f"lowerarm01.{side}", f"wrist.{side}")
    return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def _gait(pose: Poser, phase, stride, stance, lift, reach, arm_swing, elbow, lean) -> None:
    """Shared walk/run: foot paths, pelvis height from the legs, counter-rotating torso, arms.

    Each ankle moves back by ``stride`` at constant speed during its ``stance`` fraction of the
    cycle and swings forward on a raised half-cosine. The pelvis rides as high as the legs allow
    at ``reach`` × their full length: for each foot, sqrt(L² − dz² − dx²) + its lift; the lower of
    the two bounds the pelvis, which gives the compass-gait bob and, in a run, the flight rise.
    """
    half = stride / 2.0
    length, rest_height, lateral = _leg_reach(pose, reach)
    offsets, allowed = {}, []
    for side, shift in (("L", 0.0), ("R", 0.5)):
        p = (phase + shift) % 1.0
        in_stance = p < stance
        u = np.where(in_stance, p / stance, 0.0)
        s = np.where(in_stance, 0.0, (p - stance) / (1.0 - stance))
        z = np.where(in_stance, half - stride * u, -half + stride * 0.5 * (1.0 - np.cos(np.pi * s)))
        y = np.where(in_stance, 0.0, lift * np.sin(np.pi * s))
        offsets[side] = np.stack([np.zeros_like(z), y, z], axis=-1)
        allowed.append(np.sqrt(np.maximum(length**2 - z**2 - lateral**2, 1e-6)) + y)
    pose.translation[:, 1] = np.minimum(*allowed) - rest_height
    # The pelvis turns with the forward leg, the chest against it; the avatar leans into the gait.
    yaw = 0.07 * np.cos(2.0 * np.pi * phase)
    roll = 0.04 * np.sin(2.0 * np.pi * phase)
    pose.rotate("root", rot_y(yaw) @ rot_z(roll))
    pose.rotate("spine05", rot_x(lean))
    pose.rotate("spine03", rot_y(-1.6 * yaw) @ rot_z(-roll))
    pose.rotate("neck01", rot_y(0.6 * yaw) @ rot_x(-0.6 * lean))
    _arms_down(pose, np.radians(12.0))
    swing = arm_swing * np.cos(2.0 * np.pi * phase)  # left arm back while the left foot is ahead
    for side, sign in (("L", 1.0), ("R", -1.0)):
        pose.rotate(f"upperarm01.{side}", rot_x(sign * swing))
        flex = elbow * (1.0 + 0.3 * sign * np.cos(2.0 * np.pi * phase)) - _rest_elbow_angle(pose, side)
        pose.rotate(f"lowerarm01.{side}", axis_angle(_elbow_hinge(pose, side), flex))
    _plant_feet(pose, offsets)


def walk(skeleton: Skeleton, fps: float = 40.0, period: float = 1.1, stride: float = 0.5,
         lift: float = 0.07, arm_swing: float = 0.3) -> MotionClip:
    """Walking in place: one gait cycle (two steps) per ``period``; each foot travels ``stride``
    backward during its 62 % stance, then swings forward ``lift`` above the floor."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    _gait(pose, phase, stride, stance=0.62, lift=lift, reach=0.975, arm_swing=arm_swing, elbow=0.3, lean=0.04)
    return pose.clip("walk", fps, loop=True)


def run(skeleton: Skeleton, fps: float = 40.0, period: float = 0.72, stride: float = 0.6,
        lift: float = 0.2, arm_swing: float = 0.55) -> MotionClip:
    """Running in place: 38 % stance per foot, so both feet leave the floor twice a cycle."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    _gait(pose, phase, stride, stance=0.38, lift=lift, reach=0.95, arm_swing=arm_swing, elbow=1.5, lean=0.15)
    return pose.clip("run", fps, loop=True)


def arm_raise(skeleton: Skeleton, fps: float = 40.0, period: float = 3.0, height: float = np.radians(150.0)) -> MotionClip:
    """Both arms rise sideways from the rest A-pose to ``height`` from vertical and back down."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    w = _smooth_cycle(phase)
    for side, sign in (("L", 1.0), ("R", -1.0)):
        rest = pose.rest_direction(f"upperarm01.{side}", f"lowerarm01.{side}")
        rest_angle = np.arctan2(abs(rest[0]), -rest[1])
        pose.rotate(f"upperarm01.{side}", rot_z(sign * (height - rest_angle) * w))
        # Straighten the rest elbow bend as the arm goes up.
        pose.rotate(f"lowerarm01.{side}", axis_angle(_elbow_hinge(pose, side), -0.5 * w))
    _plant_feet(pose, {s: np.zeros((n, 3)) for s in ("L", "R")})
    return pose.clip("arm_raise", fps, loop=True)


def wave(skeleton: Skeleton, fps: float = 40.0, period: float = 0.8, amplitude: float = 0.45) -> MotionClip:
    """The right arm held out sideways, forearm up, waving ``amplitude`` either side of vertical."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    rest = pose.rest_direction("upperarm01.R", "lowerarm01.R")
    pose.rotate("upperarm01.R", rotation_between(rest, np.array([-1.0, 0.15, 0.1])))
    fore = pose.rest_direction("lowerarm01.R", "wrist.R")
    # Forearm from its rest direction (in the upper arm's frame) to straight up, then side to side.
    arm_rot = rotation_between(rest, np.array([-1.0, 0.15, 0.1]))
    up_in_rest = arm_rot.T @ np.array([0.0, 1.0, 0.0])
    pose.rotate("lowerarm01.R", rot_z(-amplitude * np.sin(2.0 * np.pi * phase)) @ rotation_between(fore, up_in_rest))
    _arms_down(pose, np.radians(15.0), sides="L")
    pose.rotate("spine03", rot_z(0.03 * np.sin(2.0 * np.pi * phase)))
    _plant_feet(pose, {s: np.zeros((n, 3)) for s in ("L", "R")})
    return pose.clip("wave", fps, loop=True)


def torso_twist(skeleton: Skeleton, fps: float = 40.0, period: float = 3.0, angle: float = np.radians(40.0)) -> MotionClip:
    """The upper body turns ±``angle`` about the vertical (spread over the spine), hips still."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    yaw = angle * np.sin(2.0 * np.pi * phase)
    for bone in _SPINE:
        pose.rotate(bone, rot_y(yaw / len(_SPINE)))
    pose.rotate("neck01", rot_y(0.2 * yaw))
    _arms_down(pose, np.radians(20.0))
    _plant_feet(pose, {s: np.zeros((n, 3)) for s in ("L", "R")})
    return pose.clip("torso_twist", fps, loop=True)


def _squat_pose(skeleton: Skeleton, fps: float, period: float, depth: float, back: float, lean: float, hold: float, name: str) -> MotionClip:
    """Knees bend until the pelvis is ``depth`` lower and ``back`` m back, the torso leaning
    ``lean`` rad, arms forward; the bottom held for about ``hold`` of the period (smoothly)."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    w = _smooth_cycle(phase)
    if hold > 0.0:
        u = np.minimum(1.0, w * (1.0 + hold))
        w = u * u * (3.0 - 2.0 * u)  # smoothstep: the held bottom is entered and left with zero slope
    pose.translation[:, 1] = -depth * w
    pose.translation[:, 2] = -back * w
    pose.rotate("spine05", rot_x(lean * w))
    pose.rotate("neck01", rot_x(-0.6 * lean * w))
    for side in ("L", "R"):
        pose.rotate(f"upperarm01.{side}", rot_x(-1.2 * w))
    _plant_feet(pose, {s: np.zeros((n, 3)) for s in ("L", "R")})
    return pose.clip(name, fps, loop=True)


def squat(skeleton: Skeleton, fps: float = 40.0, period: float = 3.0, depth: float = 0.3) -> MotionClip:
    """Knees bend until the pelvis is ``depth`` lower, hips back, torso leaning, arms forward."""
    return _squat_pose(skeleton, fps, period, depth, back=0.35 * depth, lean=0.5, hold=0.0, name="squat")


def deep_squat(skeleton: Skeleton, fps: float = 40.0, period: float = 4.0, depth: float = 0.4, hold: float = 0.6) -> MotionClip:
    """A sitting-like squat: the pelvis ``depth`` lower and back (knees bent past 90°), the torso
    fairly upright (0.3 rad), the bottom held for about ``hold`` of the period, as if sitting on
    a low stool."""
    return _squat_pose(skeleton, fps, period, depth, back=0.5 * depth, lean=0.3, hold=hold, name="deep_squat")


def leg_raise(skeleton: Skeleton, fps: float = 40.0, period: float = 5.0, height: float = np.radians(50.0)) -> MotionClip:
    """Standing on one leg, the other one's hip–ankle line raised forward ``height`` rad from
    hanging, the knee bending as it rises (the thigh near horizontal at the top), and lowered: the left leg in the first half of the period, the right in
    the second; the pelvis shifts over the standing foot."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    sk = skeleton
    raised = {"L": np.where(phase < 0.5, _smooth_cycle(2.0 * phase), 0.0), "R": np.where(phase >= 0.5, _smooth_cycle(2.0 * phase - 1.0), 0.0)}
    pose.translation[:, 0] = 0.04 * (raised["R"] - raised["L"])  # over the standing foot (+X the left)
    _arms_down(pose, np.radians(25.0))
    offsets = {}
    for side in ("L", "R"):
        hip, ankle = (sk.rest_joints[sk.index(f"{b}.{side}")] for b in ("upperleg01", "foot"))
        w = raised[side]
        rel = (ankle - hip)[None, :] * (1.0 - 0.25 * w)[:, None]  # shorter: the knee bends
        lifted = np.einsum("tij,tj->ti", rot_x(-height * w), rel)
        offsets[side] = hip + lifted - ankle + pose.translation * (w[:, None] > 0)  # the raised ankle moves with the pelvis
    _plant_feet(pose, offsets)
    return pose.clip("leg_raise", fps, loop=True)


def bend(skeleton: Skeleton, fps: float = 40.0, period: float = 3.5, angle: float = np.radians(75.0)) -> MotionClip:
    """Bending forward from the hips and spine by ``angle``, knees almost straight, hips back."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    w = _smooth_cycle(phase)
    pose.rotate("root", rot_x(0.45 * angle * w))
    for bone in ("spine04", "spine03", "spine02"):
        pose.rotate(bone, rot_x(0.55 * angle * w / 3.0))
    pose.translation[:, 2] = -0.12 * w
    pose.translation[:, 1] = -0.03 * w
    _plant_feet(pose, {s: np.zeros((n, 3)) for s in ("L", "R")})
    return pose.clip("bend", fps, loop=True)


def idle(skeleton: Skeleton, fps: float = 40.0, period: float = 4.0, sway: float = 0.03) -> MotionClip:
    """Standing with a slow weight shift ``sway`` m side to side, breathing and a small head turn."""
    phase, n = _phase(period, fps)
    pose = Poser(skeleton, n)
    s = np.sin(2.0 * np.pi * phase)
    pose.translation[:, 0] = sway * s
    pose.translation[:, 1] = -0.01 - 0.005 * np.abs(s)
    pose.rotate("root", rot_z(-0.6 * sway * s))
    pose.rotate("spine03", rot_z(0.9 * sway * s) @ rot_x(0.02 * np.sin(4.0 * np.pi * phase)))
    pose.rotate("neck01", rot_y(0.1 * np.sin(2.0 * np.pi * phase + 1.0)))
    _arms_down(pose, np.radians(18.0))
    _plant_feet(pose, {side: np.zeros((n, 3)) for side in ("L", "R")})
    return pose.clip("idle", fps, loop=True)


PROCEDURAL_CLIPS = {
    "walk": walk,
    "run": run,
    "arm_raise": arm_raise,
    "wave": wave,
    "torso_twist": torso_twist,
    "squat": squat,
    "deep_squat": deep_squat,
    "leg_raise": leg_raise,
    "bend": bend,
    "idle": idle,
}
