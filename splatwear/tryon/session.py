"""The try-on session: one avatar, a layered outfit and a motion, advanced one 1/40 s frame a call.

    session = Session(body, ["singlet", "bad_books", "fur_vest"], clip, config, device="cpu")
    frame = session.step()          # frame.image (H,W,3) float32 in [0,1], frame.timings (ms)
    session.method = "naive"        # live switch: any of splatwear.layers.METHODS
    session.sh = False              # degree-0 colours only
    session.set_garments(["bad_books", "singlet"])   # new outfit / order, restarts the motion
    session.set_clip("arm_raise")   # new motion (a clip spec or a MotionClip), restarts it
    session.orbit.azimuth_deg = 90  # the camera controller; session.camera is its core.Camera
    ahead = session.prepare([pose])  # a pose-driven frame (a tracked person), see Session.prepare
    frame = session.draw(ahead)

``garments`` is the layer order **inner → outer** (the first is worn next to the skin), as
everywhere in splatwear's code (docs/interfaces.md). Items are sample-wardrobe names, paths to
``.garment`` directories or :class:`~splatwear.garment.Garment` objects; the list may be empty
(the bare avatar). A repeated garment is an error; unknown names list the wardrobe.

One :meth:`Session.step`:

1. **sim**: pose the body at the next clip frame (skinned vertices, joints), then one cloth
   frame (:class:`~splatwear.sim.ClothSolver`: capsules between the previous and the new
   joints, 30 XPBD substeps);
2. **layers**: body + garment vertices into one scene buffer (body first, garments inner →
   outer), :class:`~splatwear.layers.LayerResolver` from the current user camera → visible
   triangles → visible Gaussians;
3. **skin**: only the visible Gaussians are deformed (:class:`~splatwear.skin.GaussianSkinner`:
   mean X₀ + F r, covariance F Σ Fᵀ; with SH of degree > 0 also the rest-frame view
   directions Rᵀ(μ − c));
4. **splat**: the drawn Gaussians through the session's :class:`~splatwear.splat.Rasterizer`
   from the user camera.

Each stage is timed between device synchronisations (:func:`splatwear.device.synchronize`),
so the ms are true on CUDA too. The per-Gaussian inputs that never change (opacities, SH) are
concatenated once per outfit; the per-frame outputs (scene vertices, means, covariances, view
directions, gathered opacities/SH) are buffers allocated once per outfit and filled in place.
:meth:`set_garments` keeps every garment it has loaded (asset, skinner) and the layer
resolvers' and rasterizer's compiled kernels; it rebuilds the cloth solver (its constraint
colouring depends on the order) and the scene index arrays.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import torch

from splatwear.config import Config
from splatwear.core import Camera
from splatwear.device import synchronize
from splatwear.errors import SplatwearError
from splatwear.layers import DRAW_ALL_METHODS, LEVELSET_METHODS, LayeredScene, ScenePart

__all__ = ["Session", "Frame", "PreparedFrame", "STAGES"]


STAGES = ("sim", "layers", "skin", "splat", "total")
"""Keys of :attr:`Frame.timings` (wall ms): pose + cloth; layer resolution; skinning of the
drawn Gaussians; splatting; the whole step."""


@dataclass
class Frame:
    """One step's result. ``image`` (H,W,3) float32 in [0, 1] and ``dominant_id`` (H,W) int64
    (index into the session's Gaussians, −1 where empty) are the rasterizer's buffers, valid
    until the next step (clone to keep); ``timings`` in ms (:data:`STAGES`); ``drawn`` /
    ``total`` Gaussians; ``step`` is the simulation step just shown (0 = the first).
    ``worker_timings`` (pipelined steps only): ``{"sim", "layers"}`` wall ms and ``{"sim_cpu",
    "layers_cpu"}`` thread CPU ms the other threads spent on this frame while earlier ones were
    drawn (``timings`` then counts the caller's waits, so ``timings["total"]`` stays the wall
    time of the step)."""

    image: torch.Tensor | None
    dominant_id: torch.Tensor | None
    alpha: torch.Tensor | None
    timings: dict[str, float]
    drawn_count: int | torch.Tensor  # a 0-dim device tensor when culled by opacity (render.cull): not read back per frame
    total: int
    step: int
    method: str
    worker_timings: dict[str, float] | None = None

    @property
    def drawn(self) -> int:
        """Gaussians drawn (culled by opacity, this reads one number back from the device)."""
        return int(self.drawn_count)

    def image_uint8(self):
        """The image as an (H,W,3) uint8 numpy array (a copy)."""
        if self.image is None:
            raise SplatwearError("this step was not rendered (step(render=False))")
        return (self.image.clamp(0.0, 1.0) * 255.0 + 0.5).to(torch.uint8).cpu().numpy()


_SLOTS = 3  # pipelined steps: frame n drawn, n+1 resolved, n+2 simulated


@dataclass
class _Prefetched:
    """A frame simulated (and maybe resolved) ahead on the other threads, into slot ``slot``."""

    step: int
    slot: int
    camera: Camera | None  # the camera its layers were resolved from; None: not resolved
    method: str | None
    sim_ms: float
    layers_ms: float
    sim_cpu_ms: float = 0.0  # CPU time of the thread that did it
    layers_cpu_ms: float = 0.0


@dataclass(eq=False)
class PreparedFrame:
    """A pose-driven frame handed to :meth:`Session.prepare`, to be drawn by :meth:`Session.draw`:
    ``steps`` simulation steps, the last one ``step``."""

    step: int
    steps: int
    future: object  # concurrent.futures.Future of the _Prefetched result


def _same_camera(a: Camera | None, b: Camera) -> bool:
    return a is not None and (a.width, a.height, a.model) == (b.width, b.height, b.model) and torch.equal(a.viewmat, b.viewmat) and torch.equal(a.K, b.K)


class _Part:
    """One skinned Gaussian set of the scene (the body or a garment) and its skinner."""

    def __init__(self, name, rest_vertices, triangles, binding, gaussians, device):
        from splatwear.skin import GaussianSkinner

        self.name = name
        self.rest_vertices = rest_vertices.detach().to("cpu", torch.float32)
        self.triangles = triangles.detach().to("cpu", torch.int64)
        self.gaussians = gaussians
        self.binding = binding
        self.skinner = GaussianSkinner(self.rest_vertices, self.triangles, binding, gaussians, device)
        self.num_gaussians = len(gaussians)
        self.scene_part = ScenePart.from_asset(name, self.rest_vertices, self.triangles, binding, gaussians)


class Session:
    """A try-on session on ``device``; see the module docstring for one step's stages.

    Args:
        body: a :class:`splatwear.body.Body`.
        garments: inner → outer list of sample names, ``.garment`` paths or Garment objects.
        clip: a :class:`~splatwear.motion.MotionClip` at the simulation rate (1/``sim.dt``), or
            None for ``config.motion.clip`` via :func:`splatwear.tryon.motion.session_clip`.
        config: :class:`~splatwear.config.Config` (stages' settings; ``config.session`` for the
            camera and scale).
        device: "cpu" or "cuda".
        orbit: the :class:`~splatwear.tryon.OrbitController` that places the user's camera
            (default from the config); :attr:`camera` is its current
            :class:`~splatwear.core.Camera`.
        body_gaussians: ``(GaussianSet, Binding)`` of the avatar's own Gaussians (default:
            :func:`splatwear.garment.body_gaussians` at ``config.session.scale``).
    """

    def __init__(self, body, garments=(), clip=None, config: Config | None = None, device: str = "cpu", orbit=None, body_gaussians=None):
        from splatwear.splat import Rasterizer
        from splatwear.tryon.orbit import OrbitController

        self.config = config = config or Config()
        self.device = str(device)
        self.body = body
        self.scale = config.session.scale
        if self.scale not in ("cpu", "paper"):
            raise SplatwearError(f"session.scale must be 'cpu' or 'paper', got {self.scale!r}")
        self.clip = self._checked_clip(config.motion.clip if clip is None else clip)
        self.orbit = orbit or OrbitController.from_config(config.session, config.render)
        if body_gaussians is None:
            from splatwear.garment import body_gaussians as make

            body_gaussians = make(body, self.scale, config.garment, config.body)
        self._body_part = _Part("body", body.rest_vertices, body.triangles, body_gaussians[1], body_gaussians[0], self.device)
        self._loaded: dict[str, tuple[object, _Part]] = {}  # garment key → (Garment, _Part), kept across outfits
        self._outfits: dict[tuple, tuple] = {}  # outfits with a bottom, by order: (nested (Garment, _Part)s, always-visible mask, level-set shells)
        self._resolvers: dict[str, object] = {}
        self._method = config.layers.method
        self.sh = bool(config.render.sh)
        self.rasterizer = Rasterizer(self.device, config.render)
        if config.render.cull not in ("auto", "gather", "opacity"):
            raise SplatwearError(f"render.cull must be auto, gather or opacity, got {config.render.cull!r}")
        self._cull_by_opacity = config.render.cull == "opacity" or (config.render.cull == "auto" and self.device.startswith("cuda"))
        self._pipeline = bool(config.session.pipeline)
        self._threads: dict = {}  # pipelined steps: the "sim" and "layers" threads (created on first use)
        self._sims: deque = deque()  # (step, Future) of frames being simulated ahead, in order
        self._layers = None  # (step, Future) of the next frame's layer resolution
        self._unused_layers = None  # a prefetched frame's layers that its step did not draw
        self._prepared: deque = deque()  # PreparedFrames not drawn yet, in order
        self._prepare_slot = 0
        self._clip_kinematics = None  # (clip, first frame, bone transforms, joints) of one batch of clip frames (_clip_kinematics_at)
        self.set_garments(garments)

    # ------------------------------------------------------------------ outfit
    @property
    def garment_names(self) -> list[str]:
        """The current outfit, inner → outer."""
        return [p.name for p in self._parts[1:]]

    def _load(self, item):
        from splatwear.garment import WARDROBE, Garment, load_garment, resolve_garment, sample_wardrobe

        if isinstance(item, Garment):
            key = f"object:{id(item)}"
            if key not in self._loaded:
                self._loaded[key] = (item, _Part(item.name, item.vertices, item.triangles, item.binding, item.gaussians, self.device))
            return self._loaded[key]
        text = str(item).strip()
        sample = text in {w.name for w in WARDROBE}
        if sample:  # the wardrobe built for this session's body settings
            path = sample_wardrobe(self.scale, self.config.garment, self.config.body)[text]
        else:
            path = resolve_garment(text, self.scale, self.config.garment)
        key = str(Path(path).resolve())
        if key not in self._loaded:
            garment = load_garment(path, self.config.garment)
            if not sample:  # made on another body (its meta["body"]; default: the default body): draped onto this one, cached
                from splatwear.garment.drape import wear_on

                garment = wear_on(garment, self.body, self.config, str(self.device))
            self._loaded[key] = (garment, _Part(garment.name, garment.vertices, garment.triangles, garment.binding, garment.gaussians, self.device))
        return self._loaded[key]

    @staticmethod
    def _check_names(garments) -> None:
        """Unknown names and repeated names fail before anything is loaded or built."""
        from splatwear.garment import WARDROBE, Garment, resolve_garment

        texts = []
        for item in garments:
            if isinstance(item, Garment):
                continue
            if not isinstance(item, (str, Path)) or not str(item).strip():
                raise SplatwearError(f"garments: expected sample names, .garment paths or Garment objects, got {item!r}")
            text = str(item).strip()
            if text not in {w.name for w in WARDROBE}:
                resolve_garment(text)  # raises for a name that is neither a path nor a sample garment
            if text in texts:
                raise SplatwearError(f"garment {text!r} appears twice in the layer order {[str(g) for g in garments]} (inner → outer): each garment can be worn once")
            texts.append(text)

    def set_garments(self, garments) -> None:
        """Dress the avatar in ``garments`` (inner → outer) and restart the motion from its first
        frame. Garments loaded before are reused (no file reads, no new skinners)."""
        from splatwear.sim import ClothSolver

        if isinstance(garments, (str, Path)):
            raise SplatwearError(f"garments must be a list (inner → outer), got the single value {garments!r}")
        garments = list(garments)
        self.wait()  # the second thread may be stepping the current solver
        self._check_names(garments)
        loaded = [self._load(g) for g in garments]
        names = [garment.name for garment, _ in loaded]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise SplatwearError(f"garment {name!r} appears twice in the layer order {names} (inner → outer): each garment can be worn once")
        keys = [id(part) for _, part in loaded]
        if len(set(keys)) != len(keys):
            raise SplatwearError(f"the layer order {names} lists the same garment twice")
        dev = self.device
        loaded, always_visible, shells = self._worn_together(loaded)
        parts = [self._body_part] + [part for _, part in loaded]
        solver = None
        if loaded:
            solver = ClothSolver([g for g, _ in loaded], self.body.capsules, self.config.sim, dev, rest_joints=self.body.rest_joints)
        self.garments = [g for g, _ in loaded]
        self._parts = parts
        self.solver = solver
        self._set_solver_threads()
        self.scene = scene = LayeredScene([p.scene_part for p in parts], always_visible, dev, shells)
        g0 = self.num_gaussians = scene.num_gaussians
        # Per-frame buffers.
        self._scene_vertices = scene.vertices.clone()
        self._means = torch.zeros((g0, 3), dtype=torch.float32, device=dev)
        self._covars = torch.zeros((g0, 3, 3), dtype=torch.float32, device=dev)
        self._view_dirs = torch.zeros((g0, 3), dtype=torch.float32, device=dev)
        self._opacity = torch.zeros(g0, dtype=torch.float32, device=dev)
        self._sh = torch.zeros_like(scene.sh)
        self._sh_dc = scene.sh[:, :1].contiguous()  # the degree-0 coefficients: all a culled frame gathers with SH off
        self._sh_dc_drawn = torch.zeros_like(self._sh_dc)
        # Pipelined steps: slots (step mod 3) of scene vertices and layer masks: frame n is drawn
        # from its slot while the layer thread fills n+1's masks and the sim thread n+2's vertices.
        self._slot_vertices = [torch.zeros_like(self._scene_vertices) for _ in range(_SLOTS)]
        self._slot_visible = [torch.zeros(scene.num_triangles, dtype=torch.bool, device=dev) for _ in range(_SLOTS)]
        self._slot_gmask = [torch.zeros(g0, dtype=torch.bool, device=dev) for _ in range(_SLOTS)]
        self._drawn_ids = torch.arange(g0, dtype=torch.int64, device=dev)
        self._last_drawn_ids = self._drawn_ids
        self._last_visible = None
        self._resolvers = {}
        self._projectors: dict[str, object] = {}  # level-set baselines, by method
        self.restart()

    def _worn_together(self, loaded):
        """``loaded`` ((Garment, _Part) inner → outer) as worn in this order, the body's
        always-visible mask and the level-set shells (:func:`splatwear.garment.layering.dress_outfit`:
        an outfit with a bottom has its rest meshes nested in the order, the legs a bottom covers
        are left to the layer resolution, each vertex gets the shell of the garments under it).
        Cached per order."""
        from splatwear.garment.layering import dress_outfit, held_by_waist

        if not any(held_by_waist(g) for g, _ in loaded):
            return loaded, self.body.always_visible, None
        key = tuple(id(part) for _, part in loaded)
        if key not in self._outfits:
            outfit = dress_outfit([g for g, _ in loaded], self.body, self.config)
            worn = [(g, _Part(g.name, g.vertices, g.triangles, g.binding, g.gaussians, self.device)) if m else item
                    for g, m, item in zip(outfit.garments, outfit.moved, loaded)]  # fmt: skip
            self._outfits[key] = (worn, outfit.always_visible, outfit.shells)
        return self._outfits[key]

    def restart(self) -> None:
        """Back to the clip's first frame: cloth at rest, layer history cleared."""
        self._drop_prefetched()  # frames simulated ahead are dropped
        self._unused_layers = None
        if self.solver is not None:
            self.solver.reset()
        for resolver in self._resolvers.values():
            resolver.reset()
        self._step = -1
        self._joints = self.body.rest_joints.detach().to(self.device)
        self._scene_vertices.copy_(self.scene.vertices)

    # ------------------------------------------------------------------ motion
    def _checked_clip(self, clip):
        """``clip`` (a MotionClip, or a spec for :func:`~splatwear.tryon.motion.session_clip`),
        checked to run at the simulation rate."""
        if isinstance(clip, str):
            from splatwear.tryon.motion import session_clip

            cfg = self.config
            clip = session_clip(clip, self.body, cfg.motion, 1.0 / cfg.sim.dt, cfg.session.transition_seconds)
        dt = self.config.sim.dt
        if abs(clip.fps * dt - 1.0) > 1e-6:
            raise SplatwearError(f"motion clip {clip.name!r} runs at {clip.fps} fps but the simulation steps {dt} s: resample it to {1.0 / dt:g} fps")
        return clip

    def set_clip(self, clip) -> None:
        """Play ``clip`` (a MotionClip at the simulation rate, or a clip spec such as
        ``"walk+arm_raise"``) from its first frame: the session restarts (cloth at rest). A bad
        clip raises before anything changes."""
        clip = self._checked_clip(clip)
        self.wait()  # the other threads may be simulating frames of the old clip
        self.clip = clip
        self.restart()

    # ------------------------------------------------------------------ live settings
    @property
    def method(self) -> str:
        return self._method

    @method.setter
    def method(self, name: str) -> None:
        from splatwear.layers import METHODS

        if name not in METHODS:
            raise SplatwearError(f"method must be one of {', '.join(METHODS)}, got {name!r}")
        if name != self._method and name in self._resolvers:
            self.wait()  # the second thread may be resolving with it
            self._resolvers[name].reset()
        self._method = name

    def _resolver(self, method: str):
        from splatwear.layers import LayerResolver

        resolver = self._resolvers.get(method)
        if resolver is None:
            resolver = self._resolvers[method] = LayerResolver(
                self.scene.triangles, self.scene.triangle_layer, self.scene.always_visible, self.scene.gaussian_triangle,
                self.config.layers, self.device, method=method,
            )
        return resolver

    def _projector(self, method: str):
        from splatwear.layers import LevelSetProjector

        projector = self._projectors.get(method)
        if projector is None:
            counts = self.scene.vertex_counts
            mode, cfg = LEVELSET_METHODS[method], self.config.layers
            offsets = cfg.levelset_offsets_exact if mode == "exact" else cfg.levelset_offsets
            projector = self._projectors[method] = LevelSetProjector(self.body.triangles, counts, offsets, mode, self.device, shells=self.scene.garment_shells)
        return projector

    @property
    def camera(self) -> Camera:
        """The user's camera now (host tensors): :attr:`orbit`'s current view."""
        return self.orbit.camera()

    @property
    def layer_resolution(self) -> int:
        """Pixels per side of the layer rig's views (``layers.resolution_cpu`` / ``_paper``)."""
        return self._resolver("ours").resolution

    @property
    def sh_degree(self) -> int:
        """SH degree drawn now: the assets' degree with ``sh`` on, 0 with it off."""
        return self.scene.sh_degree if self.sh else 0

    @property
    def scene_vertices(self) -> torch.Tensor:
        """(Vt,3) current vertices, body first then garments inner → outer (a buffer, overwritten)."""
        return self._scene_vertices

    @property
    def vertex_slices(self) -> list[slice]:
        """Rows of :attr:`scene_vertices` per part: [body, innermost garment, …]."""
        return list(self.scene.vertex_slices)

    @property
    def drawn_ids(self) -> torch.Tensor:
        """(M,) int64 session Gaussian ids drawn by the last render, in the order the rasterizer
        got them: ``Frame.dominant_id`` indexes this (a buffer, overwritten)."""
        return self._last_drawn_ids

    @property
    def num_triangles(self) -> int:
        """Scene triangles (body + garments) the layer resolution sees."""
        return self.scene.num_triangles

    @property
    def num_virtual_views(self) -> int:
        """Virtual cameras of the layer rig (``layers.views``), the user view not counted."""
        return self._resolver("ours").rig.num_virtual

    def triangles_culled(self) -> int:
        """Scene triangles hidden by the last render's layer resolution (0 for ``naive``).
        Reads one number back from the device: for stats readouts, not the frame loop."""
        return 0 if self._last_visible is None else self.num_triangles - int(self._last_visible.sum())

    # ------------------------------------------------------------------ the frame
    def step(self, render: bool = True, pose: tuple | None = None) -> Frame:
        """Advance one simulation frame (``config.sim.dt``, 1/40 s) and, when ``render``, resolve
        the layers and draw it from the current camera. The orbit camera moves on by dt.

        With :attr:`pipelined` on, the next two frames are simulated on a second thread and, when
        this step rendered, the next frame's layers resolved (for the camera and method in effect)
        on a third, while this one is skinned and splatted; see ``docs/tryon.md`` for when that
        equals the serial result.

        ``pose = (rotations (B,3,3), root_translation (3,))`` drives this frame instead of the
        clip (e.g. a tracked person; frames are then not known ahead, so the step is serial); the
        clip's frame counter still advances."""
        self._check_nothing_prepared("step")
        if self.pipelined and pose is None:
            return self._step_pipelined(render)
        dev = self.device
        synchronize(dev)
        t0 = time.perf_counter()
        self._step += 1
        job = self._next_prefetched(self._step) if pose is None else None  # left by pipelined steps before the pipeline was switched off
        self._unused_layers = job if job is not None and job.method is not None else None
        if job is not None:
            self._scene_vertices.copy_(self._slot_vertices[job.slot])
        else:
            self._simulate(self._step, self._scene_vertices, pose)
        self.orbit.advance(self.config.sim.dt)
        synchronize(dev)
        t_sim = time.perf_counter()
        if not render:
            ms = 1e3 * (t_sim - t0)
            return Frame(None, None, None, {"sim": ms, "layers": 0.0, "skin": 0.0, "splat": 0.0, "total": ms}, 0, self.num_gaussians, self._step, self._method)
        frame = self.render()
        frame.timings["sim"] = 1e3 * (t_sim - t0)
        frame.timings["total"] += frame.timings["sim"]
        return frame

    def _simulate(self, step: int, vertices: torch.Tensor, pose: tuple | None = None) -> None:
        """Pose the body at clip frame ``step`` (or as ``pose``, see :meth:`step`) and run one cloth
        frame; scene vertices into ``vertices``."""
        transforms, body_joints = self._clip_kinematics_at(self.clip.frame_index(step)) if pose is None else self.body.forward_kinematics(*pose)

        def skin_body():  # the body's vertices, needed by the render only: skinned beside the cloth substeps
            vertices[self.scene.vertex_slices[0]] = self.body.skinned(transforms, body_joints).vertices[0]

        joints = body_joints[0].to(self.device)
        if self.solver is not None:
            vertices[self.scene.vertex_slices[1].start :] = self.solver.step(self._joints, joints, beside=skin_body)
        else:
            skin_body()
        self._joints = joints

    def _clip_kinematics_at(self, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Bone transforms (1,B,4,4) and joints (1,B,3) of clip frame ``k`` (:meth:`Body.forward_kinematics`),
        from a batch of ``session.pose_batch_frames`` clip frames starting at ``k`` (computed when
        ``k`` leaves the batch held; a clip plays its frames in order)."""
        held = self._clip_kinematics
        if held is None or held[0] is not self.clip or not 0 <= k - held[1] < len(held[3]):
            stop = min(k + max(1, int(self.config.session.pose_batch_frames)), self.clip.num_frames)
            held = (self.clip, k, *self.body.forward_kinematics(self.clip.rotations[k:stop], self.clip.root_translation[k:stop]))
            self._clip_kinematics = held  # one assignment: a thread that reads it sees one batch whole
        i = k - held[1]
        return held[2][i : i + 1], held[3][i : i + 1]

    # ------------------------------------------------------------------ pipelined frames
    @property
    def pipelined(self) -> bool:
        """Whether :meth:`step` overlaps the next frames' simulation and layer resolution with
        this frame's skinning and splatting on two more threads (``session.pipeline``; CPU only:
        on CUDA the device queue already overlaps the host)."""
        return self._pipeline and self.device == "cpu"

    @pipelined.setter
    def pipelined(self, on: bool) -> None:
        self._pipeline = bool(on)  # frames already simulated ahead are taken by the next steps either way
        self._set_solver_threads()

    def _set_solver_threads(self) -> None:
        """The solver's CPU threads (read at its next step): one when pipelined, whose threads keep
        the cores busy already, else ``sim.cpu_threads``."""
        if self.solver is not None:
            self.solver.cpu_threads = 1 if self.pipelined else self.config.sim.cpu_threads

    def wait(self) -> None:
        """Let the frames being prepared on the other threads finish (they are kept for the next
        steps). After it, :attr:`solver` holds the state of the last frame simulated ahead."""
        for _, future in self._sims:
            future.result()
        if self._layers is not None:
            self._layers[1].result()
        for prepared in self._prepared:
            prepared.future.result()

    def _drop_prefetched(self) -> None:
        self.wait()
        self._sims.clear()
        self._layers = None
        self._prepared.clear()

    def _next_prefetched(self, step: int) -> "_Prefetched | None":
        """Frame ``step`` as prepared ahead (waiting for it; with its layers when they were
        resolved ahead), or None when nothing was simulated ahead."""
        if not self._sims:
            return None
        ahead, future = self._sims.popleft()
        if ahead != step:
            raise RuntimeError(f"pipelined session: frame {ahead} was simulated ahead where frame {step} was due")
        job = future.result()
        if self._layers is not None:
            due, layers = self._layers
            self._layers = None
            if due == step:
                job = layers.result()
        return job

    def _thread(self, name: str):
        if name not in self._threads:
            from concurrent.futures import ThreadPoolExecutor

            self._threads[name] = ThreadPoolExecutor(1, thread_name_prefix=f"splatwear-{name}")
        return self._threads[name]

    def _sim_job(self, step: int, slot: int, torch_threads: int) -> "_Prefetched":
        """Sim thread: frame ``step`` into slot ``slot``."""
        torch.set_num_threads(torch_threads)
        t0, c0 = time.perf_counter(), time.thread_time()
        self._simulate(step, self._slot_vertices[slot])
        return _Prefetched(step, slot, None, None, 1e3 * (time.perf_counter() - t0), 0.0, 1e3 * (time.thread_time() - c0))

    def _layers_job(self, sim, resolver, camera, torch_threads: int) -> "_Prefetched":
        """Layer thread: once the sim thread has the frame (``sim``, its future), resolve its
        layers from ``camera`` into its slot."""
        job = sim.result()
        torch.set_num_threads(torch_threads)
        t0, c0 = time.perf_counter(), time.thread_time()
        self._resolve_into(resolver, self._slot_vertices[job.slot], camera, job.slot)
        wall, cpu = 1e3 * (time.perf_counter() - t0), 1e3 * (time.thread_time() - c0)
        return dataclasses.replace(job, camera=camera, method=resolver.method, layers_ms=wall, layers_cpu_ms=cpu)

    def _resolve_into(self, resolver, vertices: torch.Tensor, camera: Camera, slot: int) -> None:
        """Resolve ``vertices`` from ``camera`` (host tensors); the visible triangles and
        Gaussians are copied into slot ``slot`` (the resolver's own buffers are overwritten by
        its next call, which may run on another thread)."""
        visible = resolver.resolve(vertices, camera)
        self._slot_visible[slot].copy_(visible)
        self._slot_gmask[slot].copy_(resolver.gaussian_mask())

    def _step_pipelined(self, render: bool) -> Frame:
        t0 = time.perf_counter()
        self._step += 1
        step = self._step
        job = self._next_prefetched(step)
        if job is None:  # nothing simulated ahead (first step, after a restart): simulate here
            slot = step % _SLOTS
            self._simulate(step, self._slot_vertices[slot])
        else:
            slot = job.slot
        self._scene_vertices.copy_(self._slot_vertices[slot])
        self.orbit.advance(self.config.sim.dt)
        t_sim = time.perf_counter()
        method = self._method
        camera = self.camera
        gmask = None
        if render and method not in DRAW_ALL_METHODS:
            if job is None or job.method != method or not _same_camera(job.camera, camera):
                self._resolve_into(self._resolver(method), self._slot_vertices[slot], camera, slot)  # not prepared (or stale)
            self._last_visible = self._slot_visible[slot]
            gmask = self._slot_gmask[slot]
        elif render:
            self._last_visible = None
        t_layers = time.perf_counter()
        # The next frames on the other threads, overlapping this frame's skinning and splatting:
        # the sim thread keeps two frames ahead, the layer thread resolves the next one.
        threads = torch.get_num_threads()
        last = self._sims[-1][0] if self._sims else step
        for ahead in range(last + 1, step + _SLOTS):
            self._sims.append((ahead, self._thread("sim").submit(self._sim_job, ahead, ahead % _SLOTS, threads)))
        if render and method not in DRAW_ALL_METHODS:
            orbit = copy.copy(self.orbit)
            orbit.advance(self.config.sim.dt)
            self._layers = (step + 1, self._thread("layers").submit(self._layers_job, self._sims[0][1], self._resolver(method), orbit.camera(), threads))
        worker = None if job is None else {"sim": job.sim_ms, "layers": job.layers_ms, "sim_cpu": job.sim_cpu_ms, "layers_cpu": job.layers_cpu_ms}
        # Layers resolved ahead but not drawn by this step: the next render() of this frame uses them.
        self._unused_layers = job if not render and job is not None and job.method is not None else None
        if not render:
            ms = 1e3 * (t_sim - t0)
            return Frame(None, None, None, {"sim": ms, "layers": 0.0, "skin": 0.0, "splat": 0.0, "total": ms}, 0, self.num_gaussians, step, method, worker)
        frame = self._draw(method, gmask, camera, t_sim, t_layers)
        frame.timings["sim"] = 1e3 * (t_sim - t0)
        frame.timings["total"] += frame.timings["sim"]
        frame.worker_timings = worker
        return frame

    # ------------------------------------------------------------------ pose-driven frames, prepared ahead
    def prepare(self, poses) -> PreparedFrame:
        """Start a pose-driven frame: one simulation step per pose of ``poses`` (a non-empty list
        of ``(rotations (B,3,3), root_translation (3,))``, as :meth:`step`'s ``pose``), then the
        layers of the last one resolved from the camera after those steps. Pipelined sessions
        (CPU, :attr:`pipelined`) run it on the sim thread and return at once, so that the caller
        draws the previous prepared frame meanwhile (frames are not known ahead, as with a tracked
        person); other sessions, and the first frame after a restart, run it here. :meth:`draw` draws it; at most two prepared frames
        may wait to be drawn (the slots of the scene buffers). The images equal those of
        :meth:`step` with the same poses.
        """
        from concurrent.futures import Future

        poses = list(poses)
        if not poses:
            raise SplatwearError("prepare: poses must hold at least one (rotations, root_translation) pair")
        if len(self._prepared) >= _SLOTS - 1:
            raise RuntimeError(f"prepare: {len(self._prepared)} prepared frames are waiting to be drawn; draw one first")
        if self._sims or self._layers is not None:
            self._drop_prefetched()  # clip frames simulated ahead by pipelined step()s: the poses take over
            self._unused_layers = None
        first = self._step + 1
        self._step += len(poses)
        for _ in poses:
            self.orbit.advance(self.config.sim.dt)
        method = self._method
        resolver = None if method in DRAW_ALL_METHODS else self._resolver(method)
        self._prepare_slot = (self._prepare_slot + 1) % _SLOTS  # round robin: never the slot of a frame still waiting
        args = (poses, first, self._prepare_slot, method, resolver, self.camera, torch.get_num_threads())
        if self.pipelined and first > 0:  # the first frame after a restart records the solver's graph here (docs/tryon.md)
            future = self._thread("sim").submit(self._prepare_job, *args)
        else:
            future = Future()
            future.set_result(self._prepare_job(*args))
        prepared = PreparedFrame(self._step, len(poses), future)
        self._prepared.append(prepared)
        return prepared

    def _prepare_job(self, poses, first: int, slot: int, method: str, resolver, camera: Camera, torch_threads: int) -> "_Prefetched":
        """:meth:`prepare`'s work (on the sim thread when pipelined): the steps into slot ``slot``,
        then the layers of the last one (``method`` and ``resolver`` as at :meth:`prepare`: the
        caller may switch the method before this runs)."""
        torch.set_num_threads(torch_threads)
        t0, c0 = time.perf_counter(), time.thread_time()
        for i, pose in enumerate(poses):
            self._simulate(first + i, self._slot_vertices[slot], pose)
        synchronize(self.device)
        t1, c1 = time.perf_counter(), time.thread_time()
        if resolver is not None:
            self._resolve_into(resolver, self._slot_vertices[slot], camera, slot)
            synchronize(self.device)
        t2, c2 = time.perf_counter(), time.thread_time()
        return _Prefetched(first + len(poses) - 1, slot, camera, method, 1e3 * (t1 - t0), 1e3 * (t2 - t1), 1e3 * (c1 - c0), 1e3 * (c2 - c1))

    def draw(self, prepared: PreparedFrame) -> Frame:
        """Skin and splat ``prepared`` (the oldest frame :meth:`prepare` started; waits for it).
        ``timings["sim"]`` and ``["layers"]`` are the wall ms of that work wherever it ran
        (``total`` their sum with the caller's skinning and splatting); pipelined sessions also
        give ``worker_timings``: the caller's ``wait`` ms and the sim thread's ``sim_cpu`` and
        ``layers_cpu`` thread-CPU ms."""
        if not self._prepared or self._prepared[0] is not prepared:
            raise RuntimeError("draw: prepared frames are drawn once each, in the order they were prepared")
        t0 = time.perf_counter()
        job = prepared.future.result()
        self._prepared.popleft()
        t1 = time.perf_counter()
        self._scene_vertices.copy_(self._slot_vertices[job.slot])
        gmask = None
        self._last_visible = None
        if job.method not in DRAW_ALL_METHODS:
            self._last_visible, gmask = self._slot_visible[job.slot], self._slot_gmask[job.slot]
        frame = self._draw(job.method, gmask, job.camera, t1, t1)
        frame.step = job.step
        frame.timings["sim"], frame.timings["layers"] = job.sim_ms, job.layers_ms
        frame.timings["total"] += job.sim_ms + job.layers_ms
        if self.pipelined:
            frame.worker_timings = {"wait": 1e3 * (t1 - t0), "sim": job.sim_ms, "layers": job.layers_ms, "sim_cpu": job.sim_cpu_ms, "layers_cpu": job.layers_cpu_ms}
        return frame

    def _check_nothing_prepared(self, what: str) -> None:
        if self._prepared:
            raise RuntimeError(f"{what}: {len(self._prepared)} prepared frames are waiting; draw them first")

    def close(self) -> None:
        """Finish the frames prepared ahead and stop the extra threads (pipelined sessions)."""
        self.wait()
        for pool in self._threads.values():
            pool.shutdown(wait=True)
        self._threads = {}

    # ------------------------------------------------------------------ drawing
    def render(self, vertices: torch.Tensor | None = None, method: str | None = None) -> Frame:
        """Layer resolution, skinning and splatting of the current state (no simulation step).

        ``vertices`` (Vt,3) replaces the scene vertices (body first, garments inner → outer) for
        this call — e.g. a posed scene built elsewhere; ``method`` overrides :attr:`method` for
        this call (the history of each method's resolver is its own)."""
        self._check_nothing_prepared("render")
        dev = self.device
        method = method or self._method
        if method != self._method:
            from splatwear.layers import METHODS

            if method not in METHODS:
                raise SplatwearError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        if vertices is not None:
            if tuple(vertices.shape) != tuple(self._scene_vertices.shape):
                raise SplatwearError(f"render: vertices must be {tuple(self._scene_vertices.shape)} (body + garments), got {tuple(vertices.shape)}")
            self._scene_vertices.copy_(vertices)
        self._settle_resolver(method)
        cam = self.camera
        synchronize(dev)
        t0 = time.perf_counter()
        naive = method in DRAW_ALL_METHODS
        self._last_visible = None
        gmask = None
        ahead = self._unused_layers
        if not naive and vertices is None and ahead is not None and ahead.method == method and _same_camera(ahead.camera, cam):
            self._unused_layers = None
            self._last_visible, gmask = self._slot_visible[ahead.slot], self._slot_gmask[ahead.slot]  # resolved on the second thread
        elif not naive:
            resolver = self._resolver(method)
            self._last_visible = resolver.resolve(self._scene_vertices, cam)
            gmask = resolver.gaussian_mask()
        synchronize(dev)
        return self._draw(method, gmask, cam, t0, time.perf_counter())

    def _settle_resolver(self, method: str) -> None:
        """A resolver the second thread may be running (pipelined sessions) is waited for first."""
        if self._layers is not None and method not in DRAW_ALL_METHODS:
            self._layers[1].result()

    def _draw(self, method: str, gmask: torch.Tensor | None, cam: Camera, t0: float, t1: float) -> Frame:
        """Skin the Gaussians of ``gmask`` (None: all) and splat them from ``cam`` (host
        tensors); ``t0``–``t1`` was the layer stage."""
        dev = self.device
        naive = gmask is None
        rotations = self.sh_degree > 0
        # level-set baselines (paper Fig. 8) draw every Gaussian, skinned on projected vertices
        skin_vertices = self._projector(method).project(self._scene_vertices) if method in LEVELSET_METHODS else self._scene_vertices
        centre = cam.centre.tolist() if rotations else None  # from the host copy: no device read
        offset = 0
        ids_parts = []
        scene = self.scene
        by_opacity = not naive and self._cull_by_opacity
        gather = not naive and not by_opacity
        for part, vsl, gsl in zip(self._parts, scene.vertex_slices, scene.gaussian_slices):
            out = (self._means[offset:], self._covars[offset:], self._view_dirs[offset:])  # written in place
            means, _, _ = part.skinner.deform(skin_vertices[vsl], mask=gmask[gsl] if gather else None, rotations=rotations, out=out, view_from=centre)
            m = means.shape[0]
            if gather:
                ids_parts.append(part.skinner.selected + gsl.start)
            offset += m
        drawn = offset
        if naive:
            drawn_ids = self._drawn_ids  # all, in order
            opacity, sh = scene.opacities, scene.sh
        elif by_opacity:  # all skinned, the hidden ones made transparent: no nonzero, no size read back
            drawn_ids = self._drawn_ids
            opacity, sh = torch.mul(scene.opacities, gmask, out=self._opacity), scene.sh
            drawn = gmask.sum()
        else:
            drawn_ids = torch.cat(ids_parts) if ids_parts else self._drawn_ids[:0]
            sh_all, sh_drawn = (scene.sh, self._sh) if rotations else (self._sh_dc, self._sh_dc_drawn)  # degree 0 reads coefficient 0 only
            opacity, sh = self._opacity[:offset], sh_drawn[:offset]
            torch.index_select(scene.opacities, 0, drawn_ids, out=opacity)
            torch.index_select(sh_all, 0, drawn_ids, out=sh)
        self._last_drawn_ids = drawn_ids
        synchronize(dev)
        t2 = time.perf_counter()
        out = self.rasterizer.render(
            self._means[:offset], None, None, opacity, sh, cam.viewmat.to(dev), cam.K.to(dev), cam.width, cam.height,
            sh_degree=self.sh_degree, background=self.config.render.background,
            view_dirs=self._view_dirs[:offset] if rotations else None, covars=self._covars[:offset],
        )  # fmt: skip
        synchronize(dev)
        t3 = time.perf_counter()
        timings = {"sim": 0.0, "layers": 1e3 * (t1 - t0), "skin": 1e3 * (t2 - t1), "splat": 1e3 * (t3 - t2), "total": 1e3 * (t3 - t0)}
        return Frame(out["rgb"], out["dominant_id"], out["alpha"], timings, drawn, self.num_gaussians, max(self._step, 0), method)

    def dominant_layer(self, frame: Frame, alpha_min: float = 0.5) -> torch.Tensor:
        """(H,W) int64 layer of each pixel's dominant Gaussian (0 body, 1 innermost garment, …;
        −1 where empty or alpha < ``alpha_min``), for the last rendered ``frame``."""
        dom = frame.dominant_id
        ok = (dom >= 0) & (frame.alpha >= alpha_min)
        scene_id = self.drawn_ids[dom.clamp(min=0)]
        return torch.where(ok, self.scene.gaussian_layer[scene_id], torch.full_like(dom, -1))
