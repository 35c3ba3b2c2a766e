"""Scenes of ``splatwear bench layers``: the bench scenes on :class:`~splatwear.layers.LayeredScene`
(the sample-wardrobe outfits on the anny body, the synthetic stand-in), their penetrated states,
the user cameras, the Gaussian label renders, and the scored frames of each scene set."""

from __future__ import annotations

LABEL_COLOURS = ((1.0, 1.0, 1.0), (0.85, 0.65, 0.5), (0.2, 0.4, 0.85), (0.95, 0.55, 0.1), (0.3, 0.7, 0.3))  # bg, body, 1, 2, 3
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
# --part lower (issue 31): held-out scenes with a bottom, tucked and untucked; bumps as above (the second-outermost pushed out through the outermost).
LOWER_BODY = (
    ("bumps untucked: singlet < jeans < bad_books", "bumps", ("singlet", "jeans", "bad_books"), None, 30.0),
    ("bumps tucked: singlet < bad_books < jeans", "bumps", ("singlet", "bad_books", "jeans"), None, 30.0),
    ("bumps: jeans < skirt", "bumps", ("jeans", "skirt"), None, 30.0),  # the sample jeans sit 1 cm off the skin: tight as leggings
    ("bumps, four layers: singlet < jeans < bad_books < fur_vest", "bumps", ("singlet", "jeans", "bad_books", "fur_vest"), None, 30.0),
)
BUMP_MAX_GAP = 0.05  # m: bumps push a garment only where it lies this close under the outer one
POSED_STEPS = (24, 36)  # walk frames (1/40 s) whose simulated states the posed bump scene uses
HELD_OUT_SEEDS = (10, 11)
ARM_RAISE_EXTRA = {"warmup": 10, "frames": 16}  # the raise takes 60 frames: by default score frames 30 (half-way up) to 61 (the top)

CAMERA_DISTANCE = 2.6  # m from the target
CAMERA_ELEVATION_DEG = 5.0
CAMERA_TARGET = (0.0, 1.1, 0.0)  # m: the torso
CAMERA_FOV_DEG = 30.0


def user_camera(angle_deg: float, size: int, distance: float = CAMERA_DISTANCE):
    """A size² perspective camera at azimuth ``angle_deg`` (0 = in front, on +Z) around the avatar,
    ``distance`` m from the torso."""
    import math

    from splatwear.core import Camera

    a, e = math.radians(angle_deg), math.radians(CAMERA_ELEVATION_DEG)
    d, target = distance, CAMERA_TARGET
    eye = (d * math.cos(e) * math.sin(a), target[1] + d * math.sin(e), d * math.cos(e) * math.cos(a))
    return Camera.look_at(eye, target, size, size, CAMERA_FOV_DEG)


def render_labels(means, covars, opacity, sh, layer, user, resolution: int, drawn=None):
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


class SplatRender:
    """Gaussians standing in for a garment asset: ``count`` flat, surface-aligned Gaussians
    (in-plane σ = the mean spacing, normal σ a tenth of it) sampled area-uniformly on the
    (correct-state) triangles, each bound to its triangle by fixed barycentric coordinates and
    oriented by the current triangle normal (so they follow the mesh), coloured by layer: each
    layer alone is an opaque cover, as the paper's captured garments are. Renders with
    :func:`splatwear.splat.rasterize`; the label of a pixel is the layer of its dominant Gaussian
    (largest alpha·T) where alpha ≥ 0.5, else −1 (docs/design.md's leak/hole definition)."""

    def __init__(self, vertices, triangles, triangle_layer, count: int, resolution: int, device: str, seed: int = 7):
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
        self.layer = torch.as_tensor(triangle_layer).to(device, torch.int64)[self.triangle]
        self._sigma = float(np.sqrt(area.sum() / count))  # the mean spacing
        self._opacity = torch.full((count,), 0.95, device=device)
        colours = torch.tensor(LABEL_COLOURS[1:], device=device)[self.layer.clamp(max=len(LABEL_COLOURS) - 2)]
        self._sh = rgb_to_sh0(colours)[:, None, :]

    def __call__(self, vertices, user, drawn=None):
        """(label, rgb) of the Gaussians ``drawn`` (see :func:`render_labels`)."""
        import torch

        corners = vertices[self._corners]
        means = (corners * self._bary[..., None]).sum(1)
        n = torch.nn.functional.normalize(torch.linalg.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), dim=-1)
        nn = n[:, :, None] * n[:, None, :]
        eye = torch.eye(3, device=self.device)
        covars = self._sigma**2 * (eye - nn) + (0.1 * self._sigma) ** 2 * nn
        return render_labels(means, covars, self._opacity, self._sh, self.layer, user, self.resolution, drawn)


class BenchScene:
    """A scene of the benchmark on a :class:`~splatwear.layers.LayeredScene` (``layered``): the
    correct state, the index arrays the methods take, and ``splat`` (labels of a state)."""

    kind = ""

    def __init__(self, layered, garments):
        self.layered = layered
        self.garments = list(garments)
        self.correct = layered.vertices  # (Vt, 3) the correct (penetration-free) state

    @property
    def triangles(self):
        return self.layered.triangles

    @property
    def triangle_layer(self):
        return self.layered.triangle_layer

    @property
    def counts(self) -> list[int]:
        """Triangles per layer [body, innermost garment, …]."""
        return self.layered.triangle_counts

    @property
    def vertex_counts(self) -> list[int]:
        return self.layered.vertex_counts

    @property
    def always_visible(self):
        return self.layered.always_visible

    @property
    def body_triangles(self):
        """(Fb, 3) the body's triangles (they index the first scene vertices)."""
        return self.layered.triangles[self.layered.triangle_slices[0]].cpu()

    @property
    def gaussian_triangle(self):
        return self.splat.triangle


class SyntheticScene(BenchScene):
    """Set 1 on the stand-in avatar of :func:`splatwear.layers.synthetic.nested_layered_scene`."""

    kind = "synthetic"

    def __init__(self, triangles: int, gaussians: int, eval_res: int, device: str):
        from splatwear.layers.synthetic import nested_layered_scene

        super().__init__(nested_layered_scene(triangles, protrusion=None, device=device), ["shirt", "jacket"])
        self._triangles, self._device = triangles, device
        layered = self.layered
        self.splat = SplatRender(layered.vertices.cpu().numpy(), layered.triangles.cpu().numpy(), self.triangle_layer, gaussians, eval_res, device)
        self.description = (
            f"Synthetic stand-in avatar ({layered.num_triangles} triangles: body+arms, shirt, jacket = {self.counts}; {gaussians} flat "
            "surface-aligned Gaussians sampled on the triangles and bound to them, each layer alone an opaque cover); the shirt "
            "pushed out through the jacket by smooth bumps and narrow sideways spikes (1–4 cm out); the body outside the "
            "jacket (legs, head) always visible, as the paper's head/hands/legs"
        )

    def bumped(self, seed: int):
        from splatwear.layers.synthetic import nested_layered_scene

        return nested_layered_scene(self._triangles, seed=seed, device=self._device).vertices


class SkinnedSplatRender:
    """The scene's real Gaussians (body + garments), skinned to the current vertices with
    :class:`splatwear.skin.GaussianSkinner`, degree-0 colours, rendered like :class:`SplatRender`.
    ``assets``: (Binding, GaussianSet) per part of ``layered``."""

    def __init__(self, layered, assets, resolution: int, device: str):
        from splatwear.skin import GaussianSkinner

        self.resolution = resolution
        self.device = device
        self._skinners = [GaussianSkinner(part.vertices, part.triangles, binding, gaussians, device)
                          for part, (binding, gaussians) in zip(layered.parts, assets)]  # fmt: skip
        self._slices = layered.vertex_slices
        self.layer = layered.gaussian_layer
        self._opacity = layered.opacities
        self._sh = layered.sh[:, :1].contiguous()
        self.triangle = layered.gaussian_triangle

    def __call__(self, vertices, user, drawn=None):
        import torch

        means, covars = [], []
        for skinner, part in zip(self._skinners, self._slices):
            m, c, _ = skinner.deform(vertices[part], rotations=False)
            means.append(m.clone())
            covars.append(c.clone())
        means, covars = torch.cat(means), torch.cat(covars)
        return render_labels(means, covars, self._opacity, self._sh, self.layer, user, self.resolution, drawn)


class SampleScene(BenchScene):
    """Set 1 on the real avatar: the anny body at rest with sample-wardrobe garments (names) or
    ``.garment`` paths (inner → outer), the second-outermost pushed out through the outermost by
    smooth random bumps and narrow spikes along its normals, each reaching U(1, 4) cm beyond it."""

    kind = "sample"

    def __init__(self, names, eval_res: int, device: str, config, body, bumps_where: str = "near"):
        import numpy as np

        from splatwear.garment import body_gaussians, load_garment, resolve_garment
        from splatwear.garment.layering import dress_outfit
        from splatwear.layers import LayeredScene, ScenePart
        from splatwear.skin import closest_triangles

        self._device = device
        garments = [load_garment(resolve_garment(n, "cpu", config.garment, config.body), config.garment) for n in names]
        outfit = dress_outfit(garments, body, config)  # as the session wears them (a bottom: nested in this order)
        garments = outfit.garments
        body_set, body_binding = body_gaussians(body, "cpu", config.garment, config.body)
        parts = [ScenePart.from_asset("body", body.rest_vertices.cpu().float(), body.triangles.cpu(), body_binding, body_set)]
        parts += [ScenePart.from_asset(n, g.vertices, g.triangles, g.binding, g.gaussians) for n, g in zip(names, garments)]
        super().__init__(LayeredScene(parts, outfit.always_visible.cpu(), device, outfit.shells), names)
        assets = [(body_binding, body_set)] + [(g.binding, g.gaussians) for g in garments]
        self.splat = SkinnedSplatRender(self.layered, assets, eval_res, device)
        # Bumps on the second-outermost garment, scaled by its local gap to the outermost.
        inner, outer = garments[-2], garments[-1]
        iv = inner.vertices.double().numpy()
        self._inner_triangles = inner.triangles.numpy()
        _, closest = closest_triangles(outer.vertices, outer.triangles, inner.vertices)
        self._gap = np.linalg.norm(closest.double().numpy() - iv, axis=1)
        self._under = self._gap < BUMP_MAX_GAP  # "near": within reach of the outer garment
        if bumps_where == "covered":  # only where the outer garment covers it (its skin ray meets it), as garment.layering does
            from splatwear.garment.layering import covered_by

            self._under &= covered_by(iv, outer.vertices.numpy(), outer.triangles.numpy(), body, BUMP_MAX_GAP)
        elif bumps_where != "near":
            raise ValueError(f"bumps_where must be near or covered, got {bumps_where!r}")
        self._inner_rest = iv
        self._inner_slice = self.layered.vertex_slices[-2]
        self.description = (
            f"anny body at rest + sample garments {' → '.join(names)} ({self.layered.num_triangles} triangles = {self.counts}, "
            f"{self.layered.num_gaussians} Gaussians skinned with `splatwear.skin`); {names[-2]} pushed out through {names[-1]} by smooth "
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
        under = self._under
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


class ScoredFrame:
    """One scored frame: the correct and the penetrated scene vertices, the user cameras at the
    scoring and the layer resolution, and whether it continues the previous frame (history)."""

    def __init__(self, name, correct, state, user, user_mesh, continues: bool):
        self.name, self.correct, self.state, self.user, self.user_mesh, self.continues = name, correct, state, user, user_mesh, continues


class SceneRun:
    """One scene of a set: its outfit (triangles, Gaussians), its frames, and how leak is scored."""

    def __init__(self, name, kind, scene, frames, outer_only: bool):
        self.name, self.kind, self.scene, self.frames, self.outer_only = name, kind, scene, frames, outer_only
        self.truth = None  # correct labels per frame, filled on first use

    def truth_labels(self):
        if self.truth is None:
            self.truth = [self.scene.splat(f.correct, f.user)[0] for f in self.frames]
        return self.truth


def bump_frames(scene, seeds, cameras: int, first_deg: float, eval_res: int, res: int) -> list:
    frames = []
    for seed in seeds:
        bumped = scene.bumped(seed)
        for c in range(cameras):
            angle = first_deg + 360.0 * c / cameras
            frames.append(ScoredFrame(f"seed{seed}_cam{int(angle)}", scene.correct, bumped, user_camera(angle, eval_res), user_camera(angle, res), False))
    return frames


def posed_bump_frames(scene, names, clip: str, steps, seeds, cameras: int, first_deg: float, config, device, body, eval_res: int, res: int) -> list:
    """Bump frames on simulated poses: ``names`` on ``clip`` with the layer springs on, the states
    at ``steps`` the correct ones, each bumped with every seed and seen from every camera."""
    import copy

    from splatwear.tryon import Session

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
                frames.append(ScoredFrame(f"step{step}_seed{seed}_cam{int(angle)}", correct, bumped, user_camera(angle, eval_res), user_camera(angle, res), False))
    return frames


def sequence_frames(names, clip: str, azimuth: float, warmup: int, count: int, config, device, body, eval_res: int, res: int) -> list:
    """Simulate ``names`` on ``clip`` with the layer springs on and off; frames after ``warmup``:
    correct = springs on, penetrated = the outermost garment of that run with the inner ones of
    the springs-off run (with one-sided springs only the garments under another differ)."""
    import copy

    from splatwear.progress import progress
    from splatwear.tryon import Session

    def session(springs: bool):
        cfg = copy.deepcopy(config)
        cfg.sim.layer_springs = springs
        cfg.motion.clip = clip
        return Session(body, list(names), config=cfg, device=device)

    on, off = session(True), session(False)
    slices = on.vertex_slices
    inner = slice(slices[1].start, slices[-1].start)
    user, user_mesh = user_camera(azimuth, eval_res, SEQUENCE_DISTANCE), user_camera(azimuth, res, SEQUENCE_DISTANCE)
    frames = []
    for step in progress(range(warmup + count), desc=f"simulate {clip} {'<'.join(names)}"):
        on.step(render=False)
        off.step(render=False)
        if step < warmup:
            continue
        correct = on.scene_vertices.clone()
        mixed = correct.clone()
        mixed[inner] = off.scene_vertices[inner]
        frames.append(ScoredFrame(f"frame{step}", correct, mixed, user, user_mesh, bool(frames)))
    return frames


def lower_body_runs(options, config, device, body, res: int, eval_res: int) -> list:
    """The :data:`LOWER_BODY` scenes as :class:`SceneRun` (held-out seeds, ``options.cameras`` cameras)."""
    runs = []
    for name, kind, garments, _, azimuth in LOWER_BODY:
        scene = SampleScene(garments, eval_res, device, config, body, bumps_where=options.lower_bumps)
        runs.append(SceneRun(name, kind, scene, bump_frames(scene, HELD_OUT_SEEDS, options.cameras, azimuth, eval_res, res), False))
    return runs


def scene_sets(options, config, device, body, cost_scene, res: int, eval_res: int):
    """(tuning runs, held-out runs) of :class:`SceneRun`."""
    if body is None:  # synthetic: one outfit, other seeds and cameras held out
        tune = [SceneRun("synthetic bumps (tuning seeds)", "bumps", cost_scene, bump_frames(cost_scene, range(options.seeds), options.cameras, 0.0, eval_res, res), False)]
        held = [SceneRun("synthetic bumps (held-out seeds)", "bumps", cost_scene,
                          bump_frames(cost_scene, [1000 + s for s in range(options.seeds)], options.cameras, 180.0 / options.cameras, eval_res, res), False)]
        return tune, held
    outfits = {("singlet", "longsleeve"): cost_scene}

    def build(spec, tuning: bool):
        name, kind, garments, clip, azimuth = spec
        if garments not in outfits:
            outfits[garments] = SampleScene(garments, eval_res, device, config, body)
        scene = outfits[garments]
        seeds = range(options.seeds) if tuning else HELD_OUT_SEEDS
        if kind == "bumps":
            return SceneRun(name, kind, scene, bump_frames(scene, seeds, options.cameras, azimuth, eval_res, res), False)
        if kind == "posed bumps":
            cameras = max(1, options.cameras // 2)
            frames = posed_bump_frames(scene, garments, clip, POSED_STEPS, seeds, cameras, azimuth, config, device, body, eval_res, res)
            return SceneRun(name, kind, scene, frames, False)
        warmup, count = options.sequence_warmup, options.sequence_frames
        if clip == "arm_raise":
            warmup, count = warmup + ARM_RAISE_EXTRA["warmup"], count + ARM_RAISE_EXTRA["frames"]
        frames = sequence_frames(garments, clip, azimuth, warmup, count, config, device, body, eval_res, res)
        return SceneRun(name, kind, scene, frames, True)

    return [build(s, True) for s in TUNING], [build(s, False) for s in HELD_OUT]
