"""A wardrobe folder: ``.garment`` folders with an index, ``wardrobe.json``, written by
``splatwear capture batch`` (docs/batch.md) and read by ``view --wardrobe`` / ``demo --wardrobe``.

``wardrobe.json`` holds ``{"format": 1, "state": …, "garments": [record, …]}``; a record names
the garment (``name``, ``kind``, ``garment``: its folder relative to the wardrobe), its
``status`` (``done``, ``skipped`` — done in an earlier run —, ``failed`` with ``reason``, or
not finished: ``queued``, ``running``, ``interrupted``), stage times and quality numbers, and
``thumbnail`` (a square PNG under ``thumbnails/``); ``previous``: the record of the version
finished before, while a garment is made again. ``contact_sheet.png`` shows every garment.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.outputs import atomic_file

__all__ = ["INDEX", "CONTACT_SHEET", "FINISHED", "read_index", "write_index", "index_garments", "thumbnail", "write_thumbnail",
           "write_contact_sheet"]  # fmt: skip

INDEX = "wardrobe.json"
CONTACT_SHEET = "contact_sheet.png"
FORMAT = 1
FINISHED = ("done", "skipped")  # statuses whose garment is in the wardrobe


def read_index(folder: str | Path) -> dict | None:
    """The index of the wardrobe ``folder`` (None when it has none); a malformed one is an
    :class:`~splatwear.errors.InputError`."""
    path = Path(folder) / INDEX
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except ValueError as exc:
        raise InputError(path, f"not a wardrobe index ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("garments"), list):
        raise InputError(path, f"not a wardrobe index of format {FORMAT}")
    return doc


def write_index(folder: str | Path, doc: dict) -> None:
    """Replace the index of ``folder`` atomically with ``doc`` (its ``format`` set)."""
    with atomic_file(Path(folder) / INDEX) as tmp:
        tmp.write_text(json.dumps({**doc, "format": FORMAT}, indent=1, default=float) + "\n")


def index_garments(folder: str | Path) -> dict[str, Path] | None:
    """Name → ``.garment`` folder of every finished garment the index of ``folder`` lists
    (in its order; ones whose folder is missing are left out), a garment being made again
    (failed, interrupted) by its earlier version; None when ``folder`` has no index."""
    doc = read_index(folder)
    if doc is None:
        return None
    found = {}
    for record in doc["garments"]:
        path = Path(folder) / str(record.get("garment", ""))
        finished = record.get("status") in FINISHED or (record.get("previous") or {}).get("status") in FINISHED
        if finished and path.name.endswith(".garment") and path.is_dir():
            found[str(record["name"])] = path
    return found


def thumbnail(garment_folder: str | Path, size: int) -> np.ndarray:
    """The front view of a garment's ``turntable.png`` (its first square) as (size, size, 3) uint8."""
    from PIL import Image

    with Image.open(Path(garment_folder) / "turntable.png") as strip:
        side = strip.height
        return np.asarray(strip.convert("RGB").crop((0, 0, side, side)).resize((size, size), Image.LANCZOS))


def write_thumbnail(folder: str | Path, name: str, image: np.ndarray) -> str:
    """Write ``image`` as ``thumbnails/NAME.png`` in the wardrobe ``folder``; returns that relative path."""
    from PIL import Image

    relative = f"thumbnails/{name}.png"
    with atomic_file(Path(folder) / relative) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    return relative


def _tile(record: dict, folder: Path, size: int) -> np.ndarray:
    """A record's thumbnail, or a grey square (light: not finished, dark red: failed)."""
    from PIL import Image

    path = folder / str(record.get("thumbnail") or "")
    if record.get("status") in FINISHED and record.get("thumbnail") and path.is_file():
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB").resize((size, size)))
    colour = (120, 40, 40) if record.get("status") == "failed" else (200, 200, 200)
    return np.full((size, size, 3), colour, dtype=np.uint8)


def write_contact_sheet(folder: str | Path, records: list[dict], size: int, columns: int) -> Path:
    """``contact_sheet.png`` in ``folder``: one ``size``-px tile per record (its thumbnail, or
    grey), captioned with the name and status, ``columns`` wide."""
    from PIL import Image

    from splatwear.tryon.video import contact_sheet

    folder = Path(folder)
    tiles = [_tile(r, folder, size) for r in records]
    captions = [f"{r['name']} ({r.get('status')})" for r in records]
    sheet = contact_sheet(tiles, columns=columns, captions=captions)
    with atomic_file(folder / CONTACT_SHEET) as tmp:
        Image.fromarray(sheet).save(tmp, format="PNG")
    return folder / CONTACT_SHEET
