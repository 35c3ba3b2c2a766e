"""``splatwear bench garment_import``: a real garment mesh through ``splatwear garment import``.

Imports ``--mesh`` (default: the DiffAvatar T-shirt of the test data, a CLO-made tee in cm) for
the default avatar and reports what the import detected and did (units, up, kind, girth ratios,
relaxation, simulation-mesh quality, the closest vertex to the skin), its wall time, then plays
the procedural walk for ``--seconds`` with the garment alone and between two sample garments
(``--between``, inner and outer): ms per frame (median), rollbacks, the largest fraction of
particles inside a capsule (sampled every second), mean stretch at the end, layer penetration
(outer-garment particles inside the garment beneath, mean over the samples), and the rest-pose
nesting of the imported garment with its neighbours (:func:`splatwear.garment.layering.nesting_report`).
With ``--md PATH`` a turntable of the imported garment on the avatar is written beside it (PATH.png).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "garment import: a real CLO T-shirt onto the avatar (detection, fit, relaxation, mesh quality), then 10 s of walking alone and layered"


@dataclass
class GarmentImportBenchOptions:
    """What ``splatwear bench garment_import`` imports and simulates (the command-line options)."""

    device: str = "cpu"
    mesh: str = "tests/data/garments/diffavatar_tshirt.obj"  # garment mesh to import
    gaussians: int = 30_000  # Gaussians of the imported garment
    seconds: float = 10.0  # seconds of the walk
    between: str = "singlet,fur_vest"  # sample garments worn inside and outside it
    md: str | None = None  # where the markdown goes (the turntable PNG lies beside it)


def add_arguments(parser) -> None:
    d = GarmentImportBenchOptions()
    parser.add_argument("--mesh", default=d.mesh, help="garment mesh to import (default: the DiffAvatar T-shirt)")
    parser.add_argument("--gaussians", type=number(int, 1), default=d.gaussians, help="Gaussians of the imported garment (default 30000)")
    parser.add_argument("--seconds", type=number(float, 0, low_open=True), default=d.seconds, help="seconds of the walk (default 10)")
    parser.add_argument("--between", default=d.between, help="sample garments worn inside and outside it (default singlet,fur_vest)")


def options_from_args(args) -> GarmentImportBenchOptions:
    """The parsed command line as :class:`GarmentImportBenchOptions`."""
    return fill_options(GarmentImportBenchOptions, args)



def _walk(solver, joints, body, sample_every: int = 40) -> dict:
    times, tunnel, layer = [], [], []
    previous = body.rest_joints
    for k in range(len(joints)):
        t0 = time.perf_counter()
        solver.step(previous, joints[k])
        times.append(time.perf_counter() - t0)
        previous = joints[k]
        if k % sample_every == sample_every - 1:
            tunnel.append(solver.tunnel_fraction(joints[k]))
            layer.append(solver.layer_penetration_fraction())
    return {
        "particles": solver.num_particles,
        "ms_per_frame_median": round(1e3 * float(np.median(times[5:])), 2),
        "rollbacks": int(solver.rollbacks),
        "finite": bool(np.isfinite(solver.positions.cpu().numpy()).all()),
        "tunnel_fraction_max": round(float(max(tunnel)), 5),
        "stretch_end": round(solver.stretch(), 5),
        "layer_penetration_mean": round(float(np.mean(layer)), 5),
    }


def run(options: GarmentImportBenchOptions, config) -> dict:
    import warnings

    from splatwear.bench.sim import _walk_joints
    from splatwear.body import Body
    from splatwear.garment import load_garment, sample_wardrobe, import_garment
    from splatwear.garment.layering import nesting_report
    from splatwear.garment.procedural import BodySurface
    from splatwear.sim import ClothSolver, SimulationWarning

    body = Body(config.body)
    surface = BodySurface(body)
    t0 = time.perf_counter()
    garment, report = import_garment(options.mesh, body, n_gaussians=options.gaussians, config=config, device=options.device, surface=surface)
    import_s = time.perf_counter() - t0
    skin, _, _, _ = surface.signed_distance(garment.vertices.double().numpy())
    frames = int(round(options.seconds / config.sim.dt))
    joints = _walk_joints(body, frames, config)
    inner_name, outer_name = [n.strip() for n in options.between.split(",")]
    wardrobe = sample_wardrobe("cpu", config.garment, config.body)
    inner, outer = load_garment(wardrobe[inner_name]), load_garment(wardrobe[outer_name])
    bv, bf = body.rest_vertices.numpy(), body.triangles.numpy()
    nesting = {
        f"{inner_name} inside it": nesting_report(inner.vertices.numpy(), garment.vertices.numpy(), garment.triangles.numpy(), bv, bf),
        f"it inside {outer_name}": nesting_report(garment.vertices.numpy(), outer.vertices.numpy(), outer.triangles.numpy(), bv, bf),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # counted as rollbacks
        alone = _walk(ClothSolver([garment], body.capsules, config.sim, options.device, rest_joints=body.rest_joints), joints, body)
        layered = _walk(ClothSolver([inner, garment, outer], body.capsules, config.sim, options.device, rest_joints=body.rest_joints), joints, body)
    preview = None
    if getattr(options, "md", None):  # the turntable beside the table
        from PIL import Image

        from splatwear.garment import body_gaussians
        from splatwear.garment.preview import preview_strip

        preview = Path(options.md).with_suffix(".png")
        preview.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(preview_strip([garment.gaussians], body_gaussians(body, "cpu", config.garment, config.body)[0], (0, 60, 120, 180, 240, 300), 240)).save(preview)
    return {
        "machine": machine_summary(options.device),
        "preview": preview.name if preview else None,
        "mesh": Path(options.mesh).name,
        "import_seconds": round(import_s, 1),
        "report": report.lines(),
        "kind": garment.kind,
        "units": report.units,
        "up": report.up,
        "vertices": len(garment.vertices),
        "triangles": len(garment.triangles),
        "gaussians": len(garment.gaussians),
        "min_angle_deg": round(report.quality["min_angle_deg"], 2),
        "min_skin_distance_m": round(float(skin.min()), 5),
        "penetrating_vertices": int((skin < 0).sum()),
        "seconds": options.seconds,
        "walk_alone": alone,
        "walk_layered": {"garments": [inner_name, garment.name, outer_name], **layered},
        "nesting_at_rest": nesting,
    }


def to_markdown(result: dict) -> str:
    a, w = result["walk_alone"], result["walk_layered"]
    lines = [
        "# Garment import benchmark",
        "",
        f"`splatwear bench garment_import` — {result['machine']}; other jobs shared the cores, so wall times are upper bounds.",
        "",
        f"`{result['mesh']}` imported in {result['import_seconds']} s (body surface ready; {result['gaussians']:,} Gaussians): "
        f"{result['units']}, up {result['up']}, kind {result['kind']}, {result['vertices']} vertices / {result['triangles']} triangles, "
        f"min angle {result['min_angle_deg']}°, closest vertex {1e3 * result['min_skin_distance_m']:.1f} mm outside the skin "
        f"({result['penetrating_vertices']} inside). The import's report:",
        "",
        *[f"    {line}" for line in result["report"]],
        "",
        *([f"Turntable of its Gaussians (untextured: the default colour) on the avatar: ![turntable]({result['preview']})", ""] if result.get("preview") else []),
        f"Walk, {result['seconds']:g} s (procedural walk with its blend-in, 30 substeps per 1/40 s frame); tunnel = particles inside a capsule "
        "(max over samples every second), layer penetration = outer particles inside the garment beneath (mean):",
        "",
        "| garments (inner → outer) | particles | ms/frame (median) | rollbacks | finite | tunnel (max) | stretch (end) | layer penetration |",
        "|---|---:|---:|---:|---|---:|---:|---:|",
        f"| {result['kind']} (imported) alone | {a['particles']} | {a['ms_per_frame_median']:.1f} | {a['rollbacks']} | {a['finite']} | "
        f"{a['tunnel_fraction_max']:.2%} | {a['stretch_end']:.2%} | – |",
        f"| {', '.join(w['garments'])} | {w['particles']} | {w['ms_per_frame_median']:.1f} | {w['rollbacks']} | {w['finite']} | "
        f"{w['tunnel_fraction_max']:.2%} | {w['stretch_end']:.2%} | {w['layer_penetration_mean']:.2%} |",
        "",
        "Rest-pose nesting (`nesting_report`: covered inner vertices, those not enclosed by the outer garment, the deepest):",
        "",
        "| pair | covered | penetrating | max penetration |",
        "|---|---:|---:|---:|",
    ]
    for pair, n in result["nesting_at_rest"].items():
        lines.append(f"| {pair} | {n['covered']} | {n['penetrating']} | {1e3 * n['max_penetration_m']:.1f} mm |")
    return "\n".join(lines) + "\n"
