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

``--corpus DIR`` imports every mesh in DIR instead (:data:`~splatwear.garment.mesh_io.MESH_SUFFIXES`;
``--hostile`` adds the meshes :func:`write_hostile_meshes` makes from the T-shirt, ``--dense-scan
N`` a scan of at least N triangles made by subdividing it), each in a process of its own so that
its peak memory is its own: one row per mesh ``{name, input_triangles, repairs, units, up, kind,
vertices, min_angle_deg, relax_frames, rollbacks, seconds, peak_mb, error}`` — ``seconds`` the read
and import (the avatar built apart), ``rollbacks`` those of ``--seconds`` of the walk with the
garment alone, ``peak_mb`` the process's peak RSS (the avatar model included). With ``--md`` a
contact sheet of the corpus turntables lies beside it (PATH.png).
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
    corpus: str | None = None  # a folder of meshes: one row each instead of the single-mesh run
    hostile: bool = False  # --corpus: add the hostile meshes made from the T-shirt
    dense_scan: int = 0  # --corpus: add a scan of at least this many triangles (0: none)


def add_arguments(parser) -> None:
    d = GarmentImportBenchOptions()
    parser.add_argument("--mesh", default=d.mesh, help="garment mesh to import (default: the DiffAvatar T-shirt)")
    parser.add_argument("--gaussians", type=number(int, 1), default=d.gaussians, help="Gaussians of the imported garment (default 30000)")
    parser.add_argument("--seconds", type=number(float, 0, low_open=True), default=d.seconds, help="seconds of the walk (default 10)")
    parser.add_argument("--between", default=d.between, help="sample garments worn inside and outside it (default singlet,fur_vest)")
    parser.add_argument("--corpus", default=None, metavar="DIR", help="import every mesh in DIR, one row each (instead of --mesh)")
    parser.add_argument("--hostile", action="store_true", help="--corpus: add meshes made hostile from the T-shirt (CAD slivers, a scan, a smaller tee)")
    parser.add_argument("--dense-scan", type=number(int, 0), default=d.dense_scan, metavar="N",
                        help="--corpus: add a scan of at least N triangles made by subdividing the T-shirt (default 0: none)")  # fmt: skip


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
    if options.corpus is not None:
        return run_corpus(options, config)
    return _run_one(options, config)


def _run_one(options: GarmentImportBenchOptions, config) -> dict:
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
    if "rows" in result:
        return _corpus_markdown(result)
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


# --------------------------------------------------------------------------- the corpus
def _corpus_meshes(options: GarmentImportBenchOptions, made: Path) -> list[Path]:
    """The corpus folder's meshes (sorted), then the made ones (written into ``made``)."""
    from splatwear.errors import InputError
    from splatwear.garment.mesh_io import MESH_SUFFIXES

    folder = Path(options.corpus)
    if not folder.is_dir():
        raise InputError(folder, "--corpus must be a folder of meshes")
    meshes = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if options.hostile:
        meshes += write_hostile_meshes(Path(options.mesh), made)
    if options.dense_scan:
        meshes.append(write_dense_scan(Path(options.mesh), made / f"dense_scan_{options.dense_scan // 1000}k.ply", options.dense_scan))
    if not meshes:
        raise InputError(folder, f"holds no mesh ({', '.join(MESH_SUFFIXES)})")
    return meshes


_CORPUS_SECTIONS = ("body", "garment", "importer", "sim", "motion")  # the settings a corpus row reads, passed to its process


def run_corpus(options: GarmentImportBenchOptions, config) -> dict:
    """One row per corpus mesh, each imported and walked in a child process (its own peak RSS)."""
    import json
    import os
    import subprocess
    import sys
    import tempfile

    from splatwear.progress import stage_line

    rows = []
    with tempfile.TemporaryDirectory(prefix="splatwear-corpus-") as tmp:
        work = Path(tmp)
        meshes = _corpus_meshes(options, work)
        settings = work / "config.json"
        settings.write_text(json.dumps({k: v for k, v in config.to_dict().items() if k in _CORPUS_SECTIONS}))
        for k, mesh in enumerate(meshes):
            stage_line(f"corpus: {k + 1} of {len(meshes)}: {mesh.name}")
            out = work / f"row{k}.json"
            args = [sys.executable, "-c", "import sys; from splatwear.bench.garment_import import corpus_child; corpus_child(*sys.argv[1:])",
                    str(mesh), str(settings), str(out), str(options.gaussians), str(options.seconds), options.device]  # fmt: skip
            child = subprocess.Popen(args, stdout=subprocess.DEVNULL)
            _, status, usage = os.wait4(child.pid, 0)
            child.returncode = os.waitstatus_to_exitcode(status)
            row = json.loads(out.read_text()) if out.is_file() else {"name": mesh.name, "error": f"the import process ended with code {child.returncode}"}
            row["peak_mb"] = round(usage.ru_maxrss / 1024.0, 1)  # Linux: kB
            rows.append(row)
            stage_line(f"corpus: {mesh.name}: " + (f"error: {row['error']}" if row.get("error") else
                       f"{row['kind']}, {row['vertices']} vertices, min angle {row['min_angle_deg']}°, {row['rollbacks']} rollbacks, {row['seconds']} s, {row['peak_mb']} MB"))  # fmt: skip
        sheet = None
        if options.md:
            sheet = Path(options.md).with_suffix(".png")
            sheet.parent.mkdir(parents=True, exist_ok=True)
            _contact_sheet(rows, work, sheet)
    for row in rows:
        row.pop("preview", None)
    return {"machine": machine_summary(options.device), "corpus": str(options.corpus), "seconds_walked": options.seconds,
            "contact_sheet": sheet.name if sheet else None, "rows": rows}  # fmt: skip


def corpus_row(mesh: Path, config, gaussians: int, seconds: float, device: str, preview: Path | None = None) -> dict:
    """Read, repair and import ``mesh`` (timed, the avatar built apart), walk it ``seconds`` alone
    and write its turntable to ``preview``: one corpus row (``peak_mb`` is the caller's)."""
    import warnings

    from splatwear.bench.sim import _walk_joints
    from splatwear.body import Body
    from splatwear.errors import SplatwearError
    from splatwear.garment import import_garment, read_garment_mesh, validate_garment
    from splatwear.garment.procedural import BodySurface
    from splatwear.sim import ClothSolver, SimulationWarning

    row = {"name": mesh.name, "input_triangles": None, "repairs": None, "units": None, "up": None, "kind": None, "vertices": None,
           "min_angle_deg": None, "relax_frames": None, "rollbacks": None, "seconds": None, "peak_mb": None, "error": None}  # fmt: skip
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        source = read_garment_mesh(mesh, config=config.importer)
        read_s, read_cpu = time.perf_counter() - t0, time.process_time() - c0
        row["input_triangles"], row["repairs"] = source[0].input_triangles, source[1].line().removeprefix("repairs: ")
        body = Body(config.body)
        surface = BodySurface(body)
        t0, c0 = time.perf_counter(), time.process_time()
        garment, report = import_garment(mesh, body, n_gaussians=gaussians, config=config, device=device, surface=surface, source=source)
        validate_garment(garment, config.garment)
        row["seconds"] = round(read_s + time.perf_counter() - t0, 1)
        row["cpu_seconds"] = round(read_cpu + time.process_time() - c0, 1)  # this process's CPU time: the load of other jobs left out
        row.update(units=report.units, up=report.up, kind=report.kind, vertices=len(garment.vertices), min_angle_deg=round(report.quality["min_angle_deg"], 2),
                   relax_frames=report.relax["frames"], relax_rollbacks=report.relax["rollbacks"], body_scale=round(report.body_scale, 3),
                   sliver_guard_dropped=report.sliver_guard_dropped, notes=[n for n in report.notes if "mtl" not in n.lower()])  # fmt: skip
        if report.drape:  # made for a smaller body: worn as the session wears it, draped onto the avatar (cached by the import)
            from splatwear.garment.drape import wear_on

            garment = wear_on(garment, body, config, device)
            row["made_for"] = report.made_for["fitted"]
            row["drape"] = {k: report.drape[k] for k in ("rollbacks", "frames", "seconds", "stretch_mean_by_region")}
        joints = _walk_joints(body, int(round(seconds / config.sim.dt)), config)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SimulationWarning)  # counted as rollbacks
            walk = _walk(ClothSolver([garment], body.capsules, config.sim, device, rest_joints=body.rest_joints), joints, body)
        row["rollbacks"], row["walk_finite"] = walk["rollbacks"], walk["finite"]
        if preview is not None:
            from PIL import Image

            from splatwear.garment import body_gaussians
            from splatwear.garment.preview import preview_strip

            Image.fromarray(preview_strip([garment.gaussians], body_gaussians(body, "cpu", config.garment, config.body)[0], (0, 90, 180, 270), 160)).save(preview)
            row["preview"] = preview.name
    except SplatwearError as exc:
        row["error"] = str(exc)
    return row


def corpus_child(mesh: str, settings: str, out: str, gaussians: str, seconds: str, device: str) -> None:
    """The child process of :func:`run_corpus`: one :func:`corpus_row` written as JSON to ``out``."""
    import json

    from splatwear.config import Config

    config = Config().update(json.loads(Path(settings).read_text()), source=settings)
    preview = Path(out).with_suffix(".png")
    Path(out).write_text(json.dumps(corpus_row(Path(mesh), config, int(gaussians), float(seconds), device, preview)))


def _contact_sheet(rows: list[dict], folder: Path, out: Path) -> None:
    """The corpus turntables one under another, each with its name (and error) above it."""
    from PIL import Image, ImageDraw

    strips = []
    for row in rows:
        image = Image.open(folder / row["preview"]).convert("RGB") if row.get("preview") else Image.new("RGB", (640, 60), "white")
        label = Image.new("RGB", (image.width, 18), "white")
        text = row["name"] + (f": {row['kind']}, {row['vertices']} vertices, {row['rollbacks']} rollbacks" if not row.get("error") else f": error: {row['error'][:100]}")
        ImageDraw.Draw(label).text((4, 3), text, fill="black")
        strips += [label, image]
    width = max(s.width for s in strips)
    sheet = Image.new("RGB", (width, sum(s.height for s in strips)), "white")
    y = 0
    for strip in strips:
        sheet.paste(strip, (0, y))
        y += strip.height
    sheet.save(out)


def _corpus_markdown(result: dict) -> str:
    lines = [
        "# Garment import corpus",
        "",
        f"`splatwear bench garment-import --corpus {result['corpus']}` — {result['machine']}; other jobs shared the cores, so times are upper bounds.",
        f"Each mesh in a process of its own: seconds = read + repair + import (the avatar built apart), rollbacks in {result['seconds_walked']:g} s "
        "of the walk (the garment alone), CPU s = the process's CPU time for the same (other jobs' load left out), "
        "peak = the process's peak RSS (the ~0.8 GB avatar model included).",
        "",
        "| mesh | input triangles | repairs | units | up | kind | vertices | min angle | rollbacks | seconds | CPU s | peak MB | error |",
        "|---|---:|---|---|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in result["rows"]:
        cells = [r["name"], f"{r['input_triangles']:,}" if r.get("input_triangles") else "–", r.get("repairs") or "–", r.get("units") or "–",
                 r.get("up") or "–", r.get("kind") or "–", r.get("vertices") or "–", f"{r['min_angle_deg']}°" if r.get("min_angle_deg") else "–",
                 r["rollbacks"] if r.get("rollbacks") is not None else "–", r.get("seconds") or "–", r.get("cpu_seconds") or "–", r.get("peak_mb") or "–",
                 r.get("error") or ""]  # fmt: skip
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    lines += ["", "What else each import reported (relaxation frames; a garment made for a smaller body: the body estimated from its girths "
              "(chest / waist / hips cm, the avatar's height), the drape onto the avatar (rollbacks, mean stretch of chest / waist / hips) and "
              "any uniform scale left; triangles the sliver guard dropped; notes):", "",
              "| mesh | relaxation frames | made for | drape | uniform scale | guard dropped | notes |", "|---|---:|---|---|---:|---:|---|"]  # fmt: skip
    for r in result["rows"]:
        if r.get("error") is None:
            made = r.get("made_for")
            made = f"{made['chest_cm']:.0f} / {made['waist_cm']:.0f} / {made['hips_cm']:.0f}" if made else "the avatar"
            drape = r.get("drape")
            drape = (f"{drape['rollbacks']} rollbacks; " + " / ".join(f"{100 * drape['stretch_mean_by_region'][k]:+.1f} %" for k in ("chest", "waist", "hips")
                                                                      if k in drape["stretch_mean_by_region"])) if drape else "–"  # fmt: skip
            lines.append(f"| {r['name']} | {r['relax_frames']} | {made} | {drape} | {r['body_scale']:g} | {r['sliver_guard_dropped']} | "
                         + "; ".join(r["notes"]).replace("|", "/") + " |")  # fmt: skip
    if result.get("contact_sheet"):
        lines += ["", f"Contact sheet of the turntables (front, side, back, side): ![corpus]({result['contact_sheet']})"]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- meshes made hostile
def _sqrt3_subdivide(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """√3-subdivision (Kobbelt 2000), positions not smoothed: a vertex at each triangle's centroid,
    then every interior old edge flipped to join the two centroids beside it (boundary edges keep
    their triangle): three times the triangles, near-uniform (no needles)."""
    from splatwear.garment.geometry import unique_edges

    c = len(v) + np.arange(len(f))
    v = np.concatenate([v, v[f].mean(axis=1)])
    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero(count[face_edge] == 1)
    out = [np.stack([f[t, k], f[t, (k + 1) % 3], c[t]], axis=1)]  # boundary edge k of t with its centroid
    t, k = np.nonzero(count[face_edge] == 2)
    order = np.argsort(face_edge[t, k], kind="stable")
    t1, t2 = t[order].reshape(-1, 2).T
    k1 = k[order].reshape(-1, 2)[:, 0]
    a, b = f[t1, k1], f[t1, (k1 + 1) % 3]  # t1 traverses a → b: its centroid is on the left, t2's on the right
    out += [np.stack([a, c[t2], c[t1]], axis=1), np.stack([c[t2], b, c[t1]], axis=1)]
    return v, np.concatenate(out)


def _read_plain(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Welded vertices and triangles of a mesh file (no repair)."""
    import trimesh

    mesh = trimesh.load(path, process=False, force="mesh")
    mesh.merge_vertices(merge_tex=True, merge_norm=True)  # by position only: UV seams joined (noise must not open them)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def _stripes(v: np.ndarray) -> np.ndarray:
    """uint8 (V, 4) vertex colours: horizontal stripes 4 cm apart (a scan's colour)."""
    band = (np.floor(v[:, 1] / 0.04) % 2)[:, None]
    rgb = band * np.array([0.85, 0.3, 0.2]) + (1 - band) * np.array([0.95, 0.9, 0.8])
    return np.concatenate([(rgb * 255).astype(np.uint8), np.full((len(v), 1), 255, np.uint8)], axis=1)


def write_dense_scan(source: Path, out: Path, triangles: int, seed: int = 0) -> Path:
    """A raw-scan stand-in of at least ``triangles`` triangles from the garment at ``source`` (cm,
    Y-up): subdivided (1→4 and √3 steps: near-uniform, as a reconstruction's) to the smallest count reaching it,
    0.2 mm of noise (a structured-light scanner's), striped vertex colours, 1 % of triangles zero-area (a repeated corner), in metres,
    Z-up, binary PLY."""
    import trimesh

    v, f = _read_plain(source)
    v = v * 0.01
    best = None
    for fours in range(8):
        for threes in range(8):
            n = len(f) * 4**fours * 3**threes
            if n >= triangles and (best is None or n < best[0]):
                best = (n, fours, threes)
    _, fours, threes = best
    for _ in range(fours):
        v, f = trimesh.remesh.subdivide(v, f)
    for _ in range(threes):
        v, f = _sqrt3_subdivide(v, f)
    rng = np.random.default_rng(seed)
    v = v + rng.normal(0.0, 0.0002, v.shape)
    bad = rng.random(len(f)) < 0.01
    f = f.copy()
    f[bad, 2] = f[bad, 0]
    colours = _stripes(v)
    v = v[:, [0, 2, 1]] * [1.0, -1.0, 1.0]  # Y-up → Z-up (front −Y), as scanners and anny
    trimesh.Trimesh(v, f, vertex_colors=colours, process=False).export(out)
    return out


def write_hostile_meshes(source: Path, folder: Path, seed: int = 0) -> list[Path]:
    """Meshes made hostile from the garment at ``source`` (cm, Y-up), written into ``folder``:

    - ``cad_slivers.obj``: a CAD export — 400 triangles split at a point 1e-4 of an edge from
      that edge (slivers and needles), 200 triangles written with their own vertices 1e-6 m
      apart (near-duplicates), 50 zero-area and 50 duplicate triangles, 100 flipped, a fin;
    - ``scan_dense.ply``: a scan — subdivided twice (≥ 50k triangles), 1 mm noise, striped vertex
      colours, zero-area faces, three small holes, a crumb and an inner wall 3 mm inside, metres, Z-up;
    - ``small_tee.obj``: the garment at 0.8 of its size (made for a smaller body).
    """
    import trimesh

    rng = np.random.default_rng(seed)
    v, f = _read_plain(source)
    out = []
    # CAD export
    cv, cf = v.copy(), f.copy()
    split = rng.choice(len(cf), 400, replace=False)
    t = 1e-4
    p = (1 - t) * (0.5 * (cv[cf[split, 0]] + cv[cf[split, 1]])) + t * cv[cf[split, 2]]  # just off edge 0–1
    k = len(cv) + np.arange(len(split))
    cv = np.concatenate([cv, p])
    a, b, c = cf[split].T
    cf = np.concatenate([np.delete(cf, split, axis=0), np.stack([a, k, c], 1), np.stack([k, b, c], 1)])  # edge 0–1 stays whole on the neighbour: a T-junction sliver
    own = rng.choice(len(cf), 200, replace=False)
    copies = cv[cf[own]].reshape(-1, 3) + rng.normal(0.0, 1e-4, (3 * len(own), 3))  # 1e-6 m in cm
    cf[own] = len(cv) + np.arange(3 * len(own)).reshape(-1, 3)
    cv = np.concatenate([cv, copies])
    zero = np.stack([cf[:50, 0], cf[:50, 1], cf[:50, 0]], axis=1)
    flipped = rng.choice(len(cf), 100, replace=False)
    cf[flipped] = cf[flipped, ::-1]
    fin_tip = len(cv)
    cv = np.concatenate([cv, [cv[cf[7, 0]] + [0.0, 0.0, 3.0]]])
    cf = np.concatenate([cf, zero, cf[100:150], [[cf[7, 0], cf[7, 1], fin_tip]]])
    path = folder / "cad_slivers.obj"
    trimesh.Trimesh(cv, cf, process=False).export(path)
    out.append(path)
    # scan
    sv, sf = v * 0.01, f
    for _ in range(2):
        sv, sf = trimesh.remesh.subdivide(sv, sf)
    sv = sv + rng.normal(0.0, 0.001, sv.shape)
    normals = trimesh.Trimesh(sv, sf, process=False).vertex_normals
    holes = []
    for centre in rng.choice(len(sf), 3, replace=False):
        d = np.linalg.norm(sv[sf].mean(axis=1) - sv[sf[centre]].mean(axis=0), axis=1)
        holes.append(np.flatnonzero(d < 0.008))
    keep = np.ones(len(sf), dtype=bool)
    keep[np.concatenate(holes)] = False
    patch = sf[(np.linalg.norm(sv[sf].mean(axis=1) - sv[sf[len(sf) // 3]].mean(axis=0), axis=1) < 0.06)]
    inner = sv - 0.003 * normals * np.sign(np.einsum("ij,ij->i", normals, sv - sv.mean(axis=0)))[:, None]  # 3 mm towards the inside
    crumb = sv[sf[0]] + [0.3, 0.3, 0.3]
    sf = sf[keep].copy()
    bad = rng.random(len(sf)) < 0.005
    sf[bad, 1] = sf[bad, 0]
    allv = np.concatenate([sv, inner, crumb])
    allf = np.concatenate([sf, patch + len(sv), [[2 * len(sv), 2 * len(sv) + 1, 2 * len(sv) + 2]]])
    colours = _stripes(allv)
    allv = allv[:, [0, 2, 1]] * [1.0, -1.0, 1.0]  # Z-up
    path = folder / "scan_dense.ply"
    trimesh.Trimesh(allv, allf, vertex_colors=colours, process=False).export(path)
    out.append(path)
    # made for a smaller body
    path = folder / "small_tee.obj"
    trimesh.Trimesh(v * 0.8, f, process=False).export(path)
    out.append(path)
    return out
