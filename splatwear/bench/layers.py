"""``splatwear bench layers``: quality and cost of the layer resolution.

Scene set 1 (controlled penetration), two scenes (``--scene``):

- ``sample`` (default): the anny body at rest with sample-wardrobe garments nested inner →
  outer (the correct state), the inner garment then pushed out through the outer one by smooth
  random bumps and narrow spikes along its normals reaching 1–4 cm beyond it; the garments' and
  body's own Gaussians, skinned with :mod:`splatwear.skin`;
- ``synthetic``: a stand-in avatar (:func:`splatwear.layers.synthetic.nested_scene`: body and
  arm tubes, a shirt, a jacket, ~35k triangles) with flat Gaussians sampled on its triangles.

Several seeds × user cameras around the avatar. Scored two ways:

- Gaussian renders (DESIGN.md's leak/hole): :func:`splatwear.splat.rasterize`; a pixel's label
  is the layer of its dominant Gaussian (alpha ≥ 0.5);
- triangle-label renders: the layer of the front-most drawn triangle (exact rasterizer at the
  layer resolution) — the visibility decision alone.

Flicker on set 1: a static camera while the bumps swell and recede and the avatar turns
slowly, label changes between frames minus the correct images'.

Sets 2 and 3 (``--part sequence``, part of ``all`` with ``--scene sample``): sample garments
simulated through :class:`splatwear.tryon.session.Session` with the cloth–cloth layer springs on
(the correct state) and off; the outermost garment of the springs-on run combined with the inner
garments of the springs-off run; leak scored only where the correct image shows the outermost
garment; flicker from the fixed camera over the sequence.

Cost: median wall-clock ms per frame of each stage on the scene's penetrated state, and the
calling thread's CPU time (on the CPU device Warp runs a launch on that thread, so it is robust
to other load on the machine).
"""

from __future__ import annotations

import time

DESCRIPTION = "layer resolution: leak/hole/flicker per method and rig layout, and cost (anny + sample garments, or a synthetic avatar)"


def add_arguments(parser) -> None:
    parser.add_argument("--resolutions", default="128,256,512", help="comma-separated square resolutions (default 128,256,512)")
    parser.add_argument("--strategies", default="kbuffer,peel", help="rasterizer strategies to time (kbuffer, peel)")
    parser.add_argument("--triangles", type=int, default=35_000, help="scene size (default 35000)")
    parser.add_argument("--frames", type=int, default=20, help="timed frames per setting after 2 warm-up frames")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads for the rasterizer (default: layers.cpu_threads)")
    parser.add_argument("--part", choices=("all", "quality", "sequence", "cost"), default="all",
                        help="what to measure (default all; the simulated sequence needs --scene sample)")
    parser.add_argument("--sequence-garments", default="singlet,bad_books,hoodie",
                        help="simulated sequence: garments inner → outer (default singlet,bad_books,hoodie; with one-sided "
                             "springs only a middle garment differs between the two runs, so use three or more)")
    parser.add_argument("--sequence-frames", type=int, default=40, help="simulated sequence: scored frames (default 40)")
    parser.add_argument("--sequence-warmup", type=int, default=20, help="simulated sequence: frames simulated before scoring (default 20)")
    parser.add_argument("--sequence-azimuth", type=float, default=30.0, help="simulated sequence: fixed camera azimuth in degrees (default 30)")
    parser.add_argument("--seeds", type=int, default=4, help="penetration seeds of scene set 1 (default 4)")
    parser.add_argument("--cameras", type=int, default=6, help="user cameras around the avatar per seed (default 6)")
    parser.add_argument("--layer-resolution", type=int, default=None, help="layer-resolution R for the quality part (default: layers.resolution_cpu / _paper)")
    parser.add_argument("--eval-resolution", type=int, default=None, help="Gaussian-render resolution for scoring (default: 2 × the layer resolution)")
    parser.add_argument("--gaussians", type=int, default=60_000, help="synthetic scene: Gaussians sampled on its triangles (default 60000)")
    parser.add_argument("--scene", choices=("sample", "synthetic"), default="sample",
                        help="set-1 scene: the synthetic stand-in, or the anny body with sample-wardrobe garments")
    parser.add_argument("--garments", default="singlet,longsleeve", help="sample scene: garments inner → outer (default singlet,longsleeve)")
    parser.add_argument("--png", metavar="DIR", default=None, help="write side-by-side Gaussian renders (correct, each method) of the worst scenes here")


LABEL_COLOURS = ((1.0, 1.0, 1.0), (0.85, 0.65, 0.5), (0.2, 0.4, 0.85), (0.95, 0.55, 0.1), (0.3, 0.7, 0.3))  # bg, body, 1, 2, 3
QUALITY_METHODS = ("naive", "single_view_visible", "single_view_processed", "ours")
EXTENSION = "ours_fall_through"  # ours with LayerConfig.fall_through_bad (beyond DESIGN.md's reading)
SCORED = QUALITY_METHODS + (EXTENSION,)
QUALITY_LAYOUTS = ("A", "B", "C", "D", "E", "17")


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
    result = {"machine": machine_summary(device), "layers": config.layers.layers}
    cfg = config.layers
    res = args.layer_resolution or (cfg.resolution_cpu if device == "cpu" else cfg.resolution_paper)
    eval_res = args.eval_resolution or 2 * res
    scene = _SampleScene(args, eval_res, device, config) if args.scene == "sample" else _SyntheticScene(args, eval_res, device)
    if args.part in ("all", "quality"):
        result.update(_quality(args, config, device, scene, res, eval_res))
    if args.part == "sequence" or (args.part == "all" and args.scene == "sample"):
        if args.scene != "sample":
            raise SplatwearError("--part sequence needs --scene sample (it simulates the sample garments)")
        result["sequence"] = _sequence(args, config, device)
    if args.part in ("all", "cost"):
        result.update(_cost(args, config, device, scene))
    return result


# Set-1 user cameras: fixed here (not the session's settings) so results stay comparable.
CAMERA_DISTANCE = 2.6  # m from the target
CAMERA_ELEVATION_DEG = 5.0
CAMERA_TARGET = (0.0, 1.1, 0.0)  # m: the torso
CAMERA_FOV_DEG = 30.0


def _user_camera(angle_deg: float, size: int):
    """A size² perspective camera at azimuth ``angle_deg`` (0 = in front, on +Z) around the avatar."""
    import math

    from splatwear.layers import UserCamera
    from splatwear.splat.camera import intrinsics_from_fov, look_at

    a, e = math.radians(angle_deg), math.radians(CAMERA_ELEVATION_DEG)
    d, target = CAMERA_DISTANCE, CAMERA_TARGET
    eye = (d * math.cos(e) * math.sin(a), target[1] + d * math.sin(e), d * math.cos(e) * math.cos(a))
    return UserCamera(look_at(eye, target), size, size, K=intrinsics_from_fov(size, size, CAMERA_FOV_DEG))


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
    (largest alpha·T) where alpha ≥ 0.5, else −1 (DESIGN.md's leak/hole definition)."""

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


def _score(correct, shown) -> tuple[int, int, int, int]:
    """(leak pixels, garment pixels, hole pixels, covered pixels) of one label image pair."""
    garment = correct >= 1
    leak = garment & (shown >= 0) & (shown < correct)
    covered = correct >= 0
    hole = covered & (shown < 0)
    return int(leak.sum()), int(garment.sum()), int(hole.sum()), int(covered.sum())


def _pct(a, b) -> float:
    return round(100.0 * float(a) / max(float(b), 1.0), 3)


class _SyntheticScene:
    """Set 1 on the stand-in avatar of :func:`splatwear.layers.synthetic.nested_scene`."""

    name = "synthetic"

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

    name = "sample"

    def __init__(self, args, eval_res: int, device: str, config):
        import numpy as np
        import torch

        from splatwear.body import Body
        from splatwear.errors import SplatwearError
        from splatwear.garment import body_gaussians, load_garment, sample_wardrobe
        from splatwear.layers import triangle_layers
        from splatwear.skin import closest_triangles

        names = [n.strip() for n in str(args.garments).split(",") if n.strip()]
        if len(names) < 2:
            raise SplatwearError(f"--garments: need at least two garments inner → outer, got {args.garments!r}")
        self._device = device
        body = Body(config.body)
        wardrobe = sample_wardrobe("cpu", config.garment, config.body)
        unknown = [n for n in names if n not in wardrobe]
        if unknown:
            raise SplatwearError(f"--garments: unknown {unknown} (sample wardrobe: {', '.join(wardrobe)})")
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
        self.always_visible = body.always_visible.cpu()
        self.splat = _SkinnedSplatRender(parts, eval_res, device)
        self.gaussian_triangle = self.splat.triangle
        # Bumps on the second-outermost garment, scaled by its local gap to the outermost.
        inner, outer = garments[-2], garments[-1]
        iv = inner.vertices.double().numpy()
        it = inner.triangles.numpy()
        normal = np.zeros_like(iv)
        face = np.cross(iv[it[:, 1]] - iv[it[:, 0]], iv[it[:, 2]] - iv[it[:, 0]])
        for corner in range(3):
            np.add.at(normal, it[:, corner], face)
        self._normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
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

    def bumped(self, seed: int):
        import numpy as np
        import torch

        rng = np.random.default_rng(seed)
        v = self._inner_rest
        push = np.zeros(len(v))
        for radius, count in ((0.05, 6), (0.02, 3)):
            for centre in v[rng.choice(len(v), size=count, replace=False)]:
                weight = np.exp(-np.sum((v - centre) ** 2, axis=1) / radius**2)
                push += weight * (self._gap + rng.uniform(0.01, 0.04))
        out = self.correct.clone()
        out[self._inner_slice] = torch.from_numpy((v + push[:, None] * self._normal).astype(np.float32)).to(self._device)
        return out


def _quality(args, config, device, scene, res: int, eval_res: int) -> dict:
    import dataclasses

    import numpy as np
    import torch

    from splatwear.layers import LayerResolver

    cfg = config.layers
    mesh = _LabelRender(scene.triangles, scene.tri_layer, res, device)

    def resolver(method, layout=None, fall_through=False):
        return LayerResolver(scene.triangles, scene.tri_layer, scene.always_visible, gaussian_triangle=scene.gaussian_triangle,
                             config=dataclasses.replace(cfg, method=method, fall_through_bad=fall_through), device=device, resolution=res, layout=layout)

    resolvers = {m: resolver(m) for m in QUALITY_METHODS}
    resolvers[EXTENSION] = resolver("ours", fall_through=True)
    resolvers.update({f"layout:{n}": resolver("ours", n) for n in QUALITY_LAYOUTS})
    totals = {(kind, key): np.zeros(4, dtype=np.int64) for key in resolvers for kind in ("splat", "mesh")}
    pictures = []
    for seed in range(args.seeds):
        bumped = scene.bumped(seed)
        for c in range(args.cameras):
            angle = 360.0 * c / args.cameras
            user = _user_camera(angle, eval_res)
            user_mesh = _user_camera(angle, res)
            truth_splat, truth_rgb = scene.splat(scene.correct, user)
            truth_mesh = mesh(scene.correct, user_mesh)
            tiles = [(truth_rgb.clamp(0.0, 1.0) * 255).to(torch.uint8).cpu()]
            interest = 0
            for key, r in resolvers.items():
                r.reset()
                visible = r.resolve(bumped, user).clone()
                shown, rgb = scene.splat(bumped, user, r.gaussian_mask(visible))
                score = _score(truth_splat, shown)
                totals[("splat", key)] += score
                totals[("mesh", key)] += _score(truth_mesh, mesh(bumped, user_mesh, visible))
                if key in SCORED:
                    tiles.append((rgb.clamp(0.0, 1.0) * 255).to(torch.uint8).cpu())
                if key in ("single_view_processed", "ours"):
                    interest += score[0]  # pictures: the scenes where the methods still differ most
            pictures = sorted(pictures + [(interest, f"{scene.name}_seed{seed}_cam{int(angle)}", tiles)], key=lambda p: -p[0])[:3]
    flicker = _flicker(scene, resolvers, mesh, res, eval_res, device)

    def scores(kind, key):
        t = totals[(kind, key)]
        return {"leak": _pct(t[0], t[1]), "hole": _pct(t[2], t[3])}

    return {
        "methods": {m: {**scores("splat", m), "flicker": flicker[("splat", m)]} for m in SCORED},
        "layouts": {n: {**scores("splat", f"layout:{n}"), "views": resolvers[f"layout:{n}"].rig.num_virtual + 1} for n in QUALITY_LAYOUTS},
        "mesh_scoring": {
            "methods": {m: {**scores("mesh", m), "flicker": flicker[("mesh", m)]} for m in SCORED},
            "layouts": {n: scores("mesh", f"layout:{n}") for n in QUALITY_LAYOUTS},
        },
        "resolution": res,
        "views": resolvers["ours"].rig.num_virtual + 1,
        "quality_scene": {"scene": scene.name, "description": scene.description, "triangles": int(scene.triangles.shape[0]),
                          "per_layer": [int(c) for c in scene.counts], "seeds": args.seeds, "cameras": args.cameras, "eval_resolution": eval_res},
        "pngs": _write_pngs(args.png, [(name, tiles) for _, name, tiles in pictures]) if args.png else [],
    }


def _flicker(scene, resolvers, mesh, res, eval_res, device) -> dict:
    """Per scoring and method: % of pixels whose label changes between consecutive frames of a
    static camera (the avatar turns 0.5°/frame while the bumps swell and recede), minus the
    same figure for the correct images."""
    import math

    import numpy as np
    import torch

    frames = 24
    bumped = scene.bumped(101)
    user, user_mesh = _user_camera(30.0, eval_res), _user_camera(30.0, res)
    centre = scene.correct.mean(0)

    def turned(v, f):
        a = math.radians(0.5 * f)
        rot = torch.tensor([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]], device=device)
        return ((v - centre) @ rot.T + centre).contiguous()

    keys = [(kind, m) for kind in ("splat", "mesh") for m in SCORED + ("correct",)]
    changes = {k: [] for k in keys}
    previous: dict = {}
    for m in SCORED:
        resolvers[m].reset()
    for f in range(frames):
        swell = 0.5 - 0.5 * math.cos(2.0 * math.pi * f / frames)
        state = turned(scene.correct + swell * (bumped - scene.correct), f)
        good = turned(scene.correct, f)
        current = {("splat", "correct"): scene.splat(good, user)[0], ("mesh", "correct"): mesh(good, user_mesh)}
        for m in SCORED:
            r = resolvers[m]
            visible = r.resolve(state, user).clone()
            current[("splat", m)] = scene.splat(state, user, r.gaussian_mask(visible))[0]
            current[("mesh", m)] = mesh(state, user_mesh, visible)
        for k, img in current.items():
            if k in previous:
                changes[k].append(float((img != previous[k]).float().mean()))
        previous = current
    return {(kind, m): round(100.0 * (float(np.mean(changes[(kind, m)])) - float(np.mean(changes[(kind, "correct")]))), 3)
            for kind in ("splat", "mesh") for m in SCORED}


def _sequence(args, config, device) -> dict:
    """Sets 2 and 3: the sample garments simulated with the layer springs on (the correct state)
    and off, the outer garment of the springs-on run combined with the inner garments of the
    springs-off run (so they penetrate where they deviate), from a fixed camera. Leak is scored
    only where the correct image shows the outermost garment (identical in both states, so any
    inner label there is a leak); flicker is the label change rate between frames minus the
    correct sequence's."""
    import copy

    import numpy as np
    import torch

    from splatwear.body import Body
    from splatwear.errors import SplatwearError
    from splatwear.tryon.session import Session

    names = [n.strip() for n in str(args.sequence_garments).split(",") if n.strip()]
    if len(names) < 2:
        raise SplatwearError(f"--sequence-garments: need at least two garments inner → outer, got {args.sequence_garments!r}")
    if args.sequence_frames < 2 or args.sequence_warmup < 0:
        raise SplatwearError("--sequence-frames must be ≥ 2 and --sequence-warmup ≥ 0")
    body = Body(config.body)

    def session(springs: bool, fall_through: bool = False):
        cfg = copy.deepcopy(config)
        cfg.sim.layer_springs = springs
        cfg.layers.fall_through_bad = fall_through
        cfg.session.camera_mode = "fixed"
        cfg.session.camera_azimuth_deg = args.sequence_azimuth
        return Session(body, names, config=cfg, device=device)

    on, off, extension = session(True), session(False), session(True, fall_through=True)
    slices = on.vertex_slices
    inner = slice(slices[1].start, slices[-1].start)  # every garment but the outermost
    outer = len(names)
    totals = {m: np.zeros(4, dtype=np.int64) for m in SCORED}
    changes = {m: [] for m in SCORED + ("correct",)}
    previous: dict = {}
    worst = (-1, "", [])  # the frame where naive leaks most, for the picture
    for frame in range(args.sequence_warmup + args.sequence_frames):
        on.step(render=False)
        off.step(render=False)
        if frame < args.sequence_warmup:
            continue
        correct_state = on.scene_vertices.clone()
        mixed = correct_state.clone()
        mixed[inner] = off.scene_vertices[inner]
        current, tiles = {}, []
        for key, sess, state, method in [("correct", on, correct_state, "naive")] + [(m, on, mixed, m) for m in QUALITY_METHODS] + [
            (EXTENSION, extension, mixed, "ours")
        ]:
            rendered = sess.render(state, method)
            current[key] = sess.dominant_layer(rendered)
            tiles.append(torch.from_numpy(rendered.image_uint8()))
        truth = current["correct"]
        scored = truth == outer
        naive_leak = 0
        for m in SCORED:
            shown = current[m]
            leak = int((scored & (shown >= 0) & (shown < outer)).sum())
            naive_leak = leak if m == "naive" else naive_leak
            totals[m] += (leak, int(scored.sum()), int(((truth >= 0) & (shown < 0)).sum()), int((truth >= 0).sum()))
        if naive_leak > worst[0]:
            worst = (naive_leak, f"sequence_frame{frame}", tiles)
        for key, img in current.items():
            if key in previous:
                changes[key].append(float((img != previous[key]).float().mean()))
        previous = current
    base = float(np.mean(changes["correct"]))
    return {
        "garments": names,
        "frames": args.sequence_frames,
        "warmup": args.sequence_warmup,
        "azimuth": args.sequence_azimuth,
        "clip": on.clip.name,
        "resolution": [on.camera.width, on.camera.height],
        "methods": {m: {"leak": _pct(t[0], t[1]), "hole": _pct(t[2], t[3]), "flicker": round(100.0 * (float(np.mean(changes[m])) - base), 3)}
                    for m, t in totals.items()},
        "pngs": _write_pngs(args.png, [worst[1:]]) if args.png and worst[2] else [],
    }


def _write_pngs(directory, pictures) -> list[str]:
    from pathlib import Path

    import imageio.v3 as iio
    import numpy as np

    path = Path(directory)
    path.mkdir(parents=True, exist_ok=True)
    written = []
    for name, images in pictures:
        tiles = []
        for img in images:  # (R, R, 3) uint8
            rgb = img.numpy()
            scale = max(1, 384 // rgb.shape[0])  # nearest-neighbour upscaling, pixels stay visible
            tiles.append(np.pad(rgb.repeat(scale, 0).repeat(scale, 1), ((4, 4), (4, 4), (0, 0)), constant_values=128))
        out = path / f"{name}.png"
        iio.imwrite(out, np.concatenate(tiles, axis=1))
        written.append(str(out))
    return written


def _cost(args, config, device, scene) -> dict:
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
    for strategy in strategies:
        for res in resolutions:
            layer_cfg = dataclasses.replace(cfg, raster_strategy=strategy, cpu_threads=threads, method="ours")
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
                    "resolution": res,
                    "views": resolver.views.count,
                    "ms": {key: round(_median(v), 2) for key, v in wall.items()},
                    "cpu_ms": round(_median(cpu), 2),
                    "bad_triangles": int(resolver.bad_triangles().sum()),
                }
            )
            print(f"{strategy:8s} {res:4d}² {rows[-1]['ms']} cpu {rows[-1]['cpu_ms']} ms")
    default = next((r for r in rows if r["strategy"] == cfg.raster_strategy and r["resolution"] == 256), rows[0] if rows else None)
    return {
        "ms": default["ms"] if default else {},
        "cost_scene": {"scene": scene.name, "triangles": int(scene.triangles.shape[0]), "per_layer": [int(c) for c in scene.counts]},
        "cost_views": rows[0]["views"] if rows else 0,
        "threads": threads,
        "frames": args.frames,
        "cost": rows,
    }


def _targets(methods: dict, name: str = "ours") -> list[str]:
    """The issue's targets on set 1 for method ``name``, checked against the measured numbers."""
    ours, naive = methods[name], methods["naive"]
    single = max(methods["single_view_visible"]["leak"], methods["single_view_processed"]["leak"])
    best_single = min(methods["single_view_visible"]["leak"], methods["single_view_processed"]["leak"])

    def ratio(a, b):
        return float("inf") if a == 0 else b / a

    def mark(ok):
        return "met" if ok else "missed"

    return [
        f"- {name} leak {ours['leak']} % (target ≤ 1 %: {mark(ours['leak'] <= 1.0)}), hole {ours['hole']} % (target ≤ 1 %: {mark(ours['hole'] <= 1.0)});",
        f"- {name} leak is {ratio(ours['leak'], best_single):.1f}× lower than the better single-view method and "
        f"{ratio(ours['leak'], single):.1f}× lower than the worse (target ≥ 3× both: {mark(ratio(ours['leak'], best_single) >= 3.0)});",
        f"- {ratio(ours['leak'], naive['leak']):.1f}× lower than naive (target ≥ 10×: {mark(ratio(ours['leak'], naive['leak']) >= 10.0)}).",
    ]


def _method_rows(methods: dict) -> list[str]:
    rows = ["| method | leak % | hole % | flicker % |", "|---|---|---|---|"]
    return rows + [f"| {m} | {v['leak']} | {v['hole']} | {v['flicker']} |" for m, v in methods.items()]


def _layout_rows(layouts: dict, views: dict) -> list[str]:
    rows = ["| layout | views | leak % | hole % |", "|---|---|---|---|"]
    return rows + [f"| {n} | {views[n]} | {v['leak']} | {v['hole']} |" for n, v in layouts.items()]


def to_markdown(result: dict) -> str:
    from pathlib import Path

    lines = ["# Layer resolution benchmark", "", f"Machine: {result['machine']}.", ""]
    if "methods" in result:
        q = result["quality_scene"]
        views = {n: v["views"] for n, v in result["layouts"].items()}
        lines += [
            "## Scene set 1: controlled penetration",
            "",
            f"{q['description']}; {q['seeds']} seeds × {q['cameras']} user cameras around the avatar (static frames, history "
            f"irrelevant); layer resolution {result['resolution']}², {result['views']} views, k = {result['layers']}.",
            "",
            f"**Gaussian scoring** (DESIGN.md's metrics), rendered with `splatwear.splat.rasterize` at {q['eval_resolution']}²; "
            "a pixel's label is the layer of its dominant Gaussian where alpha ≥ 0.5. Percentages.",
            "",
            *_method_rows(result["methods"]),
            "",
            f"`{EXTENSION}`: ours with `layers.fall_through_bad` — an extension beyond DESIGN.md's reading: a user-view pixel "
            "whose top triangle is still in `bad` (nothing of a higher layer behind it to replace it: an inner garment poking out "
            "past the outer garment's silhouette, the paper's Fig. 3 yellow case) shows the first non-bad triangle behind it.",
            "",
            "Targets (the issue's), for ours as DESIGN.md reads Algorithm 1:",
            "",
            *_targets(result["methods"]),
            "",
            f"and for `{EXTENSION}`:",
            "",
            *_targets(result["methods"], EXTENSION),
            "",
            "Rig layouts (method ours, Fig. 13):",
            "",
            *_layout_rows(result["layouts"], views),
            "",
            f"**Triangle scoring** (the visibility decision alone): each pixel shows the layer of the front-most drawn "
            f"triangle, rendered exactly at the layer resolution {result['resolution']}². Naive and single_view_visible "
            "coincide here by construction (the raw top triangles are what a full render shows); Gaussians differ because "
            "Gaussians of hidden triangles near the surface still poke through.",
            "",
            *_method_rows(result["mesh_scoring"]["methods"]),
            "",
            *_layout_rows(result["mesh_scoring"]["layouts"], views),
        ]
        if result.get("pngs"):
            legend = {"sample": "the body's and garments' own colours", "synthetic": "tan body, blue shirt, orange jacket"}[q["scene"]]
            lines += ["", "Side by side, Gaussian renders (correct / naive / single view visible / single view processed / ours / "
                      f"ours with fall-through; {legend}), the scenes where single_view_processed and ours leak most:", ""]
            # Links relative to the markdown file, which sits beside the PNG folder (benchmarks/layers.md, benchmarks/layers/).
            lines += [f"![{Path(p).stem}]({Path(p).parent.name}/{Path(p).name})" for p in result["pngs"]]
        lines.append("")
    if "sequence" in result:
        q = result["sequence"]
        lines += [
            "## Scene sets 2 and 3: simulated sequence",
            "",
            f"{' → '.join(q['garments'])} simulated on clip {q['clip']!r} with the cloth–cloth layer springs on (the correct "
            f"state) and off; the outer garment of the springs-on run combined with the inner garments of the springs-off run. "
            f"{q['frames']} frames after {q['warmup']} of warm-up, fixed camera at azimuth {q['azimuth']}°, "
            f"{q['resolution'][0]}×{q['resolution'][1]} Gaussian renders, history on. Leak is scored only where the correct image "
            "shows the outermost garment; flicker: label changes between consecutive frames minus the correct sequence's. Percentages.",
            "",
            *_method_rows(q["methods"]),
            "",
        ]
        if q.get("pngs"):
            lines += ["The frame where naive leaks most (correct / naive / single view visible / single view processed / ours / "
                      "ours with fall-through):", ""]
            lines += [f"![{Path(p).stem}]({Path(p).parent.name}/{Path(p).name})" for p in q["pngs"]] + [""]
    if "cost" in result:
        lines += [
            "## Cost",
            "",
            f"Scene {result['cost_scene']['scene']} (penetrated state of seed 0), {result['cost_scene']['triangles']} triangles "
            f"{result['cost_scene']['per_layer']}; {result['cost_views']} views (17 virtual + user), "
            f"k = {result['layers']}, rasterizer threads {result['threads']}; medians over {result['frames']} frames. Wall-clock ms "
            "per frame (other load on a shared machine inflates these) and the calling thread's CPU ms.",
            "",
            "| strategy | resolution | rasterize ms | resolve ms | total ms | CPU ms | bad triangles |",
            "|---|---|---|---|---|---|---|",
        ]
        for row in result["cost"]:
            ms = row["ms"]
            lines.append(f"| {row['strategy']} | {row['resolution']}² | {ms['rasterize']} | {ms['resolve']} | {ms['total']} | {row['cpu_ms']} | {row['bad_triangles']} |")
        lines.append("")
    return "\n".join(lines)
