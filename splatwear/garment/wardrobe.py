"""The sample wardrobe: six named procedural tops like the paper's (Table 2) and three bottoms
(jeans, shorts, a skirt: issue 31), built into
the cache on first use and reused after, one folder per body: the default body's in
``$SPLATWEAR_CACHE/assets/wardrobe-<scale>/``, another body's (``--body``, ``[body]``) in
``wardrobe-<scale>-body-<digest>/`` (a digest of its shape fields), so two bodies' wardrobes
coexist and two sessions on different bodies do not rebuild each other's.

A build key (a hash of the garment specs, the garment and body settings and the asset format
version) is stored beside the garments; a changed key rebuilds that body's wardrobe.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from splatwear.config import BodyConfig, GarmentConfig
from splatwear.errors import SplatwearError
from splatwear.garment.textures import Pattern

__all__ = ["WardrobeItem", "WARDROBE", "SCALES", "sample_wardrobe", "wardrobe_dir", "garment_count", "resolve_garment", "make_sample", "sample_item"]

log = logging.getLogger(__name__)

SCALES = ("cpu", "paper")
GENERATOR_VERSION = 6  # bump when the procedural generator changes what it builds


@dataclass(frozen=True)
class WardrobeItem:
    """One sample garment: its kind, texture, fur flag, simulation-mesh size (vertices),
    Gaussian count at paper scale (Table 2 of the paper) and extra looseness (m) over its
    kind's default — a looser cut, so that two garments of one kind are distinct meshes that
    can be worn together."""

    name: str
    kind: str
    pattern: Pattern
    vertices: int
    paper_gaussians: int
    fur: bool = False
    seed: int = 0
    extra_looseness: float = 0.0


WARDROBE: tuple[WardrobeItem, ...] = (
    WardrobeItem(
        "singlet", "singlet",
        Pattern("stripes", ((0.95, 0.95, 0.93), (0.12, 0.2, 0.55)), period=0.05, noise=0.04),
        vertices=1100, paper_gaussians=200_000, seed=1,
    ),
    WardrobeItem(
        "bad_books", "tee",
        Pattern("print", ((0.14, 0.14, 0.16), (0.98, 0.78, 0.15)), noise=0.05, motif="text", text="BAD BOOKS"),
        vertices=2000, paper_gaussians=250_000, seed=2, extra_looseness=0.004,
    ),
    WardrobeItem(
        "pigeons", "tee",
        Pattern("print", ((0.55, 0.78, 0.92), (0.45, 0.47, 0.52), (0.2, 0.45, 0.35)), period=0.07, noise=0.04, motif="birds"),
        vertices=2000, paper_gaussians=500_000, seed=3,
    ),
    WardrobeItem(
        "longsleeve", "longsleeve",
        Pattern("plaid", ((0.7, 0.08, 0.1), (0.08, 0.08, 0.1), (0.95, 0.85, 0.3)), period=0.09, noise=0.05),
        vertices=2000, paper_gaussians=250_000, seed=4,
    ),
    WardrobeItem(
        "hoodie", "hoodie",
        Pattern("solid", ((0.25, 0.45, 0.25),), noise=0.12),
        vertices=2400, paper_gaussians=400_000, seed=5,
    ),
    WardrobeItem(
        "fur_vest", "vest",
        Pattern("fur", ((0.55, 0.38, 0.22),), noise=0.35),
        vertices=1100, paper_gaussians=400_000, fur=True, seed=6,
    ),
    # bottoms (beyond the paper, issue 31): paper-scale counts by area, as the tee's density
    WardrobeItem(
        "jeans", "trousers",
        Pattern("denim", ((0.13, 0.21, 0.42), (0.62, 0.68, 0.8)), period=0.012, noise=0.05),
        vertices=2000, paper_gaussians=400_000, seed=7,
    ),
    WardrobeItem(
        "shorts", "shorts",
        Pattern("solid", ((0.72, 0.62, 0.42),), noise=0.1),
        vertices=1500, paper_gaussians=200_000, seed=8,
    ),
    WardrobeItem(
        "skirt", "skirt",
        Pattern("plaid", ((0.14, 0.18, 0.4), (0.08, 0.3, 0.2), (0.85, 0.85, 0.8)), period=0.08, noise=0.05),
        vertices=1600, paper_gaussians=300_000, seed=9,
    ),
)  # fmt: skip


def garment_count(item: WardrobeItem, scale: str, config: GarmentConfig) -> int:
    """Number of Gaussians of ``item`` at ``scale`` ("cpu": ``gaussians_per_garment_cpu``,
    "paper": the paper's Table 2 count)."""
    if scale not in SCALES:
        raise SplatwearError(f"unknown wardrobe scale {scale!r} (known: {', '.join(SCALES)})")
    return item.paper_gaussians if scale == "paper" else config.gaussians_per_garment_cpu


def wardrobe_dir(scale: str = "cpu", body_config: BodyConfig | None = None) -> Path:
    """The folder of the sample wardrobe at ``scale`` built for ``body_config``'s body shape
    (None: the default body's, ``wardrobe-<scale>``; another shape: ``wardrobe-<scale>-body-<digest>``)."""
    from splatwear.garment.drape import body_record
    from splatwear.paths import assets_dir

    record = body_record(body_config or BodyConfig())
    if record == body_record(BodyConfig()):
        return assets_dir() / f"wardrobe-{scale}"
    digest = hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:12]
    return assets_dir() / f"wardrobe-{scale}-body-{digest}"


def _build_key(scale: str, config: GarmentConfig, body_config: BodyConfig) -> str:
    from splatwear.garment.asset import FORMAT_VERSION

    blob = json.dumps(
        {
            "format": FORMAT_VERSION,
            "generator": GENERATOR_VERSION,
            "scale": scale,
            "items": [{**asdict(i), "pattern": i.pattern.to_dict()} for i in WARDROBE],
            "garment": asdict(config),
            "body": asdict(body_config),
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def sample_wardrobe(
    scale: str = "cpu",
    config: GarmentConfig | None = None,
    body_config: BodyConfig | None = None,
    force: bool = False,
    progress_bar: bool | None = None,
) -> dict[str, Path]:
    """``{name: path}`` of the sample garments at ``scale``, building them (with a progress
    bar) when missing, stale or ``force``."""
    from splatwear.progress import progress

    config = config or GarmentConfig()
    body_config = body_config or BodyConfig()
    directory = wardrobe_dir(scale, body_config)
    key = _build_key(scale, config, body_config)
    paths = {item.name: directory / f"{item.name}.garment" for item in WARDROBE}
    manifest = directory / "wardrobe.json"
    if not force and manifest.is_file():
        try:
            stored = json.loads(manifest.read_text())
        except json.JSONDecodeError:
            stored = {}
        if stored.get("key") == key and all((p / "garment.json").is_file() for p in paths.values()):
            return paths
    from splatwear.body import Body
    from splatwear.garment.asset import save_garment
    from splatwear.garment.procedural import BodySurface

    directory.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    body = Body(body_config)
    surface = BodySurface(body)
    timings = {}
    for item in progress(WARDROBE, desc=f"building the {scale} wardrobe", enabled=progress_bar):
        t0 = time.perf_counter()
        garment = make_sample(item, body, scale, config, surface)
        save_garment(garment, paths[item.name], overwrite=True)
        timings[item.name] = round(time.perf_counter() - t0, 2)
        log.info("built %s: %s (%.1f s)", item.name, garment, timings[item.name])
    total = time.perf_counter() - start
    manifest.write_text(json.dumps({"key": key, "scale": scale, "build_seconds": round(total, 1), "garment_seconds": timings}, indent=2) + "\n")
    return paths


def make_sample(item: WardrobeItem, body, scale: str = "cpu", config: GarmentConfig | None = None, surface=None):
    """The sample garment ``item`` made on ``body`` (a :class:`~splatwear.body.Body`) at ``scale``,
    not saved (:func:`sample_wardrobe` builds and caches them all; this makes one, e.g. on a body
    that only one capture uses). ``surface``: that body's BodySurface when already made."""
    from splatwear.garment.procedural import looseness_for, make_garment

    config = config or GarmentConfig()
    return make_garment(
        body,
        item.kind,
        item.pattern,
        looseness=looseness_for(item.kind) + item.extra_looseness,
        n_gaussians=garment_count(item, scale, config),
        name=item.name,
        fur=item.fur,
        target_vertices=item.vertices,
        seed=item.seed,
        config=config,
        surface=surface,
    )


def sample_item(name: str) -> WardrobeItem | None:
    """The sample wardrobe's item called ``name`` (None: no such sample)."""
    return next((item for item in WARDROBE if item.name == name), None)


def resolve_garment(name_or_path: str | Path, scale: str = "cpu", config: GarmentConfig | None = None,
                    body_config: BodyConfig | None = None) -> Path:
    """A path to a ``.garment`` directory, or the name of a sample garment (built if needed, for
    ``body_config``'s body)."""
    path = Path(name_or_path)
    if path.exists() or path.suffix == ".garment" or "/" in str(name_or_path):
        return path
    names = [item.name for item in WARDROBE]
    if str(name_or_path) not in names:
        raise SplatwearError(f"{name_or_path!r} is neither a .garment directory nor a sample garment ({', '.join(names)})")
    return sample_wardrobe(scale, config, body_config)[str(name_or_path)]
