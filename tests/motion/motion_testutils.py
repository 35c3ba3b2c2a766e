"""Test helpers: writers of small motion files in each supported format, continuity measures."""

from __future__ import annotations

import json

import numpy as np

# A CMU-named T-pose skeleton in centimetres: hips 90 above the toes, arms along ±X.
_BVH_HIERARCHY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftUpLeg
  {
    OFFSET 9 -5 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftLeg
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET 0 -5 12
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -9 -5 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT RightLeg
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET 0 -5 12
        }
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftArm
    {
      OFFSET 18 35 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftForeArm
      {
        OFFSET 28 0 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET 25 0 0
        }
      }
    }
    JOINT RightArm
    {
      OFFSET -18 35 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightForeArm
      {
        OFFSET -28 0 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET -25 0 0
        }
      }
    }
  }
}
"""
BVH_CHANNELS = 6 + 3 * 11  # Hips + 11 three-channel joints
BVH_LEFT_LEG_X = 6 + 3 * 1 + 2  # column of LeftLeg's Xrotation


def write_bvh(path, knee_degrees=(0, 15, 30, 45, 60), frame_time=1 / 30, hierarchy=_BVH_HIERARCHY, rows=None):
    """Frames where the left knee flexes (shin back) by ``knee_degrees`` and the hips move +X."""
    if rows is None:
        rows = []
        for k, angle in enumerate(knee_degrees):
            row = np.zeros(BVH_CHANNELS)
            row[0], row[1] = 2.0 * k, 90.0
            row[BVH_LEFT_LEG_X] = angle
            rows.append(" ".join(f"{v:g}" for v in row))
    text = hierarchy + f"MOTION\nFrames: {len(rows)}\nFrame Time: {frame_time:.6f}\n" + "\n".join(rows) + "\n"
    path.write_text(text)
    return path


def amass_arrays(frames=6, knee=np.radians(50.0)):
    """Upright in a Z-up world (root turned +90° about X), left knee flexing to ``knee`` rad."""
    root = np.tile([np.pi / 2, 0.0, 0.0], (frames, 1))
    body = np.zeros((frames, 63))
    body[:, 9] = np.linspace(0.0, knee, frames)  # joint 4 (left knee) is pose_body[(4-1)*3]
    trans = np.stack([np.linspace(0, 0.1, frames), np.zeros(frames), np.full(frames, 0.95)], axis=-1)
    return root, body, trans


def write_amass(path, frames=6, knee=np.radians(50.0), layout="split", **override):
    root, body, trans = amass_arrays(frames, knee)
    if layout == "split":
        arrays = dict(root_orient=root, pose_body=body, trans=trans, mocap_framerate=np.array(60.0))
    else:
        poses = np.zeros((frames, 156))
        poses[:, :3], poses[:, 3:66] = root, body
        arrays = dict(poses=poses, trans=trans, mocap_framerate=np.array(60.0))
    arrays.update(override)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)
    return path


def deepmimic_frames(elbow=(0.0, 0.3, 0.6, 0.3), knee=-0.6, dt=1 / 30):
    """Identity joints, the right elbow bending through ``elbow``, right knee at ``knee`` rad;
    the root walks +X (the humanoid's forward). A final copy of the first pose closes the wrap."""
    ident = [1.0, 0.0, 0.0, 0.0]
    frames = []
    for k, e in enumerate(list(elbow) + [elbow[0]]):
        frame = [dt, 0.1 * k, 0.9, 0.0] + ident  # dt, root xyz, root quat
        frame += ident + ident  # chest, neck
        frame += ident + [knee] + ident + ident + [e]  # right hip, knee, ankle, shoulder, elbow
        frame += ident + [0.0] + ident + ident + [0.0]  # left hip, knee, ankle, shoulder, elbow
        frames.append(frame)
    return frames


def write_deepmimic(path, loop="wrap", frames=None):
    path.write_text(json.dumps({"Loop": loop, "Frames": frames if frames is not None else deepmimic_frames()}))
    return path


def max_step_degrees(clip, skeleton) -> float:
    """Largest change of any bone's world rotation between consecutive playback frames, in degrees,
    including the wrap from the last frame back to ``loop_start`` for loops."""
    from splatwear.core import angle_between_rotations

    world, _ = skeleton.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())
    steps = [angle_between_rotations(world[1:], world[:-1])]
    if clip.loop:
        steps.append(angle_between_rotations(world[-1:], world[clip.loop_start : clip.loop_start + 1]))
    return float(np.degrees(np.concatenate(steps)).max())


def max_translation_step(clip) -> float:
    t = clip.root_translation.double().numpy()
    steps = [np.linalg.norm(t[1:] - t[:-1], axis=-1)]
    if clip.loop:
        steps.append(np.linalg.norm(t[-1:] - t[clip.loop_start : clip.loop_start + 1], axis=-1))
    return float(np.concatenate(steps).max())
