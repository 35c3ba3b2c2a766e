"""The garment asset: a directory ``NAME.garment/`` holding

- ``garment.json``  name, kind, format_version, units ("m"), up ("+y"), layer_hint
  (inner | middle | outer), counts, source (procedural | captured | imported), material hints for the
  cloth solver (stretch_compliance m/N, bend_compliance, mass_per_area kg/m², friction) and meta;
- ``mesh.ply``      the rest-pose simulation mesh, world space (metres, Y up);
- ``gaussians.ply`` the rest-pose Gaussians, world space, 3DGS layout (viewable on its own);
- ``binding.npz``   per Gaussian ``triangle`` (int64), ``anchor`` (int64 vertex index) and
  ``offset`` (float32 (N, 3), r = μ − X_anchor), paper §3.3.
- ``.splatwear-output.json`` the marker that splatwear made the folder (:mod:`splatwear.outputs`).

:func:`save_garment` writes into a temporary sibling directory and renames it into place, so a
crash never leaves a half-written asset, and it never replaces an existing directory unless
``overwrite=True`` (and then only one that is itself a garment asset: the rule of
:mod:`splatwear.outputs`).
:func:`validate_garment` checks what the online pipeline relies on and raises
:class:`~splatwear.errors.InputError` naming the asset and the problem.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from splatwear.config import GarmentConfig
from splatwear.core import triangle_areas
from splatwear.errors import InputError, SplatwearError
from splatwear.garment.binding import Binding
from splatwear.garment.geometry import triangle_angles, unique_edges
from splatwear.garment.kinds import held_by
from splatwear.outputs import check_output_folder, discard_temp, mark, replace_folder, temp_folder
from splatwear.splat import GaussianSet, read_ply, write_ply

__all__ = ["Garment", "load_garment", "save_garment", "validate_garment", "FORMAT_VERSION", "LAYER_HINTS", "MATERIAL_FIELDS"]

FORMAT_VERSION = 1
LAYER_HINTS = ("inner", "middle", "outer")
SOURCES = ("procedural", "captured", "imported")
MATERIAL_FIELDS = ("stretch_compliance", "bend_compliance", "mass_per_area", "friction")
SUFFIX = ".garment"


@dataclass
class Garment:
    """One garment in its rest pose (world space, metres).

    ``vertices`` (V, 3) float32, ``triangles`` (F, 3) int64 (outward winding),
    ``gaussians`` a :class:`~splatwear.splat.GaussianSet`, ``binding`` the
    :class:`~splatwear.garment.Binding` of those Gaussians to the triangles, ``material`` the
    solver hints (:data:`MATERIAL_FIELDS`), ``source`` "procedural" or "captured", ``meta``
    free-form JSON (pattern, looseness, mesh statistics, ...)."""

    name: str
    kind: str
    layer_hint: str
    vertices: torch.Tensor
    triangles: torch.Tensor
    gaussians: GaussianSet
    binding: Binding
    material: dict
    source: str = "procedural"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.vertices = torch.as_tensor(self.vertices).float()
        self.triangles = torch.as_tensor(self.triangles).long()

    @property
    def held_by(self) -> str:
        """How the body holds the garment, from its kind (:mod:`splatwear.garment.kinds`):
        "waist" (a bottom: the topmost boundary loop of its mesh, the waistband, is attached)
        or "shoulders" (a top, and any unknown or legacy kind: it hangs from them)."""
        return held_by(self.kind)

    def __repr__(self) -> str:
        return (
            f"Garment({self.name!r}, kind={self.kind!r}, layer_hint={self.layer_hint!r}, "
            f"V={len(self.vertices)}, F={len(self.triangles)}, gaussians={len(self.gaussians)})"
        )

    def describe(self) -> dict:
        """The ``garment.json`` content."""
        return {
            "name": self.name,
            "kind": self.kind,
            "format_version": FORMAT_VERSION,
            "units": "m",
            "up": "+y",
            "layer_hint": self.layer_hint,
            "source": self.source,
            "counts": {
                "vertices": int(len(self.vertices)),
                "triangles": int(len(self.triangles)),
                "gaussians": int(len(self.gaussians)),
                "sh_degree": int(self.gaussians.sh_degree),
            },
            "material": {k: float(v) for k, v in self.material.items()},
            "meta": self.meta,
        }


# --------------------------------------------------------------------------- save
def save_garment(garment: Garment, path: str | Path, overwrite: bool = False, extras: Callable[[Path], None] | None = None) -> Path:
    """Write ``garment`` as the directory ``path`` (``.garment`` is appended when missing),
    marked as a splatwear ``garment`` (:mod:`splatwear.outputs`).

    Writes everything into a temporary sibling first (``extras(tmp)`` may add files there) and
    renames it into place. An existing ``path`` raises :class:`SplatwearError` unless
    ``overwrite``; even then, a directory that is not a garment asset is never replaced.
    Returns the final path."""
    path = Path(path)
    if path.suffix != SUFFIX:
        path = path.with_name(path.name + SUFFIX)
    check_output_folder(path, "garment", overwrite)
    validate_garment(garment, source=f"garment {garment.name!r}")
    tmp = temp_folder(path)
    try:
        _write(garment, tmp)
        if extras is not None:
            extras(tmp)
        mark(tmp, "garment")
        replace_folder(tmp, path)
    finally:
        discard_temp(tmp)
    return path


def _write(garment: Garment, directory: Path) -> None:
    import trimesh

    mesh = trimesh.Trimesh(garment.vertices.detach().cpu().numpy().astype(np.float64), garment.triangles.detach().cpu().numpy(), process=False)
    mesh.export(directory / "mesh.ply", encoding="binary")
    write_ply(directory / "gaussians.ply", garment.gaussians.to("cpu"), comment=f"garment {garment.name} ({garment.kind})")
    b = garment.binding.to("cpu")
    np.savez(directory / "binding.npz", triangle=b.triangle.numpy(), anchor=b.anchor.numpy(), offset=b.offset.numpy())
    (directory / "garment.json").write_text(json.dumps(garment.describe(), indent=2) + "\n")


# --------------------------------------------------------------------------- load
def load_garment(path: str | Path, config: GarmentConfig | None = None, validate: bool = True) -> Garment:
    """Read a ``.garment`` directory (see the module docstring); validated unless told not to."""
    import trimesh

    path = Path(path)
    if not path.exists():
        raise InputError(path, "garment asset does not exist")
    if not path.is_dir():
        raise InputError(path, "a garment asset is a directory NAME.garment/ (garment.json, mesh.ply, gaussians.ply, binding.npz)")
    for name in ("garment.json", "mesh.ply", "gaussians.ply", "binding.npz"):
        if not (path / name).is_file():
            raise InputError(path, f"missing {name}")
    try:
        info = json.loads((path / "garment.json").read_text())
    except json.JSONDecodeError as exc:
        raise InputError(path / "garment.json", f"not valid JSON: {exc}") from None
    if not isinstance(info, dict):
        raise InputError(path / "garment.json", "must be a JSON object")
    for key in ("name", "kind", "format_version", "layer_hint", "material"):
        if key not in info:
            raise InputError(path / "garment.json", f"missing field {key!r}")
    if info["format_version"] != FORMAT_VERSION:
        raise InputError(path / "garment.json", f"format_version {info['format_version']!r} is not supported (this splatwear reads {FORMAT_VERSION})")
    if info.get("units", "m") != "m":
        raise InputError(path / "garment.json", f"units must be 'm', got {info.get('units')!r}")
    try:
        mesh = trimesh.load(path / "mesh.ply", process=False, force="mesh")
    except Exception as exc:  # noqa: BLE001 - any parse failure is the file's fault
        raise InputError(path / "mesh.ply", f"cannot read the mesh: {exc}") from None
    vertices = np.asarray(mesh.vertices)
    faces = np.asarray(mesh.faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise InputError(path / "mesh.ply", f"must hold a triangle mesh, got faces of shape {faces.shape}")
    gaussians = read_ply(path / "gaussians.ply")
    try:
        with np.load(path / "binding.npz") as data:
            missing = [k for k in ("triangle", "anchor", "offset") if k not in data]
            if missing:
                raise InputError(path / "binding.npz", f"missing array(s) {', '.join(missing)}")
            binding = Binding(torch.from_numpy(data["triangle"]), torch.from_numpy(data["anchor"]), torch.from_numpy(data["offset"]))
    except SplatwearError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(path / "binding.npz", str(exc)) from None
    except (ValueError, OSError) as exc:
        raise InputError(path / "binding.npz", f"cannot read: {exc}") from None
    counts = info.get("counts", {})
    for key, actual in (("vertices", len(vertices)), ("triangles", len(faces)), ("gaussians", len(gaussians))):
        if key in counts and counts[key] != actual:
            raise InputError(path, f"garment.json says {counts[key]} {key}, the files hold {actual}")
    garment = Garment(
        name=str(info["name"]),
        kind=str(info["kind"]),
        layer_hint=str(info["layer_hint"]),
        vertices=torch.from_numpy(vertices.astype(np.float32)),
        triangles=torch.from_numpy(faces.astype(np.int64)),
        gaussians=gaussians,
        binding=binding,
        material=dict(info["material"]),
        source=str(info.get("source", "procedural")),
        meta=dict(info.get("meta", {})),
    )
    if validate:
        validate_garment(garment, config, source=path)
    return garment


# --------------------------------------------------------------------------- validate
def validate_garment(garment: Garment, config: GarmentConfig | None = None, source: str | Path | None = None) -> None:
    """Raise :class:`InputError` (naming ``source``, default the garment's name) when the asset
    cannot be simulated and skinned:

    - ``layer_hint``/``source``/material values unknown, missing or not positive;
    - vertices not finite; triangle indices out of range or repeated within a triangle;
    - degenerate triangles (an angle below ``min_triangle_angle_deg``), isolated vertices,
      non-manifold edges (shared by more than two triangles), inconsistent winding;
    - binding length ≠ number of Gaussians, triangle/anchor indices out of range, anchors not
      a corner of their triangle, offsets that do not reproduce the Gaussian means, or a
      Gaussian farther than ``max_binding_distance`` from its triangle.
    """
    config = config or GarmentConfig()
    where = source if source is not None else f"garment {garment.name!r}"

    def fail(problem: str):
        raise InputError(where, problem)

    _check_metadata(garment, fail)
    v = garment.vertices.detach().cpu().double().numpy()
    f = garment.triangles.detach().cpu().numpy()
    _check_mesh(v, f, config, fail)
    _check_binding(garment, len(v), config, fail)


def _check_metadata(garment: Garment, fail) -> None:
    """layer_hint, source and material values (``fail(problem)`` raises)."""
    if garment.layer_hint not in LAYER_HINTS:
        fail(f"layer_hint {garment.layer_hint!r} is not one of {', '.join(LAYER_HINTS)}")
    if garment.source not in SOURCES:
        fail(f"source {garment.source!r} is not one of {', '.join(SOURCES)}")
    for key in MATERIAL_FIELDS:
        value = garment.material.get(key)
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0 or (key == "mass_per_area" and value == 0):
            fail(f"material.{key} must be a non-negative number (mass_per_area > 0), got {value!r}")


def _check_mesh(v: np.ndarray, f: np.ndarray, config: GarmentConfig, fail) -> None:
    """Shapes, finite values, index range, degenerate triangles, isolated vertices, manifold edges, winding."""
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        fail(f"mesh vertices must be (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        fail(f"mesh triangles must be (F, 3), got {f.shape}")
    if not np.isfinite(v).all():
        fail(f"mesh has {int((~np.isfinite(v)).any(axis=1).sum())} vertices with NaN/Inf coordinates")
    if f.min() < 0 or f.max() >= len(v):
        fail(f"mesh triangle indices span [{f.min()}, {f.max()}] but there are {len(v)} vertices")
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if repeated.any():
        fail(f"mesh has {int(repeated.sum())} triangles that repeat a vertex (first: triangle {int(np.flatnonzero(repeated)[0])})")
    angles = triangle_angles(v, f).min(axis=1)
    areas = triangle_areas(v, f)
    degenerate = (angles < config.min_triangle_angle_deg) | (areas <= 0)
    if degenerate.any():
        i = int(np.flatnonzero(degenerate)[0])
        fail(f"mesh has {int(degenerate.sum())} degenerate triangles (angle < {config.min_triangle_angle_deg}°; first: triangle {i}, min angle {angles[i]:.3g}°)")
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        fail(f"mesh has {int((~used).sum())} isolated vertices (first: vertex {int(np.flatnonzero(~used)[0])})")
    edges, _, count = unique_edges(f)
    if (count > 2).any():
        e = edges[np.flatnonzero(count > 2)[0]]
        fail(f"mesh has {int((count > 2).sum())} non-manifold edges shared by 3+ triangles (first: vertices {int(e[0])}–{int(e[1])})")
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    _, directed_count = np.unique(directed, axis=0, return_counts=True)
    if (directed_count > 1).any():
        fail(f"mesh winding is inconsistent: {int((directed_count > 1).sum())} edges are traversed the same way by two triangles")


def _check_binding(garment: Garment, num_vertices: int, config: GarmentConfig, fail) -> None:
    """The binding covers every Gaussian, reproduces the means and keeps them near their triangles."""
    b = garment.binding.to("cpu")
    n = len(garment.gaussians)
    if len(b) != n:
        fail(f"binding has {len(b)} entries for {n} Gaussians")
    if n == 0:
        fail("the garment has no Gaussians")
    try:
        b.check(num_vertices, garment.triangles.cpu())
    except SplatwearError as exc:
        fail(str(exc))
    means = garment.gaussians.means.detach().cpu()
    if not torch.isfinite(means).all():
        fail("Gaussian means contain NaN/Inf")
    mismatch = torch.linalg.norm(b.rest_means(garment.vertices.cpu()) - means, dim=1)
    if float(mismatch.max()) > 1e-4:
        fail(f"binding offsets do not reproduce {int((mismatch > 1e-4).sum())} Gaussian means (max error {float(mismatch.max()):.3g} m)")
    distance = b.distances(garment.vertices.cpu(), garment.triangles.cpu(), means)
    far = distance > config.max_binding_distance
    if bool(far.any()):
        fail(
            f"{int(far.sum())} Gaussians lie farther than max_binding_distance = {config.max_binding_distance} m from their triangle "
            f"(max {float(distance.max()):.3g} m, first: Gaussian {int(torch.nonzero(far)[0, 0])})"
        )
