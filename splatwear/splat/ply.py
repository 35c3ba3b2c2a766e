"""3DGS PLY files: the de-facto layout of the Inria 3DGS code, read by every splat viewer.

One ``vertex`` element, one row per Gaussian, float32 properties in this order::

    x y z  nx ny nz  f_dc_0..2  f_rest_0..(3(K-1)-1)  opacity  scale_0..2  rot_0..3

with ``f_rest`` channel-major (all red higher-order coefficients, then green, then blue),
``opacity`` a logit, ``scale_*`` log standard deviations in metres, ``rot_*`` a (w, x, y, z)
quaternion and ``nx ny nz`` unused (written as zeros). :func:`write_ply` writes binary
little-endian; :func:`read_ply` also reads big-endian and ASCII files, with any scalar property
types, other elements and extra properties (ignored). A written file is baked to our world
space: metres, Y up. Writing then reading is bit-exact.
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np
import torch
from numpy.lib.recfunctions import structured_to_unstructured

from splatwear.errors import InputError, SplatwearError
from splatwear.splat.gaussians import GaussianSet
from splatwear.splat.sh import sh_degree_of

__all__ = ["read_ply", "write_ply", "PlyQuaternionWarning", "PlyOpacityWarning"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_FORMATS = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": None}
_HEADER_LIMIT = 1 << 20  # bytes searched for ``end_header``
_QUAT_TOLERANCE = 1e-4  # | |q| − 1 | above this counts as unnormalised
OPACITY_LOGIT_LIMIT = 20.0  # ±inf logits are clamped here: float32 sigmoid(±20) is 1.0 / 2e-9
_REQUIRED = ("x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
             "rot_0", "rot_1", "rot_2", "rot_3")  # fmt: skip
WORLD_COMMENT = "splatwear 3DGS layout; world space, metres, Y up (avatar on y=0 facing +Z)"


class PlyQuaternionWarning(UserWarning):
    """A PLY held quaternions that were not unit length; they were normalised on reading."""


class PlyOpacityWarning(UserWarning):
    """A PLY held infinite logit opacities (files converted from ``.splat`` have them:
    sigmoid(±inf) = 1 or 0); they were clamped to ±:data:`OPACITY_LOGIT_LIMIT` on reading."""


class _Element:
    def __init__(self, name: str, count: int):
        self.name = name
        self.count = count
        self.properties: list[tuple[str, str]] = []  # (name, numpy type code)
        self.has_list = False


def _parse_header(path: Path, blob: bytes) -> tuple[str | None, list[_Element], int]:
    """(byte-order prefix or None for ASCII, elements, offset of the data)."""
    if not blob.startswith(b"ply") or blob[3:4] not in (b"\n", b"\r"):
        raise InputError(path, "not a PLY file (it does not start with 'ply')")
    end = blob.find(b"end_header", 0, _HEADER_LIMIT)
    if end < 0:
        raise InputError(path, "PLY header has no 'end_header' line (truncated or not a PLY file)")
    newline = blob.find(b"\n", end)
    if newline < 0:
        raise InputError(path, "PLY file ends inside its header")
    try:
        lines = blob[:end].decode("ascii").splitlines()[1:]
    except UnicodeDecodeError:
        raise InputError(path, "PLY header is not ASCII text") from None
    byte_order: str | None = None
    seen_format = False
    elements: list[_Element] = []
    for number, raw in enumerate(lines, start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        keyword = words[0]
        if keyword == "format":
            if len(words) != 3 or words[1] not in _FORMATS:
                raise InputError(path, f"header line {number}: unsupported PLY format {raw.strip()!r}")
            byte_order, seen_format = _FORMATS[words[1]], True
        elif keyword == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise InputError(path, f"header line {number}: malformed element line {raw.strip()!r}")
            elements.append(_Element(words[1], int(words[2])))
        elif keyword == "property":
            if not elements:
                raise InputError(path, f"header line {number}: property before any element")
            element = elements[-1]
            if len(words) == 5 and words[1] == "list":
                element.has_list = True
                element.properties.append((words[4], "list"))
            elif len(words) == 3 and words[1] in _TYPES:
                if any(name == words[2] for name, _ in element.properties):
                    raise InputError(path, f"header line {number}: duplicate property {words[2]!r}")
                element.properties.append((words[2], _TYPES[words[1]]))
            else:
                raise InputError(path, f"header line {number}: malformed property line {raw.strip()!r}")
        else:
            raise InputError(path, f"header line {number}: unknown keyword {keyword!r}")
    if not seen_format:
        raise InputError(path, "PLY header has no 'format' line")
    return byte_order, elements, newline + 1


def _read_vertex_rows(path: Path, blob: bytes) -> np.ndarray:
    """The vertex element as a structured array (one field per property)."""
    byte_order, elements, offset = _parse_header(path, blob)
    index = next((i for i, e in enumerate(elements) if e.name == "vertex"), None)
    if index is None:
        raise InputError(path, "PLY has no 'vertex' element (a 3DGS file stores one Gaussian per vertex)")
    vertex = elements[index]
    if vertex.has_list:
        raise InputError(path, "the 'vertex' element has a list property; 3DGS files have scalar properties only")
    if byte_order is None:
        return _read_ascii(path, blob[offset:], elements, index)
    for element in elements[:index]:
        if element.has_list:
            raise InputError(path, f"element {element.name!r} before 'vertex' has list properties (unsupported)")
        offset += element.count * np.dtype([(n, t) for n, t in element.properties]).itemsize
    dtype = np.dtype([(name, byte_order + code) for name, code in vertex.properties])
    need = vertex.count * dtype.itemsize
    have = len(blob) - offset
    if have < need:
        raise InputError(
            path,
            f"truncated: header declares {vertex.count} vertices ({need} bytes), the file holds {max(have, 0)} bytes "
            f"({max(have, 0) // dtype.itemsize} vertices)",
        )
    if all(not e.has_list for e in elements[index + 1 :]):
        tail = sum(e.count * np.dtype([(n, t) for n, t in e.properties]).itemsize for e in elements[index + 1 :])
        if have > need + tail:
            raise InputError(
                path, f"{have - need - tail} bytes after the declared data: the vertex count {vertex.count} in the header is wrong"
            )
    return np.frombuffer(blob, dtype=dtype, count=vertex.count, offset=offset)


def _read_ascii(path: Path, body: bytes, elements: list[_Element], index: int) -> np.ndarray:
    lines = body.decode("ascii", errors="replace").splitlines()
    skip = sum(e.count for e in elements[:index])
    vertex = elements[index]
    rows = lines[skip : skip + vertex.count]
    if len(rows) < vertex.count:
        raise InputError(path, f"truncated: header declares {vertex.count} vertices, the file has {len(rows)} rows")
    width = len(vertex.properties)
    try:
        values = np.array(" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        raise InputError(path, "ASCII vertex rows contain a value that is not a number") from None
    if values.size != width * vertex.count:
        raise InputError(path, f"ASCII vertex rows hold {values.size} values, expected {vertex.count} × {width}")
    values = values.reshape(vertex.count, width)
    out = np.empty(vertex.count, dtype=[(name, code) for name, code in vertex.properties])
    for column, (name, _) in enumerate(vertex.properties):
        out[name] = values[:, column]
    return out


def _sh_properties(path: Path, names) -> tuple[list[str], int]:
    """The required properties are present and the f_rest_* ones numbered 0… for an SH degree
    0–3: returns (the f_rest names in order, the degree)."""
    missing = [name for name in _REQUIRED if name not in names]
    if missing:
        raise InputError(path, f"missing 3DGS propert{'y' if len(missing) == 1 else 'ies'} {', '.join(missing)}")
    rest_names = [name for name in names if name.startswith("f_rest_")]
    expected_rest = [f"f_rest_{i}" for i in range(len(rest_names))]
    if sorted(rest_names, key=lambda s: (len(s), s)) != expected_rest:
        absent = sorted(set(expected_rest) - set(rest_names), key=lambda s: (len(s), s))
        raise InputError(path, f"f_rest properties are not numbered 0..{len(rest_names) - 1} (missing {', '.join(absent)})")
    if len(rest_names) % 3:
        raise InputError(path, f"{len(rest_names)} f_rest properties is not a multiple of 3 colour channels")
    try:
        degree = sh_degree_of(len(rest_names) // 3 + 1)
    except ValueError:
        raise InputError(path, f"{len(rest_names)} f_rest properties do not match SH degree 0..3 (expected 0, 9, 24 or 45)") from None
    return expected_rest, degree


def _columns(path: Path, table: np.ndarray, position: dict, fields: list[str], allow_inf: bool = False) -> np.ndarray:
    """The (n, len(fields)) float32 columns ``fields`` of ``table``, checked finite (NaN-free with ``allow_inf``)."""
    where = [position[name] for name in fields]
    if where and where == list(range(where[0], where[0] + len(where))):
        out = table[:, where[0] : where[0] + len(where)]  # a view: the usual layout
    else:
        out = table[:, where]
    valid = ~np.isnan(out) if allow_inf else np.isfinite(out)
    if not valid.all():
        j = int(np.flatnonzero(~valid.all(axis=0))[0])
        bad = ~valid[:, j]
        first = int(np.flatnonzero(bad)[0])
        what = "NaN" if allow_inf else "NaN/Inf"
        raise InputError(path, f"property {fields[j]}: {int(bad.sum())} {what} values (first at Gaussian {first})")
    return out


def read_ply(path: str | Path, device: str | torch.device = "cpu") -> GaussianSet:
    """Read a 3DGS PLY into a :class:`GaussianSet` on ``device``.

    Raises :class:`InputError` (naming the file and the field) for a file that is missing, not a
    PLY, truncated or with a wrong count, lacking a required property, with a number of
    ``f_rest_*`` properties that is not 3((deg+1)²−1) for a degree 0–3, or with NaN values,
    infinite values (but in ``opacity``) or zero quaternions. The unused normals ``nx ny nz`` may
    be absent. Quaternions that are not unit length (normal in trained 3DGS files) are
    normalised, with a :class:`PlyQuaternionWarning`; logit opacities of ±inf (opaque or
    invisible, as files converted from ``.splat`` store them) are clamped to
    ±:data:`OPACITY_LOGIT_LIMIT`, with a :class:`PlyOpacityWarning` giving the count.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file does not exist")
    rows = _read_vertex_rows(path, path.read_bytes())
    names = rows.dtype.names or ()
    expected_rest, degree = _sh_properties(path, names)
    n = rows.shape[0]

    table = structured_to_unstructured(rows, dtype=np.float32)  # (n, properties), one pass
    position = {name: j for j, name in enumerate(names)}

    columns = functools.partial(_columns, path, table, position)

    means = columns(["x", "y", "z"])
    dc = columns(["f_dc_0", "f_dc_1", "f_dc_2"])
    rest = columns(expected_rest)
    opacity = columns(["opacity"], allow_inf=True)[:, 0]
    infinite = np.isinf(opacity)
    if infinite.any():
        warnings.warn(
            f"{path}: {int(infinite.sum())} of {n} logit opacities were ±inf (opaque/invisible); "
            f"clamped to ±{OPACITY_LOGIT_LIMIT:g}",
            PlyOpacityWarning,
            stacklevel=2,
        )
        opacity = np.clip(opacity, -OPACITY_LOGIT_LIMIT, OPACITY_LOGIT_LIMIT)
    log_scales = columns(["scale_0", "scale_1", "scale_2"])
    quats = columns(["rot_0", "rot_1", "rot_2", "rot_3"])

    k = (degree + 1) ** 2
    sh = np.empty((n, k, 3), dtype=np.float32)
    sh[:, 0, :] = dc
    sh[:, 1:, :] = rest.reshape(n, 3, k - 1).transpose(0, 2, 1)  # channel-major → (coeff, channel)

    norms = np.linalg.norm(quats.astype(np.float64), axis=1)
    zero = norms < 1e-12
    if zero.any():
        raise InputError(path, f"properties rot_0..3: {int(zero.sum())} zero-length quaternions (first at Gaussian {int(np.flatnonzero(zero)[0])})")
    off = np.abs(norms - 1.0) > _QUAT_TOLERANCE
    if off.any():
        warnings.warn(
            f"{path}: {int(off.sum())} of {n} quaternions (rot_0..3) were not unit length; normalised",
            PlyQuaternionWarning,
            stacklevel=2,
        )
        quats = (quats / norms[:, None]).astype(np.float32)
    return GaussianSet(means, quats, log_scales, opacity, sh, device=device)


def write_ply(path: str | Path, gaussians: GaussianSet, comment: str | None = None) -> Path:
    """Write ``gaussians`` (world space) as a binary little-endian 3DGS PLY; returns the path.

    ``comment`` lines go into the header after the world-space note. Refuses NaN/Inf values
    (:class:`SplatwearError`) so that no corrupt file is written.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(path, "the folder to write into does not exist")
    n = len(gaussians)
    k = gaussians.sh.shape[1]
    rest_names = [f"f_rest_{i}" for i in range(3 * (k - 1))]
    names = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", *rest_names, "opacity",
             "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]  # fmt: skip
    sh = gaussians.sh.detach().cpu().numpy()
    table = np.concatenate(
        [
            gaussians.means.detach().cpu().numpy(),
            np.zeros((n, 3), dtype=np.float32),
            sh[:, 0, :],
            sh[:, 1:, :].transpose(0, 2, 1).reshape(n, 3 * (k - 1)),
            gaussians.logit_opacities.detach().cpu().numpy()[:, None],
            gaussians.log_scales.detach().cpu().numpy(),
            gaussians.quats.detach().cpu().numpy(),
        ],
        axis=1,
    ).astype("<f4", copy=False)
    if not np.isfinite(table).all():
        column = int(np.flatnonzero(~np.isfinite(table).all(axis=0))[0])
        raise SplatwearError(f"refusing to write {path}: property {names[column]} has NaN/Inf values")
    lines = ["ply", "format binary_little_endian 1.0", f"comment {WORLD_COMMENT}"]
    for extra in (comment or "").splitlines():
        lines.append(f"comment {extra}".rstrip())
    lines.append(f"element vertex {n}")
    lines += [f"property float {name}" for name in names]
    lines.append("end_header")
    with path.open("wb") as handle:
        handle.write(("\n".join(lines) + "\n").encode("ascii", errors="replace"))
        handle.write(memoryview(np.ascontiguousarray(table)))
    return path
