"""Reading garment meshes made elsewhere (CLO 3D / Marvelous Designer, pattern tools, the web,
scans): OBJ (+MTL, texture, vertex colours), glTF/GLB and PLY, through trimesh.

:func:`read_garment_mesh` returns a :class:`SourceMesh` in the file's own units and axes:
triangles, the UV of each triangle corner (kept per corner because seams split UVs),
per-vertex colours, the texture image and ``notes`` (what was left out, one line each), repaired
by :func:`~splatwear.garment.repair.repair_mesh` (welded, decimated when dense, degenerate
triangles dropped, non-manifold edges and bow-ties split, stray pieces and inner shells dropped,
small holes closed, winding made consistent), with the :class:`~splatwear.garment.repair.Repairs`.

Problems a user must fix raise :class:`~splatwear.errors.InputError` naming the file, one line:
a missing or unreadable file, an unknown format, more triangles than
``importer.max_source_triangles`` (counted in the file before it is read where the format
allows: OBJ face lines, the PLY header), a point cloud (no faces), an unknown ``--object``, a
mesh with nothing usable left after repair, a closed surface (no opening to put it on by). A
missing MTL or texture is noted (imported untextured); several objects are merged unless
``--object``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.config import ImportConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.garment.repair import Repairs, repair_mesh

__all__ = ["SourceMesh", "read_garment_mesh", "read_texture", "MESH_SUFFIXES", "UNIT_SCALES", "detect_units"]

MESH_SUFFIXES = (".obj", ".glb", ".gltf", ".ply")
UNIT_SCALES = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254}  # dm: MakeHuman's assets


def detect_units(vertices: np.ndarray, config: ImportConfig) -> str:
    """The unit of :data:`UNIT_SCALES` that brings the largest bounding-box extent closest (in
    log scale) to ``config.reference_extent``."""
    extent = float(np.ptp(vertices, axis=0).max())
    if extent <= 0:
        raise SplatwearError("the mesh has no extent (all vertices coincide)")
    return min(UNIT_SCALES, key=lambda u: abs(np.log(extent * UNIT_SCALES[u] / config.reference_extent)))


@dataclass
class SourceMesh:
    """A garment mesh as read, in the file's units and axes.

    ``vertices`` (V, 3) float64, ``triangles`` (F, 3) int64 (welded: shared positions are one
    vertex), ``corner_uv`` (F, 3, 2) float64 UV of each triangle corner (v up, as in OBJ/glTF
    after trimesh) or None, ``vertex_colours`` (V, 3) float64 in [0, 1] or None, ``texture``
    (H, W, 3) float64 in [0, 1] or None, ``texture_source`` where it came from, ``objects``
    the names of the objects merged, ``notes`` one line per omission, ``input_triangles`` the
    count as read (before repair)."""

    path: Path
    vertices: np.ndarray
    triangles: np.ndarray
    corner_uv: np.ndarray | None = None
    vertex_colours: np.ndarray | None = None
    texture: np.ndarray | None = None
    texture_source: str = ""
    objects: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    input_triangles: int = 0  # as read, before repair


def read_texture(path: str | Path) -> np.ndarray:
    """An image file as (H, W, 3) float64 RGB in [0, 1] (alpha dropped)."""
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "texture image does not exist")
    try:
        with Image.open(path) as image:
            return _image_array(image)
    except (UnidentifiedImageError, OSError) as exc:
        raise InputError(path, f"cannot read the texture image: {exc}") from None


def _image_array(image) -> np.ndarray:
    return np.asarray(image.convert("RGB"), dtype=np.float64) / 255.0


def _obj_references(path: Path) -> tuple[list[str], bool]:
    """(notes, has a texture) for an OBJ: notes name a missing MTL or a missing diffuse texture
    (trimesh then loads the mesh with a placeholder image, without saying so)."""
    notes, textured = [], False
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return notes, textured
    for name in re.findall(r"^\s*mtllib\s+(.+?)\s*$", text, flags=re.M):
        mtl = path.parent / name
        if not mtl.is_file():
            notes.append(f"{name} (named by the OBJ) is missing: imported without its material and texture")
            continue
        for image in re.findall(r"^\s*map_Kd\s+(?:-\S+\s+\S+\s+)*(.+?)\s*$", mtl.read_text(errors="replace"), flags=re.M):
            if (mtl.parent / image).is_file():
                textured = True
            else:
                notes.append(f"texture {image} (named by {name}) is missing: imported untextured")
    return notes, textured


def _load_scene(path: Path):
    import trimesh

    kwargs = {"split_objects": True} if path.suffix.lower() == ".obj" else {}
    try:
        return trimesh.load_scene(path, process=False, **kwargs)
    except Exception as exc:  # noqa: BLE001 - any parse failure is the file's fault
        raise InputError(path, f"cannot read the mesh: {type(exc).__name__}: {exc}") from None


def _visual_arrays(mesh) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(uv (V, 2), texture (H, W, 3), vertex colours (V, 3)) of a trimesh mesh, each or None."""
    visual = mesh.visual
    uv = texture = colours = None
    kind = getattr(visual, "kind", None)
    if kind == "texture":
        if getattr(visual, "uv", None) is not None and len(visual.uv) == len(mesh.vertices):
            uv = np.asarray(visual.uv, dtype=np.float64)
        material = getattr(visual, "material", None)
        image = getattr(material, "image", None) or getattr(material, "baseColorTexture", None)
        if image is not None:
            texture = _image_array(image)
            factor = getattr(material, "baseColorFactor", None)
            if factor is not None:
                texture = texture * (np.asarray(factor[:3], dtype=np.float64) / 255.0 if np.max(factor) > 1 else np.asarray(factor[:3]))
    elif kind == "vertex":  # trimesh reports "vertex" only when the file has per-vertex colours
        c = np.asarray(visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0
        if len(c) == len(mesh.vertices):
            colours = c
    return uv, texture, colours


def _file_face_count(path: Path) -> tuple[int, str] | None:
    """(count, "triangles" or "faces") from the file without parsing it into a mesh: an OBJ's face
    lines (an n-gon is n − 2 triangles), a PLY header's face element; None for other formats."""
    suffix = path.suffix.lower()
    if suffix == ".obj":
        triangles = 0
        with path.open("rb") as fh:
            for line in fh:
                if line.startswith((b"f ", b"f\t")):
                    triangles += len(line.split()) - 3
        return triangles, "triangles"
    if suffix == ".ply":
        with path.open("rb") as fh:
            for line in fh:
                words = line.split()
                if words[:2] == [b"element", b"face"] and len(words) == 3 and words[2].isdigit():
                    return int(words[2]), "faces"
                if words[:1] == [b"end_header"]:
                    break
    return None


def _check_size(path: Path, count: int, what: str, max_triangles: int) -> None:
    if count > max_triangles:
        raise InputError(
            path, f"has {count:,} {what}: garment import takes at most {max_triangles:,} triangles (importer.max_source_triangles); "
            f"decimate it to {max_triangles:,} or fewer first (e.g. Blender's Decimate modifier, ratio {max_triangles / count:.2g})"
        )  # fmt: skip


def read_garment_mesh(path: str | Path, object_name: str | None = None, texture: str | Path | None = None,
                      config: ImportConfig | None = None, units: str = "auto") -> tuple[SourceMesh, Repairs]:  # fmt: skip
    """Read and repair a garment mesh (see the module docstring); returns (the mesh, what
    :func:`~splatwear.garment.repair.repair_mesh` repaired).

    ``object_name`` picks one object of a file holding several (else all are merged, noted);
    ``texture`` overrides the texture image (the mesh must have UVs); ``config`` the import
    settings (``max_source_triangles``: a larger file is refused, before it is read where
    :func:`_file_face_count` can count it; the repair's tolerances); ``units`` the file's units
    (auto: :func:`detect_units`), which turn the repair's metric tolerances into file units."""
    config = config or ImportConfig()
    max_triangles = config.max_source_triangles
    path = Path(path)
    if not path.exists():
        raise InputError(path, "mesh file does not exist")
    if not path.is_file():
        raise InputError(path, "is not a file (expected a mesh: " + ", ".join(MESH_SUFFIXES) + ")")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(path, f"unsupported mesh format {path.suffix or '(no suffix)'!r} (supported: {', '.join(MESH_SUFFIXES)}; convert FBX to OBJ or GLB first)")
    is_obj = path.suffix.lower() == ".obj"
    notes, obj_textured = _obj_references(path) if is_obj else ([], False)
    counted = _file_face_count(path)
    if counted is not None:
        _check_size(path, *counted, max_triangles)
    scene = _load_scene(path)
    meshes = _scene_meshes(path, scene, object_name, notes)

    vertices, triangles, uvs, colours, images = [], [], [], [], []
    offset = 0
    for label, _, _, transform, mesh in meshes:
        v = np.asarray(mesh.vertices, dtype=np.float64) @ transform[:3, :3].T + transform[:3, 3]
        f = np.asarray(mesh.faces, dtype=np.int64)
        uv, image, vc = _visual_arrays(mesh)
        vertices.append(v)
        triangles.append(f + offset)
        uvs.append(uv[f] if uv is not None else None)
        colours.append(vc)
        images.append(None if is_obj and not obj_textured else image)
        offset += len(v)
    v = np.concatenate(vertices)
    f = np.concatenate(triangles)
    _check_size(path, len(f), "triangles", max_triangles)
    corner_uv = np.concatenate(uvs) if all(u is not None for u in uvs) else None
    if corner_uv is None and any(u is not None for u in uvs):
        notes.append("only some objects have UV coordinates: imported untextured")
    vertex_colours = np.concatenate(colours) if all(c is not None for c in colours) else None
    image, texture_source = None, ""
    found = [i for i in images if i is not None]
    if found:
        image, texture_source = found[0], "the file's material"
        if len(found) > 1:
            notes.append(f"{len(found)} textures in the file: the first is used for all objects")
    if texture is not None:
        image, texture_source = read_texture(texture), str(texture)
        if corner_uv is None:
            raise InputError(path, f"has no UV coordinates, so --texture {texture} cannot be mapped onto it")
    if image is not None and corner_uv is None:
        notes.append("the texture has no UV coordinates to map it with: imported untextured")
        image, texture_source = None, ""
    if not np.isfinite(v).all():
        raise InputError(path, f"{int((~np.isfinite(v)).any(axis=1).sum())} vertices have NaN/Inf coordinates")

    if not len(f):
        raise InputError(path, "holds no triangles")
    mesh = SourceMesh(path, v, f, corner_uv, vertex_colours, image, texture_source, [p[0] for p in meshes], notes, len(f))
    metres_per_unit = UNIT_SCALES[detect_units(v, config) if units == "auto" else units]
    return repair_mesh(mesh, config, metres_per_unit)


def _scene_meshes(path: Path, scene, object_name: str | None, notes: list[str]) -> list[tuple]:
    """The triangle meshes of a trimesh scene as (label, geometry name, node, transform (4,4),
    mesh), only ``object_name``'s when given (several merged are noted)."""
    import trimesh

    parts = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        geometry = scene.geometry[name]
        label = node if node == name else f"{node} ({name})"
        parts.append((label, name, node, np.asarray(transform, dtype=np.float64), geometry))
    meshes = [p for p in parts if isinstance(p[4], trimesh.Trimesh) and len(p[4].faces)]
    if not meshes:
        points = sum(len(getattr(p[4], "vertices", ())) for p in parts)
        if points:
            raise InputError(path, f"has no faces (a point cloud of {points} points): garment import needs a triangle mesh (reconstruct a surface first)")
        raise InputError(path, "holds no mesh (no vertices and faces)")
    if object_name is not None:
        chosen = [p for p in meshes if object_name in (p[1], p[2])]
        if not chosen:
            raise InputError(path, f"has no object {object_name!r} (objects: {', '.join(p[0] for p in meshes)})")
        meshes = chosen[:1]
    elif len(meshes) > 1:
        notes.append(f"{len(meshes)} objects ({', '.join(p[0] for p in meshes)}) merged into one garment; pick one with --object NAME")
    return meshes
