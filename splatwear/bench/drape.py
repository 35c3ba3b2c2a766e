"""``splatwear bench drape``: every sample garment and the imported DiffAvatar tee draped onto
a few bodies (docs/fit.md).

Per (garment, body): the drape (the garment's own body morphing into the target over
``drape.morph_seconds``, then ``settle_seconds``; the cache off) — CPU wall seconds, solver
rollbacks, vertices the last pass moved out of the skin, the smallest signed skin distance
after it — the fit map's area-weighted mean and max principal strain over the whole garment
and its chest and hips stretch and ease (a bottom has no chest region), then ``--seconds`` of
the procedural walk with the draped garment (rollbacks, max tunnel fraction). Bodies: the measurement files of
``tests/data/bodies/*.toml`` when present (fitted by :mod:`splatwear.body.fit`), else
phenotype variants of the default body (named as such in the report).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

__all__ = ["DESCRIPTION", "add_arguments", "run", "to_markdown", "DrapeBenchOptions", "options_from_args", "PHENOTYPE_BODIES"]

DESCRIPTION = "draping: sample garments and the imported tee on several bodies (drape time, stretch, rollbacks, 10 s walk)"

# Phenotype variants used when no measurement files are given: name → BodyConfig fields.
PHENOTYPE_BODIES = {
    "default": {},
    "slim (weight 0)": {"weight": 0.0},
    "heavy (weight 1)": {"weight": 1.0},
    "heavy, muscular (weight 1, muscle 1)": {"weight": 1.0, "muscle": 1.0},
    "tall man (gender 0, height 1)": {"gender": 0.0, "height": 1.0},  # anny's gender: 0 male … 1 female (docs/body.md)
    "petite woman (gender 1, height 0)": {"gender": 1.0, "height": 0.0},
}
BODY_FILES = "tests/data/bodies"


@dataclass
class DrapeBenchOptions:
    """What ``splatwear bench drape`` measures (the command-line options; see ``--help``)."""

    device: str = "cpu"
    garments: str = ""  # comma-separated sample names / .garment paths ("" = every sample garment)
    imported: str = "tests/data/garments/diffavatar_tshirt.obj"  # a garment mesh imported on the default body and draped too ("" = none)
    bodies: str = ""  # comma-separated measurement TOMLs ("" = tests/data/bodies/*.toml, else the phenotype variants)
    seconds: float = 10.0  # seconds of walk with each draped garment
    threads: int = 1  # torch CPU threads


def add_arguments(parser) -> None:
    d = DrapeBenchOptions()
    parser.add_argument("--garments", default=d.garments, help="comma-separated sample names or .garment paths (default: every sample garment)")
    parser.add_argument("--imported", default=d.imported, help="a garment mesh to import on the default body and drape too ('' for none)")
    parser.add_argument("--bodies", default=d.bodies, help=f"comma-separated measurement TOMLs (default: {BODY_FILES}/*.toml, else phenotype variants)")
    parser.add_argument("--seconds", type=number(float, 0), default=d.seconds, help="seconds of walk with each draped garment (default 10)")
    parser.add_argument("--threads", type=number(int, 1), default=d.threads, help="torch CPU threads (default 1)")


def options_from_args(args) -> DrapeBenchOptions:
    """The parsed command line as :class:`DrapeBenchOptions`."""
    return fill_options(DrapeBenchOptions, args)


def _bodies(options: DrapeBenchOptions, config) -> tuple[str, dict]:
    """(what the bodies are, name → BodyConfig)."""
    import dataclasses

    files = [Path(p) for p in options.bodies.split(",") if p.strip()] or sorted(Path(BODY_FILES).glob("*.toml"))
    if files:
        from splatwear.body import load_body_file

        return "fitted to the measurement files", {f.stem: load_body_file(f, config.body, config.body_fit) for f in files}
    return "phenotype variants of the default body (no measurement files)", {name: dataclasses.replace(config.body, **v) for name, v in PHENOTYPE_BODIES.items()}


def _garments(options: DrapeBenchOptions, config) -> list:
    from splatwear.body import Body
    from splatwear.garment import WARDROBE, import_garment, load_garment, resolve_garment

    names = [n.strip() for n in options.garments.split(",") if n.strip()] or [w.name for w in WARDROBE]
    garments = [load_garment(resolve_garment(n, config=config.garment), config.garment) for n in names]
    if options.imported:
        garment, _ = import_garment(options.imported, Body(), config=config, device=options.device)
        garments.append(garment)
    return garments


def _walk(garment, body, seconds: float, config, device: str) -> dict:
    """Rollbacks and the largest tunnel fraction of ``seconds`` of the procedural walk with ``garment`` alone."""
    import warnings

    from splatwear.bench.garment_import import _walk as walk
    from splatwear.bench.sim import _walk_joints
    from splatwear.sim import ClothSolver, SimulationWarning

    frames = int(round(seconds / config.sim.dt))
    if frames == 0:
        return {"walk_rollbacks": None, "walk_tunnel_max": None}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # counted in the rollbacks
        out = walk(ClothSolver([garment], body.capsules, config.sim, device, rest_joints=body.rest_joints), _walk_joints(body, frames, config), body)
    return {"walk_rollbacks": out["rollbacks"], "walk_tunnel_max": out["tunnel_fraction_max"]}


def run(options: DrapeBenchOptions, config) -> dict:
    import dataclasses

    import numpy as np
    import torch

    from splatwear.body import Body
    from splatwear.garment.drape import drape_garment, garment_body_config
    from splatwear.garment.fitmap import fit_map, too_small
    from splatwear.progress import progress

    torch.set_num_threads(options.threads)
    config = dataclasses.replace(config, drape=dataclasses.replace(config.drape, cache=False))
    what, bodies = _bodies(options, config)
    garments = _garments(options, config)
    sources = {}
    rows = []
    for body_name, body_config in progress(list(bodies.items()), "bodies"):
        start = time.perf_counter()
        body = Body(body_config)
        build = time.perf_counter() - start
        for garment in garments:
            source_config = garment_body_config(garment)
            key = repr(source_config)
            sources.setdefault(key, Body(source_config))
            cpu = time.process_time()
            draped, result = drape_garment(garment, body, config, options.device, source=sources[key])
            cpu = time.process_time() - cpu
            fm = fit_map(garment, draped.vertices.numpy(), body, config, rollbacks=result.rollbacks)
            area = fm.extra["area"]
            chest, hips = fm.regions.get("chest"), fm.regions.get("hips")
            rows.append({
                "body": body_name, "garment": garment.name, "vertices": len(garment.vertices), "body_build_s": round(build, 2),
                "drape_s": round(result.seconds, 2), "drape_cpu_s": round(cpu, 2), "frames": result.frames, "rollbacks": result.rollbacks,
                "pushed_out": result.pushed_out, "min_skin_distance_mm": round(1000 * result.min_skin_distance, 3),
                "stretch_mean": round(float(np.average(fm.stretch, weights=area)), 4), "stretch_max": round(float(fm.stretch.max()), 4),
                "stretch_p99": round(float(np.percentile(fm.stretch, 99)), 4),
                "chest_stretch": round(chest.stretch_mean, 4) if chest else None, "chest_ease_cm": round(chest.ease_cm, 1) if chest else None,
                "hips_stretch": round(hips.stretch_mean, 4) if hips else None, "hips_ease_cm": round(hips.ease_cm, 1) if hips else None,
                "too_small": too_small(fm, config), **_walk(draped, body, options.seconds, config, options.device),
            })  # fmt: skip
    return {"machine": machine_summary(options.device), "bodies": what, "body_configs": {k: dataclasses.asdict(v) for k, v in bodies.items()},
            "seconds_walked": options.seconds, "morph_seconds": config.drape.morph_seconds, "settle_seconds": config.drape.settle_seconds, "rows": rows}  # fmt: skip


def to_markdown(result: dict) -> str:
    rows = result["rows"]
    lines = [
        "# Draping garments onto other bodies (`splatwear bench drape`)", "",
        f"{result['machine']}. Bodies: {result['bodies']}. Each drape: {result['morph_seconds']:g} s of the garment's own body morphing "
        f"into the target, then {result['settle_seconds']:g} s of settling (30 substeps per 1/40 s frame), then the last pass puts any vertex "
        f"still inside the skin onto it (+2 mm; `pushed`); then {result['seconds_walked']:g} s of the procedural walk with the draped garment. "
        "Stretch: the largest principal strain per triangle against the garment's own rest shape (area-weighted mean, 99th percentile, max); "
        "chest / hips ease: the garment's girth minus the body's at the chest / fullest-hips level, – where the garment has no such region (docs/fit.md). Drape time: wall (CPU) seconds of the simulation.", "",
        "| body | garment | V | drape s (CPU) | rollbacks | pushed | min skin mm | stretch mean | stretch p99 | stretch max | chest stretch | chest ease cm | hips stretch | hips ease cm | walk rollbacks | walk tunnel max | too small |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]  # fmt: skip
    for r in rows:
        pct = lambda x: "–" if x is None else f"{100 * x:.1f} %"  # noqa: E731
        cm = lambda x: "–" if x is None else x  # noqa: E731
        lines.append(f"| {r['body']} | {r['garment']} | {r['vertices']} | {r['drape_s']:.2f} ({r['drape_cpu_s']:.2f}) | {r['rollbacks']} | {r['pushed_out']} | "
                     f"{r['min_skin_distance_mm']:.2f} | {pct(r['stretch_mean'])} | {pct(r['stretch_p99'])} | {pct(r['stretch_max'])} | {pct(r['chest_stretch'])} | "
                     f"{cm(r['chest_ease_cm'])} | {pct(r['hips_stretch'])} | {cm(r['hips_ease_cm'])} | {r['walk_rollbacks']} | {r['walk_tunnel_max']} | {r['too_small'] or ''} |")  # fmt: skip
    total = len(rows)
    clean = sum(r["rollbacks"] == 0 and r["min_skin_distance_mm"] >= 0 and r["walk_rollbacks"] in (0, None) for r in rows)
    lines += ["", f"{clean} of {total} pairs: 0 drape rollbacks, every vertex outside the skin, 0 walk rollbacks."]
    return "\n".join(lines) + "\n"
