"""Scoring of ``splatwear bench layers``: the metrics (docs/design.md's leak, hole, flicker; spill),
the methods run on a scene, the tuning and held-out sets, and the cost part."""

from __future__ import annotations

import time

from splatwear.bench.layers.scenes import ARM_RAISE_EXTRA, HELD_OUT_SEEDS, SampleScene, SceneRun, lower_body_runs, scene_sets, sequence_frames, user_camera

ABLATION = ("naive", "single_view_visible", "single_view_processed", "ours_paper")
LEVELSETS = ("levelset_inside", "levelset_exact")
EXTENSION_FIELDS = {"fall_through_bad": False, "history_drops_bad": False, "bad_hold": 0, "grow_visible": 0, "flood_rings": 0, "bad_ring": 0}  # off = ours_paper
CANDIDATES = {  # extension sets on top of ours_paper; the tuning set picks one (LayerConfig's defaults are set to it)
    "ours_paper+fall_through": {"fall_through_bad": True},
    "ours_paper+fall_through+grow1": {"fall_through_bad": True, "grow_visible": 1},
    "ours_paper+fall_through+drop+hold2": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2},
    "ours_paper+fall_through+drop+hold2+grow1": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2, "grow_visible": 1},
    "ours_paper+fall_through+drop+hold2+grow1+flood4": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2, "grow_visible": 1, "flood_rings": 4},
    "ours_paper+fall_through+drop+hold2+grow1+flood4+ring1": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2, "grow_visible": 1, "flood_rings": 4,
                                                              "bad_ring": 1},
}
REPORTED = ABLATION + ("ours",) + LEVELSETS
RIG_VARIANTS = {  # ours with other rig-saving settings (issue 17), scored beside it on the held-out set and timed with it
    # every triangle in every view of the paper's 17, every frame (before the savings)
    "ours_full_rig": {"rig_proximity": 0.0, "rig_refresh": 1, "skip_always_visible": False, "views_ours": "17"},
}
LEVELSET_GRID = [(first, step) for first in (0.004, 0.010) for step in (0.008, 0.016, 0.024, 0.032)]  # m: offsets first + step·i
QUALITY_LAYOUTS = ("A", "B", "C", "D", "E", "17")
STRIP_FRAMES = 5  # pictures: one frame from each of the first held-out scenes (the middle one of each)


def median(values):
    values = sorted(values)
    return values[len(values) // 2]


class LabelRender:
    """Layer label (−1 background) of the front-most drawn triangle per pixel of the user view."""

    def __init__(self, triangles, triangle_layer, resolution: int, device: str):
        import torch

        from splatwear.layers import KLayerRasterizer, VirtualCameraRig

        self.triangles = torch.as_tensor(triangles).to(device, torch.int32)
        self.triangle_layer = torch.as_tensor(triangle_layer).to(device, torch.int64)
        self.rig = VirtualCameraRig(None, resolution, device=device)
        self.raster = KLayerRasterizer(1, device=device)
        self.device = device

    def __call__(self, vertices, user, drawn=None):
        import torch

        from splatwear.layers import decode_keys

        tris = self.triangles if drawn is None else self.triangles[drawn]
        layer = self.triangle_layer if drawn is None else self.triangle_layer[drawn]
        views = self.rig.views(torch.zeros(3, device=self.device), torch.ones((), device=self.device), user)
        ids = decode_keys(self.raster.rasterize(vertices, tris.contiguous(), views))[0][0, 0]
        return torch.where(ids >= 0, layer[ids.clamp(min=0)], torch.full_like(ids, -1))


def score(correct, shown, outer: int | None = None) -> tuple[int, int, int, int, int]:
    """(leak pixels, garment pixels, hole pixels, covered pixels, spill pixels) of one label image
    pair. With ``outer``, only pixels whose correct label is that layer count (as garment: leak
    is an inner label shown there; as covered: a hole is nothing shown there) — the layer whose
    geometry the correct and the penetrated state share. Spill (not a docs/design.md metric): pixels
    shown covered where the correct image is empty — what leak and hole do not see when a
    method inflates the garments (the level-set baselines); reported as % of covered pixels."""
    garment = correct >= 1 if outer is None else correct == outer
    leak = garment & (shown >= 0) & (shown < correct)
    covered = correct >= 0 if outer is None else garment
    hole = covered & (shown < 0)
    spill = (correct < 0) & (shown >= 0)
    return int(leak.sum()), int(garment.sum()), int(hole.sum()), int(covered.sum()), int(spill.sum())


def pct(a, b) -> float:
    return round(100.0 * float(a) / max(float(b), 1.0), 3)


class ChangeRate:
    """Running mean, over consecutive frame pairs, of the fraction of pixels whose label changes
    (labels: (H, W) int tensors). :meth:`cut` starts a new sequence (no pair across it)."""

    def __init__(self):
        self._previous, self._sum, self._pairs = None, 0.0, 0

    def add(self, label) -> None:
        if self._previous is not None:
            self._sum += float((label != self._previous).float().mean())
            self._pairs += 1
        self._previous = label

    def cut(self) -> None:
        self._previous = None

    @property
    def pairs(self) -> int:
        return self._pairs

    @property
    def rate(self) -> float:
        return self._sum / self._pairs if self._pairs else 0.0


def flicker(shown, correct) -> float:
    """docs/design.md's flicker in percentage points: the % of pixels whose label changes between
    consecutive frames of the ``shown`` label sequence minus the same for the ``correct`` one."""
    meters = [ChangeRate(), ChangeRate()]
    for meter, sequence in zip(meters, (shown, correct)):
        for label in sequence:
            meter.add(label)
    return round(100.0 * (meters[0].rate - meters[1].rate), 3)


class Methods:
    """The methods on one scene: a LayerResolver per resolver method and variant, a
    LevelSetProjector per level-set baseline (offsets per mode)."""

    def __init__(self, scene, cfg, device: str, res: int, offsets: dict, names, layouts=()):
        import dataclasses

        from splatwear.layers import LEVELSET_METHODS, LayerResolver, LevelSetProjector

        def resolver(method, layout=None, overrides=None, **extensions):
            c = dataclasses.replace(cfg, method=method, **({**EXTENSION_FIELDS, **extensions} if extensions else {}), **(overrides or {}))
            return LayerResolver(scene.triangles, scene.triangle_layer, scene.always_visible, gaussian_triangle=scene.gaussian_triangle,
                                 config=c, device=device, resolution=res, layout=layout)

        self.scene = scene
        self.resolvers, self.projectors = {}, {}
        for name in names:
            if name in LEVELSET_METHODS:
                self.projectors[name] = LevelSetProjector(scene.body_triangles, scene.vertex_counts, offsets[name], LEVELSET_METHODS[name], device,
                                                          shells=getattr(scene.layered, "garment_shells", None))  # fmt: skip
            elif name in CANDIDATES:
                self.resolvers[name] = resolver("ours", **CANDIDATES[name])
            elif name in RIG_VARIANTS:
                self.resolvers[name] = resolver("ours", overrides=RIG_VARIANTS[name])
            elif name != "naive":
                self.resolvers[name] = resolver(name)
        for n in layouts:
            self.resolvers[f"layout:{n}"] = resolver("ours", layout=n)

    def reset(self) -> None:
        for r in self.resolvers.values():
            r.reset()

    def render(self, name: str, state, user):
        """(label, rgb, drawn vertices, visible triangles or None = all) of method ``name``."""
        if name in self.projectors:
            state = self.projectors[name].project(state).clone()
        if name in self.resolvers:
            r = self.resolvers[name]
            visible = r.resolve(state, user).clone()
            label, rgb = self.scene.splat(state, user, r.gaussian_mask(visible))
            return label, rgb, state, visible
        label, rgb = self.scene.splat(state, user)
        return label, rgb, state, None


def evaluate(run: SceneRun, methods: Methods, names, mesh=None, strip_frame: int | None = None) -> dict:
    """Per method name: leak/hole (%) over the run's frames, flicker (pp over the correct images')
    for sequences; triangle scoring when ``mesh`` is given; the strip tile of frame ``strip_frame``."""
    import numpy as np

    outer = len(run.scene.counts) - 1 if run.outer_only else None
    totals = {n: np.zeros(5, dtype=np.int64) for n in names}
    mesh_totals = {n: np.zeros(5, dtype=np.int64) for n in names}
    changes = {n: ChangeRate() for n in list(names) + ["correct"]}
    tiles = {}
    truths = run.truth_labels()
    for index, (frame, truth) in enumerate(zip(run.frames, truths)):
        if not frame.continues:
            methods.reset()
            for meter in changes.values():
                meter.cut()
        changes["correct"].add(truth)
        truth_mesh = mesh(frame.correct, frame.user_mesh) if mesh is not None else None
        for name in names:
            label, rgb, drawn, visible = methods.render(name, frame.state, frame.user)
            totals[name] += score(truth, label, outer)
            changes[name].add(label)
            if mesh is not None:
                mesh_totals[name] += score(truth_mesh, mesh(drawn, frame.user_mesh, visible), outer)
            if index == strip_frame:
                tiles[name] = marked(rgb, truth, label, outer)
        if index == strip_frame:
            tiles["correct"] = marked(run.scene.splat(frame.correct, frame.user)[1], truth, truth, outer)
    out = {}
    for n in names:
        t = totals[n]
        out[n] = {"leak": pct(t[0], t[1]), "hole": pct(t[2], t[3]), "spill": pct(t[4], t[3])}
        if changes["correct"].pairs:
            out[n]["flicker"] = round(100.0 * (changes[n].rate - changes["correct"].rate), 3)
        if mesh is not None:
            m = mesh_totals[n]
            out[n]["mesh"] = {"leak": pct(m[0], m[1]), "hole": pct(m[2], m[3]), "spill": pct(m[4], m[3])}
    return {"methods": out, "tiles": tiles}


def write_strips(directory, strips: dict) -> list[str]:
    """One PNG per method: its tiles side by side (grey gaps)."""
    from pathlib import Path

    import imageio.v3 as iio
    import numpy as np

    path = Path(directory)
    path.mkdir(parents=True, exist_ok=True)
    written = []
    for name, tiles in strips.items():
        row = [np.pad(t.numpy(), ((4, 4), (4, 4), (0, 0)), constant_values=128) for t in tiles]
        out = path / f"strip_{name.replace('+', '_')}.png"
        tmp = out.with_suffix(".tmp.png")
        iio.imwrite(tmp, np.concatenate(row, axis=1))
        tmp.replace(out)
        written.append(str(out))
    return written


def marked(rgb, truth, shown, outer):
    """(R, R, 3) uint8 render with leaking pixels red and holes blue (see :func:`score`)."""
    import torch

    garment = truth >= 1 if outer is None else truth == outer
    leak = garment & (shown >= 0) & (shown < truth)
    hole = (truth >= 0 if outer is None else garment) & (shown < 0)
    img = rgb.clamp(0.0, 1.0).clone()
    img[leak] = torch.tensor([1.0, 0.0, 0.0], device=img.device)
    img[hole] = torch.tensor([0.0, 0.0, 1.0], device=img.device)
    return (img * 255.0 + 0.5).to(torch.uint8).cpu()


def mean(per_scene: list[dict], key: str):
    vals = [s[key] for s in per_scene if key in s]
    return round(sum(vals) / len(vals), 3) if vals else None


def pooled(scenes: list[dict], names) -> dict:
    """Per method: leak/hole/spill averaged over the scenes (each scene weighs the same); flicker
    over the scenes that have it."""
    out = {}
    for n in names:
        rows = [s["methods"][n] for s in scenes if n in s["methods"]]
        out[n] = {"leak": mean(rows, "leak"), "hole": mean(rows, "hole"), "spill": mean(rows, "spill")}
        flicker = mean(rows, "flicker")
        if flicker is not None:
            out[n]["flicker"] = flicker
    return out


def objective(row: dict) -> float:
    """What the tuning set minimises (offsets and candidates alike): leak + hole + spill + flicker
    above the correct images' (all %, pp). Without spill the level-set offsets would grow until
    the garments balloon (nothing of the inner garments left to leak, no holes)."""
    return row["leak"] + row["hole"] + row.get("spill", 0.0) + max(0.0, row.get("flicker", 0.0))


class _Ours:
    """How ``ours`` is scored: when LayerConfig's extensions equal a candidate set (``alias``),
    ``ours`` is that candidate's row (not evaluated twice)."""

    def __init__(self, cfg):
        self.extensions = {f: getattr(cfg, f) for f in EXTENSION_FIELDS}
        self.alias = next((n for n, ext in CANDIDATES.items() if {**EXTENSION_FIELDS, **ext} == self.extensions), None)

    def finish(self, rows: dict) -> dict:
        if self.alias:
            rows["ours"] = rows[self.alias]
        return rows


def _scene_row(run, methods: dict, **extra) -> dict:
    return {"name": run.name, "kind": run.kind, "garments": list(run.scene.garments), "frames": len(run.frames), **extra, "methods": methods}


def _tune(tune, cfg, device: str, res: int, ours: _Ours) -> dict:
    """Tuning set: the ablation and the candidates (the chosen one), then the level-set offsets
    on a grid (the best per baseline)."""
    from splatwear.progress import progress

    base = list(ABLATION) + list(CANDIDATES) + ([] if ours.alias else ["ours"])
    scenes = []
    for run in progress(tune, desc="tuning scenes"):
        methods = Methods(run.scene, cfg, device, res, {}, base)
        scenes.append(_scene_row(run, ours.finish(evaluate(run, methods, base)["methods"])))
    grid = []
    for first, step in progress(LEVELSET_GRID, desc="level-set offsets"):
        offsets = {m: (first, round(first + step, 6)) for m in LEVELSETS}
        per_scene = []
        for run in tune:
            methods = Methods(run.scene, cfg, device, res, offsets, LEVELSETS)
            per_scene.append({"methods": evaluate(run, methods, LEVELSETS)["methods"]})
        grid.append({"offsets": [first, round(first + step, 6)], "methods": pooled(per_scene, LEVELSETS), "scenes": per_scene})
    best = {m: min(grid, key=lambda g: objective(g["methods"][m])) for m in LEVELSETS}
    for i, scene in enumerate(scenes):
        for m in LEVELSETS:
            scene["methods"][m] = best[m]["scenes"][i]["methods"][m]
    tuning_pooled = pooled(scenes, base + ["ours"] + list(LEVELSETS))
    return {
        "scenes": scenes,
        "grid": grid,
        "offsets": {m: best[m]["offsets"] for m in LEVELSETS},
        "pooled": tuning_pooled,
        "chosen": min(CANDIDATES, key=lambda n: (objective(tuning_pooled[n]), len(CANDIDATES[n]))),
    }


def _held_out(held, cfg, device: str, res: int, offsets: dict, names, ours: _Ours, layouts_too: bool = True) -> dict:
    """Held-out set: every method with the tuned level-set offsets; rig layouts (unless not
    ``layouts_too``) and triangle scoring on the bump scenes; strip tiles of the first scenes."""
    from splatwear.progress import progress

    evaluated = [n for n in names if not (ours.alias and n == "ours")]
    scenes, strips, mesh_rows, layout_rows = [], {}, [], []
    for index, run in enumerate(progress(held, desc="held-out scenes")):
        layouts = QUALITY_LAYOUTS if run.kind != "sequence" and layouts_too else ()
        methods = Methods(run.scene, cfg, device, res, offsets, evaluated, layouts)
        mesh = LabelRender(run.scene.triangles, run.scene.triangle_layer, res, device) if run.kind != "sequence" else None
        strip_frame = len(run.frames) // 2 if index < STRIP_FRAMES else None
        done = evaluate(run, methods, evaluated + [f"layout:{n}" for n in layouts], mesh, strip_frame)
        rows = ours.finish(done["methods"])
        tiles = done["tiles"]
        if ours.alias and ours.alias in tiles:
            tiles["ours"] = tiles[ours.alias]
        for name in ("correct",) + REPORTED:
            if name in tiles:
                strips.setdefault(name, []).append(tiles[name])
        if mesh is not None:
            mesh_rows.append({"methods": {n: rows[n]["mesh"] for n in names}})
            if layouts:
                layout_rows.append({"methods": {n: rows[f"layout:{n}"] for n in layouts}, "mesh": {n: rows[f"layout:{n}"]["mesh"] for n in layouts}})
        table = {n: {k: v for k, v in rows[n].items() if k != "mesh"} for n in names}
        scenes.append(_scene_row(run, table, triangles=int(run.scene.triangles.shape[0])))
    pooled_rows = pooled(scenes, names)
    flicker_scenes = [s for s in scenes if s["kind"] == "sequence" and len(s["garments"]) == 3]
    for n in names:  # the three-layer sequences' flicker only (absent without sequences, e.g. --scene synthetic)
        pooled_rows[n].pop("flicker", None)
        if flicker_scenes:
            pooled_rows[n]["flicker"] = mean([s["methods"][n] for s in flicker_scenes], "flicker")
    return {"scenes": scenes, "pooled": pooled_rows, "strips": strips, "mesh_rows": mesh_rows, "layout_rows": layout_rows}


def quality(options, config, device, body, cost_scene, res: int, eval_res: int) -> dict:
    """The quality part of the result: the tuning set's choices, the held-out set's scores."""
    from splatwear.layers import VirtualCameraRig

    cfg = config.layers
    ours = _Ours(cfg)
    tune, held = scene_sets(options, config, device, body, cost_scene, res, eval_res)
    tuning = _tune(tune, cfg, device, res, ours)
    names = list(REPORTED) + list(CANDIDATES) + list(RIG_VARIANTS)
    out = _held_out(held, cfg, device, res, tuning["offsets"], names, ours)
    rows, layout_rows = out["pooled"], out["layout_rows"]
    views = {n: VirtualCameraRig(n, res, cfg.frame_margin, device).num_virtual + 1 for n in QUALITY_LAYOUTS}
    tuning_methods = list(ABLATION) + ["ours"] + list(CANDIDATES) + list(LEVELSETS)
    return {
        "methods": {n: rows[n] for n in REPORTED},
        "candidates": {n: rows[n] for n in CANDIDATES},
        "rig_variants": {n: rows[n] for n in RIG_VARIANTS},
        "rig_settings": {"views_ours": cfg.views_ours, "rig_proximity": cfg.rig_proximity, "rig_refresh": cfg.rig_refresh, "skip_always_visible": cfg.skip_always_visible},
        "scenes": out["scenes"],
        "tuning": {"scenes": tuning["scenes"], "methods": {n: tuning["pooled"][n] for n in tuning_methods},
                   "chosen": tuning["chosen"], "ours_is": ours.alias, "ours_extensions": ours.extensions, "levelset_offsets": tuning["offsets"],
                   "levelset_grid": [{"offsets": g["offsets"], "methods": g["methods"]} for g in tuning["grid"]]},
        "layouts": {n: {**pooled(layout_rows, [n])[n], "views": views[n]} for n in QUALITY_LAYOUTS} if layout_rows else {},
        "mesh_scoring": {"methods": pooled(out["mesh_rows"], names),
                         "layouts": {n: pooled([{"methods": r["mesh"]} for r in layout_rows], [n])[n] for n in QUALITY_LAYOUTS} if layout_rows else {}},
        "resolution": res,
        "views": views["17"],
        "views_ours": VirtualCameraRig(cfg.views_ours, res, cfg.frame_margin, device).num_virtual + 1,
        "quality_scene": {"scene": cost_scene.kind, "description": cost_scene.description, "seeds": options.seeds, "cameras": options.cameras,
                          "held_out_seeds": list(HELD_OUT_SEEDS) if body is not None else [1000 + s for s in range(options.seeds)], "eval_resolution": eval_res,
                          "sequence_frames": options.sequence_frames, "sequence_warmup": options.sequence_warmup,
                          "arm_raise": {"frames": options.sequence_frames + ARM_RAISE_EXTRA["frames"], "warmup": options.sequence_warmup + ARM_RAISE_EXTRA["warmup"]}},
        "sequence": next((s for s in out["scenes"] if s["kind"] == "sequence"), None),
        "pngs": write_strips(options.png, out["strips"]) if options.png else [],
    }


def lower_body_part(options, config, device, body, res: int, eval_res: int) -> dict:
    """``--part lower``: the outfits with a bottom (:data:`~splatwear.bench.layers.scenes.LOWER_BODY`,
    tucked and untucked) scored as held-out bump scenes with every reported method; the level-set
    baselines take the configured offsets (``layers.levelset_offsets``, ``_exact``: the tuning
    set's choice), ``ours`` the configured extensions (no tuning here)."""
    cfg = config.layers
    ours = _Ours(cfg)
    runs = lower_body_runs(options, config, device, body, res, eval_res)
    offsets = {"levelset_inside": tuple(cfg.levelset_offsets), "levelset_exact": tuple(cfg.levelset_offsets_exact)}
    names = list(REPORTED) + ([ours.alias] if ours.alias else [])
    out = _held_out(runs, cfg, device, res, offsets, names, ours, layouts_too=False)
    for scene, run in zip(out["scenes"], runs):
        scene["always_visible"] = int(run.scene.always_visible.sum()) if run.scene.always_visible is not None else 0
    return {
        "lower_body": {
            "methods": {n: out["pooled"][n] for n in REPORTED},
            "mesh_scoring": pooled(out["mesh_rows"], REPORTED),
            "scenes": [{**s, "methods": {n: s["methods"][n] for n in REPORTED}} for s in out["scenes"]],
            "levelset_offsets": {m: list(v) for m, v in offsets.items()},
            "bumps_where": options.lower_bumps, "ours_is": ours.alias, "resolution": res, "eval_resolution": eval_res, "seeds": list(HELD_OUT_SEEDS), "cameras": options.cameras,
            "pngs": write_strips(options.png, {n: t for n, t in out["strips"].items()}) if options.png else [],
        }
    }  # fmt: skip


def sequence_part(options, config, device, body, res: int, eval_res: int) -> dict:
    """``--part sequence``: the outfit ``options.sequence_garments`` (sample names or ``.garment``
    paths, inner → outer) simulated on ``options.sequence_clip`` as a held-out sequence scene is
    (springs on = correct, the inner garments of the springs-off run = penetrated), scored with the
    ablation methods and ``ours``; the middle frame's tiles as strips under ``options.png``."""
    names = list(options.sequence_garments)
    scene = SampleScene(tuple(names), eval_res, device, config, body)
    frames = sequence_frames(names, options.sequence_clip, options.sequence_azimuth, options.sequence_warmup, options.sequence_frames,
                             config, device, body, eval_res, res)
    run = SceneRun("sequence", "sequence", scene, frames, True)
    methods = list(ABLATION) + ["ours"]
    done = evaluate(run, Methods(scene, config.layers, device, res, {}, methods), methods, strip_frame=len(frames) // 2 if options.png else None)
    return {
        "sequence": {
            "garments": names, "frames": len(frames), "warmup": options.sequence_warmup, "azimuth": options.sequence_azimuth,
            "clip": options.sequence_clip, "resolution": [eval_res, eval_res], "layer_resolution": res,
            "triangles": [int(c) for c in scene.counts], "methods": done["methods"],
            "pngs": write_strips(options.png, {n: [t] for n, t in done["tiles"].items()}) if options.png else [],
        }
    }  # fmt: skip


def cost(options, config, device, scene) -> dict:
    """Per strategy and resolution: median ms of method ``ours`` (the configured extensions) on
    the scene's penetrated state; at 256² also ``ours_paper`` (no extensions), same run."""
    import dataclasses

    from splatwear.device import synchronize
    from splatwear.layers import LayerResolver

    resolutions, strategies = list(options.resolutions), list(options.strategies)
    vertices = scene.bumped(0)
    user = user_camera(30.0, 512)
    cfg = config.layers
    threads = cfg.cpu_threads if options.threads is None else options.threads
    rows = []
    for strategy, res, method in [(s, r, "ours") for s in strategies for r in resolutions]:
        layer_cfg = dataclasses.replace(cfg, raster_strategy=strategy, cpu_threads=threads, method=method)
        resolver = LayerResolver(scene.triangles, scene.triangle_layer, scene.always_visible, config=layer_cfg, device=device, resolution=res)
        wall = {"rasterize": [], "resolve": [], "total": []}
        cpu = []
        for frame in range(options.frames + 2):
            t0 = time.thread_time()
            resolver.resolve(vertices, user, profile=True)
            synchronize(device)
            if frame >= 2:
                cpu.append(1e3 * (time.thread_time() - t0))
                for key in wall:
                    wall[key].append(resolver.timings[key])
        rows.append(
            {
                "strategy": strategy,
                "method": method,
                "resolution": res,
                "views": resolver.views.count,
                "ms": {key: round(median(v), 2) for key, v in wall.items()},
                "cpu_ms": round(median(cpu), 2),
                "bad_triangles": int(resolver.bad_triangles().sum()),
            }
        )
        print(f"{method:10s} {strategy:8s} {res:4d}² {rows[-1]['ms']} cpu {rows[-1]['cpu_ms']} ms")
    # The extensions' cost: ours vs ours_paper at the default settings, and ours vs its rig variants, frames interleaved (same load).
    pair_res = 256 if 256 in resolutions else resolutions[0]
    pair = {m: LayerResolver(scene.triangles, scene.triangle_layer, scene.always_visible, device=device, resolution=pair_res,
                             config=dataclasses.replace(cfg, cpu_threads=threads, method=m)) for m in ("ours_paper", "ours")}
    for name, overrides in RIG_VARIANTS.items():
        pair[name] = LayerResolver(scene.triangles, scene.triangle_layer, scene.always_visible, device=device, resolution=pair_res,
                                   config=dataclasses.replace(cfg, cpu_threads=threads, method="ours", **overrides))
    paired = {m: [] for m in pair}
    paired_cpu = {m: [] for m in pair}
    for frame in range(options.frames + 2):
        for m, resolver in pair.items():
            t0 = time.thread_time()
            resolver.resolve(vertices, user, profile=True)
            if frame >= 2:
                paired[m].append(resolver.timings["total"])
                paired_cpu[m].append(1e3 * (time.thread_time() - t0))
    extension_cost = {m: round(median(paired[m]), 2) for m in ("ours_paper", "ours")}
    extension_cost["ratio"] = round(extension_cost["ours"] / max(extension_cost["ours_paper"], 1e-9), 3)
    extension_cost["resolution"] = pair_res
    rig_cost = {m: {"ms": round(median(paired[m]), 2), "cpu_ms": round(median(paired_cpu[m]), 2)} for m in pair}
    print(f"ours vs ours_paper at {pair_res}²: {extension_cost}; rig variants (wall / CPU ms): {rig_cost}")
    default = next((r for r in rows if r["strategy"] == cfg.raster_strategy and r["resolution"] == 256 and r["method"] == "ours"), rows[0] if rows else None)
    return {
        "ms": default["ms"] if default else {},
        "cost_scene": {"scene": scene.kind, "triangles": int(scene.triangles.shape[0]), "per_layer": [int(c) for c in scene.counts]},
        "cost_views": rows[0]["views"] if rows else 0,
        "threads": threads,
        "frames": options.frames,
        "cost": rows,
        "extension_cost": extension_cost,
        "rig_cost": rig_cost,
    }
