"""Collision capsules between skeleton joints, with radii fitted to the rest-pose skin.

A capsule ``c`` runs along the segment between joints ``joint_a[c]`` and ``joint_b[c]``, each end
shifted sideways by a small fitted offset, and tapers linearly from ``radius_a[c]`` to
``radius_b[c]``. The offsets live in a frame built from joint positions only, so
:meth:`Capsules.endpoints` is a function of the posed joints and moves with the skeleton:

    e1 = unit(J[b] − J[a])                      (along the capsule)
    e2 = unit(l − (l·e1) e1),  l = J[lateral_to] − J[lateral_from]   (sideways, e.g. hip to hip)
    e3 = e1 × e2
    end_a = J[a] + offset[c,0,0] e2 + offset[c,0,1] e3,   end_b likewise with offset[c,1]

Its signed distance (the definition every consumer uses) is

    t(p)  = clamp(((p − end_a)·(end_b − end_a)) / |end_b − end_a|², 0, 1)
    sd(p) = |p − (end_a + t (end_b − end_a))| − ((1 − t) r_a + t r_b)     (metres, < 0 inside)

Fitting (:func:`fit_capsules`), capsule by capsule in :data:`CAPSULE_SPECS` order: for given
offsets, the radii are the pair on the boundary of ``{(r_a, r_b) ≥ 0 : (1 − t_i) r_a + t_i r_b ≤ d_i
for every skin vertex i}`` (so the capsule contains no skin vertex: it stays inside the skin) that
covers the most vertices of its part within the tolerance (sd ≤ tol), counting vertices already
covered by the part's other capsules as covered; the offsets are found by coordinate descent on
that coverage (steps 2 cm, 1 cm, 5 mm, 2.5 mm). A greedy pass in spec order is followed by a
refinement pass that refits each capsule against all the others. Radii finally lose 10 µm so that
float32 rounding never puts a binding vertex inside. :func:`capsule_fit` measures the result.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from splatwear.body.parts import PART_NAMES, part_index
from splatwear.paths import cache_dir

__all__ = ["Capsules", "CAPSULE_SPECS", "fit_capsules", "cached_fit_capsules", "capsule_signed_distance", "capsule_fit"]


# (name, joint a, joint b, lateral from, lateral to, body part, kind). Kinds: "side" — a left
# capsule, mirrored to the right one (``_l``/``.L`` → ``_r``/``.R``); "sagittal" — a central
# capsule along the body, shifted only forward/back; "across" — a central capsule from right to
# left, both ends shifted alike, one radius.
_HIPS = ("upperleg01.R", "upperleg01.L")
_SHOULDERS = ("shoulder01.R", "shoulder01.L")
_CHEST_UP = ("spine03", "spine01")
_HAND_ACROSS = ("finger5-1.L", "finger2-1.L")  # across the knuckles: ~the wrist's flexion axis
_FOREARM = ("lowerarm01.L", "wrist.L")  # the elbow bends in a plane: stable off the upper-arm axis
_FOOT = ("foot.L", "toe3-1.L")  # forward: turns with the leg, stable off the shin axis
CAPSULE_SPECS: tuple[tuple[str, str, str, str, str, str, str], ...] = (
    ("spine_lower", "spine05", "spine04", *_HIPS, "torso", "sagittal"),
    ("spine_belly", "spine04", "spine03", *_HIPS, "torso", "sagittal"),
    ("spine_waist", "spine03", "spine02", *_HIPS, "torso", "sagittal"),
    ("spine_chest", "spine02", "spine01", *_SHOULDERS, "torso", "sagittal"),
    ("spine_upper", "spine01", "neck01", *_SHOULDERS, "torso", "sagittal"),
    ("side_l", "upperleg01.L", "shoulder01.L", *_HIPS, "torso", "side"),
    ("chest", "shoulder01.R", "shoulder01.L", *_CHEST_UP, "torso", "across"),
    ("flank_l", "pelvis.L", "shoulder01.L", *_HIPS, "torso", "side"),
    ("breast_l", "clavicle.L", "upperleg01.L", *_SHOULDERS, "torso", "side"),
    ("back_l", "spine04", "shoulder01.L", *_HIPS, "torso", "side"),
    ("belly_l", "pelvis.L", "clavicle.L", *_HIPS, "torso", "side"),
    ("bust_l", "upperarm01.L", "spine02", *_SHOULDERS, "torso", "side"),
    ("scapula_l", "spine02", "shoulder01.L", *_SHOULDERS, "torso", "side"),
    ("buttock_l", "upperleg01.L", "spine04", *_HIPS, "torso", "side"),
    ("neck", "neck01", "head", "clavicle.R", "clavicle.L", "neck", "sagittal"),
    ("neck_l", "clavicle.L", "neck03", *_SHOULDERS, "neck", "side"),
    ("upperarm_l", "upperarm01.L", "lowerarm01.L", *_FOREARM, "upperarm_l", "side"),
    ("upperarm_low_l", "upperarm02.L", "lowerarm01.L", *_FOREARM, "upperarm_l", "side"),
    ("deltoid_l", "shoulder01.L", "upperarm02.L", *_SHOULDERS, "upperarm_l", "side"),
    ("upperarm_top_l", "upperarm01.L", "upperarm02.L", *_FOREARM, "upperarm_l", "side"),
    ("forearm_l", "lowerarm01.L", "wrist.L", *_HAND_ACROSS, "forearm_l", "side"),
    ("thigh_l", "upperleg01.L", "lowerleg01.L", *_HIPS, "thigh_l", "side"),
    ("thigh_low_l", "upperleg02.L", "lowerleg01.L", *_HIPS, "thigh_l", "side"),
    ("thigh_top_l", "upperleg01.L", "upperleg02.L", *_HIPS, "thigh_l", "side"),
    ("shin_l", "lowerleg01.L", "foot.L", *_FOOT, "shin_l", "side"),
    ("calf_l", "lowerleg01.L", "lowerleg02.L", *_FOOT, "shin_l", "side"),
    ("shin_back_l", "lowerleg01.L", "foot.L", *_FOOT, "shin_l", "side"),
)

_OFFSET_STEPS = (0.02, 0.01, 0.005, 0.0025)  # m, coordinate-descent steps
_RADIUS_CANDIDATES = 64  # r_a samples along the feasible boundary
_REGION = 0.35  # m: only skin vertices this close to the joint segment can bind or be covered
_PASSES = 2  # greedy pass + refinement passes
_SAFETY = 1e-5  # m taken off the fitted radii, so float32 rounding never puts a binding vertex inside


@dataclass
class Capsules:
    """Tapered capsules as plain tensors (C capsules); positions come from :meth:`endpoints`.

    joint_a, joint_b, lateral_from, lateral_to: (C,) int64 joint indices; offsets: (C,2,2)
    float32 metres (end, [e2, e3]); radius_a, radius_b: (C,) float32 metres; part: (C,) int64
    index into PART_NAMES of the part each capsule stands for; names: C names.
    """

    joint_a: torch.Tensor
    joint_b: torch.Tensor
    lateral_from: torch.Tensor
    lateral_to: torch.Tensor
    offsets: torch.Tensor
    radius_a: torch.Tensor
    radius_b: torch.Tensor
    part: torch.Tensor
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.names)

    def endpoints(self, joints: torch.Tensor) -> torch.Tensor:
        """Capsule end points for joint positions ``joints`` (…,B,3) → (…,C,2,3) (module docstring)."""
        return _endpoints(joints, self.joint_a, self.joint_b, self.lateral_from, self.lateral_to, self.offsets)

    def signed_distance(self, points: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
        """Signed distance (N,C) in metres of points (N,3) to every capsule, for joints (B,3)."""
        return capsule_signed_distance(points, self.endpoints(joints), self.radius_a, self.radius_b)

    def to(self, device) -> "Capsules":
        moved = {name: getattr(self, name).to(device) for name in _TENSOR_FIELDS}
        return Capsules(**moved, names=self.names)


_TENSOR_FIELDS = ("joint_a", "joint_b", "lateral_from", "lateral_to", "offsets", "radius_a", "radius_b", "part")


def _endpoints(joints, joint_a, joint_b, lateral_from, lateral_to, offsets):
    a = joints[..., joint_a, :]
    b = joints[..., joint_b, :]
    e1 = torch.nn.functional.normalize(b - a, dim=-1)
    lateral = joints[..., lateral_to, :] - joints[..., lateral_from, :]
    e2 = torch.nn.functional.normalize(lateral - (lateral * e1).sum(-1, keepdim=True) * e1, dim=-1)
    e3 = torch.linalg.cross(e1, e2, dim=-1)
    shift = offsets[..., 0, None] * e2[..., None, :] + offsets[..., 1, None] * e3[..., None, :]  # (…,C,2,3)
    return torch.stack((a, b), dim=-2) + shift


def capsule_signed_distance(points: torch.Tensor, ends: torch.Tensor, radius_a: torch.Tensor, radius_b: torch.Tensor) -> torch.Tensor:
    """Signed distance (N,C) in metres of points (N,3) to capsules with ends (C,2,3) (module docstring)."""
    a = ends[:, 0]
    axis = ends[:, 1] - a  # (C,3)
    rel = points[:, None, :] - a[None]  # (N,C,3)
    length2 = (axis * axis).sum(-1).clamp_min(1e-12)
    t = ((rel * axis[None]).sum(-1) / length2).clamp(0.0, 1.0)  # (N,C)
    dist = (rel - t[..., None] * axis[None]).norm(dim=-1)
    return dist - ((1.0 - t) * radius_a + t * radius_b)


def _segment_params(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clamped segment parameter t (N,) and distance d (N,) of points (N,3) to segment a-b."""
    axis = b - a
    t = np.clip((points - a) @ axis / max(float(axis @ axis), 1e-12), 0.0, 1.0)
    dist = np.linalg.norm(points - (a + t[:, None] * axis), axis=1)
    return t, dist


def _best_radii(t, d, own, covered_before, tolerance, equal=False):
    """Radii on the feasible boundary covering the most ``own`` vertices; returns (count, r_a, r_b).

    ``equal``: one radius for both ends (r ≤ min d).
    """
    if equal:
        r_a = np.linspace(0.0, float(d.min()), _RADIUS_CANDIDATES)
        r_b = r_a
    else:
        # r_a from 0 to its largest feasible value (r_b = 0); r_b the largest feasible for each.
        room_a = float(np.min(d[t < 1.0] / (1.0 - t[t < 1.0]), initial=np.inf))
        room_b = float(np.min(d[t > 0.0] / t[t > 0.0], initial=np.inf))
        r_a = np.linspace(0.0, room_a, _RADIUS_CANDIDATES)  # (R,)
        # Only vertices closer than the largest radius possible can bind.
        binding = (t > 1e-6) & (d <= max(room_a, room_b) + 1e-9)
        if binding.any():
            tb, db = t[binding], d[binding]
            r_b = np.maximum(((db[None] - (1.0 - tb)[None] * r_a[:, None]) / tb[None]).min(axis=1), 0.0)
        else:
            r_b = np.full_like(r_a, room_b if np.isfinite(room_b) else room_a)
    radius = (1.0 - t[own])[None] * r_a[:, None] + t[own][None] * r_b[:, None]  # (R, N_own)
    hits = ((d[own][None] - radius) <= tolerance) | covered_before[None]
    count = hits.sum(axis=1) + 1e-6 * (r_a + r_b)  # ties: the larger capsule
    best = int(count.argmax())
    return float(count[best]), float(r_a[best]), float(r_b[best])


def _mirror_name(name: str) -> str:
    """``x.L`` ↔ ``x.R``, ``x_l`` ↔ ``x_r``; central names unchanged."""
    for left, right in ((".L", ".R"), ("_l", "_r"), (".R", ".L"), ("_r", "_l")):
        if name.endswith(left):
            return name[: -len(left)] + right
    return name


def _offsets(kind: str, params: np.ndarray) -> np.ndarray:
    """(2,2) end offsets from the free parameters of a capsule kind (see CAPSULE_SPECS)."""
    if kind == "side":
        return params.reshape(2, 2)
    if kind == "sagittal":  # no sideways shift: stays in the mirror plane
        return np.array([[0.0, params[0]], [0.0, params[1]]])
    return np.stack([params, params])  # "across": both ends shifted alike


def _member_sd(job, ends: np.ndarray, r_a: float, r_b: float) -> np.ndarray:
    """Signed distance of ``job``'s part's skin vertices to one capsule (float64)."""
    t, d = _segment_params(job["member_points"], ends[0], ends[1])
    return d - ((1.0 - t) * r_a + t * r_b)


def fit_capsules(
    rest_vertices: np.ndarray,
    rest_joints: np.ndarray,
    vertex_part: np.ndarray,
    skin: np.ndarray,
    bone_names: list[str],
    tolerance: float,
    specs=CAPSULE_SPECS,
    passes: int = _PASSES,
) -> Capsules:
    """Fit offsets and radii of ``specs`` to the rest pose (module docstring), on the CPU.

    Pass 1 is greedy in ``specs`` order; each later pass refits every capsule, starting from its
    current offsets, against the coverage of all the other capsules of its part. Each "side"
    capsule is fitted on the left and mirrored (x → −x) to the right, so the capsules are exactly
    left/right symmetric for a symmetric body.

    Args:
        rest_vertices: (V,3) rest-pose vertices (m); rest_joints: (B,3);
        vertex_part: (V,) part indices; skin: (V,) bool, the vertices capsules must stay outside
        of (inner cavities excluded); tolerance: cover tolerance (m); passes: ≥ 1.
    """
    index = {name: i for i, name in enumerate(bone_names)}
    joints_t = torch.tensor(rest_joints, dtype=torch.float64)
    jobs = [_fit_job(spec, index, rest_vertices, rest_joints, vertex_part, skin) for spec in specs]
    for _ in range(max(1, passes)):
        for job in jobs:
            _refit(job, jobs, joints_t, tolerance)
    return _assemble(jobs, joints_t, rest_vertices[skin])


def _fit_job(spec, index: dict, rest_vertices, rest_joints, vertex_part, skin) -> dict:
    """One fitted (left or central) capsule's search data and current result."""
    name, bone_a, bone_b, lat_from, lat_to, part_name, kind = spec
    part = part_index(part_name)
    bones = tuple(index[b] for b in (bone_a, bone_b, lat_from, lat_to))
    _, d0 = _segment_params(rest_vertices, rest_joints[bones[0]], rest_joints[bones[1]])
    region = skin & (d0 < _REGION)
    member = skin & (vertex_part == part)  # the part's skin vertices
    return dict(
        name=name, kind=kind, part=part, part_name=part_name,
        bones=bones, mirror_bones=tuple(index[_mirror_name(b)] for b in (bone_a, bone_b, lat_from, lat_to)),
        idx=tuple(torch.tensor([i]) for i in bones),
        points=rest_vertices[region], own=vertex_part[region] == part,
        own_in_member=region[member],  # which of the part's skin vertices the region holds
        member_points=rest_vertices[member],
        params=np.zeros(4 if kind == "side" else 2), radii=None, sd=None,
    )  # fmt: skip


def _covered_by_others(job: dict, jobs: list[dict], tolerance: float) -> np.ndarray:
    """Over ``job``'s part's skin vertices: covered by another already-fitted capsule of the part."""
    others = [o["sd"] for o in jobs if o is not job and o["part"] == job["part"] and o["sd"] is not None]
    if not others:
        return np.zeros(len(job["member_points"]), dtype=bool)
    return np.min(others, axis=0) <= tolerance


def _ends_of(job: dict, joints_t: torch.Tensor, params: np.ndarray) -> np.ndarray:
    return _endpoints(joints_t, *job["idx"], torch.tensor(_offsets(job["kind"], params)[None])).numpy()[0]


def _refit(job: dict, jobs: list[dict], joints_t: torch.Tensor, tolerance: float) -> None:
    """Coordinate search of ``job``'s offsets (coarse to fine steps) for the best radii, given the
    coverage of the other capsules of its part; updates the job in place."""
    covered_before = _covered_by_others(job, jobs, tolerance)[job["own_in_member"]]

    def evaluate(params: np.ndarray):
        ends = _ends_of(job, joints_t, params)
        t, d = _segment_params(job["points"], ends[0], ends[1])
        return _best_radii(t, d, job["own"], covered_before, tolerance, equal=job["kind"] == "across")

    params = job["params"]
    best = evaluate(params)
    for step in _OFFSET_STEPS:
        improved = True
        while improved:
            improved = False
            for k in range(len(params)):
                for sign in (1.0, -1.0):
                    trial = params.copy()
                    trial[k] += sign * step
                    result = evaluate(trial)
                    if result[0] > best[0]:
                        params, best, improved = trial, result, True
    job["params"], job["radii"] = params, best[1:]
    job["sd"] = sd = _member_sd(job, _ends_of(job, joints_t, params), *best[1:])
    if job["kind"] == "side" and part_index(_mirror_name(job["part_name"])) == job["part"]:
        # A central part (torso, neck): the mirrored right capsule covers it too.
        mirror = _endpoints(
            joints_t, *(torch.tensor([i]) for i in job["mirror_bones"]),
            torch.tensor((_offsets("side", params) * np.array([1.0, -1.0]))[None]),
        ).numpy()[0]  # fmt: skip
        job["sd"] = np.minimum(sd, _member_sd(job, mirror, *best[1:]))


def _assemble(jobs: list[dict], joints_t: torch.Tensor, skin_points: np.ndarray) -> Capsules:
    """The fitted capsules, each side capsule with its mirrored right copy, radii less the safety margin."""
    rows: dict[str, list] = {name: [] for name in _TENSOR_FIELDS}
    names = []
    for job in jobs:
        offset = _offsets(job["kind"], job["params"])
        r_a, r_b = (max(r - _SAFETY, 0.0) for r in job["radii"])
        ends = _ends_of(job, joints_t, job["params"])
        t, d = _segment_params(skin_points, ends[0], ends[1])
        if ((1.0 - t) * r_a + t * r_b > d + 1e-9).any():  # a vertex outside the search region binds
            raise RuntimeError(f"capsule {job['name']}: fitted radii reach past the {_REGION} m search region")
        copies = [(job["name"], job["bones"], offset, job["part"])]
        if job["kind"] == "side":  # e3 changes sign under the mirror
            copies.append((_mirror_name(job["name"]), job["mirror_bones"], offset * np.array([1.0, -1.0]), part_index(_mirror_name(job["part_name"]))))
        for name, bones, shift, part in copies:
            for field, value in zip(_TENSOR_FIELDS, (*bones, shift, r_a, r_b, part)):
                rows[field].append(value)
            names.append(name)
    ints = {f: torch.tensor(rows[f], dtype=torch.int64) for f in ("joint_a", "joint_b", "lateral_from", "lateral_to", "part")}
    floats = {f: torch.tensor(np.array(rows[f]), dtype=torch.float32) for f in ("offsets", "radius_a", "radius_b")}
    return Capsules(**ints, **floats, names=tuple(names))


def cached_fit_capsules(
    rest_vertices: np.ndarray,
    rest_joints: np.ndarray,
    vertex_part: np.ndarray,
    skin: np.ndarray,
    bone_names: list[str],
    tolerance: float,
) -> Capsules:
    """:func:`fit_capsules` for :data:`CAPSULE_SPECS`, memoised on disk under
    ``$SPLATWEAR_CACHE/body/`` (the fit takes seconds). The key hashes every input and this
    module's source, so a different shape, tolerance or fitting code is fitted afresh."""
    digest = hashlib.sha256(Path(__file__).read_bytes())
    for array in (rest_vertices, rest_joints, vertex_part, skin):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(repr((list(bone_names), float(tolerance))).encode())
    path = cache_dir() / "body" / f"capsules-{digest.hexdigest()[:24]}.npz"
    if path.is_file():
        try:
            with np.load(path) as data:
                tensors = {name: torch.from_numpy(data[name]) for name in _TENSOR_FIELDS}
                return Capsules(**tensors, names=tuple(str(n) for n in data["names"]))
        except (OSError, KeyError, ValueError):
            path.unlink(missing_ok=True)  # a broken cache entry: fit again
    capsules = fit_capsules(rest_vertices, rest_joints, vertex_part, skin, bone_names, tolerance)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as handle:
        np.savez(handle, names=np.array(capsules.names), **{n: getattr(capsules, n).numpy() for n in _TENSOR_FIELDS})
    os.replace(handle.name, path)  # atomic: concurrent processes never read a partial file
    return capsules


def capsule_fit(
    capsules: Capsules,
    vertices: torch.Tensor,
    joints: torch.Tensor,
    vertex_part: torch.Tensor,
    skin: torch.Tensor,
    tolerance: float,
) -> dict[str, dict[str, float]]:
    """How well capsules cover the skin of the parts they stand for.

    For every part that has capsules: ``covered`` = fraction of its skin vertices within
    ``tolerance`` metres of the surface of one of that part's capsules (sd ≤ tolerance),
    ``covered_any`` = the same against all capsules, ``inside`` = fraction of its skin vertices
    outside every capsule (sd ≥ −1 µm), ``median_gap`` = median sd to its own capsules (m).
    """
    sd = capsules.signed_distance(vertices[skin], joints)  # (N,C)
    parts = vertex_part[skin]
    report: dict[str, dict[str, float]] = {}
    for part in sorted(set(capsules.part.tolist())):
        rows = parts == part
        own = sd[rows][:, capsules.part == part].min(dim=1).values
        nearest = sd[rows].min(dim=1).values
        report[PART_NAMES[part]] = {
            "vertices": int(rows.sum()),
            "covered": float((own <= tolerance).float().mean()),
            "covered_any": float((nearest <= tolerance).float().mean()),
            "inside": float((nearest >= -1e-6).float().mean()),
            "median_gap": float(own.median()),
        }
    return report
