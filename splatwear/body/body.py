"""The avatar: anny's default body in our world (Y-up, facing +Z, feet on y = 0).

Frames. anny is Z-up, faces −Y and its left is +X; ours is Y-up, faces +Z, left is +X. A point
maps as ``p_ours = C p_anny + o`` with

    C = [[1, 0, 0],
         [0, 0, 1],
         [0, −1, 0]]        (x → x, anny up z → our y, anny forward −y → our z)

and ``o = (0, −min y, 0)`` lifting the rest pose's lowest vertex onto the floor.

Posing. ``rotations[b]`` is bone ``b``'s delta rotation at its head in world-aligned axes of our
world (anny's ``local-ref`` parameterisation; a bone's world rotation is the product of the
deltas down its chain, as in SMPL). anny's deltas live in its identity-pose frame conjugated by
the root's reference orientation ``U0``, so a delta ``G`` of ours becomes ``D = M G Mᵀ`` with
``M = U0 Cᵀ``, and the root translation ``t`` becomes ``d0 = M t``. anny's forward kinematics
then gives bone transforms ``T_b`` (anny frame); linear blend skinning in our frame is one
sparse product, ``v_i = Σ_b w_ib (C T_b [x_i; 1]) + o`` with ``x_i`` the shaped rest vertex.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field

import numpy as np
import torch

from splatwear.body.anny_model import LOCAL_CHANGES
from splatwear.body.capsules import Capsules, cached_fit_capsules, capsule_fit
from splatwear.body.parts import MASK_PARTS, PART_NAMES, SKIN_EXCLUDED_LABELS, label_parts
from splatwear.config import BodyConfig
from splatwear.core import triangle_normals
from splatwear.errors import SplatwearError

__all__ = ["Body", "BodyPose", "ANNY_TO_WORLD"]

ANNY_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

PHENOTYPE_FIELDS = ("gender", "age", "muscle", "weight", "height", "proportions")
MAX_ROOT_TRANSLATION = 100.0  # m; beyond it a translation is a unit or data error
ROTATION_TOLERANCE = 1e-3  # max |RᵀR − I| entry accepted as a rotation matrix


@dataclass
class BodyPose:
    """A posed body, T frames, metres: vertices (T,V,3), joints (T,B,3) bone heads.

    ``triangle_normals`` (T,F,3), unit, is computed on first access (the cloth solver needs only
    joints) and then kept.
    """

    vertices: torch.Tensor
    joints: torch.Tensor
    triangles: torch.Tensor = field(repr=False)
    vertex_major: torch.Tensor | None = field(default=None, repr=False)  # (V,T,3), the fast layout

    @functools.cached_property
    def triangle_normals(self) -> torch.Tensor:
        if self.vertex_major is not None:
            return triangle_normals(self.vertex_major, self.triangles, vertex_dim=0).permute(1, 0, 2).contiguous()
        return triangle_normals(self.vertices, self.triangles)


class Body:
    """anny's default model (13,718 vertices, 27,420 triangles, 104 bones) in our world.

    Args:
        config: phenotype (each in [0, 1]), local changes (each in [-1, 1]) and the always-visible
            parts; default BodyConfig(). ``config.measurements`` (a measurements TOML) is fitted
            (:func:`splatwear.body.fit.load_body_file`, cached) and replaces both.
        device: torch device for every tensor and for :meth:`pose`.

    Attributes (torch, on ``device``): rest_vertices (V,3), triangles (F,3) int64 (outward
    winding), rest_joints (B,3), vertex_part (V,) / triangle_part (F,) int64 indices into
    PART_NAMES, always_visible (F,) bool, skin (V,) bool (False for the eye/mouth cavities),
    capsules, bone_names, bone_parents, num_bones, device, config.
    """

    def __init__(self, config: BodyConfig | None = None, device: str = "cpu"):
        from splatwear.body.anny_model import load_anny_model

        self.config = config if config is not None else BodyConfig()
        if self.config.measurements:
            from splatwear.body.fit import load_body_file

            self.config = load_body_file(self.config.measurements, self.config)
        self.device = torch.device(device)
        phenotype = self._phenotype(self.config)
        always_names = tuple(self.config.always_visible)
        unknown = [name for name in always_names if name not in PART_NAMES]
        if unknown:
            raise SplatwearError(f"body.always_visible: unknown part(s) {unknown} (known: {', '.join(PART_NAMES)})")

        model = load_anny_model()
        local = self._local_changes(self.config)
        self.bone_names: list[str] = list(model.bone_labels)
        self.bone_parents: list[int] = [int(p) for p in model.bone_parents]
        self.bone_parents[0] = -1
        self.num_bones = len(self.bone_names)

        with torch.no_grad():
            dtype = model.dtype
            kwargs = {name: torch.tensor([value], dtype=dtype) for name, value in phenotype.items()}
            identity = torch.eye(4, dtype=dtype).expand(1, self.num_bones, 4, 4)
            local_kwargs = {LOCAL_CHANGES[name]: torch.tensor([value], dtype=dtype) for name, value in local.items()}
            anny_rest = model(pose_parameters=identity, phenotype_kwargs=kwargs, local_changes_kwargs=local_kwargs)
        shaped_vertices = anny_rest["rest_vertices"][0].numpy()
        rest_bone_poses = anny_rest["rest_bone_poses"][0]
        identity_vertices = anny_rest["vertices"][0].numpy() @ ANNY_TO_WORLD.T
        floor = np.array([0.0, -identity_vertices[:, 1].min(), 0.0])
        root_reference = model.reference_bone_orientations[0].numpy()
        anny_from_world = root_reference @ ANNY_TO_WORLD.T  # M = U0 Cᵀ

        triangles = model.faces.numpy().astype(np.int64)
        if triangles.ndim != 2 or triangles.shape[1] != 3:
            raise RuntimeError(f"anny's default model should be triangulated, got faces {tuple(triangles.shape)}")
        face_masks = _face_masks(model)
        vertex_part, triangle_part = label_parts(
            triangles,
            len(shaped_vertices),
            model.vertex_bone_indices.numpy(),
            model.vertex_bone_weights.numpy(),
            self.bone_names,
            face_masks,
        )
        skin = np.ones(len(shaped_vertices), dtype=bool)
        inner = np.zeros(len(triangles), dtype=bool)
        for label in SKIN_EXCLUDED_LABELS:
            inner |= face_masks[label]
        skin[np.unique(triangles[inner])] = False
        skin[np.unique(triangles[~inner])] = True  # vertices shared with real skin stay skin

        f32 = dict(dtype=torch.float32, device=self.device)
        self._C = torch.tensor(ANNY_TO_WORLD, **f32)
        self._M = torch.tensor(anny_from_world, **f32)
        self._floor = torch.tensor(floor, **f32)
        self._rest_bone_poses = rest_bone_poses.to(**f32)
        self._reference_orientations = model.reference_bone_orientations.to(**f32)
        levels, indices = model.kinematic_chain_levels, model.kinematic_chain_indices
        self._chain = (levels, indices.to(self.device))
        self._skinning = _skinning_matrix(
            shaped_vertices, model.vertex_bone_indices.numpy(), model.vertex_bone_weights.numpy(), self.num_bones
        ).to(self.device)
        self.triangles = torch.tensor(triangles, dtype=torch.int64, device=self.device)
        self.vertex_part = torch.tensor(vertex_part, dtype=torch.int64, device=self.device)
        self.triangle_part = torch.tensor(triangle_part, dtype=torch.int64, device=self.device)
        self.skin = torch.tensor(skin, device=self.device)
        visible_parts = torch.tensor([PART_NAMES.index(n) for n in always_names], dtype=torch.int64, device=self.device)
        self.always_visible = torch.isin(self.triangle_part, visible_parts)

        rest = self.pose(self.identity_rotations())
        self._rest_pose = rest
        self.rest_vertices = rest.vertices[0]
        self.rest_joints = rest.joints[0]
        self.capsules: Capsules = cached_fit_capsules(
            self.rest_vertices.cpu().numpy().astype(np.float64),
            self.rest_joints.cpu().numpy().astype(np.float64),
            vertex_part,
            skin,
            self.bone_names,
            self.config.capsule_cover_tolerance,
        ).to(self.device)

    # -- construction helpers -------------------------------------------------------------

    @staticmethod
    def _phenotype(config: BodyConfig) -> dict[str, float]:
        values = {}
        for name in PHENOTYPE_FIELDS:
            value = getattr(config, name)
            if not isinstance(value, (int, float)) or not (0.0 <= float(value) <= 1.0):
                raise SplatwearError(f"body.{name} must be a number in [0, 1], got {value!r}")
            values[name] = float(value)
        return values

    @staticmethod
    def _local_changes(config: BodyConfig) -> dict[str, float]:
        values = {}
        for name in LOCAL_CHANGES:
            value = getattr(config, name)
            if not isinstance(value, (int, float)) or not (-1.0 <= float(value) <= 1.0):
                raise SplatwearError(f"body.{name} must be a number in [-1, 1], got {value!r}")
            values[name] = float(value)
        return values

    # -- posing ---------------------------------------------------------------------------

    @property
    def num_vertices(self) -> int:
        return int(self.skin.shape[0])

    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def identity_rotations(self, frames: int | None = None) -> torch.Tensor:
        """Identity deltas (the rest pose): (B,3,3), or (frames,B,3,3) when ``frames`` is given."""
        eye = torch.eye(3, dtype=torch.float32, device=self.device)
        shape = (self.num_bones, 3, 3) if frames is None else (frames, self.num_bones, 3, 3)
        return eye.expand(shape).clone()

    def rest_pose(self) -> BodyPose:
        """The rest pose (identity rotations, no translation) as a one-frame BodyPose, precomputed."""
        return self._rest_pose

    def pose(self, rotations, root_translation=None) -> BodyPose:
        """Pose the body for T frames at once.

        Args:
            rotations: (T,B,3,3) or (B,3,3) per-bone delta rotations in our world axes
                (identity = rest); torch or numpy.
            root_translation: (T,3) or (3,) metres in our world, or None for zero.
        Returns:
            BodyPose with a leading frame axis T (T = 1 for unbatched input).
        Raises:
            SplatwearError: wrong shapes, non-finite values, matrices that are not rotations,
            translations beyond 100 m.
        """
        return self.skinned(*self.forward_kinematics(rotations, root_translation))

    def skinned(self, transforms: torch.Tensor, joints: torch.Tensor) -> BodyPose:
        """The posed body of :meth:`forward_kinematics`' ``transforms`` (T,B,4,4) and ``joints`` (T,B,3)."""
        frames = joints.shape[0]
        # Bone transforms in our frame, as (4B, 3T): per bone the rows [R_bᵀ; t_bᵀ], frames side by side.
        ours = torch.empty((frames, self.num_bones, 4, 3), dtype=torch.float32, device=self.device)
        ours[:, :, :3, :] = (self._C @ transforms[..., :3, :3]).transpose(-1, -2)
        ours[:, :, 3, :] = transforms[..., :3, 3] @ self._C.T + self._floor
        flat = ours.reshape(frames, 4 * self.num_bones, 3).permute(1, 0, 2).reshape(4 * self.num_bones, 3 * frames)
        skinned = (self._skinning @ flat).reshape(-1, frames, 3)  # (V,T,3)
        return BodyPose(
            vertices=skinned.permute(1, 0, 2).contiguous(), joints=joints, triangles=self.triangles, vertex_major=skinned
        )

    def pose_joints(self, rotations, root_translation=None) -> torch.Tensor:
        """Joint (bone-head) positions only, (T,B,3) metres: forward kinematics without skinning.

        Same arguments and errors as :meth:`pose`; equals ``pose(...).joints``.
        """
        return self.forward_kinematics(rotations, root_translation)[1]

    def forward_kinematics(self, rotations, root_translation=None) -> tuple[torch.Tensor, torch.Tensor]:
        """Checked inputs → anny's FK: bone transforms (T,B,4,4) in anny's frame, joints (T,B,3)
        metres in ours — :meth:`pose` without the skinning (batch many frames here, skin each
        with :meth:`skinned`). Same arguments and errors as :meth:`pose`."""
        from anny.utils.kinematics import forward_kinematic

        rotations, translation = self._check_pose_inputs(rotations, root_translation)
        frames = rotations.shape[0]
        M = self._M
        delta = torch.zeros((frames, self.num_bones, 4, 4), dtype=torch.float32, device=self.device)
        delta[..., :3, :3] = M @ rotations @ M.T
        delta[..., 3, 3] = 1.0
        delta[:, 0, :3, 3] = translation @ M.T
        transforms, poses = forward_kinematic(
            self._chain, self._rest_bone_poses, delta, "local-ref", self._reference_orientations
        )
        return transforms, poses[..., :3, 3] @ self._C.T + self._floor

    def _check_pose_inputs(self, rotations, root_translation) -> tuple[torch.Tensor, torch.Tensor]:
        rotations = _as_tensor(rotations, "rotations", self.device)
        if rotations.ndim == 3:
            rotations = rotations[None]
        if rotations.ndim != 4 or rotations.shape[1:] != (self.num_bones, 3, 3):
            raise SplatwearError(
                f"pose: rotations must have shape (T, {self.num_bones}, 3, 3) or ({self.num_bones}, 3, 3), got {tuple(rotations.shape)}"
            )
        frames = rotations.shape[0]
        if not torch.isfinite(rotations).all():
            bad = (~torch.isfinite(rotations)).flatten(1).any(1).nonzero()[0].item()
            raise SplatwearError(f"pose: rotations contain NaN or infinite values (first in frame {bad})")
        gram = rotations.transpose(-1, -2) @ rotations - torch.eye(3, device=self.device)
        error = gram.abs().amax(dim=(-1, -2))
        det = torch.linalg.det(rotations)
        bad = (error > ROTATION_TOLERANCE) | (det <= 0)
        if bad.any():
            frame, bone = (int(i) for i in bad.nonzero()[0])
            raise SplatwearError(
                f"pose: rotations[{frame}, {bone}] ({self.bone_names[bone]}) is not a rotation matrix "
                f"(|RᵀR − I| = {float(error[frame, bone]):.3g}, det = {float(det[frame, bone]):.3g})"
            )
        if root_translation is None:
            translation = torch.zeros((frames, 3), dtype=torch.float32, device=self.device)
        else:
            translation = _as_tensor(root_translation, "root_translation", self.device)
            if translation.ndim == 1:
                translation = translation[None]
            if translation.shape != (frames, 3):
                raise SplatwearError(f"pose: root_translation must have shape ({frames}, 3) or (3,), got {tuple(translation.shape)}")
            if not torch.isfinite(translation).all():
                raise SplatwearError("pose: root_translation contains NaN or infinite values")
            largest = float(translation.abs().max())
            if largest > MAX_ROOT_TRANSLATION:
                raise SplatwearError(f"pose: root_translation of {largest:.3g} m exceeds {MAX_ROOT_TRANSLATION:g} m (wrong units?)")
        return rotations, translation

    # -- capsules -------------------------------------------------------------------------

    def capsule_fit(self, pose: BodyPose | None = None, frame: int = 0) -> dict[str, dict[str, float]]:
        """Capsule coverage per part (see :func:`splatwear.body.capsules.capsule_fit`) for one frame of ``pose`` (default rest)."""
        pose = pose if pose is not None else self._rest_pose
        return capsule_fit(
            self.capsules,
            pose.vertices[frame],
            pose.joints[frame],
            self.vertex_part,
            self.skin,
            self.config.capsule_cover_tolerance,
        )

    def __repr__(self) -> str:
        height = float(self.rest_vertices[:, 1].max())
        return f"Body({self.num_vertices} vertices, {self.num_triangles} triangles, {self.num_bones} bones, height {height:.3f} m, device {self.device})"


def _as_tensor(value, name: str, device) -> torch.Tensor:
    try:
        tensor = torch.as_tensor(value)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise SplatwearError(f"pose: {name} is not a numeric array ({exc})") from None
    if not (tensor.is_floating_point() or tensor.dtype in (torch.int32, torch.int64)):
        raise SplatwearError(f"pose: {name} must be a float array, got dtype {tensor.dtype}")
    return tensor.to(device=device, dtype=torch.float32)


def _face_masks(model) -> dict[str, np.ndarray]:
    """anny's shipped segmentation: label -> (F,) bool, by the colour of the segmentation image
    at each face's mean texture coordinate (nearest pixel)."""
    import yaml
    from anny.paths import get_anny_root_dir
    from PIL import Image

    folder = get_anny_root_dir() / "data" / "segmentation"
    image = np.asarray(Image.open(folder / "body_parts_segmentation.png").convert("RGB"))
    with open(folder / "body_parts_segmentation.yaml") as handle:
        colours = yaml.safe_load(handle)["colors"]
    uv = model.texture_coordinates[model.face_texture_coordinate_indices].mean(dim=1).cpu().numpy()
    height, width = image.shape[:2]
    u = np.clip(np.round(uv[:, 0] * width).astype(np.int64), 0, width - 1)
    v = np.clip(np.round((1.0 - uv[:, 1]) * height).astype(np.int64), 0, height - 1)
    face_colours = image[v, u]
    return {label: np.all(face_colours == np.asarray(colours[label]), axis=-1) for label in MASK_PARTS}


def _skinning_matrix(rest: np.ndarray, bone_indices: np.ndarray, bone_weights: np.ndarray, num_bones: int) -> torch.Tensor:
    """Sparse CSR (V, 4B): row i holds w_ib [x_i, 1] in columns 4b..4b+3, so that
    ``S @ stack_b([R_bᵀ; t_bᵀ])`` is the blended skinned position Σ_b w_ib (R_b x_i + t_b)."""
    count, influences = bone_indices.shape
    homogeneous = np.concatenate([rest, np.ones((count, 1))], axis=1)  # (V,4)
    rows = np.repeat(np.arange(count), influences * 4)
    cols = (bone_indices[:, :, None] * 4 + np.arange(4)).reshape(-1)
    vals = (bone_weights[:, :, None] * homogeneous[:, None, :]).reshape(-1)
    keep = np.repeat(bone_weights.reshape(-1) > 0, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch: "sparse CSR support is in beta", "invariant checks disabled"
        coo = torch.sparse_coo_tensor(
            torch.tensor(np.stack([rows[keep], cols[keep]])),
            torch.tensor(vals[keep], dtype=torch.float32),
            (count, 4 * num_bones),
        ).coalesce()
        return coo.to_sparse_csr()
