"""Where commands write: output paths checked before any work, and replacement that never loses
what the user owns (``docs/conventions.md``, "Outputs").

The rule, for every command and library entry point that writes:

- inputs and every output path are checked *before* any work (:func:`check_output_file`,
  :func:`check_output_folder`); an output that exists is refused unless ``overwrite``;
- an output is never an input, and a folder output never contains one;
- ``overwrite`` replaces a folder only when it holds splatwear's marker file (:data:`MARKER`,
  written by :func:`mark` into every folder splatwear makes) for the same kind of output, and
  never when it lies inside an input;
- replacement is atomic: the new content is written into a temporary sibling
  (:func:`temp_folder`, :func:`atomic_file`) and renamed into place (:func:`publish`,
  :func:`replace_folder`), so a reader never sees half an output and a failure keeps the old one.

The only folder deletions in splatwear are here: :func:`remove_ours` (a marked folder) and
:func:`discard_temp` (a temporary folder made by :func:`temp_folder` in this process).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

from splatwear.errors import SplatwearError

__all__ = [
    "MARKER",
    "check_output_file",
    "check_output_folder",
    "check_not_input",
    "mark",
    "read_marker",
    "is_ours",
    "remove_ours",
    "replace_folder",
    "temp_folder",
    "discard_temp",
    "publish",
    "atomic_file",
    "files_digest",
    "settings_digest",
]

MARKER = ".splatwear-output.json"
# Folders made before markers existed, recognised by their own identity file and keys: a garment
# asset's garment.json (format 1). Datasets are not: a hand-written dataset.json may sit among
# the user's own photos.
_LEGACY_IDENTITY = {"garment": ("garment.json", ("format_version", "layer_hint", "counts"))}
_TEMPS: set[Path] = set()  # temporary folders made by temp_folder in this process


def _resolved(path: str | Path) -> Path:
    return Path(path).expanduser().resolve()


def _relation(out: Path, source: Path) -> str | None:
    """How ``out`` relates to ``source``: "is", "contains", "inside" or None (both resolved)."""
    if out == source:
        return "is"
    if out in source.parents:
        return "contains"
    if source in out.parents:
        return "inside"
    return None


def check_not_input(path: str | Path, inputs: Iterable, option: str = "--out", allow_inside: bool = True) -> None:
    """Refuse an output ``path`` that is an input or contains one (and, unless
    ``allow_inside``, one that lies inside an input folder)."""
    out = _resolved(path)
    for source in inputs:
        if source is None:
            continue
        relation = _relation(out, _resolved(source))
        if relation == "is":
            raise SplatwearError(f"{option} {path} is the input {source}: choose another output")
        if relation == "contains":
            raise SplatwearError(f"{option} {path} contains the input {source}: choose an output outside it")
        if relation == "inside" and not allow_inside:
            raise SplatwearError(f"{option} {path} lies inside the input {source}: refusing to replace it, choose an output outside it")


def check_output_file(path: str | Path, overwrite: bool = False, inputs: Iterable = (), option: str = "--out",
                      suffixes: Iterable[str] = ()) -> Path:  # fmt: skip
    """Check the output file ``path`` before any work: not a folder, not an input (nor, when it
    exists, a file inside an input folder), one of ``suffixes`` (lower-case, with the dot) when
    given, and refused when it exists unless ``overwrite``. Returns it as a :class:`Path`."""
    path = Path(path)
    suffixes = tuple(suffixes)
    if suffixes and path.suffix.lower() not in suffixes:
        raise SplatwearError(f"{option} {path}: expected a {' or '.join(suffixes)} file")
    if path.is_dir():
        raise SplatwearError(f"{option} {path} is a folder: give a file name")
    check_not_input(path, inputs, option, allow_inside=not path.exists())
    if path.exists() and not overwrite:
        raise SplatwearError(f"{option} {path} exists: pass --overwrite to replace it, or choose another name")
    _check_parent(path, option)
    return path


def check_output_folder(path: str | Path, what: str, overwrite: bool = False, inputs: Iterable = (), option: str = "--out") -> Path:
    """Check the output folder ``path`` (a splatwear ``what``: "dataset", "garment", …) before
    any work. A missing or empty folder is fine; an existing one is refused unless
    ``overwrite``, and even then unless it holds the marker of a ``what`` and lies outside every
    input. Returns it as a :class:`Path`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SplatwearError(f"{option} {path} is a file: give a folder")
    check_not_input(path, inputs, option)
    if path.is_dir() and any(path.iterdir()):
        if not overwrite:
            raise SplatwearError(f"{option} {path} exists and is not empty: pass --overwrite to replace it, or choose another folder")
        check_not_input(path, inputs, option, allow_inside=False)
        _check_replaceable(path, what, option)
    _check_parent(path, option)
    return path


def _check_parent(path: Path, option: str) -> None:
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise SplatwearError(f"{option} {path}: {parent} is a file, not a folder")
            return


def _check_replaceable(path: Path, what: str, option: str) -> None:
    found = read_marker(path)
    if found is None:
        raise SplatwearError(f"{option} {path} was not made by splatwear (no {MARKER} in it): refusing to replace it; "
                             "move it away yourself or choose another folder")  # fmt: skip
    if found.get("what") != what:
        raise SplatwearError(f"{option} {path} holds a splatwear {found.get('what')}, not a {what}: refusing to replace it")


def mark(folder: str | Path, what: str, key: str | None = None, **info) -> None:
    """Write the marker into ``folder``: splatwear made it, as a ``what``; ``key`` identifies
    the inputs it was made from (resumable stages compare it)."""
    from splatwear import __version__

    doc = {"made_by": "splatwear", "version": __version__, "what": what, "key": key, **info}
    (Path(folder) / MARKER).write_text(json.dumps(doc, indent=1) + "\n")


def read_marker(folder: str | Path) -> dict | None:
    """The marker of ``folder`` (None when it has none). A garment asset made before markers
    existed counts as marked ``garment``."""
    folder = Path(folder)
    try:
        doc = json.loads((folder / MARKER).read_text())
        if isinstance(doc, dict) and doc.get("made_by") == "splatwear":
            return doc
    except (OSError, ValueError):
        pass
    for what, (name, keys) in _LEGACY_IDENTITY.items():
        try:
            doc = json.loads((folder / name).read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and all(k in doc for k in keys):
            return {"made_by": "splatwear", "what": what, "key": None, "legacy": True}
    return None


def is_ours(folder: str | Path, what: str | None = None) -> bool:
    """Whether ``folder`` holds splatwear's marker (of a ``what``, when given)."""
    found = read_marker(folder)
    return found is not None and (what is None or found.get("what") == what)


def remove_ours(folder: str | Path) -> None:
    """Delete ``folder`` and all it holds, only when it holds splatwear's marker (an error otherwise)."""
    folder = Path(folder)
    if not folder.exists():
        return
    if not folder.is_dir() or read_marker(folder) is None:
        raise SplatwearError(f"{folder} was not made by splatwear (no {MARKER} in it): refusing to delete it")
    shutil.rmtree(folder)


def temp_folder(beside: str | Path) -> Path:
    """A new, private temporary folder next to ``beside`` (same file system, so that it can be
    renamed onto it); remove it with :func:`discard_temp`."""
    beside = Path(beside)
    beside.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{beside.name}.", suffix=".tmp", dir=beside.parent))
    _TEMPS.add(tmp.resolve())
    return tmp


def discard_temp(tmp: str | Path) -> None:
    """Delete a folder made by :func:`temp_folder` in this process (anything else is left alone)."""
    tmp = Path(tmp).resolve()
    if tmp in _TEMPS:
        shutil.rmtree(tmp, ignore_errors=True)
        if not tmp.exists():
            _TEMPS.discard(tmp)


def publish(tmp: str | Path, path: str | Path, directory: bool = False) -> None:
    """Give a temporary file (or folder) the permissions a plain write would have (umask
    applied; mkstemp/mkdtemp make them private) and rename it onto ``path`` atomically."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, (0o777 if directory else 0o666) & ~umask)
    os.replace(tmp, path)
    if directory:
        _TEMPS.discard(Path(tmp).resolve())


def replace_folder(tmp: str | Path, folder: str | Path) -> None:
    """Put the finished temporary folder ``tmp`` (from :func:`temp_folder`) at ``folder``: an
    existing ``folder`` (which must be empty or marked, see :func:`check_output_folder`) is
    renamed aside first and deleted only after ``tmp`` took its place."""
    folder = Path(folder)
    if folder.is_dir() and any(folder.iterdir()):
        if read_marker(folder) is None:
            raise SplatwearError(f"{folder} was not made by splatwear (no {MARKER} in it): refusing to replace it")
        aside = temp_folder(folder)
        os.replace(folder, aside / "old")
        try:
            publish(tmp, folder, directory=True)
        except BaseException:
            os.replace(aside / "old", folder)
            raise
        finally:
            discard_temp(aside)
    else:
        if folder.is_dir():
            folder.rmdir()  # empty: rename cannot land on it on every platform
        publish(tmp, folder, directory=True)


@contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """``with atomic_file(path) as tmp:`` write ``tmp`` (same suffix, same folder); on success it
    replaces ``path`` atomically, on failure it is removed and ``path`` is untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    tmp = Path(name)
    try:
        yield tmp
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def files_digest(paths: Iterable[str | Path], extra: str = "") -> str:
    """A hex digest of the bytes of ``paths`` (a folder: every file under it, by relative name,
    splatwear's markers left out) and the text ``extra`` — the key of a stage's inputs."""
    h = hashlib.blake2b(digest_size=16)
    for path in paths:
        path = Path(path)
        files = sorted(p for p in path.rglob("*") if p.is_file() and p.name != MARKER) if path.is_dir() else [path]
        for file in files:
            h.update((file.relative_to(path).as_posix() if path.is_dir() else "").encode() + b"\0")
            with open(file, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 22), b""):
                    h.update(block)
    h.update(extra.encode())
    return h.hexdigest()


def settings_digest(*parts) -> str:
    """A hex digest of ``parts`` (dataclasses, dicts, strings, numbers) as sorted JSON."""
    import dataclasses

    def plain(x):
        return dataclasses.asdict(x) if dataclasses.is_dataclass(x) and not isinstance(x, type) else x

    text = json.dumps([plain(p) for p in parts], sort_keys=True, default=str)
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()
