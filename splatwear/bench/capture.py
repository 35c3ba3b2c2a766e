"""``splatwear bench capture``: the dual reconstruction on synthetic captures of sample garments.

For each garment: a synthetic capture (``capture synth`` defaults; not timed), then
``capture build`` with the unconditional fit #2 as well (same seeds and budget; not counted in
``minutes``), scored against the truth the capture keeps aside:

- ``chamfer_mm``: symmetric surface Chamfer (mean of both directions, 20k samples each) of the
  fitted mesh and the true mesh, the fitted mesh mapped back into the true frame through the
  estimated placement and the true similarity (so it scores the shape; ``placement_mm``, the
  mean distance between where the true mesh's vertices land through both transforms and where
  they are, scores the placement);
- ``psnr_heldout``: fit #2 on the held-out views as the capture scene shows it (whole image,
  black background; only the Gaussians of the garment triangles the view sees past the mannequin
  drawn, as fit #2 trains and the try-on draws them: :func:`~splatwear.capture.conditional.scene_scores`);
  ``psnr_heldout_all_drawn``: the same views with every Gaussian drawn and no mannequin;
- ``psnr_visible_conditional`` / ``_unconditional``: that render scored only where a garment
  triangle is visible, fit #2 with and without conditional rendering;
- the mesh: vertices, triangles, min angle, self-intersections, vertices inside the rest body;
  ``walk``: 10 s of the walk clip with the cloth solver, rollbacks counted;
- ``minutes``: wall minutes of the build (all stages) on this machine; ``cpu_minutes`` the
  build process's CPU minutes (what it costs when other work shares the cores);
- ``chamfer_avatar_mm``: the Chamfer of the garment as it is worn — its mesh in the avatar's
  world, shape and placement together — against the true mesh (the synthetic mannequin is the
  avatar's torso, so the truth's frame is the avatar's world); ``mannequin`` and ``phone`` say
  what the capture was.

With ``--videos room,plain`` the bench also films each backdrop as a phone would (``capture
synth --video`` at its defaults: 300 frames, 30 fps, 720p) and runs ``capture run`` on the clip
with no other option (automatic masks, automatic placement); those rows add the prepare step's
registration and mask IoU against the true masks.

With ``--mannequins phenotype,headless,dress_form`` the bench films each garment of
``--mannequin-garments`` (bad_books, longsleeve) on each of :data:`MANNEQUINS` (mannequins
unlike the avatar: another anny body, a form, a stand, a finish) with the ``--phone`` settings
(:data:`splatwear.config.PHONES`, ``harsh`` by default) and runs ``capture run`` on the clip
with no other option. The truth is then the garment as it sits on the mannequin's body, and as
worn on the avatar it is that garment draped onto the avatar (``garment.drape.wear_on``), the
build's garment draped the same way from the body it records: ``chamfer_avatar_mm`` compares
the two. Those rows add the mannequin's true height and the height of the body the build
settled on (``height_error_cm``), and a build that stops is a row with its error.
"""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

from dataclasses import dataclass

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.config import PHONES, with_phone
from splatwear.errors import SplatwearError
from splatwear.parsing import number

DESCRIPTION = "capture build on synthetic captures: Chamfer to the true mesh, PSNR, conditional vs unconditional, mesh checks, walk"

__all__ = ["DESCRIPTION", "CaptureBenchOptions", "add_arguments", "options_from_args", "run", "to_markdown", "score_capture", "MANNEQUINS"]

MANNEQUINS = {  # --mannequins: name → (what it is, SynthCaptureConfig fields, finish of synth.MANNEQUIN_MATERIALS)
    "phenotype": ("another body (gender 0.1, weight 0.7) with a head, matte",
                  {"mannequin_body": "gender=0.1,weight=0.7", "mannequin_form": "head"}, "matte"),
    "headless": ("another body (gender 0.3, muscle 0.7, weight 0.4), headless, glossy black, on a stand pole",
                 {"mannequin_body": "gender=0.3,muscle=0.7,weight=0.4", "mannequin_form": "torso", "mannequin_pole": True}, "glossy-black"),
    "dress_form": ("an armless dress form, another body (gender 0.9, weight 0.35, height 0.65), white, on a stand pole",
                   {"mannequin_body": "gender=0.9,weight=0.35,height=0.65", "mannequin_form": "dress_form", "mannequin_pole": True}, "white"),
}  # fmt: skip


@dataclass
class CaptureBenchOptions:
    """What ``splatwear bench capture`` captures, builds and walks (the command-line options)."""

    device: str = "cpu"
    garments: str = "pigeons,longsleeve,singlet"  # sample garments to capture (comma-separated)
    work: str = "bench-capture"  # folder for the captures and builds (reused: finished stages are skipped)
    seconds: float = 10.0  # seconds of the walk
    videos: str = ""  # backdrops filmed as phone clips and run through capture run (comma-separated: room, plain)
    video_garment: str = "bad_books"  # sample garment of the clips
    mannequins: str = ""  # mannequins of MANNEQUINS filmed as phone clips and run through capture run (comma-separated)
    mannequin_garments: str = "bad_books,longsleeve"  # sample garments filmed on each of them
    phone: str = "harsh"  # the phone settings of those clips (splatwear.config.PHONES)
    mannequin_backdrop: str = "room"  # their backdrop: room or plain


def add_arguments(parser) -> None:
    d = CaptureBenchOptions()
    parser.add_argument("--garments", default=d.garments, help=f"sample garments to capture (comma-separated; default {d.garments})")
    parser.add_argument("--work", default=d.work, help="folder for the captures and builds (reused: finished stages are skipped)")
    parser.add_argument("--seconds", type=number(float, 0, low_open=True), default=d.seconds, help=f"seconds of the walk (default {d.seconds:g})")
    parser.add_argument("--videos", default=d.videos, help="also film these backdrops as phone clips and run capture run on them (room,plain)")
    parser.add_argument("--video-garment", default=d.video_garment, help=f"sample garment of the clips (default {d.video_garment})")
    parser.add_argument("--mannequins", default=d.mannequins, help=f"also film garments on these mannequins unlike the avatar ({','.join(MANNEQUINS)}) and run capture run")
    parser.add_argument("--mannequin-garments", default=d.mannequin_garments, help=f"sample garments filmed on each mannequin (default {d.mannequin_garments})")
    parser.add_argument("--phone", default=d.phone, help=f"phone settings of the mannequin clips, config.PHONES (default {d.phone})")
    parser.add_argument("--mannequin-backdrop", default=d.mannequin_backdrop, choices=("room", "plain"), help=f"backdrop of the mannequin clips (default {d.mannequin_backdrop})")


def options_from_args(args) -> CaptureBenchOptions:
    """The parsed command line as :class:`CaptureBenchOptions`."""
    return fill_options(CaptureBenchOptions, args)


def score_capture(capture: Path, report: dict) -> dict:
    """Chamfer (mm) of the build's mesh and of its template before the fit, and the placement
    error (mm), against the capture's truth; with the loaded garment."""
    from splatwear.capture import chamfer_mm, Similarity
    from splatwear.garment import load_garment

    truth = json.loads((capture / "truth.json").read_text())
    to_dataset = Similarity(truth["scale"], np.asarray(truth["rotation"]), np.asarray(truth["translation"]))
    world = Similarity.from_dict(report["stages"]["world"]["similarity"])
    with np.load(capture / "truth_mesh.npz") as m:
        tv, tf = m["vertices"].astype(np.float64), m["triangles"]
    g = load_garment(report["garment"])
    back = world.inverse().then(to_dataset.inverse())
    chamfer = chamfer_mm(back.points(g.vertices.double().numpy()), g.triangles.numpy(), tv, tf)
    with np.load(Path(report["work"]) / "template.npz") as m:
        before = chamfer_mm(back.points(m["template_vertices"]), m["template_triangles"], tv, tf)
    placement = 1e3 * np.linalg.norm(to_dataset.then(world).points(tv) - tv, axis=1)
    return {"chamfer": chamfer, "template_chamfer_mm": before["chamfer_mm"], "placement_mm": float(placement.mean()),
            "placement_max_mm": float(placement.max()), "garment": g}  # fmt: skip


def run(options: CaptureBenchOptions, config) -> dict:
    import copy

    from splatwear.bench.sim import _walk_joints
    from splatwear.body import Body
    from splatwear.capture import build_garment
    from splatwear.capture.pipeline import run_capture
    from splatwear.capture.synth import synth_capture
    from splatwear.garment import WARDROBE, load_garment

    work = Path(options.work)
    work.mkdir(parents=True, exist_ok=True)
    kinds = {item.name: item.kind for item in WARDROBE}
    backdrops = [b.strip() for b in options.videos.split(",") if b.strip()]
    names = [n.strip() for n in options.garments.split(",") if n.strip()]
    for name in names + ([options.video_garment] if backdrops else []):
        if name not in kinds:
            raise SplatwearError(f"bench capture: unknown sample garment {name!r} (known: {', '.join(kinds)})")
    for backdrop in backdrops:
        if backdrop not in ("room", "plain"):
            raise SplatwearError(f"bench capture: --videos takes room and plain, got {backdrop!r}")
    mannequins = [m.strip() for m in options.mannequins.split(",") if m.strip()]
    mannequin_garments = [n.strip() for n in options.mannequin_garments.split(",") if n.strip()] if mannequins else []
    for mannequin in mannequins:
        if mannequin not in MANNEQUINS:
            raise SplatwearError(f"bench capture: unknown mannequin {mannequin!r} (known: {', '.join(MANNEQUINS)})")
    for name in mannequin_garments:
        if name not in kinds:
            raise SplatwearError(f"bench capture: unknown sample garment {name!r} (known: {', '.join(kinds)})")
    if mannequins and options.phone not in PHONES:
        raise SplatwearError(f"bench capture: unknown phone {options.phone!r} (known: {', '.join(PHONES)})")
    body = Body(config.body)
    joints = _walk_joints(body, int(round(options.seconds / config.sim.dt)), config)
    rows = []
    for name in names:
        capture = work / f"{name}-capture"
        if not (capture / "truth.json").is_file():
            synth_capture(name, capture, config.synth, overwrite=True)
        t0 = time.perf_counter()
        report = build_garment(capture, kinds[name], work / f"{name}.garment", config, compare_unconditional=True, device=options.device)
        score = score_capture(capture, report)
        synth = config.synth
        rows.append(_row(name, kinds[name], score.pop("garment"), _truth_mesh(capture), report, score, (time.perf_counter() - t0) / 60,
                         body, joints, config, options,
                         phone=f"{len(synth.rings) * synth.views_per_ring} stills, {round(synth.long_side * 9 / 16)}×{synth.long_side} px"))  # fmt: skip
    for backdrop in backdrops:
        clip = work / f"video-{backdrop}"
        synth = copy.deepcopy(config.synth)
        synth.backdrop = backdrop
        if not (clip / "truth.json").is_file():
            synth_capture(options.video_garment, clip, synth, video=True, overwrite=True)
        t0 = time.perf_counter()
        report = run_capture(clip / "orbit.mp4", kinds[options.video_garment], work / f"video-{backdrop}.garment", config,
                             overwrite=True, device=options.device)  # fmt: skip
        row = _row(f"{options.video_garment} ({backdrop} video)", kinds[options.video_garment], load_garment(report["garment"]),
                   _truth_mesh(clip), report, None, (time.perf_counter() - t0) / 60, body, joints, config, options, phone=_clip_phone(synth))  # fmt: skip
        rows.append(row | {"backdrop": backdrop} | _prepared_columns(report, clip))
    for mannequin in mannequins:
        for name in mannequin_garments:
            rows.append(_mannequin_row(name, kinds[name], mannequin, work, body, joints, config, options))
    return {"device": machine_summary(options.device), "garments": rows}


def _clip_phone(synth) -> str:
    """What a synthetic clip's phone was, in words."""
    return (f"{synth.video_frames} frames, {synth.video_fps} fps, {round(synth.video_long_side * 9 / 16)}×{synth.video_long_side} "
            f"(rendered at {synth.video_render_long_side} px), H.264")  # fmt: skip


def _truth_mesh(capture: Path) -> tuple[np.ndarray, np.ndarray]:
    """The true garment mesh a synthetic capture keeps aside (true frame): vertices (V, 3), triangles (F, 3)."""
    with np.load(capture / "truth_mesh.npz") as m:
        return m["vertices"].astype(np.float64), m["triangles"]


def _prepared_columns(report: dict, clip: Path) -> dict:
    """The prepare step's columns of a clip's row: registration, mask method and IoU against the true masks, warnings."""
    from splatwear.bench.capture_prepare import score_against_truth

    prepared = score_against_truth(report["dataset_folder"], clip)
    masks = json.loads((Path(report["dataset_folder"]) / "prepare.json").read_text())
    return {"masks": masks["masks"]["method"], "registered": masks["sfm"]["registered"], "frames_prepared": masks["sfm"]["total"],
            "mask_iou_mean": round(prepared["mask_iou"]["mean"], 4), "mask_iou_min": round(prepared["mask_iou"]["min"], 4),
            "warnings": report.get("warnings", [])}  # fmt: skip


def _body_height(body) -> float:
    """A Body's rest height (m), floor to crown."""
    y = body.rest_vertices[:, 1]
    return float(y.max() - y.min())


def _mannequin_row(name: str, kind: str, mannequin: str, work: Path, body, joints, config, options) -> dict:
    """A garment filmed on one of :data:`MANNEQUINS` with the ``--phone`` settings, through
    ``capture run`` with no other option; as worn, both it and the truth are draped onto the
    avatar (module docstring). A build that stops is a row with ``build`` its error."""
    import dataclasses

    from splatwear.body import Body
    from splatwear.capture.pipeline import run_capture
    from splatwear.capture.synth import MANNEQUIN_MATERIALS, mannequin_garment, synth_capture
    from splatwear.garment import load_garment
    from splatwear.garment.drape import garment_body_config, wear_on

    what, fields, finish = MANNEQUINS[mannequin]
    colour, gloss = MANNEQUIN_MATERIALS[finish]
    synth = dataclasses.replace(with_phone(config.synth, options.phone), backdrop=options.mannequin_backdrop, mannequin_colour=colour,
                                mannequin_gloss=gloss, **fields)  # fmt: skip
    clip = work / f"{mannequin}-{name}-{options.phone}-{options.mannequin_backdrop}"
    if not (clip / "truth.json").is_file():
        synth_capture(name, clip, synth, video=True, overwrite=True)
    truth = json.loads((clip / "truth.json").read_text())
    base = {"name": f"{name} on {mannequin}", "kind": kind, "mannequin": f"{mannequin}: {what}", "backdrop": options.mannequin_backdrop,
            "phone": f"{options.phone} phone: {_clip_phone(synth)}", "phone_effects": truth["video"].get("phone", {}),
            "height_true_m": truth["mannequin"]["height_m"]}  # fmt: skip
    t0 = time.perf_counter()
    try:
        report = run_capture(clip / "orbit.mp4", kind, work / f"{clip.name}.garment", config, overwrite=True, device=options.device)
        captured = load_garment(report["garment"])
        worn = wear_on(captured, body, config, options.device)
    except SplatwearError as exc:
        return base | {"build": f"failed: {exc}", "wall_minutes_this_run": round((time.perf_counter() - t0) / 60, 2)}
    truth_worn = wear_on(mannequin_garment(name, synth)[0], body, config, options.device)
    row = _row(base["name"], kind, worn, (truth_worn.vertices.double().numpy(), truth_worn.triangles.numpy()), report, None,
               (time.perf_counter() - t0) / 60, body, joints, config, options, phone=base["phone"])  # fmt: skip
    estimate = report["stages"]["world"].get("mannequin") or {}
    height = _body_height(Body(garment_body_config(captured)))
    return row | base | _prepared_columns(report, clip) | {
        "build": "ok", "mannequin_fit_accepted": bool(estimate.get("accepted")), "mannequin_fit_height_m": estimate.get("height_m"),
        "height_estimated_m": round(height, 4), "height_error_cm": round(100 * (height - base["height_true_m"]), 2),
        "draped_onto_avatar": worn is not captured}  # fmt: skip


def _row(name: str, kind: str, garment, truth_mesh: tuple[np.ndarray, np.ndarray], report: dict, score: dict | None,
         wall_minutes: float, body, joints, config, options, phone: str) -> dict:  # fmt: skip
    """One row of the benchmark: the build's numbers, the walk of ``garment`` (as worn on the
    avatar), its Chamfer against the true mesh as worn ``truth_mesh`` (vertices, triangles;
    ``chamfer_avatar_mm``) and, from :func:`score_capture` when given, the shape Chamfer, the
    template's and the placement's."""
    from splatwear.bench.garment_import import _walk
    from splatwear.capture import chamfer_mm
    from splatwear.sim import ClothSolver, SimulationWarning

    worn = chamfer_mm(garment.vertices.double().numpy(), garment.triangles.numpy(), *truth_mesh)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # counted as rollbacks
        walk = _walk(ClothSolver([garment], body.capsules, config.sim, options.device, rest_joints=body.rest_joints), joints, body)
    fit2, mesh, fit1 = report["stages"]["fit2"], report["mesh"], report["stages"]["fit1"]
    row = {
        "name": name, "kind": kind, "mannequin": "the avatar's torso, neck and upper arms (default phenotype)", "phone": phone,
        "chamfer_avatar_mm": round(worn["chamfer_mm"], 2),
        "psnr_heldout": round(fit2["psnr_heldout_conditional"], 2),
        "psnr_heldout_all_drawn": round(fit2["psnr_heldout_all_drawn_conditional"], 2),
        "psnr_visible_conditional": round(fit2["psnr_visible_conditional"], 2),
        # fit #1's own wall time spans its resumes (capture.json of a resumed build counted only the last part)
        "minutes": round(report["minutes"] + max(0.0, fit1["minutes"] - fit1["stage_minutes"]), 2),
        "cpu_minutes": round(report["cpu_minutes"], 2),
        "vertices": mesh["vertices"], "triangles": mesh["triangles"], "gaussians": report["gaussians"],
        "min_angle_deg": round(mesh["min_angle_deg"], 2), "self_intersections": mesh["self_intersections"],
        "vertices_inside_body": mesh["vertices_inside_body"], "min_skin_distance_mm": round(1e3 * mesh["min_skin_distance_m"], 2),
        "walk_rollbacks": walk["rollbacks"], "walk_finite": walk["finite"],
        "fit1_iterations": fit1["iterations"], "fit2_iterations": fit2["iterations"], "fit1_psnr_heldout": round(fit1["psnr_heldout"], 2),
        "template_fit_chamfer_to_gaussians_mm": round(10 * report["stages"]["template"]["final"]["chamfer_cm"], 2),
        "wall_minutes_this_run": round(wall_minutes, 2),
    }  # fmt: skip
    if score is not None:
        row.update({
            "chamfer_mm": round(score["chamfer"]["chamfer_mm"], 2),
            "chamfer_p95_mm": round(max(score["chamfer"]["a_to_b_p95_mm"], score["chamfer"]["b_to_a_p95_mm"]), 2),
            "placement_mm": round(score["placement_mm"], 2), "template_chamfer_mm": round(score["template_chamfer_mm"], 2),
            "psnr_heldout_unconditional": round(fit2.get("psnr_heldout_unconditional", float("nan")), 2),
            "psnr_heldout_all_drawn_unconditional": round(fit2.get("psnr_heldout_all_drawn_unconditional", float("nan")), 2),
            "psnr_visible_unconditional": round(fit2["psnr_visible_unconditional"], 2),
            "minutes_unconditional_baseline": round(fit2.get("minutes_unconditional", float("nan")), 2),
        })  # fmt: skip
    return row


def to_markdown(result: dict) -> str:
    lines = ["# Capture build (`splatwear bench capture`)", "", f"Machine: {result['device']}"]
    rows = [r for r in result["garments"] if "chamfer_mm" in r]
    if rows:  # the stills' table (none when only mannequin cases ran)
        lines += ["",
                  "| garment | kind | Chamfer mm (p95) | template before fit mm | placement mm | held-out PSNR dB: scene, all drawn (fit #1) | "
                  "visible PSNR cond. / uncond. dB | V / F | min angle ° | self-int. | inside body | walk rollbacks | Gaussians | "
                  "iterations fit #1 / #2 | minutes (CPU) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['kind']} | {r['chamfer_mm']:.2f} ({r['chamfer_p95_mm']:.1f}) | {r['template_chamfer_mm']:.1f} | "
            f"{r['placement_mm']:.1f} | {r['psnr_heldout']:.2f}, {r['psnr_heldout_all_drawn']:.2f} ({r['fit1_psnr_heldout']:.2f}) | "
            f"{r['psnr_visible_conditional']:.2f} / {r['psnr_visible_unconditional']:.2f} | {r['vertices']} / {r['triangles']} | "
            f"{r['min_angle_deg']:.1f} | {r['self_intersections']} | {r['vertices_inside_body']} | {r['walk_rollbacks']} | {r['gaussians']} | "
            f"{r['fit1_iterations']} / {r['fit2_iterations']} | {r['minutes']:.1f} ({r.get('cpu_minutes', float('nan')):.1f}) |"
        )
    if rows:
        lines += ["", f"Mean Chamfer {np.mean([r['chamfer_mm'] for r in rows]):.2f} mm."]
    avatars = [r for r in result["garments"] if "height_true_m" not in r]
    if avatars:
        lines += ["", "As worn: the garment's mesh in the avatar's world (shape and placement) against the true mesh.", "",
                  "| garment | mannequin | phone | Chamfer as worn mm | masks (IoU mean / min) | posed | held-out PSNR fit #2 (fit #1) dB | "
                  "walk rollbacks | minutes |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in avatars:
        lines.append(f"| {r['name']} | {r['mannequin']} | {r['phone']} | {r['chamfer_avatar_mm']:.1f} | {_masks_cell(r)} | {_posed_cell(r)} | "
                     f"{r['psnr_heldout']:.2f} ({r['fit1_psnr_heldout']:.2f}) | {r['walk_rollbacks']} | {r['minutes']:.1f} |")
    rows = [r for r in result["garments"] if "height_true_m" in r]
    if rows:
        lines += ["", "Mannequins unlike the avatar, through `capture run` with no option (targets: build succeeds, Chamfer as worn ≤ 8 mm, "
                  "held-out PSNR ≥ 30 dB, height within 2 cm). As worn: the truth and the build both draped onto the avatar.", "",
                  "| garment | mannequin | phone | build | Chamfer as worn mm | held-out PSNR fit #2 (fit #1) dB | "
                  "height true / estimated m (error cm) | body fit accepted | masks (IoU mean / min) | posed | walk rollbacks | minutes |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in rows:
            if r["build"] != "ok":
                lines.append(f"| {r['name']} | {r['mannequin']} | {r['phone']} | {r['build']} | — | — | {r['height_true_m']:.3f} / — | — | — | — | — | "
                             f"{r['wall_minutes_this_run']:.1f} |")  # fmt: skip
                continue
            lines.append(f"| {r['name']} | {r['mannequin']} | {r['phone']} | ok | {r['chamfer_avatar_mm']:.1f} | {r['psnr_heldout']:.2f} "
                         f"({r['fit1_psnr_heldout']:.2f}) | {r['height_true_m']:.3f} / {r['height_estimated_m']:.3f} ({r['height_error_cm']:+.1f}) | "
                         f"{'yes' if r['mannequin_fit_accepted'] else 'no'} | {_masks_cell(r)} | {_posed_cell(r)} | {r['walk_rollbacks']} | "
                         f"{r['minutes']:.1f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _masks_cell(row: dict) -> str:
    return f"{row['masks']} ({row['mask_iou_mean']:.3f} / {row['mask_iou_min']:.3f})" if "masks" in row else "true masks"


def _posed_cell(row: dict) -> str:
    return f"{row['registered']} / {row['frames_prepared']}" if "registered" in row else "true cameras"
