"""Reading garment meshes made elsewhere (CLO 3D / Marvelous Designer, pattern tools, the web,
scans): OBJ (+MTL, texture, vertex colours), glTF/GLB and PLY, through trimesh.

:func:`read_garment_mesh` returns a :class:`SourceMesh` in the file's own units and axes:
welded vertices (UV seams joined, so the topology is the garment's), triangles, the UV of each
triangle corner (kept per corner because seams split UVs), per-vertex colours, the texture
image, and ``notes``: what was repaired or left out, one line each, for the user.

Problems a user must fix raise :class:`~splatwear.errors.InputError` naming the file, one line:
a missing or unreadable file, an unknown format, more triangles than ``max_triangles`` (counted
in the file before it is read where the format allows: OBJ face lines, the PLY header), a point
cloud (no faces), an unknown ``--object``, a mesh with nothing left after repair, edges shared by
three or more triangles (a fin: which triangles to drop is the user's call), a closed surface (no
opening to put it on by). What can be repaired safely is repaired and noted: a missing MTL or
texture (imported untextured), degenerate or duplicate triangles (dropped), bow-tie vertices
(split, one per fan of triangles), inconsistent winding (made consistent), small loose pieces
(dropped), several objects (merged unless ``--object``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.core import triangle_areas
from splatwear.garment.geometry import connected_components, unique_edges

__all__ = ["SourceMesh", "read_garment_mesh", "read_texture", "MESH_SUFFIXES"]

MESH_SUFFIXES = (".obj", ".glb", ".gltf", ".ply")


@dataclass
class SourceMesh:
    """A garment mesh as read, in the file's units and axes.

    ``vertices`` (V, 3) float64, ``triangles`` (F, 3) int64 (welded: shared positions are one
    vertex), ``corner_uv`` (F, 3, 2) float64 UV of each triangle corner (v up, as in OBJ/glTF
    after trimesh) or None, ``vertex_colours`` (V, 3) float64 in [0, 1] or None, ``texture``
    (H, W, 3) float64 in [0, 1] or None, ``texture_source`` where it came from, ``objects``
    the names of the objects merged, ``notes`` one line per repair or omission."""

    path: Path
    vertices: np.ndarray
    triangles: np.ndarray
    corner_uv: np.ndarray | None = None
    vertex_colours: np.ndarray | None = None
    texture: np.ndarray | None = None
    texture_source: str = ""
    objects: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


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


def read_garment_mesh(path: str | Path, object_name: str | None = None, texture: str | Path | None = None, min_piece_fraction: float = 0.01,
                      max_triangles: int | None = None) -> SourceMesh:  # fmt: skip
    """Read and repair a garment mesh (see the module docstring).

    ``object_name`` picks one object of a file holding several (else all are merged, noted);
    ``texture`` overrides the texture image (the mesh must have UVs); pieces smaller than
    ``min_piece_fraction`` of the area are dropped; a mesh of more than ``max_triangles`` is
    refused (before it is read where :func:`_file_face_count` can count it)."""
    path = Path(path)
    if not path.exists():
        raise InputError(path, "mesh file does not exist")
    if not path.is_file():
        raise InputError(path, "is not a file (expected a mesh: " + ", ".join(MESH_SUFFIXES) + ")")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(path, f"unsupported mesh format {path.suffix or '(no suffix)'!r} (supported: {', '.join(MESH_SUFFIXES)}; convert FBX to OBJ or GLB first)")
    is_obj = path.suffix.lower() == ".obj"
    notes, obj_textured = _obj_references(path) if is_obj else ([], False)
    counted = _file_face_count(path) if max_triangles is not None else None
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
    if max_triangles is not None:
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

    v, f, corner_uv, vertex_colours = _weld(v, f, corner_uv, vertex_colours)
    v, f, corner_uv, vertex_colours = _repair(path, v, f, corner_uv, vertex_colours, notes, min_piece_fraction)
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return SourceMesh(
        path, v[used], remap[f], corner_uv, None if vertex_colours is None else vertex_colours[used], image, texture_source,
        [p[0] for p in meshes], notes,
    )  # fmt: skip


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


def _weld(v, f, corner_uv, colours):
    """Join vertices at the same position (to 1e-7 of the extent; vertices nearer than that are
    snapped together first, so rounding to the tolerance grid cannot keep them apart): UV seams
    and per-face-split exports become one connected surface. Triangle order and corners are kept."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components
    from scipy.spatial import cKDTree

    extent = max(float(np.ptp(v, axis=0).max()), 1e-12)
    tolerance = 1e-7 * extent
    near = cKDTree(v).query_pairs(tolerance, output_type="ndarray")
    if len(near):  # each group of near vertices onto its first one's position
        _, group = components(coo_matrix((np.ones(len(near)), (near[:, 0], near[:, 1])), shape=(len(v), len(v))), directed=False)
        leader = np.full(group.max() + 1, len(v))
        np.minimum.at(leader, group, np.arange(len(v)))
        v = v[leader[group]]
    key = np.round((v - v.min(axis=0)) / tolerance).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    welded_colours = None if colours is None else colours[first]
    return v[first], inverse[f], corner_uv, welded_colours


def _repair(path, v, f, corner_uv, colours, notes, min_piece_fraction):
    """Drop degenerate and duplicate triangles; refuse edges shared by 3+ triangles; split bow-tie
    vertices; drop small loose pieces; refuse a closed surface; make the winding consistent.
    Returns (vertices, triangles, corner UVs, vertex colours): corner UVs follow their triangles,
    colours their vertices."""
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    area = triangle_areas(v, f)
    keep &= area > 1e-12 * max(float(np.ptp(v, axis=0).max()) ** 2, 1e-30)
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    unique = np.zeros(len(f), dtype=bool)
    unique[first] = True
    dropped = int((~keep).sum()) + int((keep & ~unique).sum())
    keep &= unique
    if dropped:
        notes.append(f"dropped {dropped} degenerate or duplicate triangles")
    f, corner_uv = f[keep], None if corner_uv is None else corner_uv[keep]
    if len(f) == 0:
        raise InputError(path, "has no valid triangles (all are degenerate)")
    edges, _, count = unique_edges(f)
    fins = np.flatnonzero(count > 2)
    if len(fins):
        raise InputError(
            path, f"{_count(len(fins), 'edge', 'edges')} shared by 3 or more triangles (non-manifold: a fin, or three panels on one seam), "
            f"{_at_the_first(len(fins))} {_position(v[edges[fins[0]]].mean(axis=0))} in the file's units: delete the extra triangles or split the seam in your modelling tool"
        )  # fmt: skip
    v, f, colours, split = _split_bow_ties(v, f, colours)
    if len(split):
        notes.append(f"split {_count(len(split), 'bow-tie vertex', 'bow-tie vertices')} (fans of triangles meeting at one point only, "
                     f"{_at_the_first(len(split))} {_position(v[split[0]])}) into one vertex per fan")  # fmt: skip
    # Small loose pieces (labels, buttons, stray triangles).
    labels = connected_components(len(v), f)
    area = np.bincount(labels, weights=triangle_areas(v, f))
    small = area < min_piece_fraction * area.sum()
    if small.any():
        drop = small[labels]
        notes.append(f"dropped {int(small.sum())} small loose piece(s) ({int(drop.sum())} triangles, {100 * area[small].sum() / area.sum():.1f} % of the area)")
        f, corner_uv, labels = f[~drop], None if corner_uv is None else corner_uv[~drop], labels[~drop]
    _, face_edge, count = unique_edges(f)
    if not (count[face_edge[labels == np.argmax(area)]] == 1).any():
        raise InputError(path, "is closed (no boundary edge: no neck, hem or sleeve opening), so it cannot be put on: cut the openings in your modelling tool")
    f, corner_uv, flipped = _consistent_winding(len(v), f, corner_uv)
    if flipped:
        notes.append(f"made the winding consistent ({flipped} triangles flipped)")
    return v, f, corner_uv, colours


def _position(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in p) + ")"


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def _at_the_first(n: int) -> str:
    return "at" if n == 1 else "the first at"


def _split_bow_ties(v: np.ndarray, f: np.ndarray, colours: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Give each fan of triangles around a vertex (triangles joined through edges at it) its own
    vertex: a bow-tie vertex, where fans meet at a point only, keeps its first fan and gets a copy
    (same position and colour) per other fan. Needs edges shared by at most two triangles.
    Returns (vertices, triangles, colours, the bow-tie vertices)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components

    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero(count[face_edge] == 2)  # local edge k of triangle t (corners k, k + 1) is interior
    order = np.argsort(face_edge[t, k], kind="stable")
    (t1, t2), (k1, k2) = t[order].reshape(-1, 2).T, k[order].reshape(-1, 2).T  # the two sides of each interior edge
    same = f[t1, k1] == f[t2, k2]  # both sides start the edge at the same vertex (inconsistent winding)
    c1, c1n = 3 * t1 + k1, 3 * t1 + (k1 + 1) % 3
    c2, c2n = 3 * t2 + k2, 3 * t2 + (k2 + 1) % 3
    rows = np.concatenate([c1, c1n])
    cols = np.concatenate([np.where(same, c2, c2n), np.where(same, c2n, c2)])  # corner at the same vertex across the edge
    corners = 3 * len(f)
    _, fan = components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(corners, corners)), directed=False)
    vertex = f.ravel()
    pairs, corner_pair = np.unique(np.stack([vertex, fan], axis=1), axis=0, return_inverse=True)
    extra = np.r_[False, pairs[1:, 0] == pairs[:-1, 0]]  # a vertex's fans after its first
    if not extra.any():
        return v, f, colours, np.zeros(0, dtype=np.int64)
    index = pairs[:, 0].copy()
    index[extra] = len(v) + np.arange(int(extra.sum()))
    split = np.unique(pairs[extra, 0])
    v = np.concatenate([v, v[pairs[extra, 0]]])
    colours = None if colours is None else np.concatenate([colours, colours[pairs[extra, 0]]])
    return v, index[corner_pair.ravel()].reshape(f.shape), colours, split


def _consistent_winding(num_vertices: int, f: np.ndarray, corner_uv: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, int]:
    """Flip triangles so that neighbours traverse their shared edge in opposite directions
    (breadth-first over each piece from its first triangle). Returns (triangles, corner UVs,
    number flipped). A non-orientable piece (a Möbius strip) keeps its conflicts."""
    from collections import deque

    edges, face_edge, count = unique_edges(f)
    if not (count == 2).any():
        return f, corner_uv, 0
    # the two triangles on each interior edge
    e_faces = np.full((len(edges), 2), -1, dtype=np.int64)
    slots = np.zeros(len(edges), dtype=np.int64)
    for k in range(3):
        for t, e in enumerate(face_edge[:, k]):
            if slots[e] < 2:
                e_faces[e, slots[e]] = t
                slots[e] += 1

    def forward(t, e):  # does triangle t traverse edge e as (lo, hi)?
        a, b = edges[e]
        tri = f[t]
        for k in range(3):
            if tri[k] == a and tri[(k + 1) % 3] == b:
                return True
        return False

    flip = np.zeros(len(f), dtype=bool)
    seen = np.zeros(len(f), dtype=bool)
    for start in range(len(f)):
        if seen[start]:
            continue
        seen[start] = True
        queue = deque([start])
        while queue:
            t = queue.popleft()
            for e in face_edge[t]:
                if count[e] != 2:
                    continue
                u = e_faces[e, 0] if e_faces[e, 1] == t else e_faces[e, 1]
                if seen[u]:
                    continue
                seen[u] = True
                same = forward(t, e) == forward(u, e)  # both the same way: inconsistent
                flip[u] = flip[t] ^ same
                queue.append(u)
    if not flip.any():
        return f, corner_uv, 0
    f = f.copy()
    f[flip] = f[flip][:, ::-1]
    if corner_uv is not None:
        corner_uv = corner_uv.copy()
        corner_uv[flip] = corner_uv[flip][:, ::-1]
    return f, corner_uv, int(flip.sum())

