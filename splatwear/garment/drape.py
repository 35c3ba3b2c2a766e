"""A garment made on one body worn on another, by draping (issue 29; docs/fit.md).

Every garment asset records the body it was made on (``meta["body"]``: the shape fields of a
:class:`~splatwear.config.BodyConfig`; an asset without it was made on the default body).
:func:`drape` simulates the garment while that body grows into the target: anny's bodies
share one topology, so the rest shapes, joints, capsule offsets and radii are interpolated
vertex-wise (weight w(t) = smoothstep(t / ``morph_seconds``)), then the cloth settles for
``settle_seconds`` on the target's rest pose. Collision is the body's capsules (the cloth
solver); capsules lie inside the skin, so a last pass puts any vertex still inside the
target's skin onto the surface (+ ``clearance``): signed distance ≥ 0 at every vertex.
:func:`drape_garment` returns the garment on the target (its rest shape the draped one, the
Gaussians carried by the binding) and caches the draped rest shape per (garment, body) under
``$SPLATWEAR_CACHE/drape/``.

The draped garment's rest shape is the draped one: simulated on the target body it keeps the
lengths it has there (a tight garment's tension is not carried into the walk); its fit is
measured against the garment's own rest shape by :mod:`splatwear.garment.fitmap`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import warnings
from dataclasses import dataclass

import numpy as np
import torch

from splatwear.config import BodyConfig, Config
from splatwear.errors import SplatwearError

__all__ = ["DrapeResult", "body_record", "garment_body_config", "same_body", "drape", "drape_garment", "drape_checked", "wear_on"]

DRAPE_VERSION = 3  # bump when the drape's code changes what it computes (cache key)
_PUSH_ROUNDS = 10  # at most this many rounds of the last pass (vertices inside the skin onto it)
_NOT_SHAPE = ("always_visible", "measurements")  # BodyConfig fields that are not the body's shape (a measurements file is fitted into the phenotype)


def body_record(config: BodyConfig) -> dict:
    """The shape fields of ``config`` as JSON values (what a garment's ``meta["body"]`` holds)."""
    record = {}
    for f in dataclasses.fields(config):
        if f.name in _NOT_SHAPE:
            continue
        value = getattr(config, f.name)
        record[f.name] = list(value) if isinstance(value, tuple) else value
    return json.loads(json.dumps(record, default=str))


def garment_body_config(garment) -> BodyConfig:
    """The body ``garment`` was made on: its ``meta["body"]``, else the default body."""
    record = (garment.meta or {}).get("body")
    if not record:
        return BodyConfig()
    known = {f.name: f for f in dataclasses.fields(BodyConfig)}
    values = {}
    for name, value in record.items():
        if name in known:
            default = getattr(BodyConfig(), name)
            values[name] = tuple(value) if isinstance(default, tuple) else value
    return BodyConfig(**values)


def same_body(a: BodyConfig, b: BodyConfig) -> bool:
    """True when ``a`` and ``b`` describe the same body shape."""
    return body_record(a) == body_record(b)


@dataclass
class DrapeResult:
    """``vertices`` (V,3) float64 m: the draped rest shape on the target body; ``rollbacks`` of
    the solver; ``seconds`` of simulation (CPU wall, 0 when ``cached``); ``frames`` simulated;
    ``pushed_out``: vertices the last pass moved out of the skin; ``min_skin_distance`` m (≥ 0)."""

    vertices: np.ndarray
    rollbacks: int
    seconds: float
    frames: int
    pushed_out: int
    min_skin_distance: float
    cached: bool = False

    def summary(self) -> dict:
        return {"rollbacks": self.rollbacks, "seconds": round(self.seconds, 3), "frames": self.frames,
                "pushed_out": self.pushed_out, "min_skin_distance_m": self.min_skin_distance, "cached": self.cached}  # fmt: skip


class _MorphingCapsules:
    """The capsules of a body between ``source`` and ``target`` (both :class:`~splatwear.body.Capsules`
    of anny bodies, same specs): offsets and radii interpolated by :meth:`at`."""

    def __init__(self, source, target):
        if source.names != target.names:
            raise SplatwearError("the two bodies' capsules differ: cannot morph one into the other")
        self._source, self._target = source, target
        self._current = source
        self.names, self.joint_a = source.names, source.joint_a  # the same specs: the waist attachment finds its capsules and joints

    def at(self, weight: float) -> None:
        s, t = self._source, self._target
        lerp = lambda a, b: (1.0 - weight) * a + weight * b  # noqa: E731
        self._current = dataclasses.replace(s, offsets=lerp(s.offsets, t.offsets), radius_a=lerp(s.radius_a, t.radius_a), radius_b=lerp(s.radius_b, t.radius_b))

    @property
    def radius_a(self):
        return self._current.radius_a

    @property
    def radius_b(self):
        return self._current.radius_b

    def endpoints(self, joints):
        return self._current.endpoints(joints)


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def drape(vertices, triangles, material: dict, source, target, config: Config | None = None, device: str = "cpu",
          held_by: str = "shoulders") -> DrapeResult:  # fmt: skip
    """Drape the rest mesh (``vertices`` (V,3) m, ``triangles`` (F,3)) made on ``source`` onto
    ``target`` (both :class:`~splatwear.body.Body`); see the module docstring. ``held_by``
    "waist" (a bottom): its waistband is attached as in the walk (docs/cloth.md), its anchors
    riding with the pelvis of the morphing body."""
    from splatwear.garment.procedural import BodySurface
    from splatwear.sim import ClothSolver, SimulationWarning

    config = config or Config()
    dc, sim = config.drape, config.sim
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(triangles, dtype=np.int64)
    morph = max(1, round(dc.morph_seconds / sim.dt))
    settle = max(0, round(dc.settle_seconds / sim.dt))
    capsules = _MorphingCapsules(source.capsules.to("cpu"), target.capsules.to("cpu"))
    j0 = source.rest_joints.detach().cpu().float()
    j1 = target.rest_joints.detach().cpu().float()
    start = time.perf_counter()
    try:
        solver = ClothSolver([(v, f, {**(material or {}), "damping": dc.damping, "held_by": held_by})], capsules, sim, device, rest_joints=j0)
    except SplatwearError as exc:
        raise SplatwearError(f"the garment does not fit the body it was made on: {str(exc).removeprefix('garment 0: ')}") from None
    previous = j0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # counted in solver.rollbacks and reported
        for frame in range(1, morph + settle + 1):
            weight = _smoothstep(frame / morph)
            capsules.at(weight)
            solver.set_capsule_radii(capsules.radius_a, capsules.radius_b)
            joints = (1.0 - weight) * j0 + weight * j1
            solver.step(previous, joints)
            previous = joints
    out = solver.positions.detach().cpu().numpy().astype(np.float64)
    seconds = time.perf_counter() - start
    if not np.isfinite(out).all():
        raise SplatwearError("draping produced non-finite positions")
    surface = BodySurface(target)
    pushed = 0
    for _ in range(_PUSH_ROUNDS):  # a vertex put on one skin point can lie inside another (creases): again
        out, moved, min_distance = surface.push_out(out, dc.clearance, below=0.0)
        pushed += moved
        if min_distance >= 0.0:
            break
    return DrapeResult(out, int(solver.rollbacks), seconds, morph + settle, pushed, min_distance)


def _cache_key(garment, source_config: BodyConfig, target_config: BodyConfig, config: Config) -> str:
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(garment.vertices.detach().cpu().numpy(), dtype=np.float32).tobytes())
    digest.update(np.ascontiguousarray(garment.triangles.detach().cpu().numpy(), dtype=np.int64).tobytes())
    settings = {"version": DRAPE_VERSION, "material": garment.material, "held_by": garment.held_by, "source": body_record(source_config), "target": body_record(target_config),
                "drape": dataclasses.asdict(config.drape), "sim": dataclasses.asdict(config.sim)}  # fmt: skip
    digest.update(json.dumps(settings, sort_keys=True, default=str).encode())
    return digest.hexdigest()[:24]


def _cached(key: str, compute) -> DrapeResult:
    from splatwear.outputs import atomic_file
    from splatwear.paths import cache_dir

    path = cache_dir() / "drape" / f"{key}.npz"
    if path.is_file():
        try:
            with np.load(path) as data:
                info = json.loads(str(data["info"]))
                return DrapeResult(data["vertices"].astype(np.float64), info["rollbacks"], 0.0, info["frames"], info["pushed_out"], info["min_skin_distance"], cached=True)
        except (OSError, KeyError, ValueError):
            pass  # a damaged cache entry is recomputed
    result = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    info = {"rollbacks": result.rollbacks, "frames": result.frames, "pushed_out": result.pushed_out, "min_skin_distance": result.min_skin_distance, "seconds": result.seconds}
    with atomic_file(path) as tmp:
        with open(tmp, "wb") as handle:
            np.savez(handle, vertices=result.vertices, info=json.dumps(info))
    return result


def drape_garment(garment, target, config: Config | None = None, device: str = "cpu", source=None):
    """``garment`` (a :class:`~splatwear.garment.Garment`) on ``target`` (a Body):
    ``(draped Garment, DrapeResult)``. ``source``: the Body it was made on (built from its
    ``meta["body"]`` when None). The draped rest shape is cached per (garment, body, settings)."""
    from splatwear.body import Body

    config = config or Config()
    source_config = garment_body_config(garment)
    if source is None:
        source = Body(source_config)
    rest_v = garment.vertices.detach().cpu().numpy().astype(np.float64)
    rest_f = garment.triangles.detach().cpu().numpy()

    def compute():
        return drape(rest_v, rest_f, garment.material, source, target, config, device, garment.held_by)

    if config.drape.cache:
        result = _cached(_cache_key(garment, source_config, target.config, config), compute)
    else:
        result = compute()
    return carry_to(garment, result.vertices, {"body": body_record(target.config), "draped_from": body_record(source_config), "drape": result.summary()}), result


def carry_to(garment, vertices: np.ndarray, meta: dict):
    """A copy of ``garment`` whose rest mesh is ``vertices`` (V,3) (same triangles), its Gaussians
    moved along by the binding (means by the triangle skinning, frames by the polar rotation)
    and bound again; ``meta`` added to its meta."""
    from splatwear.garment.asset import Garment
    from splatwear.garment.binding import bind_gaussians
    from splatwear.garment.importer import _carry_gaussians

    rest_v = garment.vertices.detach().cpu().numpy().astype(np.float64)
    rest_f = garment.triangles.detach().cpu().numpy()
    gaussians = _carry_gaussians(garment.gaussians.to("cpu"), rest_v, rest_f, np.asarray(vertices, np.float64))
    new_v = torch.from_numpy(np.asarray(vertices, np.float32))
    binding = bind_gaussians(new_v, garment.triangles.cpu(), gaussians)
    return Garment(garment.name, garment.kind, garment.layer_hint, new_v, garment.triangles.cpu(), gaussians, binding,
                   dict(garment.material), garment.source, {**garment.meta, **meta})  # fmt: skip


def drape_checked(garment, body, config: Config | None = None, device: str = "cpu"):
    """``garment`` draped onto ``body`` (:func:`drape_garment`, cached) and its fit measured:
    ``(draped Garment, DrapeResult, FitMap)``. A garment far too small for the body is refused
    with the girth that is too small (:func:`splatwear.garment.fitmap.too_small`)."""
    from splatwear.garment.fitmap import fit_map, too_small

    config = config or Config()
    draped, result = drape_garment(garment, body, config, device)
    fm = fit_map(garment, draped.vertices.numpy(), body, config, rollbacks=result.rollbacks)
    problem = too_small(fm, config)
    if problem:
        raise SplatwearError(f"{garment.name}: {problem} (splatwear garment fit shows the map)")
    return draped, result, fm


def wear_on(garment, body, config: Config | None = None, device: str = "cpu"):
    """``garment`` as worn on ``body``: itself when it was made on that body, else draped
    (cached; refused when far too small, :func:`drape_checked`)."""
    if same_body(garment_body_config(garment), body.config):
        return garment
    return drape_checked(garment, body, config, device)[0]
