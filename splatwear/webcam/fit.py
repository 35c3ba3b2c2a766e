"""Tracked landmarks → an anny pose (per-bone deltas + root translation), as docs/webcam.md.

1. **Torso.** A frame is built from a "left" vector and an "up" vector: x = left, z = x × up
   (forward), y = z × x. The pelvis frame takes left = hip_L − hip_R, the chest frame
   left = shoulder_L − shoulder_R, both up = mid-shoulders − mid-hips. The same frames of the
   avatar's rest joints (``upperleg01``, ``upperarm01``) calibrate them: the root's world
   rotation is F_pelvis · F_pelvis,restᵀ, the chest's F_chest · F_chest,restᵀ; the chest
   relative to the pelvis (≤ ``spine_max_deg``) is spread evenly over spine05…spine01.
2. **Limbs.** Each arm and leg is solved by the skeleton's two-bone IK: the target of the
   wrist (ankle) is the avatar's shoulder (hip) + ℓ_a d_a + ℓ_b d_b with the tracked unit
   segment directions d and the avatar's own segment lengths ℓ, so the avatar reproduces the
   tracked directions and middle-joint angle whatever its proportions. The bend plane comes
   from the middle joint: the pole is the elbow's (knee's) offset from the shoulder–wrist
   (hip–ankle) line; for a nearly straight limb it blends into the default pole (elbows back,
   knees forward). Limits: middle-joint flexion ≤ ``elbow_max_deg``/``knee_max_deg`` (and ≥ 0:
   the IK only bends forwards about the hinge); the thigh within ``hip_cone_deg`` of an axis
   45° forward of the pelvis' down; the upper arm within ``shoulder_cone_deg`` of the chest's
   outward axis (it may not point into the chest).
3. **Head** from the ears and the nose (left = ear_L − ear_R, forward = nose − mid-ears),
   calibrated by the same points of the avatar's rest mesh (the head's outermost vertices
   left/right and its frontmost vertex), relative to the chest ≤ ``neck_max_deg``, spread over
   neck01…neck03 and head.
4. **Size.** s = Σ tracked segment lengths / Σ the avatar's (upper arms, forearms, thighs,
   shins, both torso sides), or ``height`` / avatar height when the height is given.
5. **Placement.** The posed avatar's shoulder and hip joints P_i (root translation 0) are moved
   by the root translation t that makes their pinhole projections under K (``fov_y_deg``, principal
   point at the image centre) match the image landmarks u_i: a visibility-weighted linear
   least-squares solve of (u − c_x) z_i − f_x x_i = 0, (v − c_y) z_i − f_y y_i = 0 in
   camera coordinates (camera at the origin, looking along −Z, level), then three Gauss–Newton
   steps on the pixel error. Under a pinhole model a uniform scale of the scene about the
   camera leaves the image unchanged, so t is found for the avatar at its own size; the
   person's metric distance is s · |t| (reported, not needed for drawing).
6. **Image refinement.** BlazePose's world depths are its weakest part (a squat seen from the
   front, a forearm pointing at the camera), its image landmarks its strongest. So the limbs
   are solved twice: after the first placement each limb is re-walked in camera coordinates
   along its landmarks' viewing rays (:meth:`LandmarkFitter._image_directions`): BlazePose's
   depth, capped so that no segment grows longer than the avatar's, and for foreshortened leg
   segments Taylor's construction (the ray point at the segment length), choosing between its
   two solutions by the leg's limits and the ankle's depth; then the limbs are solved again and
   the root placed again (on the torso joints again: limb errors would otherwise pull the
   root, and the cloth, around from frame to frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from splatwear.core import cross3
from splatwear.config import WebcamConfig
from splatwear.errors import SplatwearError
from splatwear.motion.posing import Poser
from splatwear.webcam.landmarks import LANDMARK, LIMB_JOINTS, PoseLandmarks

__all__ = ["LandmarkFitter", "FittedPose", "torso_frame", "limb_angles", "limb_angle_errors", "joint_limit_violations", "CAMERA_ROTATION"]

CAMERA_ROTATION = np.diag([1.0, -1.0, -1.0])  # world → camera of a level camera looking along −Z (OpenCV axes)
_SPINE = ("spine05", "spine04", "spine03", "spine02", "spine01")
_NECK = ("neck01", "neck02", "neck03", "head")
_SIDES = (("L", "left", 1.0), ("R", "right", -1.0))
_LIMBS = {"arm": ("shoulder", "elbow", "wrist"), "leg": ("hip", "knee", "ankle")}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))  # np.linalg.norm's value, less overhead
    return v / np.maximum(n, 1e-12)


def torso_frame(left, up) -> np.ndarray:
    """Rotation (3,3) whose columns are x = left, y ≈ up, z = x × up (forward), orthonormal."""
    x = _unit(left)
    z = _unit(cross3(x, up))
    return np.stack([x, cross3(z, x), z], axis=-1)


def _frame_from_forward(left, forward) -> np.ndarray:
    """Columns x = left, z = forward ⟂ x, y = z × x."""
    x = _unit(left)
    f = np.asarray(forward, dtype=np.float64)
    z = _unit(f - np.dot(f, x) * x)
    return np.stack([x, cross3(z, x), z], axis=-1)


def _clamp_rotation(R, max_deg: float) -> np.ndarray:
    rv = Rotation.from_matrix(R).as_rotvec()
    angle = np.linalg.norm(rv)
    limit = np.radians(max_deg)
    if angle > limit:
        rv *= limit / angle
    return Rotation.from_rotvec(rv).as_matrix()


def _split_rotation(R, parts: int) -> np.ndarray:
    """The rotation whose ``parts``-th power is R (same axis, angle / parts)."""
    return Rotation.from_rotvec(Rotation.from_matrix(R).as_rotvec() / parts).as_matrix()


def _angle(a, b) -> float:
    return float(np.arccos(np.clip(np.dot(_unit(a), _unit(b)), -1.0, 1.0)))


def _limit_cone(d, axis, max_deg: float) -> np.ndarray:
    """Direction ``d`` turned towards ``axis`` (in their plane) until within ``max_deg`` of it."""
    d, axis = _unit(d), _unit(axis)
    angle = _angle(d, axis)
    limit = np.radians(max_deg)
    if angle <= limit:
        return d
    perp = d - np.dot(d, axis) * axis
    if np.linalg.norm(perp) < 1e-9:  # exactly opposite: any perpendicular will do
        perp = cross3(axis, np.eye(3)[np.argmin(np.abs(axis))])
    return np.cos(limit) * axis + np.sin(limit) * _unit(perp)


def _limit_flexion(da, db, max_deg: float) -> np.ndarray:
    """Lower-segment direction ``db`` with its angle to ``da`` at most ``max_deg``."""
    return _limit_cone(db, da, max_deg)


@dataclass
class FittedPose:
    """One frame's avatar pose: ``rotations`` (B,3,3) local-ref deltas (our world axes),
    ``root_translation`` (3,) m such that ``body.pose(rotations, root_translation)`` stands
    where the person is in *camera-centred* coordinates (camera at the origin looking along −Z,
    avatar at its own size); ``joints`` (B,3) those bone heads; ``scale`` the person's size /
    the avatar's; ``height`` m = scale × avatar height; ``reprojection_px`` the median pixel
    error of the 12 limb joints after placement."""

    rotations: np.ndarray
    root_translation: np.ndarray
    joints: np.ndarray
    scale: float
    height: float
    reprojection_px: float


class LandmarkFitter:
    """Fits :class:`FittedPose` s to :class:`PoseLandmarks` for ``body`` (a :class:`splatwear.body.Body`)."""

    def __init__(self, body, config: WebcamConfig | None = None):
        from splatwear.body import PART_NAMES
        from splatwear.motion import skeleton_for

        self.config = config or WebcamConfig()
        self.skeleton = sk = skeleton_for(body)
        rest = sk.rest_joints
        self._rest = rest
        j = lambda name: rest[sk.index(name)]  # noqa: E731
        up = 0.5 * (j("upperarm01.L") + j("upperarm01.R")) - 0.5 * (j("upperleg01.L") + j("upperleg01.R"))
        self._pelvis_rest = torso_frame(j("upperleg01.L") - j("upperleg01.R"), up)
        self._chest_rest = torso_frame(j("upperarm01.L") - j("upperarm01.R"), up)
        verts = body.rest_vertices.detach().cpu().double().numpy()
        head = verts[body.vertex_part.detach().cpu().numpy() == PART_NAMES.index("head")]
        nose, ear_l, ear_r = head[np.argmax(head[:, 2])], head[np.argmax(head[:, 0])], head[np.argmin(head[:, 0])]
        self._head_rest = _frame_from_forward(ear_l - ear_r, nose - 0.5 * (ear_l + ear_r))
        self.head_points = {"nose": nose, "left_ear": ear_l, "right_ear": ear_r}  # rest positions (m) of the head landmarks
        self.avatar_height = float(verts[:, 1].max() - verts[:, 1].min())
        self._hinge = {}
        self._lengths = {}
        for side, _, _ in _SIDES:
            arm = _unit(j(f"lowerarm01.{side}") - j(f"upperarm01.{side}"))
            self._hinge[("arm", side)] = _unit(cross3(arm, np.array([0.0, 0.0, 1.0])))
            self._hinge[("leg", side)] = np.array([1.0, 0.0, 0.0])
            for limb, (a, b, c) in (("arm", ("upperarm01", "lowerarm01", "wrist")), ("leg", ("upperleg01", "lowerleg01", "foot"))):
                self._lengths[(limb, side)] = (
                    float(np.linalg.norm(j(f"{b}.{side}") - j(f"{a}.{side}"))),
                    float(np.linalg.norm(j(f"{c}.{side}") - j(f"{b}.{side}"))),
                )
        torso = np.linalg.norm(j("upperarm01.L") - j("upperleg01.L")) + np.linalg.norm(j("upperarm01.R") - j("upperleg01.R"))
        self._avatar_segments = torso + sum(a + b for a, b in self._lengths.values())
        self._joint_bones = [sk.index(bone) for bone in LIMB_JOINTS.values()]
        self._joint_landmarks = [LANDMARK[name] for name in LIMB_JOINTS]
        self._torso_rows = [i for i, name in enumerate(LIMB_JOINTS) if name.endswith(("shoulder", "hip"))]

    # ------------------------------------------------------------------ pieces
    def intrinsics(self, width: int, height: int) -> np.ndarray:
        """Pinhole K (3,3) of a ``width`` × ``height`` frame at the configured vertical fov."""
        from splatwear.splat import intrinsics_from_fov

        return intrinsics_from_fov(width, height, self.config.fov_y_deg).double().numpy()

    def person_scale(self, lm: PoseLandmarks) -> float:
        """The person's size relative to the avatar (see the module docstring, step 4)."""
        if self.config.height > 0.0:
            return self.config.height / self.avatar_height
        W = lm.world
        p = lambda name: W[LANDMARK[name]]  # noqa: E731
        total = 0.0
        for _, word, _ in _SIDES:
            total += np.linalg.norm(p(f"{word}_shoulder") - p(f"{word}_hip"))
            for a, b, c in _LIMBS.values():
                total += np.linalg.norm(p(f"{word}_{b}") - p(f"{word}_{a}")) + np.linalg.norm(p(f"{word}_{c}") - p(f"{word}_{b}"))
        return float(total / self._avatar_segments)

    def _solve_limbs(self, pose: Poser, directions, chest, pelvis) -> None:
        """Two-bone IK of all four limbs on one forward-kinematics state of the torso (the limbs
        do not depend on each other), then their bones' deltas from the world rotations."""
        from splatwear.motion.posing import LIMBS

        cfg = self.config
        sk = self.skeleton
        G, J = pose.forward()
        straight = np.radians(cfg.straight_limb_deg)
        for side, _, sign in _SIDES:
            for limb in _LIMBS:
                da, db = directions[(limb, side)]
                if limb == "arm":
                    da = _limit_cone(da, sign * chest[:, 0], cfg.shoulder_cone_deg)
                    db = _limit_flexion(da, db, cfg.elbow_max_deg)
                    default_pole = -chest[:, 2]
                else:
                    da = _limit_cone(da, _unit(-pelvis[:, 1] + pelvis[:, 2]), cfg.hip_cone_deg)
                    db = _limit_flexion(da, db, cfg.knee_max_deg)
                    default_pole = pelvis[:, 2]
                la, lb = self._lengths[(limb, side)]
                upper, twist_u, lower, twist_l, end = LIMBS[limb](side)
                target = J[0, sk.index(upper)] + la * da + lb * db
                # Bend plane from the middle joint: its offset from the base→end line.
                line = _unit(la * da + lb * db)
                offset = la * da - np.dot(la * da, line) * line
                w = float(np.clip((_angle(da, db) - 0.5 * straight) / (0.5 * straight), 0.0, 1.0))
                w = w * w * (3.0 - 2.0 * w)
                pole = _unit(w * _unit(offset) + (1.0 - w) * default_pole) if np.linalg.norm(offset) > 1e-9 else default_pole
                sk.two_bone_ik(G, J, upper, lower, end, target[None], self._hinge[(limb, side)], pole[None])
                G[:, sk.index(end)] = G[:, sk.index(lower)] @ pose.deltas[:, sk.index(end)]  # hand/foot rigid with the forearm/shin
                for name in (upper, twist_u, lower, twist_l, end):
                    c = sk.index(name)
                    pose.deltas[:, c] = np.swapaxes(G[:, sk.parents[c]], -1, -2) @ G[:, c]

    def place(self, joints: np.ndarray, lm: PoseLandmarks, torso_only: bool = False) -> tuple[np.ndarray, float]:
        """Root translation (3,) moving ``joints`` (B,3) so the limb joints (or only the
        shoulders and hips) project onto the image landmarks (step 5), and the median
        reprojection error (px) after it."""
        K = self.intrinsics(*lm.size)
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
        use = self._torso_rows if torso_only else slice(None)
        q = joints[np.asarray(self._joint_bones)[use]] @ CAMERA_ROTATION.T  # camera coordinates at t = 0
        rows = np.asarray(self._joint_landmarks)[use]
        uv = lm.image[rows]
        w = np.clip(lm.visibility[rows], 0.05, 1.0)
        u, v = uv[:, 0] - cx, uv[:, 1] - cy
        zeros = np.zeros_like(u)
        A = np.concatenate([np.stack([-fx + zeros, zeros, u], 1), np.stack([zeros, -fy + zeros, v], 1)])
        rhs = np.concatenate([fx * q[:, 0] - u * q[:, 2], fy * q[:, 1] - v * q[:, 2]])
        ww = np.sqrt(np.concatenate([w, w]))
        s = np.linalg.lstsq(A * ww[:, None], rhs * ww, rcond=None)[0]
        for _ in range(3):  # Gauss–Newton on the pixel error
            c = q + s
            z = np.maximum(c[:, 2], 1e-3)
            r = np.concatenate([fx * c[:, 0] / z + cx - uv[:, 0], fy * c[:, 1] / z + cy - uv[:, 1]])
            Jx = np.stack([fx / z, zeros, -fx * c[:, 0] / z**2], 1)
            Jy = np.stack([zeros, fy / z, -fy * c[:, 1] / z**2], 1)
            Jm = np.concatenate([Jx, Jy]) * ww[:, None]
            s = s - np.linalg.lstsq(Jm, r * ww, rcond=None)[0]
        c = joints[self._joint_bones] @ CAMERA_ROTATION.T + s  # all 12 limb joints, for the error
        uv = lm.image[self._joint_landmarks]
        if np.any(c[:, 2] <= 0.0):
            raise SplatwearError("pose placement failed: the fitted avatar lies behind the camera (is --fov right?)")
        err = np.hypot(fx * c[:, 0] / c[:, 2] + cx - uv[:, 0], fy * c[:, 1] / c[:, 2] + cy - uv[:, 1])
        return CAMERA_ROTATION.T @ s, float(np.median(err))

    # ------------------------------------------------------------------ the fit
    def fit(self, lm: PoseLandmarks) -> FittedPose:
        cfg = self.config
        sk = self.skeleton
        W = lm.world
        p = lambda name: W[LANDMARK[name]]  # noqa: E731
        up = 0.5 * (p("left_shoulder") + p("right_shoulder")) - 0.5 * (p("left_hip") + p("right_hip"))
        pelvis = torso_frame(p("left_hip") - p("right_hip"), up)
        chest = torso_frame(p("left_shoulder") - p("right_shoulder"), up)
        root = pelvis @ self._pelvis_rest.T
        chest_world = chest @ self._chest_rest.T
        spine = _clamp_rotation(root.T @ chest_world, cfg.spine_max_deg)
        chest_world = root @ spine
        pose = Poser(sk, 1)
        pose.deltas[0, 0] = root
        step = _split_rotation(spine, len(_SPINE))
        for bone in _SPINE:
            pose.deltas[0, sk.index(bone)] = step
        head = _frame_from_forward(p("left_ear") - p("right_ear"), p("nose") - 0.5 * (p("left_ear") + p("right_ear")))
        neck = _clamp_rotation(chest_world.T @ head @ self._head_rest.T, cfg.neck_max_deg)
        step = _split_rotation(neck, len(_NECK))
        for bone in _NECK:
            pose.deltas[0, sk.index(bone)] = step
        chest_frame = chest_world @ self._chest_rest
        pelvis_frame = root @ self._pelvis_rest
        torso = pose.deltas.copy()
        directions = {}
        for side, word, _ in _SIDES:
            for limb, names in _LIMBS.items():
                a, b, c = (W[LANDMARK[f"{word}_{n}"]] for n in names)
                directions[(limb, side)] = (_unit(b - a), _unit(c - b))
        # Placement trusts only the torso: its size does not depend on the (noisier) limbs.
        self._solve_limbs(pose, directions, chest_frame, pelvis_frame)
        _, J = pose.forward()
        translation, _ = self.place(J[0], lm, torso_only=True)
        # Second pass: limb directions with the image landmarks (step 6).
        directions = self._image_directions(lm, J[0] + translation, directions, (chest_frame, pelvis_frame))
        pose.deltas = torso.copy()
        self._solve_limbs(pose, directions, chest_frame, pelvis_frame)
        _, J = pose.forward()
        translation, error = self.place(J[0], lm, torso_only=True)
        scale = self.person_scale(lm)
        return FittedPose(pose.deltas[0].copy(), translation, J[0] + translation, scale, scale * self.avatar_height, error)

    def _allowed(self, limb: str, segment: int, d, previous, frames) -> bool:
        """Whether direction ``d`` (our axes) of a limb's ``segment`` (0 upper, 1 lower) keeps the
        hip cone (thighs) or the knee's backward bend (shins); arms are not restricted here."""
        chest, pelvis = frames
        if limb != "leg":
            return True
        if segment == 0:
            return np.degrees(_angle(d, -pelvis[:, 1] + pelvis[:, 2])) <= self.config.hip_cone_deg
        return float((d - previous[0]) @ pelvis[:, 2]) <= 0.05

    def _image_directions(self, lm: PoseLandmarks, joints, directions, frames) -> dict:
        """Limb directions re-derived with the image landmarks (step 6). Walking down each limb
        in camera coordinates from the placed shoulder (hip) moved onto its landmark's ray, the
        next joint is put on its landmark's viewing ray: at the ray point nearest the
        world-landmark guess (BlazePose's depth), but never farther than the avatar's segment
        length ℓ (the ray point at ℓ on the guess's side caps the tilt); a leg segment that is
        foreshortened moves towards a ray point at ℓ (Taylor), by a weight rising from 0 where
        the ray passes the previous joint at ≥ 0.9 ℓ to 1 at 0.7 ℓ. Of a foreshortened thigh's
        two such points the one is kept whose leg keeps the hip cone and the knee's backward
        bend and puts the ankle nearest BlazePose's ankle depth (feet stay under the body in a
        squat, while a knee swung backwards would put the foot far behind). Arms never take the
        Taylor step: their two ray points are often near-symmetric, and the choice flipped the
        arm between frames."""
        Kinv = np.linalg.inv(self.intrinsics(*lm.size))
        out = {}
        for side, word, _ in _SIDES:
            for limb, names in _LIMBS.items():
                base = "upperarm01" if limb == "arm" else "upperleg01"
                rays = [_unit(Kinv @ np.array([*lm.image[LANDMARK[f"{word}_{n}"]], 1.0])) for n in names]
                placed = CAMERA_ROTATION @ joints[self.skeleton.index(f"{base}.{side}")]
                start = float(rays[0] @ placed) * rays[0]  # the placed shoulder (hip) moved onto its landmark's ray
                guesses = [CAMERA_ROTATION @ g for g in directions[(limb, side)]]
                lengths = self._lengths[(limb, side)]
                if limb == "arm":
                    points = self._walk(rays, start, lengths, guesses, taylor=False)
                else:
                    ankle_guess = start + lengths[0] * guesses[0] + lengths[1] * guesses[1]
                    options = [self._walk(rays, start, lengths, guesses, taylor=True, other_root=o) for o in (False, True)]

                    def score(points):
                        d = [CAMERA_ROTATION.T @ _unit(b - a) for a, b in zip([start, points[0]], points)]
                        bad = (not self._allowed("leg", 0, d[0], [], frames)) + (not self._allowed("leg", 1, d[1], d[:1], frames))
                        return (bad, abs(points[1][2] - ankle_guess[2]))

                    points = min(options, key=score)
                out[(limb, side)] = tuple(CAMERA_ROTATION.T @ _unit(b - a) for a, b in zip([start, points[0]], points))
        return out

    @staticmethod
    def _walk(rays, start, lengths, guesses, taylor: bool, other_root: bool = False) -> list[np.ndarray]:
        """The limb's next two joints (camera coordinates) on ``rays[1:]`` from ``start`` (see
        :meth:`_image_directions`); ``other_root`` takes the thigh's Taylor point farther from
        the guess."""
        points = []
        for k, (length, guess) in enumerate(zip(lengths, guesses)):
            ray = rays[k + 1]
            estimate = start + length * guess
            along = float(ray @ start)
            miss = float(np.sqrt(max(float(start @ start) - along**2, 0.0)))  # the ray's distance from start
            half = float(np.sqrt(max(length**2 - miss**2, 0.0)))
            point = max(float(ray @ estimate), 1e-3) * ray
            if np.linalg.norm(point - start) > length:  # BlazePose's depth would stretch the segment
                point = (along + np.sign(float(ray @ point) - along) * half) * ray
            w = float(np.clip((0.9 - miss / length) / 0.2, 0.0, 1.0)) if taylor else 0.0
            if w > 0.0:
                roots = sorted((along - half, along + half), key=lambda r: np.linalg.norm(r * ray - estimate))
                pick = roots[1] if (other_root and k == 0) else roots[0]
                w = w * w * (3.0 - 2.0 * w)
                point = (1.0 - w) * point + w * max(pick, 1e-3) * ray
            points.append(point)
            start = point
        return points


# ---------------------------------------------------------------------- evaluation helpers
def _joint(joints, skeleton, name):
    return joints[..., skeleton.index(name), :]


def limb_angles(joints, skeleton) -> dict[str, np.ndarray]:
    """Per side: shoulder/hip = the upper arm's/thigh's unit direction in the torso frame of
    the joints (left = hips + shoulders, up = hips → shoulders); elbow/knee = flexion in degrees
    (0 = straight). ``joints`` (…,B,3) bone heads."""
    j = lambda name: _joint(joints, skeleton, name)  # noqa: E731
    out = {}
    left = (j("upperleg01.L") - j("upperleg01.R")) + (j("upperarm01.L") - j("upperarm01.R"))
    up = 0.5 * (j("upperarm01.L") + j("upperarm01.R")) - 0.5 * (j("upperleg01.L") + j("upperleg01.R"))
    frames = np.stack([torso_frame(l, u) for l, u in zip(left.reshape(-1, 3), up.reshape(-1, 3))]).reshape(left.shape[:-1] + (3, 3))
    for side in ("L", "R"):
        for name, (a, b, c) in (("shoulder", ("upperarm01", "lowerarm01", "wrist")), ("hip", ("upperleg01", "lowerleg01", "foot"))):
            da = _unit(j(f"{b}.{side}") - j(f"{a}.{side}"))
            db = _unit(j(f"{c}.{side}") - j(f"{b}.{side}"))
            out[f"{name}_{side}"] = np.einsum("...ji,...j->...i", frames, da)
            middle = "elbow" if name == "shoulder" else "knee"
            out[f"{middle}_{side}"] = np.degrees(np.arccos(np.clip(np.sum(da * db, -1), -1.0, 1.0)))
    return out


def limb_angle_errors(joints, reference, skeleton) -> dict[str, np.ndarray]:
    """Degrees between two poses' :func:`limb_angles`: the angle between the shoulder/hip
    directions, the absolute difference of the elbow/knee flexions."""
    a, b = limb_angles(joints, skeleton), limb_angles(reference, skeleton)
    out = {}
    for key in a:
        if a[key].ndim > np.ndim(a["elbow_L"]):
            out[key] = np.degrees(np.arccos(np.clip(np.sum(a[key] * b[key], -1), -1.0, 1.0)))
        else:
            out[key] = np.abs(a[key] - b[key])
    return out


def joint_limit_violations(joints, skeleton, config: WebcamConfig | None = None, tolerance_deg: float = 1.0) -> list[str]:
    """Names of the limits (elbow/knee flexion, hip and shoulder cones, spine and neck bends)
    that the posed ``joints`` (B,3) exceed by more than ``tolerance_deg``; [] when all hold."""
    cfg = config or WebcamConfig()
    j = lambda name: joints[skeleton.index(name)]  # noqa: E731
    bad = []
    angles = limb_angles(joints, skeleton)
    for side in ("L", "R"):
        if angles[f"elbow_{side}"] > cfg.elbow_max_deg + tolerance_deg:
            bad.append(f"elbow_{side}")
        if angles[f"knee_{side}"] > cfg.knee_max_deg + tolerance_deg:
            bad.append(f"knee_{side}")
    up = 0.5 * (j("upperarm01.L") + j("upperarm01.R")) - 0.5 * (j("upperleg01.L") + j("upperleg01.R"))
    pelvis = torso_frame(j("upperleg01.L") - j("upperleg01.R"), up)
    chest = torso_frame(j("upperarm01.L") - j("upperarm01.R"), up)
    for side, sign in (("L", 1.0), ("R", -1.0)):
        thigh = j(f"lowerleg01.{side}") - j(f"upperleg01.{side}")
        if np.degrees(_angle(thigh, -pelvis[:, 1] + pelvis[:, 2])) > cfg.hip_cone_deg + tolerance_deg:
            bad.append(f"hip_{side}")
        arm = j(f"lowerarm01.{side}") - j(f"upperarm01.{side}")
        if np.degrees(_angle(arm, sign * chest[:, 0])) > cfg.shoulder_cone_deg + tolerance_deg:
            bad.append(f"shoulder_{side}")
    neck = j("head") - j("neck01")
    if np.degrees(_angle(neck, up)) > cfg.neck_max_deg + cfg.spine_max_deg + tolerance_deg:
        bad.append("neck")
    return bad
