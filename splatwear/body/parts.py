"""Body part labels per vertex and per triangle.

The rule (docs/body.md):

1. anny's shipped face segmentation gives head, hand.L/R and foot.L/R triangles (plus the eye,
   mouth and tongue cavities, which belong to the head). Those triangles take that part.
2. Every other triangle takes the part of its *dominant skinning bone*: the bone with the
   largest skinning weight summed over the triangle's three vertices, mapped to a part by
   :data:`BONE_PARTS` (first matching prefix). Outside the masks the head, hand and foot bones
   fall back to the neighbouring part (neck, forearm, shin), so the masks alone define the
   head, hands and feet.
3. A vertex takes the most frequent part among its incident triangles (ties: the lower part
   index, which keeps the labelling left/right symmetric).

Bone names ending ``.L`` are the avatar's left, +X in our world, hence ``_l``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PART_NAMES", "part_index", "bone_parts", "label_parts", "mirror_part", "SKIN_EXCLUDED_LABELS"]

PART_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "upperarm_l",
    "upperarm_r",
    "forearm_l",
    "forearm_r",
    "hand_l",
    "hand_r",
    "thigh_l",
    "thigh_r",
    "shin_l",
    "shin_r",
    "foot_l",
    "foot_r",
)

# (bone-name prefix, part without side suffix); first match wins, side from the ".L"/".R" suffix.
BONE_PARTS: tuple[tuple[str, str], ...] = (
    ("root", "torso"),
    ("pelvis", "torso"),
    ("spine", "torso"),
    ("clavicle", "torso"),
    ("shoulder", "upperarm"),
    ("upperarm", "upperarm"),
    ("lowerarm", "forearm"),
    ("wrist", "hand"),
    ("metacarpal", "hand"),
    ("finger", "hand"),
    ("upperleg", "thigh"),
    ("lowerleg", "shin"),
    ("foot", "foot"),
    ("toe", "foot"),
    ("neck", "neck"),
    ("head", "head"),
    ("eye", "head"),
)

# Outside anny's masks, a triangle dominated by a head/hand/foot bone belongs to this part.
_UNMASKED_FALLBACK = {"head": "neck", "hand": "forearm", "foot": "shin"}

# anny segmentation label -> part (None: decided by the dominant bone).
MASK_PARTS: dict[str, str] = {
    "head": "head",
    "eye_back.L": "head",
    "eye_front.L": "head",
    "eye_back.R": "head",
    "eye_front.R": "head",
    "eye_cavity.L": "head",
    "eye_cavity.R": "head",
    "mouth_cavity": "head",
    "tongue": "head",
    "hand.L": "hand_l",
    "hand.R": "hand_r",
    "foot.L": "foot_l",
    "foot.R": "foot_r",
}

# Inner surfaces (eyeballs' backs, eye and mouth cavities, tongue): not skin, so capsules need
# not stay outside them.
SKIN_EXCLUDED_LABELS: tuple[str, ...] = ("eye_back.L", "eye_back.R", "eye_cavity.L", "eye_cavity.R", "mouth_cavity", "tongue")


def part_index(name: str) -> int:
    """Index of ``name`` in :data:`PART_NAMES` (ValueError when unknown)."""
    return PART_NAMES.index(name)


def mirror_part(index: int) -> int:
    """The part on the other side (``upperarm_l`` ↔ ``upperarm_r``); central parts map to themselves."""
    name = PART_NAMES[index]
    if name.endswith("_l"):
        return part_index(name[:-2] + "_r")
    if name.endswith("_r"):
        return part_index(name[:-2] + "_l")
    return index


def _side(bone: str) -> str:
    if bone.endswith(".L"):
        return "_l"
    if bone.endswith(".R"):
        return "_r"
    return ""


def bone_parts(bone_names: list[str], masked: bool = True) -> np.ndarray:
    """Part index of each bone, (B,) int64.

    ``masked=False`` gives the part for triangles outside anny's head/hand/foot masks
    (head → neck, hand → forearm, foot → shin).
    """
    out = np.empty(len(bone_names), dtype=np.int64)
    for i, bone in enumerate(bone_names):
        for prefix, part in BONE_PARTS:
            if bone.startswith(prefix):
                break
        else:
            raise ValueError(f"bone {bone!r} has no body part (extend BONE_PARTS)")
        if not masked:
            part = _UNMASKED_FALLBACK.get(part, part)
        out[i] = part_index(part + (_side(bone) if part not in ("torso", "neck", "head") else ""))
    return out


def label_parts(
    triangles: np.ndarray,
    num_vertices: int,
    vertex_bone_indices: np.ndarray,
    vertex_bone_weights: np.ndarray,
    bone_names: list[str],
    face_masks: dict[str, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex and triangle part indices by the rule in the module docstring.

    Args:
        triangles: (F,3) int vertex indices.
        num_vertices: V.
        vertex_bone_indices, vertex_bone_weights: (V,K) skinning influences.
        bone_names: B names.
        face_masks: anny segmentation label -> (F,) bool (labels of :data:`MASK_PARTS`).
    Returns:
        vertex_part (V,) int64, triangle_part (F,) int64.
    """
    num_bones = len(bone_names)
    # Summed weight of each bone over each triangle's vertices: (F, B).
    vertex_weights = np.zeros((num_vertices, num_bones), dtype=np.float64)
    np.add.at(vertex_weights, (np.arange(num_vertices)[:, None], vertex_bone_indices), np.asarray(vertex_bone_weights, dtype=np.float64))
    tri_weights = vertex_weights[triangles].sum(axis=1)
    dominant = tri_weights.argmax(axis=1)
    triangle_part = bone_parts(bone_names, masked=False)[dominant]
    for label, part in MASK_PARTS.items():
        mask = face_masks.get(label)
        if mask is not None:
            triangle_part[mask] = part_index(part)
    # Vertex: most frequent incident triangle part, ties to the lower index.
    counts = np.zeros((num_vertices, len(PART_NAMES)), dtype=np.int64)
    np.add.at(counts, (triangles.reshape(-1), np.repeat(triangle_part, 3)), 1)
    if (counts.sum(axis=1) == 0).any():
        raise ValueError("some vertices belong to no triangle")
    vertex_part = counts.argmax(axis=1).astype(np.int64)
    return vertex_part, triangle_part.astype(np.int64)
