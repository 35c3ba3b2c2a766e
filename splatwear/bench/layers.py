"""``splatwear bench layers``: quality and cost of the layer resolution, per method.

Methods: the paper's ablation (naive, single_view_visible, single_view_processed), Algorithm 1
as docs/design.md reads it (``ours_paper``), ``ours`` (ours_paper with the ``LayerConfig``
extensions as configured), the candidate extension sets ``ours`` is chosen from, and the
paper's Fig. 8 level-set baselines (``levelset_inside`` = A, ``levelset_exact`` = B).

Two scene sets with the same metrics, so that nothing reported is tuned on what it reports:

- the **tuning set** picks the level-set offsets (a grid, best mean leak + hole) and the
  candidate extension set (best mean leak + hole + positive flicker);
- the **held-out set** (other garments, seeds, cameras and motions) is what is reported.

Scenes (``--scene sample``, the anny body with sample-wardrobe garments):

- *bumps*: body at rest, the second-outermost garment pushed out through the outermost by
  smooth bumps and narrow spikes along its normals (1–4 cm beyond it); seeds × cameras around
  the avatar, each frame on its own (history cleared);
- *posed bumps*: the same on simulated states of a motion (springs on), e.g. walk frames with the
  arms down against the torso;
- *sequence*: garments simulated through :class:`splatwear.tryon.session.Session` with the
  cloth–cloth layer springs on (the correct state) and off; the outermost garment of the
  springs-on run with the inner garments of the springs-off run; a static camera; leak scored
  only where the correct image shows the outermost garment (leak and hole); flicker = label changes between
  consecutive frames minus the correct sequence's (docs/design.md).

``--scene synthetic``: bumps on the stand-in avatar of :mod:`splatwear.layers.synthetic`
(tuning and held-out sets differ in seeds and cameras).

Scoring: Gaussian renders (:func:`splatwear.splat.rasterize`; a pixel's label is the layer of its
dominant Gaussian where alpha ≥ 0.5; docs/design.md's leak/hole), and on the held-out bumps also
triangle-label renders (the visibility decision alone). Pictures (``--png``): per method a strip
of the same held-out frames, leaking pixels red and holes blue.

Cost: median wall-clock ms per frame of each stage on the scene's penetrated state, the calling
thread's CPU time, and ours vs ours_paper interleaved frame by frame.
"""

from __future__ import annotations

import time

DESCRIPTION = "layer resolution: leak/hole/flicker per method (tuning vs held-out scenes), level-set baselines, and cost"


def add_arguments(parser) -> None:
    parser.add_argument("--resolutions", default="128,256,512", help="comma-separated square resolutions (default 128,256,512)")
    parser.add_argument("--strategies", default="kbuffer,peel", help="rasterizer strategies to time (kbuffer, peel)")
    parser.add_argument("--triangles", type=int, default=35_000, help="synthetic scene size (default 35000)")
    parser.add_argument("--frames", type=int, default=20, help="timed frames per setting after 2 warm-up frames")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads for the rasterizer (default: layers.cpu_threads)")
    parser.add_argument("--part", choices=("all", "quality", "cost"), default="all", help="what to measure (default all)")
    parser.add_argument("--sequence-frames", type=int, default=16, help="scored frames per simulated sequence (default 16; the arm raise 16 more)")
    parser.add_argument("--sequence-warmup", type=int, default=20, help="frames simulated before scoring (default 20; the arm raise 10 more)")
    parser.add_argument("--seeds", type=int, default=2, help="tuning bumps: penetration seeds (default 2; held-out bump scenes use 2 others)")
    parser.add_argument("--cameras", type=int, default=6, help="bump scenes: user cameras around the avatar per seed (default 6)")
    parser.add_argument("--layer-resolution", type=int, default=None, help="layer-resolution R for the quality part (default: layers.resolution_cpu / _paper)")
    parser.add_argument("--eval-resolution", type=int, default=None, help="Gaussian-render resolution for scoring (default: 2 × the layer resolution)")
    parser.add_argument("--gaussians", type=int, default=60_000, help="synthetic scene: Gaussians sampled on its triangles (default 60000)")
    parser.add_argument("--scene", choices=("sample", "synthetic"), default="sample",
                        help="the anny body with sample-wardrobe garments (default), or the synthetic stand-in")
    parser.add_argument("--png", metavar="DIR", default=None, help="write per-method strips (leak red, holes blue) of held-out frames here")


LABEL_COLOURS = ((1.0, 1.0, 1.0), (0.85, 0.65, 0.5), (0.2, 0.4, 0.85), (0.95, 0.55, 0.1), (0.3, 0.7, 0.3))  # bg, body, 1, 2, 3
ABLATION = ("naive", "single_view_visible", "single_view_processed", "ours_paper")
LEVELSETS = ("levelset_inside", "levelset_exact")
EXTENSION_FIELDS = {"fall_through_bad": False, "history_drops_bad": False, "bad_hold": 0, "grow_visible": 0}  # off = ours_paper
CANDIDATES = {  # extension sets on top of ours_paper; the tuning set picks one (LayerConfig's defaults are set to it)
    "ours_paper+fall_through": {"fall_through_bad": True},
    "ours_paper+fall_through+grow1": {"fall_through_bad": True, "grow_visible": 1},
    "ours_paper+fall_through+drop+hold2": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2},
    "ours_paper+fall_through+drop+hold2+grow1": {"fall_through_bad": True, "history_drops_bad": True, "bad_hold": 2, "grow_visible": 1},
}
REPORTED = ABLATION + ("ours",) + LEVELSETS
LEVELSET_GRID = [(first, step) for first in (0.004, 0.010) for step in (0.008, 0.016, 0.024, 0.032)]  # m: offsets first + step·i
QUALITY_LAYOUTS = ("A", "B", "C", "D", "E", "17")
SEQUENCE_DISTANCE = 3.2  # m: sequence cameras stand back so raised arms stay in view
# Scene sets of --scene sample: (name, kind, garments inner → outer, clip, camera azimuth °; bumps: seeds, first camera °).
TUNING = (
    ("bumps: singlet < longsleeve", "bumps", ("singlet", "longsleeve"), None, 0.0),
    ("walk: singlet < bad_books < hoodie", "sequence", ("singlet", "bad_books", "hoodie"), "walk", 30.0),
)
HELD_OUT = (
    ("bumps tight: singlet < bad_books", "bumps", ("singlet", "bad_books"), None, 30.0),
    ("bumps loose: singlet < hoodie", "bumps", ("singlet", "hoodie"), None, 30.0),
    ("walk, arms down: singlet < pigeons < longsleeve", "sequence", ("singlet", "pigeons", "longsleeve"), "walk", 0.0),
    ("arm raise: singlet < bad_books < hoodie", "sequence", ("singlet", "bad_books", "hoodie"), "arm_raise", 0.0),
    ("walk poses, arms down, four layers: singlet < bad_books < longsleeve < fur_vest", "posed bumps",
     ("singlet", "bad_books", "longsleeve", "fur_vest"), "walk", 30.0),
)
BUMP_MAX_GAP = 0.05  # m: bumps push a garment only where it lies this close under the outer one
POSED_STEPS = (24, 36)  # walk frames (1/40 s) whose simulated states the posed bump scene uses
HELD_OUT_SEEDS = (10, 11)
ARM_RAISE_EXTRA = {"warmup": 10, "frames": 16}  # the raise takes 60 frames: by default score frames 30 (half-way up) to 61 (the top)
STRIP_FRAMES = 5  # pictures: one frame from each of the first held-out scenes (the middle one of each)


def _median(values):
    values = sorted(values)
    return values[len(values) // 2]


def run(args, config) -> dict:
    from splatwear.bench.commands import machine_summary
    from splatwear.device import resolve_device
    from splatwear.errors import SplatwearError

    device = resolve_device(getattr(args, "device", None))
    if args.frames < 1 or args.seeds < 1 or args.cameras < 1:
        raise SplatwearError("--frames, --seeds and --cameras must be ≥ 1")
    if args.sequence_frames < 2 or args.sequence_warmup < 0:
        raise SplatwearError("--sequence-frames must be ≥ 2 and --sequence-warmup ≥ 0")
    start = time.perf_counter()
    result = {"machine": machine_summary(device), "layers": config.layers.layers}
    cfg = config.layers
    res = args.layer_resolution or (cfg.resolution_cpu if device == "cpu" else cfg.resolution_paper)
    eval_res = args.eval_resolution or 2 * res
    if args.scene == "sample":
        from splatwear.body import Body

        body = Body(config.body)
        cost_scene = _SampleScene(("singlet", "longsleeve"), eval_res, device, config, body)
    else:
        body = None
        cost_scene = _SyntheticScene(args, eval_res, device)
    if args.part in ("all", "quality"):
        result.update(_quality(args, config, device, body, cost_scene, res, eval_res))
    if args.part in ("all", "cost"):
        result.update(_cost(args, config, device, cost_scene))
    result["bench_seconds"] = round(time.perf_counter() - start, 1)
    return result


CAMERA_DISTANCE = 2.6  # m from the target
CAMERA_ELEVATION_DEG = 5.0
CAMERA_TARGET = (0.0, 1.1, 0.0)  # m: the torso
CAMERA_FOV_DEG = 30.0


def _user_camera(angle_deg: float, size: int, distance: float = CAMERA_DISTANCE):
    """A size² perspective camera at azimuth ``angle_deg`` (0 = in front, on +Z) around the avatar,
    ``distance`` m from the torso."""
    import math

    from splatwear.core import Camera

    a, e = math.radians(angle_deg), math.radians(CAMERA_ELEVATION_DEG)
    d, target = distance, CAMERA_TARGET
    eye = (d * math.cos(e) * math.sin(a), target[1] + d * math.sin(e), d * math.cos(e) * math.cos(a))
    return Camera.look_at(eye, target, size, size, CAMERA_FOV_DEG)


class _LabelRender:
    """Layer label (−1 background) of the front-most drawn triangle per pixel of the user view."""

    def __init__(self, triangles, tri_layer, resolution: int, device: str):
        import torch

        from splatwear.layers import KLayerRasterizer, VirtualCameraRig

        self.triangles = torch.as_tensor(triangles).to(device, torch.int32)
        self.tri_layer = torch.as_tensor(tri_layer).to(device, torch.int64)
        self.rig = VirtualCameraRig(None, resolution, device=device)
        self.raster = KLayerRasterizer(1, device=device)
        self.device = device

    def __call__(self, vertices, user, drawn=None):
        import torch

        from splatwear.layers import decode_keys

        tris = self.triangles if drawn is None else self.triangles[drawn]
        layer = self.tri_layer if drawn is None else self.tri_layer[drawn]
        views = self.rig.views(torch.zeros(3, device=self.device), torch.ones((), device=self.device), user)
        ids = decode_keys(self.raster.rasterize(vertices, tris.contiguous(), views))[0][0, 0]
        return torch.where(ids >= 0, layer[ids.clamp(min=0)], torch.full_like(ids, -1))


def _render_labels(means, covars, opacity, sh, layer, user, resolution: int, drawn=None):
    """Render the Gaussians ``drawn`` (bool mask; None = all) with :func:`splatwear.splat.rasterize`
    → (label (R, R) int64: the layer of the dominant Gaussian where alpha ≥ 0.5, else −1;
    rgb (R, R, 3) on white)."""
    import torch

    from splatwear.splat import rasterize

    keep = slice(None) if drawn is None else torch.nonzero(drawn)[:, 0]
    out = rasterize(means[keep], None, None, opacity[keep], sh[keep], user.viewmat, user.K, resolution, resolution,
                    background=(1.0, 1.0, 1.0), covars=covars[keep])
    dom, alpha = out["dominant_id"], out["alpha"]
    label = torch.where((alpha >= 0.5) & (dom >= 0), layer[keep][dom.clamp(min=0)], torch.full_like(dom, -1))
    return label, out["rgb"]


class _SplatRender:
    """Gaussians standing in for a garment asset: ``count`` flat, surface-aligned Gaussians
    (in-plane σ = the mean spacing, normal σ a tenth of it) sampled area-uniformly on the
    (correct-state) triangles, each bound to its triangle by fixed barycentric coordinates and
    oriented by the current triangle normal (so they follow the mesh), coloured by layer: each
    layer alone is an opaque cover, as the paper's captured garments are. Renders with
    :func:`splatwear.splat.rasterize`; the label of a pixel is the layer of its dominant Gaussian
    (largest alpha·T) where alpha ≥ 0.5, else −1 (docs/design.md's leak/hole definition)."""

    def __init__(self, vertices, triangles, tri_layer, count: int, resolution: int, device: str, seed: int = 7):
        import numpy as np
        import torch

        from splatwear.splat import rgb_to_sh0

        v = np.asarray(vertices, dtype=np.float64)
        t = np.asarray(triangles, dtype=np.int64)
        area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
        rng = np.random.default_rng(seed)
        tri = rng.choice(len(t), size=count, p=area / area.sum())
        r1, r2 = rng.random(count), rng.random(count)
        s = np.sqrt(r1)
        bary = np.stack([1.0 - s, s * (1.0 - r2), s * r2], axis=1)
        self.device = device
        self.resolution = resolution
        self.triangle = torch.from_numpy(tri).to(device)
        self._corners = torch.from_numpy(t[tri]).to(device)
        self._bary = torch.from_numpy(bary.astype(np.float32)).to(device)
        self.layer = torch.as_tensor(tri_layer).to(device, torch.int64)[self.triangle]
        self._sigma = float(np.sqrt(area.sum() / count))  # the mean spacing
        self._opacity = torch.full((count,), 0.95, device=device)
        colours = torch.tensor(LABEL_COLOURS[1:], device=device)[self.layer.clamp(max=len(LABEL_COLOURS) - 2)]
        self._sh = rgb_to_sh0(colours)[:, None, :]

    def __call__(self, vertices, user, drawn=None):
        """(label, rgb) of the Gaussians ``drawn`` (see :func:`_render_labels`)."""
        import torch

        corners = vertices[self._corners]
        means = (corners * self._bary[..., None]).sum(1)
        n = torch.nn.functional.normalize(torch.linalg.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), dim=-1)
        nn = n[:, :, None] * n[:, None, :]
        eye = torch.eye(3, device=self.device)
        covars = self._sigma**2 * (eye - nn) + (0.1 * self._sigma) ** 2 * nn
        return _render_labels(means, covars, self._opacity, self._sh, self.layer, user, self.resolution, drawn)


def _score(correct, shown, outer: int | None = None) -> tuple[int, int, int, int, int]:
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


def _pct(a, b) -> float:
    return round(100.0 * float(a) / max(float(b), 1.0), 3)

class _SyntheticScene:
    """Set 1 on the stand-in avatar of :func:`splatwear.layers.synthetic.nested_scene`."""

    kind = "synthetic"

    def __init__(self, args, eval_res: int, device: str):
        import torch

        from splatwear.layers import triangle_layers
        from splatwear.layers.synthetic import nested_scene

        self._args, self._device = args, device
        correct, tris, counts = nested_scene(args.triangles, protrusion=None)
        self.correct = torch.from_numpy(correct).to(device)
        self.triangles = torch.from_numpy(tris)
        self.counts = counts
        self.tri_layer = triangle_layers(counts)
        self.garments = ["shirt", "jacket"]
        self.body_triangles = self.triangles[: counts[0]]
        self.vertex_counts = _vertex_counts(tris, counts)
        # The paper's always-visible body parts: here the body tube outside the jacket (legs, head).
        height = correct[tris[: counts[0]]][:, :, 1].mean(1)
        self.always_visible = torch.from_numpy((height < 0.85) | (height > 1.55))
        self.splat = _SplatRender(correct, tris, self.tri_layer, args.gaussians, eval_res, device)
        self.gaussian_triangle = self.splat.triangle
        self.description = (
            f"Synthetic stand-in avatar ({len(tris)} triangles: body+arms, shirt, jacket = {counts}; {args.gaussians} flat "
            "surface-aligned Gaussians sampled on the triangles and bound to them, each layer alone an opaque cover); the shirt "
            "pushed out through the jacket by smooth bumps and narrow sideways spikes (1–4 cm out); the body outside the "
            "jacket (legs, head) always visible, as the paper's head/hands/legs"
        )

    def bumped(self, seed: int):
        import torch

        from splatwear.layers.synthetic import nested_scene

        return torch.from_numpy(nested_scene(self._args.triangles, seed=seed)[0]).to(self._device)

class _SkinnedSplatRender:
    """The scene's real Gaussians (body + garments), skinned to the current vertices with
    :class:`splatwear.skin.GaussianSkinner`, degree-0 colours, rendered like :class:`_SplatRender`."""

    def __init__(self, parts, resolution: int, device: str):
        import torch

        from splatwear.layers import gaussian_triangle_index
        from splatwear.skin import GaussianSkinner

        self.resolution = resolution
        self.device = device
        self._skinners, self._slices, start = [], [], 0
        for rest, tris, binding, gaussians in parts:
            self._skinners.append(GaussianSkinner(rest, tris, binding, gaussians, device))
            self._slices.append(slice(start, start + rest.shape[0]))
            start += rest.shape[0]
        self.layer = torch.cat([torch.full((len(g),), i, dtype=torch.int64) for i, (_, _, _, g) in enumerate(parts)]).to(device)
        self._opacity = torch.cat([g.opacities for *_, g in parts]).to(device)
        self._sh = torch.cat([g.sh[:, :1] for *_, g in parts]).to(device)
        self.triangle = gaussian_triangle_index([b.triangle for _, _, b, _ in parts], [t.shape[0] for _, t, _, _ in parts]).to(device)

    def __call__(self, vertices, user, drawn=None):
        import torch

        means, covars = [], []
        for skinner, part in zip(self._skinners, self._slices):
            m, c, _ = skinner.deform(vertices[part], rotations=False)
            means.append(m.clone())
            covars.append(c.clone())
        means, covars = torch.cat(means), torch.cat(covars)
        return _render_labels(means, covars, self._opacity, self._sh, self.layer, user, self.resolution, drawn)


class _SampleScene:
    """Set 1 on the real avatar: the anny body at rest with two sample-wardrobe garments (inner
    → outer), the inner one pushed out through the outer one by smooth random bumps and narrow
    spikes along its normals, each reaching U(1, 4) cm beyond the outer garment."""

    kind = "sample"

    def __init__(self, names, eval_res: int, device: str, config, body):
        import numpy as np
        import torch

        from splatwear.garment import body_gaussians, load_garment, sample_wardrobe
        from splatwear.layers import triangle_layers
        from splatwear.skin import closest_triangles

        self._device = device
        self.garments = list(names)
        wardrobe = sample_wardrobe("cpu", config.garment, config.body)
        garments = [load_garment(wardrobe[n], config.garment) for n in names]
        body_set, body_binding = body_gaussians(body, "cpu", config.garment, config.body)
        parts = [(body.rest_vertices.cpu().float(), body.triangles.cpu(), body_binding, body_set)]
        parts += [(g.vertices, g.triangles, g.binding, g.gaussians) for g in garments]
        verts, tris, base = [], [], 0
        for rest, t, _, _ in parts:
            verts.append(rest)
            tris.append(t + base)
            base += rest.shape[0]
        self.correct = torch.cat(verts).to(device)
        self.triangles = torch.cat(tris)
        self.counts = [int(t.shape[0]) for _, t, _, _ in parts]
        self.tri_layer = triangle_layers(self.counts)
        self.body_triangles = body.triangles.cpu()
        self.vertex_counts = [int(rest.shape[0]) for rest, _, _, _ in parts]
        self.always_visible = body.always_visible.cpu()
        self.splat = _SkinnedSplatRender(parts, eval_res, device)
        self.gaussian_triangle = self.splat.triangle
        # Bumps on the second-outermost garment, scaled by its local gap to the outermost.
        inner, outer = garments[-2], garments[-1]
        iv = inner.vertices.double().numpy()
        self._inner_triangles = inner.triangles.numpy()
        _, closest = closest_triangles(outer.vertices, outer.triangles, inner.vertices)
        self._gap = np.linalg.norm(closest.double().numpy() - iv, axis=1)
        self._inner_rest = iv
        self._inner_slice = slice(sum(p[0].shape[0] for p in parts[:-2]), sum(p[0].shape[0] for p in parts[:-1]))
        gaussian_count = len(self.splat.layer)
        self.description = (
            f"anny body at rest + sample garments {' → '.join(names)} ({int(self.triangles.shape[0])} triangles = {self.counts}, "
            f"{gaussian_count} Gaussians skinned with `splatwear.skin`); {names[-2]} pushed out through {names[-1]} by smooth "
            "bumps (radius 5 cm) and narrow spikes (2 cm) along its normals, each reaching 1–4 cm beyond it; head, hands "
            "and legs always visible"
        )

    def _normals(self, v):
        """(Vi, 3) unit area-weighted vertex normals of the bumped garment at vertices ``v``."""
        import numpy as np

        it = self._inner_triangles
        normal = np.zeros_like(v)
        face = np.cross(v[it[:, 1]] - v[it[:, 0]], v[it[:, 2]] - v[it[:, 0]])
        for corner in range(3):
            np.add.at(normal, it[:, corner], face)
        return normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)

    def bumped(self, seed: int, base=None):
        """The penetrated state of ``seed``: bumps placed and sized on the rest shape (the rest gap
        to the outer garment + U(1, 4) cm), pushed along the normals of ``base`` (scene
        vertices of a posed, correct state; default the rest state). Only where the garment is
        under the outer one (rest gap < BUMP_MAX_GAP): a sleeve beside a vest is not pushed."""
        import numpy as np
        import torch

        rng = np.random.default_rng(seed)
        v = self._inner_rest
        under = self._gap < BUMP_MAX_GAP
        push = np.zeros(len(v))
        for radius, count in ((0.05, 6), (0.02, 3)):
            for centre in v[under][rng.choice(int(under.sum()), size=count, replace=False)]:
                weight = np.exp(-np.sum((v - centre) ** 2, axis=1) / radius**2)
                push += weight * (self._gap + rng.uniform(0.01, 0.04))
        push *= under
        out = (self.correct if base is None else base).clone()
        current = out[self._inner_slice].double().cpu().numpy()
        out[self._inner_slice] = torch.from_numpy((current + push[:, None] * self._normals(current)).astype(np.float32)).to(self._device)
        return out

def _cost(args, config, device, scene) -> dict:
    """Per strategy and resolution: median ms of method ``ours`` (the configured extensions) on
    the scene's penetrated state; at 256² also ``ours_paper`` (no extensions), same run."""
    import dataclasses

    from splatwear.device import synchronize
    from splatwear.errors import SplatwearError
    from splatwear.layers import LayerResolver

    try:
        resolutions = [int(r) for r in str(args.resolutions).split(",") if r.strip()]
    except ValueError:
        raise SplatwearError(f"--resolutions: expected comma-separated integers, got {args.resolutions!r}") from None
    strategies = [s.strip() for s in str(args.strategies).split(",") if s.strip()]
    vertices = scene.bumped(0)
    user = _user_camera(30.0, 512)
    cfg = config.layers
    threads = cfg.cpu_threads if args.threads is None else args.threads
    rows = []
    for strategy, res, method in [(s, r, "ours") for s in strategies for r in resolutions]:
        layer_cfg = dataclasses.replace(cfg, raster_strategy=strategy, cpu_threads=threads, method=method)
        resolver = LayerResolver(scene.triangles, scene.tri_layer, scene.always_visible, config=layer_cfg, device=device, resolution=res)
        wall = {"rasterize": [], "resolve": [], "total": []}
        cpu = []
        for frame in range(args.frames + 2):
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
                "ms": {key: round(_median(v), 2) for key, v in wall.items()},
                "cpu_ms": round(_median(cpu), 2),
                "bad_triangles": int(resolver.bad_triangles().sum()),
            }
        )
        print(f"{method:10s} {strategy:8s} {res:4d}² {rows[-1]['ms']} cpu {rows[-1]['cpu_ms']} ms")
    # The extensions' cost: ours vs ours_paper at the default settings, frames interleaved (same load).
    pair_res = 256 if 256 in resolutions else resolutions[0]
    pair = {m: LayerResolver(scene.triangles, scene.tri_layer, scene.always_visible, device=device, resolution=pair_res,
                             config=dataclasses.replace(cfg, cpu_threads=threads, method=m)) for m in ("ours_paper", "ours")}
    paired = {m: [] for m in pair}
    for frame in range(args.frames + 2):
        for m, resolver in pair.items():
            resolver.resolve(vertices, user, profile=True)
            if frame >= 2:
                paired[m].append(resolver.timings["total"])
    extension_cost = {m: round(_median(v), 2) for m, v in paired.items()}
    extension_cost["ratio"] = round(extension_cost["ours"] / max(extension_cost["ours_paper"], 1e-9), 3)
    extension_cost["resolution"] = pair_res
    print(f"ours vs ours_paper at {pair_res}²: {extension_cost}")
    default = next((r for r in rows if r["strategy"] == cfg.raster_strategy and r["resolution"] == 256 and r["method"] == "ours"), rows[0] if rows else None)
    return {
        "ms": default["ms"] if default else {},
        "cost_scene": {"scene": scene.kind, "triangles": int(scene.triangles.shape[0]), "per_layer": [int(c) for c in scene.counts]},
        "cost_views": rows[0]["views"] if rows else 0,
        "threads": threads,
        "frames": args.frames,
        "cost": rows,
        "extension_cost": extension_cost,
    }


def _vertex_counts(triangles, counts) -> list[int]:
    """Vertices per layer [body, …] of a scene whose parts are stored in layer order (each layer's
    vertices after the previous layer's): from the largest index its triangles use."""
    import numpy as np

    tris = np.asarray(triangles, dtype=np.int64)
    ends = np.cumsum(counts)
    last = [int(tris[:end].max()) + 1 for end in ends]
    return [b - a for a, b in zip([0] + last[:-1], last)]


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


class _Frame:
    """One scored frame: the correct and the penetrated scene vertices, the user cameras at the
    scoring and the layer resolution, and whether it continues the previous frame (history)."""

    def __init__(self, name, correct, state, user, user_mesh, continues: bool):
        self.name, self.correct, self.state, self.user, self.user_mesh, self.continues = name, correct, state, user, user_mesh, continues


class _SceneRun:
    """One scene of a set: its outfit (triangles, Gaussians), its frames, and how leak is scored."""

    def __init__(self, name, kind, scene, frames, outer_only: bool):
        self.name, self.kind, self.scene, self.frames, self.outer_only = name, kind, scene, frames, outer_only
        self.truth = None  # correct labels per frame, filled on first use

    def truth_labels(self):
        if self.truth is None:
            self.truth = [self.scene.splat(f.correct, f.user)[0] for f in self.frames]
        return self.truth


def _bump_frames(scene, seeds, cameras: int, first_deg: float, eval_res: int, res: int) -> list:
    frames = []
    for seed in seeds:
        bumped = scene.bumped(seed)
        for c in range(cameras):
            angle = first_deg + 360.0 * c / cameras
            frames.append(_Frame(f"seed{seed}_cam{int(angle)}", scene.correct, bumped, _user_camera(angle, eval_res), _user_camera(angle, res), False))
    return frames


def _posed_bump_frames(scene, names, clip: str, steps, seeds, cameras: int, first_deg: float, config, device, body, eval_res: int, res: int) -> list:
    """Bump frames on simulated poses: ``names`` on ``clip`` with the layer springs on, the states
    at ``steps`` the correct ones, each bumped with every seed and seen from every camera."""
    import copy

    from splatwear.tryon.session import Session

    cfg = copy.deepcopy(config)
    cfg.motion.clip = clip
    session = Session(body, list(names), config=cfg, device=device)
    frames = []
    for step in range(max(steps) + 1):
        session.step(render=False)
        if step not in steps:
            continue
        correct = session.scene_vertices.clone()
        for seed in seeds:
            bumped = scene.bumped(seed, base=correct)
            for c in range(cameras):
                angle = first_deg + 360.0 * c / cameras
                frames.append(_Frame(f"step{step}_seed{seed}_cam{int(angle)}", correct, bumped, _user_camera(angle, eval_res), _user_camera(angle, res), False))
    return frames


def _sequence_frames(names, clip: str, azimuth: float, warmup: int, count: int, config, device, body, eval_res: int, res: int) -> list:
    """Simulate ``names`` on ``clip`` with the layer springs on and off; frames after ``warmup``:
    correct = springs on, penetrated = the outermost garment of that run with the inner ones of
    the springs-off run (with one-sided springs only the garments under another differ)."""
    import copy

    from splatwear.progress import progress
    from splatwear.tryon.session import Session

    def session(springs: bool):
        cfg = copy.deepcopy(config)
        cfg.sim.layer_springs = springs
        cfg.motion.clip = clip
        return Session(body, list(names), config=cfg, device=device)

    on, off = session(True), session(False)
    slices = on.vertex_slices
    inner = slice(slices[1].start, slices[-1].start)
    user, user_mesh = _user_camera(azimuth, eval_res, SEQUENCE_DISTANCE), _user_camera(azimuth, res, SEQUENCE_DISTANCE)
    frames = []
    for step in progress(range(warmup + count), desc=f"simulate {clip} {'<'.join(names)}"):
        on.step(render=False)
        off.step(render=False)
        if step < warmup:
            continue
        correct = on.scene_vertices.clone()
        mixed = correct.clone()
        mixed[inner] = off.scene_vertices[inner]
        frames.append(_Frame(f"frame{step}", correct, mixed, user, user_mesh, bool(frames)))
    return frames


class _Methods:
    """The methods on one scene: a LayerResolver per resolver method and variant, a
    LevelSetProjector per level-set baseline (offsets per mode)."""

    def __init__(self, scene, cfg, device: str, res: int, offsets: dict, names, layouts=()):
        import dataclasses

        from splatwear.layers import LEVELSET_METHODS, LayerResolver, LevelSetProjector

        def resolver(method, layout=None, **extensions):
            c = dataclasses.replace(cfg, method=method, **({**EXTENSION_FIELDS, **extensions} if extensions else {}))
            return LayerResolver(scene.triangles, scene.tri_layer, scene.always_visible, gaussian_triangle=scene.gaussian_triangle,
                                 config=c, device=device, resolution=res, layout=layout)

        self.scene = scene
        self.resolvers, self.projectors = {}, {}
        for name in names:
            if name in LEVELSET_METHODS:
                self.projectors[name] = LevelSetProjector(scene.body_triangles, scene.vertex_counts, offsets[name], LEVELSET_METHODS[name], device)
            elif name in CANDIDATES:
                self.resolvers[name] = resolver("ours", **CANDIDATES[name])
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


def _evaluate(run: _SceneRun, methods: _Methods, names, mesh=None, strip_frame: int | None = None) -> dict:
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
            totals[name] += _score(truth, label, outer)
            changes[name].add(label)
            if mesh is not None:
                mesh_totals[name] += _score(truth_mesh, mesh(drawn, frame.user_mesh, visible), outer)
            if index == strip_frame:
                tiles[name] = _marked(rgb, truth, label, outer)
        if index == strip_frame:
            tiles["correct"] = _marked(run.scene.splat(frame.correct, frame.user)[1], truth, truth, outer)
    out = {}
    for n in names:
        t = totals[n]
        out[n] = {"leak": _pct(t[0], t[1]), "hole": _pct(t[2], t[3]), "spill": _pct(t[4], t[3])}
        if changes["correct"].pairs:
            out[n]["flicker"] = round(100.0 * (changes[n].rate - changes["correct"].rate), 3)
        if mesh is not None:
            m = mesh_totals[n]
            out[n]["mesh"] = {"leak": _pct(m[0], m[1]), "hole": _pct(m[2], m[3]), "spill": _pct(m[4], m[3])}
    return {"methods": out, "tiles": tiles}


def _marked(rgb, truth, shown, outer):
    """(R, R, 3) uint8 render with leaking pixels red and holes blue (see :func:`_score`)."""
    import torch

    garment = truth >= 1 if outer is None else truth == outer
    leak = garment & (shown >= 0) & (shown < truth)
    hole = (truth >= 0 if outer is None else garment) & (shown < 0)
    img = rgb.clamp(0.0, 1.0).clone()
    img[leak] = torch.tensor([1.0, 0.0, 0.0], device=img.device)
    img[hole] = torch.tensor([0.0, 0.0, 1.0], device=img.device)
    return (img * 255.0 + 0.5).to(torch.uint8).cpu()


def _mean(per_scene: list[dict], key: str):
    vals = [s[key] for s in per_scene if key in s]
    return round(sum(vals) / len(vals), 3) if vals else None


def _pooled(scenes: list[dict], names) -> dict:
    """Per method: leak/hole/spill averaged over the scenes (each scene weighs the same); flicker
    over the scenes that have it."""
    out = {}
    for n in names:
        rows = [s["methods"][n] for s in scenes if n in s["methods"]]
        out[n] = {"leak": _mean(rows, "leak"), "hole": _mean(rows, "hole"), "spill": _mean(rows, "spill")}
        flicker = _mean(rows, "flicker")
        if flicker is not None:
            out[n]["flicker"] = flicker
    return out


def _objective(row: dict) -> float:
    """What the tuning set minimises (offsets and candidates alike): leak + hole + spill + flicker
    above the correct images' (all %, pp). Without spill the level-set offsets would grow until
    the garments balloon (nothing of the inner garments left to leak, no holes)."""
    return row["leak"] + row["hole"] + row.get("spill", 0.0) + max(0.0, row.get("flicker", 0.0))


def _scene_sets(args, config, device, body, cost_scene, res: int, eval_res: int):
    """(tuning runs, held-out runs) of :class:`_SceneRun`."""
    if body is None:  # synthetic: one outfit, other seeds and cameras held out
        tune = [_SceneRun("synthetic bumps (tuning seeds)", "bumps", cost_scene, _bump_frames(cost_scene, range(args.seeds), args.cameras, 0.0, eval_res, res), False)]
        held = [_SceneRun("synthetic bumps (held-out seeds)", "bumps", cost_scene,
                          _bump_frames(cost_scene, [1000 + s for s in range(args.seeds)], args.cameras, 180.0 / args.cameras, eval_res, res), False)]
        return tune, held
    outfits = {("singlet", "longsleeve"): cost_scene}

    def build(spec, tuning: bool):
        name, kind, garments, clip, azimuth = spec
        if garments not in outfits:
            outfits[garments] = _SampleScene(garments, eval_res, device, config, body)
        scene = outfits[garments]
        seeds = range(args.seeds) if tuning else HELD_OUT_SEEDS
        if kind == "bumps":
            return _SceneRun(name, kind, scene, _bump_frames(scene, seeds, args.cameras, azimuth, eval_res, res), False)
        if kind == "posed bumps":
            cameras = max(1, args.cameras // 2)
            frames = _posed_bump_frames(scene, garments, clip, POSED_STEPS, seeds, cameras, azimuth, config, device, body, eval_res, res)
            return _SceneRun(name, kind, scene, frames, False)
        warmup, count = args.sequence_warmup, args.sequence_frames
        if clip == "arm_raise":
            warmup, count = warmup + ARM_RAISE_EXTRA["warmup"], count + ARM_RAISE_EXTRA["frames"]
        frames = _sequence_frames(garments, clip, azimuth, warmup, count, config, device, body, eval_res, res)
        return _SceneRun(name, kind, scene, frames, True)

    return [build(s, True) for s in TUNING], [build(s, False) for s in HELD_OUT]


def _quality(args, config, device, body, cost_scene, res: int, eval_res: int) -> dict:
    from splatwear.progress import progress

    cfg = config.layers
    ours_extensions = {f: getattr(cfg, f) for f in EXTENSION_FIELDS}
    alias = next((n for n, ext in CANDIDATES.items() if {**EXTENSION_FIELDS, **ext} == ours_extensions), None)
    tune, held = _scene_sets(args, config, device, body, cost_scene, res, eval_res)
    base = list(ABLATION) + list(CANDIDATES) + ([] if alias else ["ours"])

    def finish(rows: dict) -> dict:
        if alias:
            rows["ours"] = rows[alias]
        return rows

    # 1. Tuning set: the ablation and the candidates; then the level-set offsets on a grid.
    tuning_scenes = []
    for run in progress(tune, desc="tuning scenes"):
        methods = _Methods(run.scene, cfg, device, res, {}, base)
        tuning_scenes.append({"name": run.name, "kind": run.kind, "garments": list(run.scene.garments), "frames": len(run.frames),
                              "methods": finish(_evaluate(run, methods, base)["methods"])})
    grid = []
    for first, step in progress(LEVELSET_GRID, desc="level-set offsets"):
        offsets = {m: (first, round(first + step, 6)) for m in LEVELSETS}
        per_scene = []
        for run in tune:
            methods = _Methods(run.scene, cfg, device, res, offsets, LEVELSETS)
            per_scene.append({"methods": _evaluate(run, methods, LEVELSETS)["methods"]})
        grid.append({"offsets": [first, round(first + step, 6)], "methods": _pooled(per_scene, LEVELSETS), "scenes": per_scene})
    best = {m: min(grid, key=lambda g: _objective(g["methods"][m])) for m in LEVELSETS}
    for i, scene in enumerate(tuning_scenes):
        for m in LEVELSETS:
            scene["methods"][m] = best[m]["scenes"][i]["methods"][m]
    tuned = {m: best[m]["offsets"] for m in LEVELSETS}
    tuning_pooled = _pooled(tuning_scenes, base + ["ours"] + list(LEVELSETS))
    chosen = min(CANDIDATES, key=lambda n: (_objective(tuning_pooled[n]), len(CANDIDATES[n])))
    # 2. Held-out set: every method, with the tuned offsets; layouts and triangle scoring on the bumps.
    names = list(REPORTED) + list(CANDIDATES)
    evaluated = [n for n in names if not (alias and n == "ours")]
    scenes, strips, mesh_rows, layout_rows = [], {}, [], []
    for index, run in enumerate(progress(held, desc="held-out scenes")):
        layouts = QUALITY_LAYOUTS if run.kind != "sequence" else ()
        methods = _Methods(run.scene, cfg, device, res, tuned, evaluated, layouts)
        mesh = _LabelRender(run.scene.triangles, run.scene.tri_layer, res, device) if run.kind != "sequence" else None
        strip_frame = len(run.frames) // 2 if index < STRIP_FRAMES else None
        layout_names = [f"layout:{n}" for n in layouts]
        done = _evaluate(run, methods, evaluated + layout_names, mesh, strip_frame)
        rows = finish(done["methods"])
        tiles = done["tiles"]
        if alias and alias in tiles:
            tiles["ours"] = tiles[alias]
        for name in ("correct",) + REPORTED:
            if name in tiles:
                strips.setdefault(name, []).append(tiles[name])
        if mesh is not None:
            mesh_rows.append({"methods": {n: rows[n]["mesh"] for n in names}})
            layout_rows.append({"methods": {n: rows[f"layout:{n}"] for n in layouts}, "mesh": {n: rows[f"layout:{n}"]["mesh"] for n in layouts}})
        table = {n: {k: v for k, v in rows[n].items() if k != "mesh"} for n in names}
        scenes.append({"name": run.name, "kind": run.kind, "garments": list(run.scene.garments), "frames": len(run.frames),
                       "triangles": int(run.scene.triangles.shape[0]), "methods": table})
    pooled = _pooled(scenes, names)
    flicker_scenes = [s for s in scenes if s["kind"] == "sequence" and len(s["garments"]) == 3]
    for n in names:  # the three-layer sequences' flicker only (absent without sequences, e.g. --scene synthetic)
        pooled[n].pop("flicker", None)
        if flicker_scenes:
            pooled[n]["flicker"] = _mean([s["methods"][n] for s in flicker_scenes], "flicker")
    from splatwear.layers import VirtualCameraRig

    views = {n: VirtualCameraRig(n, res, cfg.frame_margin, device).num_virtual + 1 for n in QUALITY_LAYOUTS}
    sequence = next((s for s in scenes if s["kind"] == "sequence"), None)
    pngs = _write_strips(args.png, strips) if args.png else []
    return {
        "methods": {n: pooled[n] for n in REPORTED},
        "candidates": {n: pooled[n] for n in CANDIDATES},
        "scenes": scenes,
        "tuning": {"scenes": tuning_scenes, "methods": {n: tuning_pooled[n] for n in list(ABLATION) + ["ours"] + list(CANDIDATES) + list(LEVELSETS)},
                   "chosen": chosen, "ours_is": alias, "ours_extensions": ours_extensions, "levelset_offsets": tuned,
                   "levelset_grid": [{"offsets": g["offsets"], "methods": g["methods"]} for g in grid]},
        "layouts": {n: {**_pooled(layout_rows, [n])[n], "views": views[n]} for n in QUALITY_LAYOUTS} if layout_rows else {},
        "mesh_scoring": {"methods": _pooled(mesh_rows, names), "layouts": {n: _pooled([{"methods": r["mesh"]} for r in layout_rows], [n])[n] for n in QUALITY_LAYOUTS} if layout_rows else {}},
        "resolution": res,
        "views": views["17"],
        "quality_scene": {"scene": cost_scene.kind, "description": cost_scene.description, "seeds": args.seeds, "cameras": args.cameras,
                          "held_out_seeds": list(HELD_OUT_SEEDS) if body is not None else [1000 + s for s in range(args.seeds)], "eval_resolution": eval_res,
                          "sequence_frames": args.sequence_frames, "sequence_warmup": args.sequence_warmup,
                          "arm_raise": {"frames": args.sequence_frames + ARM_RAISE_EXTRA["frames"], "warmup": args.sequence_warmup + ARM_RAISE_EXTRA["warmup"]}},
        "sequence": sequence,
        "pngs": pngs,
    }


def _write_strips(directory, strips: dict) -> list[str]:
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


def _targets(result: dict) -> list[str]:
    """Issue 18's targets for ``ours`` on the held-out set, checked against the measured numbers."""
    m = result["methods"]
    ours, naive, single = m["ours"], m["naive"], m["single_view_processed"]

    def ratio(a, b):
        return float("inf") if a == 0 else b / a

    def mark(ok):
        return "met" if ok else "missed"

    lines = [
        f"- ours leak {ours['leak']} % (target ≤ 0.3 %: {mark(ours['leak'] <= 0.3)}), hole {ours['hole']} % (target ≤ 0.5 %: {mark(ours['hole'] <= 0.5)});",
        f"- ours leak {ratio(ours['leak'], single['leak']):.1f}× lower than single_view_processed (target ≥ 3×: {mark(ratio(ours['leak'], single['leak']) >= 3.0)}), "
        f"{ratio(ours['leak'], naive['leak']):.1f}× lower than naive (target ≥ 20×: {mark(ratio(ours['leak'], naive['leak']) >= 20.0)});",
        f"- ours flicker {ours['flicker']} pp above the correct images' (walk and arm raise, three layers; target ≤ 0.2: {mark(ours['flicker'] <= 0.2)});"
        if "flicker" in ours else "- flicker: not measured (no sequence in this scene set);",
    ]
    for ls in LEVELSETS:
        worse = m[ls]["leak"] + m[ls]["hole"] > ours["leak"] + ours["hole"]
        lines.append(f"- {ls} leak + hole {m[ls]['leak'] + m[ls]['hole']:.3f} % vs ours {ours['leak'] + ours['hole']:.3f} % (target: worse than ours: {mark(worse)});")
    if "extension_cost" in result:
        e = result["extension_cost"]
        lines.append(f"- layer stage {e['ours']} ms (ours) vs {e['ours_paper']} ms (ours_paper, today's method) at {e['resolution']}², interleaved: "
                     f"×{e['ratio']} (target ≤ ×1.10: {mark(e['ratio'] <= 1.10)}).")
    return lines


def _method_rows(methods: dict, flicker: bool = True) -> list[str]:
    if flicker:
        rows = ["| method | leak % | hole % | flicker pp | spill % |", "|---|---|---|---|---|"]
        return rows + [f"| {m} | {v['leak']} | {v['hole']} | {v.get('flicker', '–')} | {v.get('spill', '–')} |" for m, v in methods.items()]
    rows = ["| method | leak % | hole % | spill % |", "|---|---|---|---|"]
    return rows + [f"| {m} | {v['leak']} | {v['hole']} | {v.get('spill', '–')} |" for m, v in methods.items()]


def _layout_rows(layouts: dict, views: dict) -> list[str]:
    rows = ["| layout | views | leak % | hole % |", "|---|---|---|---|"]
    return rows + [f"| {n} | {views[n]} | {v['leak']} | {v['hole']} |" for n, v in layouts.items()]


def _scene_table(scenes: list[dict], names) -> list[str]:
    """Methods × scenes: leak / hole (/ flicker) per cell."""
    rows = ["| method | " + " | ".join(f"{s['name']} ({s['frames']} frames)" for s in scenes) + " |", "|---|" + "---|" * len(scenes)]
    for n in names:
        cells = []
        for s in scenes:
            v = s["methods"][n]
            cells.append(f"{v['leak']} / {v['hole']} / {v['spill']}" + (f" / {v['flicker']}" if "flicker" in v else ""))
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    return rows


def to_markdown(result: dict) -> str:
    from pathlib import Path

    lines = ["# Layer resolution benchmark", "", f"Machine: {result['machine']}. The whole command took {result.get('bench_seconds', '?')} s.", ""]
    if "methods" in result:
        q, t = result["quality_scene"], result["tuning"]
        lines += [
            "Methods: the paper's ablation (naive, single_view_visible, single_view_processed), `ours_paper` (Algorithm 1 as "
            "docs/design.md reads it), `ours` (ours_paper with `LayerConfig`'s extensions as configured: "
            f"{', '.join(f'{k} = {v}' for k, v in t['ours_extensions'].items())}), and the paper's Fig. 8 level-set baselines "
            "(`levelset_inside` = A: garment vertices inside their level set of the body's signed distance projected onto it; "
            "`levelset_exact` = B: all projected onto it; render only, every Gaussian drawn).",
            "",
            f"Layer resolution {result['resolution']}², {result['views']} views, k = {result['layers']}; Gaussian renders at "
            f"{q['eval_resolution']}², a pixel's label is the layer of its dominant Gaussian where alpha ≥ 0.5 (docs/design.md's leak / hole). "
            + (f"{q['description']}; tuning seeds 0–{q['seeds'] - 1}, held-out seeds {q['held_out_seeds']}, {q['cameras']} cameras around "
               "the avatar per seed (held-out ones turned by half a step), each frame on its own; spill (not a docs/design.md metric) = pixels "
               "drawn where the correct image is empty, % of the correct covered pixels. Per-set figures are means over the set's scenes."
               if q["scene"] == "synthetic" else
            "Bump scenes: the body at rest (posed bumps: simulated walk frames, arms down), the second-outermost garment pushed "
            "1–4 cm out through the outermost by smooth bumps and narrow spikes, each frame on its own "
            f"({q['cameras']} cameras around the avatar per seed at rest, half as many posed). Sequences: the outfit "
            "simulated with the layer springs on (correct) and off, the outermost garment of the first with the inner ones of the "
            f"second, a static camera, {q['sequence_frames']} frames after {q['sequence_warmup']} of warm-up (arm raise: "
            f"{q['arm_raise']['frames']} after {q['arm_raise']['warmup']}), history on; leak only where the correct image shows the "
            "outermost garment (leak and hole); flicker = label changes between consecutive frames minus the correct sequence's, percentage points; "
            "spill (not a docs/design.md metric) = pixels drawn where the correct image is empty, % of the correct covered pixels. "
            "Per-set figures are means over the set's scenes (each scene weighs the same); flicker over the three-layer walk and arm raise."),
            "",
            "## Held-out set (reported; nothing was tuned on it)",
            "",
            *_method_rows(result["methods"]),
            "",
            "Targets (issue 18):",
            "",
            *_targets(result),
            "",
            "Candidate extension sets (`ours` is chosen among them on the tuning set), held-out:",
            "",
            *_method_rows(result["candidates"]),
            "",
            "### Per scene (leak % / hole % / spill % / flicker pp)",
            "",
            *_scene_table(result["scenes"], list(result["methods"]) + list(result["candidates"])),
            "",
            "## Tuning set",
            "",
            *_scene_table(t["scenes"], list(t["methods"])),
            "",
            "Means over the tuning scenes:",
            "",
            *_method_rows(t["methods"]),
            "",
            f"Chosen on the tuning set (least leak + hole + spill + positive flicker): **{t['chosen']}**; `ours` as configured is "
            f"{t['ours_is'] or 'none of the candidates'}" + (" — the same." if t["ours_is"] == t["chosen"] else " — NOT the tuning set's choice.") + "",
            "",
            "Level-set offsets (m, innermost garment first, then the same spacing outwards), grid on the tuning set; chosen: "
            + ", ".join(f"{m} {v}" for m, v in t["levelset_offsets"].items()) + ".",
            "",
            "| offsets m | " + " | ".join(f"{m} leak / hole / spill" for m in LEVELSETS) + " |",
            "|---|" + "---|" * len(LEVELSETS),
            *[f"| {g['offsets']} | " + " | ".join(f"{g['methods'][m]['leak']} / {g['methods'][m]['hole']} / {g['methods'][m]['spill']}" for m in LEVELSETS) + " |"
              for g in t["levelset_grid"]],
            "",
        ]
        if result.get("layouts"):
            views = {n: v["views"] for n, v in result["layouts"].items()}
            lines += [
                "## Rig layouts and triangle scoring (held-out bump scenes)",
                "",
                "Method ours with each rig layout (Fig. 13):",
                "",
                *_layout_rows(result["layouts"], views),
                "",
                f"**Triangle scoring** (the visibility decision alone): each pixel shows the layer of the front-most drawn triangle, "
                f"rendered exactly at the layer resolution {result['resolution']}².",
                "",
                *_method_rows(result["mesh_scoring"]["methods"], flicker=False),
                "",
                *_layout_rows(result["mesh_scoring"]["layouts"], views),
                "",
            ]
        if result.get("pngs"):
            lines += ["## Pictures", "", "The same held-out frames (the middle frame of each held-out scene) per method; "
                      "leaking pixels red, holes blue:", ""]
            lines += [f"{Path(p).stem.removeprefix('strip_')}:\n\n![{Path(p).stem}]({Path(p).parent.name}/{Path(p).name})\n" for p in result["pngs"]]
    if "cost" in result:
        lines += [
            "## Cost",
            "",
            f"Scene {result['cost_scene']['scene']} (penetrated state of seed 0), {result['cost_scene']['triangles']} triangles "
            f"{result['cost_scene']['per_layer']}; {result['cost_views']} views (17 virtual + user), "
            f"k = {result['layers']}, rasterizer threads {result['threads']}; medians over {result['frames']} frames. Wall-clock ms "
            "per frame (other load on a shared machine inflates these) and the calling thread's CPU ms; method ours.",
            "",
            "| strategy | resolution | rasterize ms | resolve ms | total ms | CPU ms | bad triangles |",
            "|---|---|---|---|---|---|---|",
        ]
        for row in result["cost"]:
            ms = row["ms"]
            lines.append(f"| {row['strategy']} | {row['resolution']}² | {ms['rasterize']} | {ms['resolve']} | {ms['total']} | {row['cpu_ms']} | {row['bad_triangles']} |")
        e = result["extension_cost"]
        lines += ["", f"ours vs ours_paper at {e['resolution']}², frames interleaved: {e['ours']} vs {e['ours_paper']} ms (×{e['ratio']}).", ""]
    return "\n".join(lines)
