"""``splatwear capture build``: a posed, masked capture of a garment on a mannequin → a wearable
``.garment`` (the paper's dual reconstruction, §3.2, with its manual cleanup automated).

Stages, each writing its result into the work folder (default ``NAME.capture/`` beside the
output, marked as a splatwear ``capture work`` folder) and a JSON record last. Each record holds
the stage's key: a digest of the dataset's content, the kind, the placement options and the
settings the stage reads, chained through the stages before it (:func:`stage_keys`). A stage
whose record holds the current key is skipped when the build runs again (a fit #1 that stopped
midway resumes from its checkpoint); a changed input re-runs that stage and all after it:

1. ``fit1/``: 3DGS fit (:func:`~splatwear.capture.trainer.fit`) with the scale regularisers, on
   black, with the masks;
2. ``world.json``: the similarity into the avatar's world (:mod:`splatwear.capture.world`), or
   the user's ``height`` / ``transform``;
3. ``template.npz`` / ``template.json``: the kind's body crop fitted to the opaque fit-#1
   Gaussians (:mod:`splatwear.capture.template`);
4. ``fit2.ply`` / ``fit2.json``: fit #2 with conditional rendering (:mod:`splatwear.capture.conditional`);
5. the ``.garment`` (cleaned, bound, material defaults of the kind) with ``turntable.png`` and
   ``capture.json`` (every stage's report) inside it.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch

from splatwear.capture.dataset import CaptureWarning, PosedImages, View, check_masks, load_dataset
from splatwear.capture.report import write_report
from splatwear.config import Config
from splatwear.errors import InputError, SplatwearError
from splatwear.outputs import (MARKER, atomic_file, check_not_input, check_output_folder, is_ours, mark, read_marker, remove_ours,
                               settings_digest)  # fmt: skip
from splatwear.progress import stage_line

__all__ = ["build_garment", "STAGES", "work_folder", "stage_keys", "check_placement", "check_build", "work_in"]

STAGES = ("fit1", "world", "template", "fit2", "garment")


def work_folder(out: str | Path) -> Path:
    """The default work folder of an output ``NAME.garment``: ``NAME.capture`` beside it."""
    out = Path(out)
    return out.with_name(out.name.removesuffix(".garment") + ".capture")


def _write_json(path: Path, data: dict) -> None:
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1, default=float))


def _read_json(path: Path) -> dict:
    return json.loads(path.read_text())


class _Stages:
    """One progress display over the stages (a bar on a terminal, one line per stage otherwise,
    see :mod:`splatwear.progress`); records each stage's wall and process-CPU minutes (CPU:
    what the build costs on a machine that others share)."""

    def __init__(self, show_progress: bool | None):
        import sys

        from tqdm.auto import tqdm

        self.lines = show_progress is None and not sys.stderr.isatty()
        enabled = sys.stderr.isatty() if show_progress is None else show_progress
        self.bar = tqdm(total=len(STAGES), desc="capture build", disable=not enabled or self.lines, dynamic_ncols=True, position=0)
        self.show = None if self.lines else enabled
        self.index = 0

    def start(self, name: str) -> float:
        self.bar.set_postfix_str(name)
        self.index += 1
        self.name = name
        if self.lines:
            stage_line(f"capture build [{self.index}/{len(STAGES)}] {name}")
        self._cpu_start = time.process_time()
        self._t0 = time.perf_counter()
        return self._t0

    def cpu_minutes(self) -> float:
        """Process CPU minutes since the last :meth:`start`."""
        return (time.process_time() - self._cpu_start) / 60

    def done(self, skipped: bool = False) -> None:
        self.bar.update(1)
        if self.lines:
            what = "skipped: done before with the same inputs" if skipped else f"done in {time.perf_counter() - self._t0:.0f} s"
            stage_line(f"capture build [{self.index}/{len(STAGES)}] {self.name}: {what}")

    def close(self) -> None:
        self.bar.close()


def stage_keys(dataset_digest: str, kind: str, height: float | None, transform, compare_unconditional: bool, config: Config) -> dict:
    """Stage name → key: a digest of what the stage's result depends on, chained (each key
    includes the one before it), so a changed input re-runs its stage and every later one."""
    build = config.capture_build

    def fields(prefix: str) -> dict:  # the capture_build settings of one stage (named by its prefix)
        return {f.name: getattr(build, f.name) for f in dataclasses.fields(build) if f.name.startswith(prefix)}

    fit1 = settings_digest("fit1", dataset_digest, config.fit, config.capture, fields("fit1_"))
    orbited = {f.name: getattr(config.prepare, f.name) for f in dataclasses.fields(config.prepare) if f.name.startswith(("object_", "floor_"))}
    world = settings_digest("world", fit1, kind, height, transform, fields("world_"), orbited, config.body, config.body_fit, config.garment)
    template = settings_digest("template", world, build, config.garment)  # the later stages: all of capture_build
    fit2 = settings_digest("fit2", template, config.fit, config.render, compare_unconditional)
    return {"fit1": fit1, "world": world, "template": template, "fit2": fit2}


def _current(record: Path, key: str) -> bool:
    """Whether the stage record ``record`` exists and holds ``key``."""
    try:
        return _read_json(record).get("key") == key
    except (OSError, ValueError):
        return False


def check_placement(height: float | None, transform) -> None:
    """The placement options, checked before any work (a bad value must not wait for fit #1)."""
    from splatwear.capture.world import Similarity, check_height

    if height is not None and transform is not None:
        raise SplatwearError("give --height or --transform, not both")
    check_height(height)
    if transform is not None:
        Similarity.from_matrix(transform)


def check_build(kind: str, out: str | Path, work: str | Path | None, height: float | None, transform, overwrite: bool,
                sources: list) -> tuple[Path, Path]:  # fmt: skip
    """Everything a build can check before any work: the kind, the placement options, ``out``
    (a new or replaceable garment, see :mod:`splatwear.outputs`) and the work folder (new, or
    one of splatwear's), both clear of ``sources``. Returns (out with ``.garment``, work folder)."""
    from splatwear.capture.template import TEMPLATE_KINDS

    if kind not in TEMPLATE_KINDS:
        raise SplatwearError(f"--kind must be one of {', '.join(TEMPLATE_KINDS)}, got {kind!r}")
    check_placement(height, transform)
    out = Path(out)
    if out.suffix != ".garment":
        out = out.with_name(out.name + ".garment")
    check_output_folder(out, "garment", overwrite, sources)
    work = Path(work) if work is not None else work_folder(out)
    if work.exists() and not work.is_dir():
        raise SplatwearError(f"--work {work} is a file: give a folder")
    check_not_input(work, [*sources, out], "--work", allow_inside=False)
    if work.is_dir() and any(work.iterdir()) and not is_ours(work, "capture work"):
        raise SplatwearError(f"--work {work} is not a splatwear capture work folder (no {MARKER} of one in it): "
                             "refusing to write there; choose another folder")  # fmt: skip
    return out, work


@contextmanager
def work_in(work: Path):
    """Create and mark the work folder ``work`` when needed; if the block fails before anything
    was written into a folder it created, remove it again (no empty ``NAME.capture/`` left)."""
    created = not work.exists()
    work.mkdir(parents=True, exist_ok=True)
    if not is_ours(work, "capture work"):
        mark(work, "capture work")
    try:
        yield work
    except BaseException:
        if created and {p.name for p in work.iterdir()} <= {MARKER}:
            remove_ours(work)
        raise


def _world_views(views: list[View], sim) -> list[View]:
    return [View(v.name, v.image, sim.camera(v.camera), v.mask) for v in views]


def _occluder(surface) -> tuple[torch.Tensor, torch.Tensor]:
    from splatwear.capture.world import mannequin_surface

    v, f = mannequin_surface(surface)
    return torch.from_numpy(v).float(), torch.from_numpy(f).long()


def _train(trainer, iterations: int, desc: str, show: bool) -> None:
    from splatwear.progress import progress

    for _ in progress(range(iterations), desc, total=iterations, enabled=show):
        trainer.step()


def build_garment(data: str | Path, kind: str, out: str | Path, config: Config | None = None, work: str | Path | None = None,
                  name: str | None = None, height: float | None = None, transform=None, overwrite: bool = False,
                  compare_unconditional: bool = False, device: str = "cpu", show_progress: bool | None = None,
                  inputs=None, until: str | None = None) -> dict:  # fmt: skip
    """Build ``out`` (``NAME.garment``) from the capture ``data`` (see the module docstring)
    and return its ``capture.json`` content. ``height`` (m) or ``transform`` (4×4) replace the
    automatic placement; ``compare_unconditional`` also trains fit #2 without conditional
    rendering (same seeds and budget) for the comparison it reports. Every option, ``out``
    (refused when it exists unless ``overwrite``) and the work folder are checked before any
    work; ``inputs``: the paths the outputs must keep clear of (default: ``data``; ``capture run``
    names its video, its dataset being the work folder's own). ``until`` (one of :data:`STAGES`
    but the last): stop after that stage and return the report so far (``capture batch`` runs
    each stage as its own task so)."""
    config = config or Config()
    if until is not None and until not in STAGES[:-1]:
        raise SplatwearError(f"until must be one of {', '.join(STAGES[:-1])}, got {until!r}")
    if not isinstance(data, PosedImages) and not Path(data).exists():
        raise InputError(data, "dataset path does not exist")
    sources = list(inputs) if inputs is not None else [] if isinstance(data, PosedImages) else [data]
    out, work = check_build(kind, out, work, height, transform, overwrite, sources)
    stages = _Stages(show_progress)
    try:
        with work_in(work):
            dataset = fit_size(data if isinstance(data, PosedImages) else load_dataset(data, config.capture), config.capture_build.fit_long_side)
            check_masks(dataset.views, config.capture, dataset.source or data)
            keys = stage_keys(dataset.digest(), kind, height, transform, compare_unconditional, config)
            return _run_stages(dataset, data, kind, out, work, name, height, transform, overwrite, compare_unconditional, device,
                               config, keys, stages, until)  # fmt: skip
    finally:
        stages.close()


def fit_size(dataset: PosedImages, long_side: int) -> PosedImages:
    """``dataset`` with its views shrunk (:meth:`~PosedImages.downscaled`) so that the longest
    side of any is at most ``long_side`` px (0, or views already as small: unchanged)."""
    longest = max(max(v.camera.width, v.camera.height) for v in dataset.views) if dataset.views else 0
    return dataset.downscaled(longest / long_side) if long_side > 0 and longest > long_side else dataset


def _run_stages(dataset, data, kind, out, work, name, height, transform, overwrite, compare_unconditional, device, config, keys,
                stages, until=None) -> dict:  # fmt: skip
    from splatwear.body import Body
    from splatwear.garment.procedural import BodySurface

    body = Body(config.body)
    surface = BodySurface(body)
    view = dataset.views[0].camera
    report = {"kind": kind, "dataset": str(dataset.source or data), "work": str(work), "keys": keys, "view_size": [view.width, view.height],
              "stages": {}}  # fmt: skip
    report["stages"]["fit1"] = _stage_fit1(dataset, work, config, device, stages, keys["fit1"])
    if until == "fit1":
        return report
    sim, report["stages"]["world"] = _stage_world(dataset, work, kind, config, surface, height, transform, stages, keys["world"])
    if until == "world":
        return report
    mesh, report["stages"]["template"] = _stage_template(work, kind, config, surface, sim, stages, keys["template"])
    if until == "template":
        return report
    gaussians, report["stages"]["fit2"] = _stage_fit2(dataset, work, config, surface, sim, mesh, compare_unconditional, device, stages,
                                                      keys["fit2"])  # fmt: skip
    if until == "fit2":
        return report
    report.update(_stage_garment(out, name or out.name.removesuffix(".garment"), kind, config, surface, body, mesh, gaussians,
                                 report, overwrite, stages, dataset))  # fmt: skip
    for line in report.get("warnings", []):
        warnings.warn(f"capture report: {line}", CaptureWarning, stacklevel=3)
    return report


def _stage_fit1(dataset: PosedImages, work: Path, config: Config, device: str, stages: _Stages, key: str) -> dict:
    from splatwear.capture.trainer import fit

    folder = work / "fit1"
    t0 = stages.start("fit #1")
    if _current(folder / "fit.json", key):
        stages.done(skipped=True)
        summary = _read_json(folder / "fit.json")
        summary.pop("curve", None)
        return summary | {"skipped": True, "stage_minutes": summary["minutes"], "stage_cpu_minutes": summary["cpu_minutes"]}
    resume = (folder / "checkpoint.pt").is_file() and (read_marker(folder) or {}).get("key") == key
    if folder.exists() and not resume:
        remove_ours(folder)  # another dataset's or settings' fit
    fit_config = copy.deepcopy(config.fit)
    fit_config.iterations = config.capture_build.fit1_iterations
    fit_config.max_gaussians = config.capture_build.fit1_max_gaussians
    fit_config.init_hull_fraction = config.capture_build.fit1_hull_fraction
    fit_config.background, fit_config.use_masks = "black", True
    summary = fit(dataset, folder, fit_config, capture=config.capture, device=device, resume=resume, show_progress=stages.show,
                  key=key)  # fmt: skip
    summary.pop("curve", None)
    stages.done()
    # the fit's own wall and CPU times span its resumes
    return summary | {"stage_minutes": max(summary["minutes"], (time.perf_counter() - t0) / 60),
                      "stage_cpu_minutes": max(summary["cpu_minutes"], stages.cpu_minutes())}  # fmt: skip


def _fit1_gaussians(work: Path):
    from splatwear.splat import read_ply

    return read_ply(work / "fit1" / "gaussians.ply")


def _stage_world(dataset, work: Path, kind: str, config: Config, surface, height, transform, stages: _Stages, key: str):
    from splatwear.capture.trainer import inside_masks
    from splatwear.capture.world import Similarity, align_to_avatar
    from splatwear.garment.kinds import garment_kind

    path = work / "world.json"
    t0 = stages.start("into the avatar's world")
    if _current(path, key):
        stored = _read_json(path)
        stages.done(skipped=True)
        return Similarity.from_dict(stored["similarity"]), stored | {"skipped": True}
    if transform is not None:
        sim = Similarity.from_matrix(transform)
        info = {"source": "transform"}
    else:
        cameras = [v.camera for v in dataset.views]
        if dataset.points is not None and len(dataset.points) >= 50:
            points = _orbited_points(dataset, config)
            on_garment = inside_masks(points, dataset.views, 0.5).numpy()
            source = "sfm points"
        else:
            g = _fit1_gaussians(work)
            points, on_garment, source = g.means[g.opacities > 0.5], None, "fit-1 gaussians"
        sim, info = align_to_avatar(points.double().numpy(), cameras, surface, config.capture_build, height=height, on_garment=on_garment,
                                    garment_gap=garment_kind(kind).looseness)  # fmt: skip
        info["source"] = source + (" + height" if height is not None else "")
        if config.capture_build.world_body and on_garment is not None and \
                int((~on_garment).sum()) >= max(50, config.capture_build.world_min_mannequin_fraction * len(on_garment)):  # as align_to_avatar's
            sim, info["mannequin"] = _mannequin_body(sim, points.double().numpy()[~on_garment], config, height)
    stored = {"key": key, "similarity": sim.to_dict(), "matrix": sim.matrix().tolist(), **info, "stage_minutes": (time.perf_counter() - t0) / 60,
              "stage_cpu_minutes": stages.cpu_minutes()}  # fmt: skip
    _write_json(path, stored)
    stages.done()
    return sim, stored


def _orbited_points(dataset, config: Config) -> torch.Tensor:
    """(N, 3) the dataset's points on what the cameras orbit (the garment on its mannequin), by
    the geometry masks' rule (``prepare.object_*``: above a floor, no strays) within
    ``capture_build.world_object_radius`` × the mean camera distance of the orbit's centre (wider
    than the masks' radius: a mannequin's legs below shorts reach farther): a video's SfM points
    also lie on the room's walls and floor, which the alignment to the mannequin would pull in (a
    room clip's cameras came out 8 cm from the axis, not 0.9 m)."""
    from splatwear.capture.masks import _object_points

    rule = dataclasses.replace(config.prepare, object_radius=config.capture_build.world_object_radius)
    return torch.from_numpy(_object_points(dataset.views, dataset.points, rule, dataset.point_track_lengths)).float()


def _mannequin_body(sim, points, config: Config, height):
    """The mannequin's own anny body fitted to its points (splatwear/capture/mannequin.py): the
    similarity refined by it when it beats the avatar's body by ``world_body_margin``, else
    refined on the avatar's body, and its report."""
    from splatwear.capture.mannequin import estimate_mannequin
    from splatwear.garment.drape import body_record

    estimate = estimate_mannequin(sim.points(points), config.body, config.capture_build, config.body_fit, free_scale=height is None)
    record = estimate.report() | {"body": body_record(estimate.body)}
    return sim.then(estimate.refine), record  # refine: the fitted body's when accepted, else the avatar's (docs/capture.md)


def _stage_template(work: Path, kind: str, config: Config, surface, sim, stages: _Stages, key: str):
    from splatwear.capture.cleanup import backdrop_coloured
    from splatwear.capture.template import fit_template, template_mesh

    t0 = stages.start("template mesh fit")
    mesh_path, info_path = work / "template.npz", work / "template.json"
    if mesh_path.is_file() and _current(info_path, key):
        with np.load(mesh_path) as m:
            mesh = (m["vertices"], m["triangles"])
        stages.done(skipped=True)
        return mesh, _read_json(info_path) | {"skipped": True}
    g = _fit1_gaussians(work)
    black = backdrop_coloured(g, config.capture_build.cleanup_background_tolerance)
    g = g[~black]  # black paint for the masked-out mannequin (its arms below a sleeve), not garment
    points = sim.points(g.means.double().numpy())
    tv, tf = template_mesh(surface, kind, config.capture_build, config.garment)
    a = sim.scale * sim.rotation
    covariances = np.einsum("ij,njk,lk->nil", a, g.covariances().double().numpy(), a)
    v, f, info = fit_template(tv, tf, points, g.opacities.double().numpy(), config.capture_build, surface, covariances,
                              show_progress=stages.show)  # fmt: skip
    with atomic_file(mesh_path) as tmp:
        np.savez(tmp, vertices=v, triangles=f, template_vertices=tv, template_triangles=tf)
    info = {"key": key, **info, "template_vertices": int(len(tv)), "backdrop_coloured_points": int(black.sum()), "stage_minutes": (time.perf_counter() - t0) / 60,
            "stage_cpu_minutes": stages.cpu_minutes()}  # fmt: skip
    _write_json(info_path, info)
    stages.done()
    return (v, f), info


def _stage_fit2(dataset, work: Path, config: Config, surface, sim, mesh, compare_unconditional: bool, device: str, stages: _Stages,
                key: str):  # fmt: skip
    from splatwear.capture.conditional import ConditionalTrainer, fit2_config, scene_scores, seed_on_mesh
    from splatwear.capture.trainer import scene_extent
    from splatwear.splat import GaussianSet, read_ply, write_ply, num_sh_coeffs

    ply, info_path = work / "fit2.ply", work / "fit2.json"
    t0 = stages.start("fit #2 (conditional)")
    if ply.is_file() and _current(info_path, key):
        stages.done(skipped=True)
        return read_ply(ply), _read_json(info_path) | {"skipped": True}
    build = config.capture_build
    fit = fit2_config(config.fit, build)
    if fit.torch_threads:  # as fit #1 does (a resumed build skips it, and with it its setting)
        torch.set_num_threads(fit.torch_threads)
    views = [View(v.name, v.image.to(device), v.camera.to(device), v.mask.to(device)) for v in _world_views(dataset.views, sim)]
    train, test = PosedImages(views).split(config.capture.holdout_every)
    _, extent = scene_extent(train)
    g1 = _fit1_gaussians(work)
    sh = torch.zeros(len(g1), num_sh_coeffs(fit.sh_degree), 3)
    sh[:, 0] = g1.sh[:, 0]  # band 0 only: higher bands do not follow the frame's rotation
    source = GaussianSet(sim.points(g1.means.double()).float(), g1.quats, g1.log_scales, g1.logit_opacities, sh)
    v, f = mesh
    seeds = seed_on_mesh(v, f, source, build, config.garment)
    vt, ft = torch.from_numpy(np.asarray(v)).float(), torch.from_numpy(np.asarray(f)).long()
    occluder = _occluder(surface)
    render = copy.deepcopy(config.render)
    render.background = (0.0, 0.0, 0.0)
    info = {"key": key, "seeds": len(seeds), "iterations": fit.iterations, "conditional": build.fit2_conditional}
    runs = [("conditional" if build.fit2_conditional else "unconditional", build.fit2_conditional)]
    if compare_unconditional and build.fit2_conditional:
        runs.append(("unconditional", False))
    result = None
    for label, conditional in runs:
        t_run = time.perf_counter()
        trainer = ConditionalTrainer(seeds, train, fit, extent, vt, ft, occluder, build, conditional, render, device)
        _train(trainer, fit.iterations, f"fit #2 ({label})", stages.show)
        scene = scene_scores(trainer, test, vt, ft, occluder)
        info[f"psnr_heldout_{label}"] = scene["psnr"]
        info[f"ssim_heldout_{label}"] = scene["ssim"]
        info[f"psnr_visible_{label}"] = scene["psnr_visible"]
        drawn_all = trainer.evaluate(test)  # every Gaussian drawn, no mannequin
        info[f"psnr_heldout_all_drawn_{label}"] = drawn_all[0]
        info[f"psnr_garment_heldout_all_drawn_{label}"] = drawn_all[2]
        info[f"minutes_{label}"] = (time.perf_counter() - t_run) / 60
        if result is None:
            result = trainer.gaussians().to("cpu")
            info["psnr_heldout"] = scene["psnr"]
            info["stage_minutes"] = (time.perf_counter() - t0) / 60
            info["stage_cpu_minutes"] = stages.cpu_minutes()
    write_ply(ply, result, comment="splatwear capture fit #2 (avatar world)")
    _write_json(info_path, info)
    stages.done()
    return result, info


def _made_on(world: dict, body) -> dict:
    """The body the garment was reconstructed on: the mannequin's estimated one when the world
    stage accepted it, else the avatar's (``meta["body"]``, which the session drapes from)."""
    from splatwear.garment.drape import body_record

    mannequin = world.get("mannequin") or {}
    return mannequin["body"] if mannequin.get("accepted") else body_record(body.config)


def _stage_garment(out: Path, name: str, kind: str, config: Config, surface, body, mesh, gaussians, report: dict,
                   overwrite: bool, stages: _Stages, dataset: PosedImages) -> dict:  # fmt: skip
    from PIL import Image

    from splatwear.capture.cleanup import clean_gaussians, mesh_checks
    from splatwear.garment import Garment, save_garment, bind_gaussians, body_gaussians
    from splatwear.garment.drape import body_record
    from splatwear.garment.kinds import garment_kind
    from splatwear.garment.preview import preview_strip

    t0 = stages.start("cleanup and garment")
    v, f = (np.asarray(x) for x in mesh)
    kept, counts = clean_gaussians(gaussians, v, f, config.capture_build)
    if len(kept) == 0:
        raise SplatwearError("cleanup removed every Gaussian: check the masks and the fit")
    vt, ft = torch.from_numpy(v).float(), torch.from_numpy(f).long()
    binding = bind_gaussians(vt, ft, kept)
    spec = garment_kind(kind)
    hint, material = spec.layer_hint, spec.material()
    checks = mesh_checks(v, f, surface)
    minutes = sum(float(s.get("stage_minutes", 0.0)) for s in report["stages"].values())
    cpu_minutes = sum(float(s.get("stage_cpu_minutes", 0.0)) for s in report["stages"].values())
    meta = {"capture": {"dataset": report["dataset"], "world": report["stages"]["world"].get("matrix"), "cleanup": counts, "mesh": checks},
            "body": _made_on(report["stages"]["world"], body)}  # the body it was placed on (docs/fit.md)
    garment = Garment(name, kind, hint, vt, ft, kept, binding, material, "captured", meta)
    strip = preview_strip([kept], body_gaussians(body, "cpu", config.garment, config.body)[0], size=config.capture_build.turntable_size)
    fit2 = report["stages"]["fit2"]
    summary = {"garment": str(out), "name": name, "layer_hint": hint, "material": material, "cleanup": counts, "mesh": checks,
               "gaussians": len(kept), "psnr_heldout": fit2.get("psnr_heldout"), "minutes": minutes,
               "cpu_minutes": cpu_minutes,
               "psnr_visible_conditional": fit2.get("psnr_visible_conditional"),
               "psnr_visible_unconditional": fit2.get("psnr_visible_unconditional")}  # fmt: skip

    def extras(folder: Path) -> None:  # inside the asset before it is published: all or nothing
        Image.fromarray(strip).save(folder / "turntable.png")
        summary["minutes"] += (time.perf_counter() - t0) / 60
        summary["cpu_minutes"] += stages.cpu_minutes()
        prepared = Path(report["dataset"]) / "prepare.json"
        findings = write_report(folder, dataset, _read_json(prepared) if prepared.is_file() else None, config.report,
                                build={**report, **summary}, work=Path(report["work"]))  # fmt: skip
        summary["warnings"] = findings["warnings"]
        (folder / "capture.json").write_text(json.dumps({**report, **summary}, indent=1, default=float))

    summary["garment"] = str(save_garment(garment, out, overwrite=overwrite, extras=extras))
    stages.done()
    return summary
