"""Synthetic phone captures of a sample garment on a mannequin, rendered from the textured
mesh with Lambert shading (not from Gaussians), for tests and benchmarks.

A capture is an orbit of ``len(rings) × views_per_ring`` portrait (9:16) views at a 26 mm-
equivalent focal length around the garment, worn by a mannequin (by default the avatar's torso,
neck and upper arms in a plain colour; ``mannequin_*`` settings give it another anny body, a
head, an armless dress form, a stand pole, a white / black / glossy finish — the garment is then
made on, or draped onto, that body), inside a textured room; each view has handheld jitter and roll,
a slowly drifting exposure and white balance and sensor noise. It is written in our dataset
format with cameras in a random similarity frame (as SfM would return them); the true
transform and the ground-truth mesh are kept aside in ``truth.json`` / ``truth_mesh.npz``.
See ``docs/capture.md``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch

from splatwear.body.parts import part_index
from splatwear.capture.dataset import PosedImages, View, save_dataset
from splatwear.capture.images import resize_image
from splatwear.capture.mesh_render import lambert, rasterize_triangles, surface_points
from splatwear.config import BodyConfig, SynthCaptureConfig
from splatwear.core import Camera
from splatwear.errors import SplatwearError
from splatwear.garment import Pattern, load_garment, resolve_garment
from splatwear.garment.wardrobe import make_sample, sample_item
from splatwear.core import vertex_normals
from splatwear.garment.textures import texture, value_noise
from splatwear.outputs import check_output_folder
from splatwear.progress import progress

__all__ = ["SceneMeshes", "PhoneEffects", "build_scene", "orbit_cameras", "handheld_orbit", "render_view", "render_blurred_view",
           "random_similarity", "synth_capture", "room_albedo", "furniture_albedo", "mannequin_body_config", "mannequin_garment", "BACKDROPS", "MANNEQUIN_FORMS", "MANNEQUIN_MATERIALS"]  # fmt: skip

MANNEQUIN_PARTS = ("torso", "neck", "upperarm_l", "upperarm_r")
MANNEQUIN_FORMS = {  # mannequin_form → the body parts it keeps
    "torso": MANNEQUIN_PARTS,  # headless, arms cut above the elbows
    "head": ("head",) + MANNEQUIN_PARTS,
    "dress_form": ("torso", "neck"),  # armless
}
MANNEQUIN_MATERIALS = {  # capture synth --mannequin-material: (mannequin_colour, mannequin_gloss)
    "matte": ((0.82, 0.8, 0.76), 0.0),
    "white": ((0.93, 0.93, 0.91), 0.0),
    "black": ((0.05, 0.05, 0.055), 0.0),
    "glossy-white": ((0.93, 0.93, 0.91), 0.5),
    "glossy-black": ((0.05, 0.05, 0.055), 0.6),
}
STAND = 3  # scene part of the stand pole and its base
BACKDROPS = ("room", "plain", "cluttered")  # synth.backdrop: the textured room, a plain studio backdrop, the room with furniture
_STAND_ALBEDO = (0.4, 0.41, 0.43)  # brushed steel
_STAND_GLOSS = 0.3
_POLE_RADIUS, _BASE_RADIUS, _BASE_HEIGHT = 0.015, 0.2, 0.02  # m
_LIGHT = np.array([0.35, 0.75, 0.55]) / np.linalg.norm([0.35, 0.75, 0.55])
_AMBIENT = 0.35
_ROOM_HALF = 2.5  # m
CLUTTER = 4  # scene part of the furniture of the cluttered room (ray cast, as the room)
# The cluttered room's furniture: (kind, (x, z) of the footprint's centre relative to the
# garment's vertical axis, (width x, height, depth z), base height), metres; all of it at least
# 1.3 m from the axis (the camera ring is at 0.9 m), none above 1.95 m.
_FURNITURE = (
    ("wood", (1.7, -1.1), (1.0, 0.75, 0.7), 0.0),  # a sideboard
    ("shelf", (-2.3, 0.4), (0.35, 1.9, 1.1), 0.0),  # a bookshelf against the wall
    ("fabric", (-1.2, -1.75), (0.85, 0.85, 0.8), 0.0),  # an armchair
    ("cardboard", (1.05, 1.75), (0.5, 0.4, 0.45), 0.0),  # a stack of boxes
    ("cardboard", (1.1, 1.72), (0.38, 0.32, 0.36), 0.4),
    ("steel", (1.95, 1.2), (0.05, 1.55, 0.05), 0.0),  # a floor lamp, its shade
    ("fabric", (1.95, 1.2), (0.36, 0.28, 0.36), 1.55),
    ("wood", (-0.3, 2.25), (1.4, 0.45, 0.4), 0.0),  # a low cabinet with a plant pot on it
    ("pot", (-0.1, 2.25), (0.25, 0.3, 0.25), 0.45),
)


class SceneMeshes:
    """Garment and mannequin as one triangle soup (world metres, Y up) inside a box room (drawn
    by ray casting), with an albedo function per part: 0 = garment (its procedural
    texture), 1 = mannequin, 2 = room, 3 = the stand (``mannequin_pole``). ``config`` (a
    :class:`SynthCaptureConfig`) picks the mannequin's form and stand."""

    def __init__(self, garment, body, config: SynthCaptureConfig | None = None):
        config = config or SynthCaptureConfig()
        if config.mannequin_form not in MANNEQUIN_FORMS:
            raise SplatwearError(f"synth: mannequin_form must be one of {', '.join(MANNEQUIN_FORMS)}, got {config.mannequin_form!r}")
        self.garment_name = garment.name
        gv, gf = garment.vertices.double(), garment.triangles
        parts = torch.tensor([part_index(p) for p in MANNEQUIN_FORMS[config.mannequin_form]])
        keep = torch.isin(body.triangle_part.cpu(), parts)
        bv, bf = body.rest_vertices.detach().cpu().double(), body.triangles.cpu()[keep]
        self.centre = 0.5 * (gv.min(0).values + gv.max(0).values)
        floor = float(bv[:, 1].min())
        self.body_height = float(bv[:, 1].max()) - floor  # m: the whole anny body's, head to floor, whatever the form keeps
        self.room_lo = torch.tensor([self.centre[0] - _ROOM_HALF, floor, self.centre[2] - _ROOM_HALF], dtype=torch.float64)
        self.room_hi = self.room_lo + torch.tensor([2 * _ROOM_HALF, 2 * _ROOM_HALF, 2 * _ROOM_HALF], dtype=torch.float64)
        # The cluttered room's furniture as boxes [lo, hi] (K, 3) in the world, and their kinds.
        c = self.centre.double()
        self.furniture_kinds = [kind for kind, _, _, _ in _FURNITURE]
        self.furniture_lo = torch.tensor([[c[0] + x - w / 2, floor + base, c[2] + z - d / 2] for _, (x, z), (w, h, d), base in _FURNITURE], dtype=torch.float64)
        self.furniture_hi = self.furniture_lo + torch.tensor([size for _, _, size, _ in _FURNITURE], dtype=torch.float64)
        pieces = [(gv, gf, 0), (bv, bf, 1)]
        if config.mannequin_pole:
            used = bv[bf.unique()]
            bottom = used[used[:, 1] < float(used[:, 1].min()) + 0.03]  # the torso's lowest ring: the pole's socket
            pieces.append((*_stand(float(bottom[:, 0].mean()), float(bottom[:, 2].mean()), floor, float(used[:, 1].min()) + 0.02), STAND))
        offsets = np.cumsum([0] + [len(v) for v, _, _ in pieces])
        self.vertices = torch.cat([v for v, _, _ in pieces])
        self.triangles = torch.cat([f + int(o) for (_, f, _), o in zip(pieces, offsets)])
        self.part = torch.cat([torch.full((len(f),), k) for _, f, k in pieces]).long()
        self.gloss, self.shininess = float(config.mannequin_gloss), float(config.mannequin_shininess)
        self.normals = torch.from_numpy(vertex_normals(self.vertices.numpy(), self.triangles.numpy()))
        self.pattern = Pattern.from_dict(garment.meta.get("pattern", {"kind": "solid", "colors": [[0.45, 0.5, 0.55]]}))
        self.seed = int(garment.meta.get("seed", 0))
        self.chest = np.array([0.0, np.percentile(gv[:, 1].numpy(), 90) - 0.16, 0.0])  # as the Gaussians' texture
        self.garment_vertices, self.garment_triangles = gv.float(), gf

    def albedo(self, points: np.ndarray, normals: np.ndarray, part: np.ndarray, mannequin: tuple[float, float, float],
               backdrop: tuple[float, float, float] | None = None, furniture: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """Albedo (P, 3) of surface points of the given parts; the room is one plain colour
        ``backdrop`` when given; ``furniture`` (P,): the piece of furniture each CLUTTER point lies on."""
        out = np.empty((len(points), 3))
        g = part == 0
        if g.any():
            out[g] = texture(self.pattern, points[g], normals[g], chest=self.chest, seed=self.seed)
        out[part == 1] = mannequin
        out[part == STAND] = _STAND_ALBEDO
        r = part == 2
        if r.any() and backdrop is not None:
            out[r] = backdrop
        elif r.any():
            out[r] = room_albedo(points[r], normals[r])
        if furniture is not None and (part == CLUTTER).any():
            k = part == CLUTTER
            out[k] = furniture_albedo(points[k], normals[k], [self.furniture_kinds[i] for i in furniture[k]])
        return np.clip(out, 0.0, 1.0)


def _cell_random(cells: np.ndarray, salt: int) -> np.ndarray:
    """(N,) pseudo-random numbers in [0, 1) of integer cells (N, k), one stream per ``salt``."""
    h = np.full(len(cells), salt * 2654435761 + 97, dtype=np.int64)
    for k in range(cells.shape[1]):
        h = (h ^ (cells[:, k] * (73856093, 19349663, 83492791)[k % 3])) * 1274126177
        h ^= h >> 15
    return (h & 0xFFFFFF) / float(0x1000000)


def room_albedo(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Albedo (P, 3) of a lived-in room at wall/floor/ceiling points (P, 3) m with their inward
    normals: grey plaster with soft blotches; on the walls, posters and frames (about half of the
    0.6 m cells hold one, 0.2–0.5 m, a random colour with printed detail and a dark rim); on the
    floor, wooden planks (0.14 m, a tint per plank, grain). The edges and detail give SfM what a
    real room gives it."""
    grey = 0.62 + 0.12 * value_noise(points, 3.0, seed=7) + 0.05 * value_noise(points, 11.0, seed=8)
    out = np.clip(grey, 0, 1)[:, None] * np.array([1.0, 0.97, 0.92])
    wall = np.abs(normals[:, 1]) < 0.5
    if wall.any():
        p, n = points[wall], normals[wall]
        along_x = np.abs(n[:, 2]) > np.abs(n[:, 0])  # a wall facing ±z runs along x
        u = np.where(along_x, p[:, 0], p[:, 2])
        side = (2 * along_x + (n[:, 0] + n[:, 2] > 0)).astype(np.int64)
        cell_size = 0.6
        cell = np.stack([np.floor(u / cell_size), np.floor(p[:, 1] / cell_size), side], 1).astype(np.int64)
        has = _cell_random(cell, 1) < 0.55
        size = 0.2 + 0.3 * np.stack([_cell_random(cell, 2), _cell_random(cell, 3)], 1)
        corner = (cell_size - size) * np.stack([_cell_random(cell, 4), _cell_random(cell, 5)], 1)
        local = np.stack([u / cell_size - cell[:, 0], p[:, 1] / cell_size - cell[:, 1]], 1) * cell_size - corner
        inside = has & (local >= 0).all(1) & (local <= size).all(1)
        rim = inside & ((local < 0.015) | (local > size - 0.015)).any(1)
        colour = np.stack([_cell_random(cell, 6 + k) for k in range(3)], 1) * 0.8 + 0.1
        detail = 0.75 + 0.25 * value_noise(p, 45.0, seed=9)
        poster = colour * detail[:, None]
        block = np.where(inside[:, None], np.where(rim[:, None], 0.12, poster), out[wall])
        out[wall] = block
    floor = normals[:, 1] > 0.9
    if floor.any():
        p = points[floor]
        plank = np.floor(p[:, 0] / 0.14).astype(np.int64)
        seam = np.abs(p[:, 0] / 0.14 - np.round(p[:, 0] / 0.14)) < 0.04
        tint = 0.3 + 0.15 * _cell_random(np.stack([plank, np.floor(p[:, 2] / 1.2 + 0.37 * plank).astype(np.int64)], 1), 10)
        grain = 1 + 0.18 * value_noise(p * np.array([30.0, 1.0, 3.0]), 4.0, seed=11)
        wood = (tint * grain)[:, None] * np.array([1.0, 0.72, 0.48])
        out[floor] = np.where(seam[:, None], 0.08, wood)
    return np.clip(out, 0.0, 1.0)


def _room_hits(origin: torch.Tensor, dirs: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Where rays from ``origin`` (3,) inside the box [lo, hi] along ``dirs`` (P, 3) leave it:
    points (P, 3) and the inward normals (P, 3) of the wall they hit."""
    safe = torch.where(dirs.abs() > 1e-12, dirs, torch.full_like(dirs, 1e-12))
    t_axis = torch.where(safe > 0, (hi - origin) / safe, (lo - origin) / safe)  # exit distance per axis
    t, axis = t_axis.min(1)
    normals = torch.zeros_like(dirs)
    normals[torch.arange(len(dirs)), axis] = -torch.sign(safe[torch.arange(len(dirs)), axis])
    return origin + t[:, None] * dirs, normals


def furniture_albedo(points: np.ndarray, normals: np.ndarray, kinds: list[str]) -> np.ndarray:
    """Albedo (P, 3) of points (P, 3) m on the cluttered room's furniture of the given kinds:
    wood with grain, book spines on a shelf's faces, fabric with a weave, cardboard with a tape
    strip, steel, a terracotta pot — each with its own texture, as real furniture has."""
    kinds = np.asarray(kinds)
    noise = value_noise(points, 25.0, seed=21)
    out = np.empty((len(points), 3))
    table = {
        "wood": lambda p, n: (0.42 + 0.12 * value_noise(p * np.array([2.0, 40.0, 2.0]), 3.0, seed=22))[:, None] * np.array([1.0, 0.68, 0.42]),
        "fabric": lambda p, n: (0.55 + 0.1 * np.sign(np.sin(220 * p[:, 0]) * np.sin(220 * p[:, 1] + 220 * p[:, 2])))[:, None] * np.array([0.35, 0.45, 0.62]),
        "cardboard": lambda p, n: np.where((np.abs(p[:, 0] - np.round(p[:, 0] * 4) / 4) < 0.025)[:, None], [0.8, 0.78, 0.7], [0.62, 0.48, 0.3]),
        "steel": lambda p, n: np.tile([0.45, 0.46, 0.48], (len(p), 1)),
        "pot": lambda p, n: np.tile([0.62, 0.32, 0.2], (len(p), 1)),
    }
    for kind in set(kinds.tolist()):
        k = kinds == kind
        if kind == "shelf":  # a spine per 3–5 cm along the shelf's length, a shelf board every 0.38 m
            p = points[k]
            spine = np.floor(p[:, 2] / 0.04).astype(np.int64)
            board = np.floor(p[:, 1] / 0.38).astype(np.int64)
            colour = np.stack([_cell_random(np.stack([spine, board], 1), 30 + c) for c in range(3)], 1) * 0.7 + 0.15
            out[k] = np.where((np.abs(p[:, 1] / 0.38 - np.round(p[:, 1] / 0.38)) < 0.05)[:, None], [0.35, 0.24, 0.15], colour)
        else:
            out[k] = table[kind](points[k], normals[k])
    return np.clip(out * (0.9 + 0.2 * noise)[:, None], 0.0, 1.0)


def _box_hits(origin: torch.Tensor, dirs: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The nearest of the boxes [lo, hi] (K, 3) that rays from ``origin`` (3,) outside them along
    ``dirs`` (P, 3) enter: distance (P,) (inf: none), the box (P,) and the outward normal (P, 3)
    of the face entered (slab method)."""
    safe = torch.where(dirs.abs() > 1e-12, dirs, torch.full_like(dirs, 1e-12))
    t_lo = (lo[None] - origin) / safe[:, None]  # (P, K, 3)
    t_hi = (hi[None] - origin) / safe[:, None]
    near, far = torch.minimum(t_lo, t_hi), torch.maximum(t_lo, t_hi)
    enter, axis = near.max(2)
    hit = (enter <= far.min(2).values) & (enter > 0)
    enter = torch.where(hit, enter, torch.full_like(enter, math.inf))
    t, box = enter.min(1)
    axis = axis[torch.arange(len(dirs)), box]
    normals = torch.zeros_like(dirs)
    normals[torch.arange(len(dirs)), axis] = -torch.sign(safe[torch.arange(len(dirs)), axis])
    return t, box, normals


def _stand(x: float, z: float, floor: float, top: float, segments: int = 16) -> tuple[torch.Tensor, torch.Tensor]:
    """A mannequin stand: a closed pole (radius ``_POLE_RADIUS``) from the floor up to ``top`` at
    (``x``, ``z``), on a round base (``_BASE_RADIUS`` × ``_BASE_HEIGHT``). (V, 3) float64, (F, 3)."""
    angle = 2 * math.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(angle), np.zeros(segments), np.sin(angle)], 1)
    verts, tris = [], []

    def cylinder(radius: float, y0: float, y1: float) -> None:
        base = sum(len(v) for v in verts)
        verts.append(np.concatenate([radius * ring + [x, y0, z], radius * ring + [x, y1, z], [[x, y0, z], [x, y1, z]]]))
        for k in range(segments):
            a, b = k, (k + 1) % segments
            tris.extend([[base + a, base + segments + a, base + b], [base + b, base + segments + a, base + segments + b],  # outward
                         [base + 2 * segments, base + a, base + b], [base + 2 * segments + 1, base + segments + b, base + segments + a]])  # fmt: skip

    cylinder(_BASE_RADIUS, floor, floor + _BASE_HEIGHT)
    cylinder(_POLE_RADIUS, floor + _BASE_HEIGHT, top)
    return torch.from_numpy(np.concatenate(verts)), torch.tensor(tris, dtype=torch.int64)


def mannequin_body_config(config: SynthCaptureConfig):
    """The :class:`~splatwear.config.BodyConfig` of the mannequin: the default body with the
    ``mannequin_body`` shape fields ("field=value,…") set."""
    import dataclasses

    from splatwear.garment.drape import body_record

    shape = set(body_record(BodyConfig()))
    values = {}
    for item in filter(None, (part.strip() for part in config.mannequin_body.split(","))):
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or name not in shape or isinstance(getattr(BodyConfig(), name), (tuple, str)):
            numeric = sorted(n for n in shape if isinstance(getattr(BodyConfig(), n), float))
            raise SplatwearError(f"synth: mannequin_body {item!r}: expected field=value with a field of {', '.join(numeric)}")
        try:
            values[name] = float(raw)
        except ValueError:
            raise SplatwearError(f"synth: mannequin_body {item!r}: {raw!r} is not a number") from None
    return dataclasses.replace(BodyConfig(), **values)


def build_scene(garment_name: str, config: SynthCaptureConfig | None = None) -> SceneMeshes:
    """The scene of a sample garment name or ``.garment`` path on the mannequin of ``config``
    (:func:`mannequin_garment`)."""
    config = config or SynthCaptureConfig()
    return SceneMeshes(*mannequin_garment(garment_name, config), config)


def mannequin_garment(garment_name: str, config: SynthCaptureConfig):
    """(the Garment as it sits on the mannequin, the mannequin's Body) for a sample garment name or
    ``.garment`` path: a sample is made on the mannequin's body; a ``.garment`` made on another
    body is draped onto it."""
    from splatwear.body import Body  # builds anny's model: only when a scene is made
    from splatwear.garment.drape import wear_on

    body_config = mannequin_body_config(config)
    body = Body(body_config)
    item = sample_item(garment_name)
    if item is not None and body_config != BodyConfig():  # a body only this clip uses: make the one sample, not its whole wardrobe
        return make_sample(item, body), body
    return wear_on(load_garment(resolve_garment(garment_name, body_config=body_config)), body), body


def _portrait_lens(config: SynthCaptureConfig, long_side: int | None = None) -> tuple[int, int, float]:
    """(width, height, vertical field of view in degrees) of the portrait 9:16 phone camera
    ``long_side`` px high (default ``config.long_side``)."""
    h = int(config.long_side if long_side is None else long_side)
    w = int(round(h * 9 / 16))
    if h < 16 or config.views_per_ring < 1 or not config.rings:
        raise SplatwearError("synth: long_side ≥ 16, views_per_ring ≥ 1 and at least one ring are required")
    f = config.focal_35mm / math.hypot(36.0, 24.0) * math.hypot(w, h)  # same diagonal field of view
    return w, h, math.degrees(2 * math.atan(0.5 * h / f))


def _smooth_noise(rng: np.random.Generator, dims: int, sigma: float, components: int = 6):
    """A smooth random function of time t (s) → (dims,) with standard deviation ``sigma``: a sum
    of ``components`` sinusoids per dimension at 0.1–1.2 Hz with random phases."""
    freq = rng.uniform(0.1, 1.2, (components, dims))
    phase = rng.uniform(0, 2 * math.pi, (components, dims))
    amp = sigma * math.sqrt(2.0 / components)
    return lambda t: amp * np.sin(2 * math.pi * freq * t + phase).sum(0)


def handheld_orbit(centre: torch.Tensor, config: SynthCaptureConfig, rng: np.random.Generator):
    """A continuous handheld orbit: a function of time t (s, 0 … video_frames / video_fps) → the
    camera then. ``video_turns`` turns at ``distance`` around the vertical axis through
    ``centre``, at the mean ring height with one slow sway of ``video_height_sway``, plus smooth
    wander of the position (``video_wander``), the aim and the roll (``video_shake_deg``, and
    ``roll_deg`` slowly); the camera is ``video_render_long_side`` px high."""
    w, h, fov_y = _portrait_lens(config, config.video_render_long_side)
    duration = config.video_frames / config.video_fps
    c = centre.double().numpy()
    start, sway_phase = rng.uniform(0, 2 * math.pi, 2)
    wander = _smooth_noise(rng, 3, config.video_wander)
    aim = _smooth_noise(rng, 3, config.distance * math.radians(config.video_shake_deg))
    roll = _smooth_noise(rng, 1, config.roll_deg, components=3)
    height = float(np.mean(config.rings))

    def camera_at(t: float) -> Camera:
        a = start + 2 * math.pi * config.video_turns * t / duration
        y = height + config.video_height_sway * math.sin(2 * math.pi * t / duration + sway_phase)
        eye = c + np.array([config.distance * math.sin(a), y, config.distance * math.cos(a)]) + wander(t)
        return Camera.look_at(eye, c + aim(t), w, h, fov_y_deg=fov_y, roll_deg=float(roll(t)[0]))

    return camera_at


def orbit_cameras(centre: torch.Tensor, config: SynthCaptureConfig, rng: np.random.Generator) -> list[Camera]:
    """Handheld orbit: per ring (height offset), ``views_per_ring`` positions at ``distance``
    around the vertical axis through ``centre``, jittered, aimed near the centre, rolled."""
    w, h, fov_y = _portrait_lens(config)
    cams = []
    c = centre.double().numpy()
    for r, height in enumerate(config.rings):
        start = rng.uniform(0, 2 * math.pi)
        for k in range(config.views_per_ring):
            a = start + 2 * math.pi * k / config.views_per_ring + rng.normal(0, 0.02)
            eye = c + np.array([config.distance * math.sin(a), height, config.distance * math.cos(a)]) + rng.normal(0, config.jitter, 3)
            target = c + rng.normal(0, 0.5 * config.jitter, 3)
            cams.append(Camera.look_at(eye, target, w, h, fov_y_deg=fov_y, roll_deg=rng.normal(0, config.roll_deg)))
    return cams


def _render_full(scene: SceneMeshes, camera: Camera, config: SynthCaptureConfig) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Shaded image (H, W, 3), garment mask (H, W) and the world point seen at each pixel centre
    (H, W, 3), float64, of ``camera`` (already at the render size)."""
    if config.backdrop not in BACKDROPS:
        raise SplatwearError(f"synth: backdrop must be one of {', '.join(BACKDROPS)}, got {config.backdrop!r}")
    ids = rasterize_triangles(scene.vertices, scene.triangles, camera)
    hit = ids >= 0
    x, bary = surface_points(ids, scene.vertices, scene.triangles, camera)
    t = ids[hit]
    normals = torch.nn.functional.normalize((bary[:, :, None] * scene.normals[scene.triangles[t]]).sum(1), dim=1)
    rays = camera.pixel_rays()[~hit]
    dirs = torch.cat([rays, torch.ones(len(rays), 1, dtype=torch.float64)], 1) @ camera.viewmat[:3, :3].double()
    room_x, room_n = _room_hits(camera.centre.double(), dirs, scene.room_lo, scene.room_hi)
    room_part = np.full(len(room_x), 2)
    furniture = np.full(len(x) + len(room_x), -1)
    if config.backdrop == "cluttered":  # furniture in front of the walls
        t_box, box, box_n = _box_hits(camera.centre.double(), dirs, scene.furniture_lo, scene.furniture_hi)
        on = torch.isfinite(t_box) & (t_box < (room_x - camera.centre.double()).norm(dim=1) / dirs.norm(dim=1))
        room_x[on] = camera.centre.double() + t_box[on, None] * dirs[on]
        room_n[on] = box_n[on]
        room_part[on.numpy()] = CLUTTER
        furniture[len(x):][on.numpy()] = box[on].numpy()
    pts = torch.cat([x, room_x]).numpy()
    nrm = torch.cat([normals, room_n]).numpy()
    part = np.concatenate([scene.part[t].numpy(), room_part])
    backdrop = tuple(config.backdrop_colour) if config.backdrop == "plain" else None
    albedo = scene.albedo(pts, nrm, part, config.mannequin_colour, backdrop, furniture)
    view = pts - camera.centre.double().numpy()
    colour = lambert(albedo, nrm, view, _LIGHT, _AMBIENT)
    gloss = np.where(part == 1, scene.gloss, np.where(part == STAND, _STAND_GLOSS, 0.0))
    if gloss.any():
        colour += gloss[:, None] * _highlight(nrm, view, scene.shininess)[:, None]
    image = torch.zeros(camera.height, camera.width, 3, dtype=torch.float64)
    mask = torch.zeros(camera.height, camera.width, dtype=torch.float64)
    world = torch.zeros(camera.height, camera.width, 3, dtype=torch.float64)
    image[hit], image[~hit] = torch.from_numpy(colour[: len(x)]), torch.from_numpy(colour[len(x):])
    world[hit], world[~hit] = x, room_x
    mask[hit] = torch.from_numpy((part[: len(x)] == 0).astype(np.float64))
    return image, mask, world


def _highlight(normals: np.ndarray, view_dirs: np.ndarray, shininess: float) -> np.ndarray:
    """(P,) Blinn-Phong highlight max(0, n·h)^shininess of the light ``_LIGHT`` (two-sided, as
    :func:`lambert`; ``view_dirs`` from the camera to the surface)."""
    v = -view_dirs / np.linalg.norm(view_dirs, axis=1, keepdims=True)
    n = np.where(((normals * v).sum(1) < 0)[:, None], -normals, normals)
    h = (v + _LIGHT) / np.linalg.norm(v + _LIGHT, axis=1, keepdims=True)
    return np.clip((n * h).sum(1), 0.0, None) ** shininess


def render_view(scene: SceneMeshes, camera: Camera, config: SynthCaptureConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Clean shaded image (H, W, 3) and garment mask (H, W) of one view, supersampled."""
    s = max(1, int(config.supersample))
    image, mask, _ = _render_full(scene, camera.scaled(s), config)
    small = resize_image(torch.cat([image, mask[..., None]], 2).float(), camera.width, camera.height)
    return small[..., :3].contiguous(), small[..., 3].contiguous()


def render_blurred_view(scene: SceneMeshes, cameras: list, config: SynthCaptureConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Image (H, W, 3) and soft garment mask (H, W) of a moving camera with the shutter open:
    rendered once at the middle camera of ``cameras`` (the poses along the exposure, in time
    order), then each pixel averages the sharp image where its scene point lay at the other
    times (the scene is static, so the blur is the camera's motion field).

    Rolling shutter: an entry of ``cameras`` may be a list of poses instead of one — the camera
    as the sensor's readout sweeps the image's columns, left to right (a phone held upright reads
    its landscape sensor's rows across the portrait frame); a column between two poses takes
    the motion field interpolated linearly between theirs."""
    s = max(1, int(config.supersample))
    sweeps = [list(c) if isinstance(c, (list, tuple)) else [c] for c in cameras]
    middle = sweeps[len(sweeps) // 2]
    mid = middle[len(middle) // 2]
    big = mid.scaled(s)
    image, mask, world = _render_full(scene, big, config)
    stack = torch.cat([image, mask[..., None]], 2).permute(2, 0, 1)[None].float()  # (1, 4, H, W)
    h, w = big.height, big.width
    cols, rows = torch.meshgrid(torch.arange(w, dtype=torch.float64) + 0.5, torch.arange(h, dtype=torch.float64) + 0.5, indexing="xy")
    pixel = torch.stack([cols, rows], -1)
    points = world.reshape(-1, 3).float()

    def flow(cam) -> torch.Tensor:  # (H, W, 2): where each pixel's point is in ``cam``'s view, minus the pixel
        uv, _ = cam.scaled(s).project(points)
        return uv.double().reshape(h, w, 2) - pixel

    total = torch.zeros_like(stack)
    for sweep in sweeps:
        flows = torch.stack([flow(cam) for cam in sweep])  # (K, H, W, 2)
        if len(sweep) > 1:  # the column's readout time, as a fractional index into the sweep's poses
            at = (cols / w * (len(sweep) - 1)).clamp(0, len(sweep) - 1)
            lo = at.floor().long().clamp(max=len(sweep) - 2)
            frac = (at - lo)[..., None]
            pick = lambda k: flows.gather(0, k[None, ..., None].expand(1, h, w, 2))[0]  # noqa: E731
            motion = (1 - frac) * pick(lo) + frac * pick(lo + 1)
        else:
            motion = flows[0]
        src = pixel - motion  # first order: the point seen at p then is the one at p − flow now
        grid = torch.stack([2 * src[..., 0] / w - 1, 2 * src[..., 1] / h - 1], -1)[None].float()
        total += torch.nn.functional.grid_sample(stack, grid, mode="bilinear", padding_mode="border", align_corners=False)
    out = (total / len(sweeps))[0].permute(1, 2, 0)
    small = resize_image(out.contiguous(), mid.width, mid.height)
    return small[..., :3].contiguous(), small[..., 3].contiguous()


def random_similarity(rng: np.random.Generator) -> tuple[float, np.ndarray, np.ndarray]:
    """(scale, rotation (3, 3), translation (3,)) of x' = s R x + t: log-uniform s in [0.5, 2],
    uniform random R, t ~ N(0, 1 m)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip
    return float(math.exp(rng.uniform(math.log(0.5), math.log(2.0)))), rot, rng.normal(size=3)


def _to_frame(camera: Camera, scale: float, rot: np.ndarray, trans: np.ndarray) -> Camera:
    """The camera in the frame x' = s R x + t: viewmat' = [R_c Rᵀ | s t_c − R_c Rᵀ t] (camera
    coordinates scaled by s, which leaves every pixel where it was)."""
    view = camera.viewmat.double()
    r = torch.from_numpy(rot)
    out = torch.eye(4, dtype=torch.float64)
    out[:3, :3] = view[:3, :3] @ r.T
    out[:3, 3] = scale * view[:3, 3] - out[:3, :3] @ torch.from_numpy(trans)
    return Camera(out, camera.K, camera.width, camera.height)


def synth_capture(garment: str, out: str | Path, config: SynthCaptureConfig | None = None, video: bool = False,
                  overwrite: bool = False, show_progress: bool | None = None) -> Path:  # fmt: skip
    """Render and write a synthetic capture of ``garment`` (sample name or ``.garment`` path)
    to the folder ``out`` (our dataset format + ``truth.json`` + ``truth_mesh.npz`` and, with
    ``video``, ``orbit.mp4``). Returns the folder."""
    config = config or SynthCaptureConfig()
    _check_settings(config)
    inputs = [garment] if Path(garment).exists() else []
    check_output_folder(out, "dataset", overwrite, inputs)
    rng = np.random.default_rng(config.seed)
    scene = build_scene(garment, config)
    cams = orbit_cameras(scene.centre, config, rng)
    scale, rot, trans = random_similarity(rng)
    n = len(cams)
    phase = rng.uniform(0, 2 * math.pi, 4)
    views = []
    for i, cam in enumerate(progress(cams, "rendering views", total=n, enabled=show_progress)):
        image, mask = render_view(scene, cam, config)
        s = i / n * 2 * math.pi
        gain = 1 + config.exposure_drift * math.sin(s + phase[0])
        balance = torch.tensor([1 + config.white_balance_drift * math.sin(2 * s + phase[k]) for k in (1, 2, 3)])
        noisy = image * gain * balance + torch.from_numpy(rng.normal(0, config.noise, image.shape)).float()
        views.append(View(f"view_{i:03d}", noisy.clamp(0, 1).float(), _to_frame(cam, scale, rot, trans), mask))
    points, colours = _sfm_points(scene, config, rng)
    points = scale * points @ torch.from_numpy(rot).T + torch.from_numpy(trans)
    data = PosedImages(views, points.float(), colours.float())
    meta = {"synthetic": True, "garment": scene.garment_name, "views": n, "rings": list(config.rings),
            "focal_35mm": config.focal_35mm}  # fmt: skip
    truth = {"transform": "x_dataset = scale * rotation @ x_true + translation", "scale": scale, "rotation": rot.tolist(),
             "translation": trans.tolist(), "mesh": "truth_mesh.npz", "garment": scene.garment_name,
             "true_cameras": [c.to_dict() for c in cams], "mannequin": _mannequin_record(config, scene)}  # fmt: skip

    def extras(folder: Path) -> None:  # the truth and the clip, inside the dataset before it is published
        np.savez(folder / "truth_mesh.npz", vertices=scene.garment_vertices.numpy(), triangles=scene.garment_triangles.numpy())
        if video and config.video_frames > 0:
            truth["video"] = _write_handheld_video(folder, scene, config, show_progress)
        elif video:
            _write_video(folder / "orbit.mp4", [v.image for v in views], config.video_fps)
        (folder / "truth.json").write_text(json.dumps(truth, indent=1))

    return save_dataset(data, out, metadata=meta, overwrite=overwrite, inputs=inputs, extras=extras)


def _check_settings(config: SynthCaptureConfig) -> None:
    """The mannequin and rolling-shutter settings, checked before anything is built."""
    if config.mannequin_form not in MANNEQUIN_FORMS:
        raise SplatwearError(f"synth: mannequin_form must be one of {', '.join(MANNEQUIN_FORMS)}, got {config.mannequin_form!r}")
    mannequin_body_config(config)  # raises for a bad mannequin_body
    if not 0 <= config.mannequin_gloss <= 1 or config.mannequin_shininess <= 0:
        raise SplatwearError("synth: 0 ≤ mannequin_gloss ≤ 1 and mannequin_shininess > 0 are required")
    if config.video_rolling_shutter < 0 or config.video_rolling_shutter * config.video_fps > 1 or config.video_rolling_samples < 2:
        raise SplatwearError("synth: 0 ≤ video_rolling_shutter ≤ 1 / video_fps (the readout fits in a frame) and video_rolling_samples ≥ 2 are required")


def _mannequin_record(config: SynthCaptureConfig, scene: SceneMeshes) -> dict:
    """The truth about the mannequin: its anny shape fields and height (m), form, stand and finish."""
    from splatwear.garment.drape import body_record

    return {"body": body_record(mannequin_body_config(config)), "height_m": round(scene.body_height, 4), "form": config.mannequin_form, "pole": config.mannequin_pole,
            "colour": list(config.mannequin_colour), "gloss": config.mannequin_gloss}  # fmt: skip


def _write_handheld_video(folder: Path, scene: SceneMeshes, config: SynthCaptureConfig,
                          show_progress: bool | None = None) -> dict:  # fmt: skip
    """Render the continuous handheld orbit into ``folder/orbit.mp4`` (motion blur, exposure and
    white-balance drift, noise, H.264 at ``video_quality``) with the true soft garment mask of
    every frame in ``folder/video_masks/NNNNN.png``; returns the truth record: fps, frame times
    and the true camera of each frame (at the middle of its exposure, true frame). Frames are
    rendered ``video_render_long_side`` px high with ``video_supersample`` and, when that is
    smaller than ``video_long_side``, upscaled (bicubic, antialiased) to it, masks and cameras too."""
    from dataclasses import replace

    from splatwear.capture.images import write_image
    from splatwear.tryon import VideoWriter

    if config.video_blur_samples < 1 or not 0 <= config.video_shutter <= 1:
        raise SplatwearError("synth: video_blur_samples ≥ 1 and 0 ≤ video_shutter ≤ 1 are required")
    render_config = replace(config, supersample=config.video_supersample)
    out_w, out_h, _ = _portrait_lens(config, max(config.video_long_side, config.video_render_long_side))
    upscale = out_h / _portrait_lens(config, config.video_render_long_side)[1]
    rng = np.random.default_rng([config.seed, 1])  # its own stream: the stills stay as they were
    camera_at = handheld_orbit(scene.centre, config, rng)
    n, fps = config.video_frames, config.video_fps
    phase = rng.uniform(0, 2 * math.pi, 4)
    offsets = (np.arange(config.video_blur_samples) + 0.5) / config.video_blur_samples - 0.5
    readout = np.linspace(-0.5, 0.5, config.video_rolling_samples) if config.video_rolling_shutter > 0 else np.zeros(1)  # × readout time
    effects = PhoneEffects.draw(config, n, np.random.default_rng([config.seed, 2]))
    cameras, times = [], []
    stored = folder / ("landscape.mp4" if config.video_rotation_flag else "orbit.mp4")
    with VideoWriter(stored, fps, quality=config.video_quality) as video:
        for i in progress(range(n), "rendering video", total=n, enabled=show_progress):
            t = i / fps
            exposure = [[camera_at(t + o * config.video_shutter / fps + r * config.video_rolling_shutter) for r in readout] for o in offsets]
            image, mask = render_blurred_view(scene, exposure, render_config)
            s = t / (n / fps) * 2 * math.pi
            gain = 1 + config.exposure_drift * math.sin(s + phase[0])
            balance = torch.tensor([1 + config.white_balance_drift * math.sin(2 * s + phase[k]) for k in (1, 2, 3)])
            noisy = image * gain * balance + torch.from_numpy(rng.normal(0, config.noise, image.shape)).float()
            if upscale != 1:
                both = torch.nn.functional.interpolate(torch.cat([noisy, mask[..., None]], 2).permute(2, 0, 1)[None], size=(out_h, out_w),
                                                       mode="bicubic", antialias=True, align_corners=False)[0].permute(1, 2, 0)  # fmt: skip
                noisy, mask = both[..., :3], both[..., 3].clamp(0, 1).contiguous()
            frame = effects.apply(i, noisy.clamp(0, 1).numpy())
            video.write(np.rot90(frame, -1) if config.video_rotation_flag else frame)
            write_image(folder / "video_masks" / f"{i:05d}.png", mask)
            cameras.append(camera_at(t).scaled(upscale).to_dict())
            times.append(t)
    if config.video_rotation_flag:
        _flag_rotation(stored, folder / "orbit.mp4")
    return {"file": "orbit.mp4", "fps": fps, "frames": n, "times": times, "masks": "video_masks", "cameras": cameras,
            "phone": effects.record(config),
            "rendered_long_side": _portrait_lens(config, config.video_render_long_side)[1], "backdrop": config.backdrop,
            "orbit_radius": config.distance, "frame": "true (apply scale, rotation, translation for the dataset frame)"}  # fmt: skip


class PhoneEffects:
    """A phone's failings drawn for a clip of ``n`` frames: auto-exposure steps (frame → gain)
    and autofocus hunts (frame → defocus σ, px), applied to (H, W, 3) float frames in [0, 1]."""

    def __init__(self, gains: np.ndarray, defocus: np.ndarray):
        self.gains, self.defocus = gains, defocus

    @classmethod
    def draw(cls, config: SynthCaptureConfig, n: int, rng: np.random.Generator) -> "PhoneEffects":
        gains, defocus = np.ones(n), np.zeros(n)
        for start in np.sort(rng.integers(1, max(2, n), config.video_exposure_jumps)):
            gains[start:] = 1 + config.video_exposure_jump * rng.choice([-1.0, 1.0])  # each step holds until the next
        length = max(1, config.video_defocus_frames)
        for start in rng.integers(0, max(1, n - length), config.video_defocus_runs):
            ramp = np.sin(np.pi * (np.arange(length) + 0.5) / length)  # the lens hunts out of focus and back
            end = min(n, start + length)
            defocus[start:end] = np.maximum(defocus[start:end], config.video_defocus_sigma * ramp[: end - start])
        return cls(gains, defocus)

    def apply(self, i: int, frame: np.ndarray) -> np.ndarray:
        """Frame ``i`` (H, W, 3) float in [0, 1] → uint8, with its gain and defocus."""
        out = frame * self.gains[i]
        if self.defocus[i] > 0.3:
            from scipy.ndimage import gaussian_filter

            out = gaussian_filter(out, sigma=(self.defocus[i], self.defocus[i], 0), mode="nearest")
        return (np.clip(out, 0, 1) * 255 + 0.5).astype(np.uint8)

    def record(self, config: SynthCaptureConfig) -> dict:
        """The truth of the effects: exposure steps (frame, gain), defocused frames, the rotation
        flag, the rolling shutter's readout time (s), the shutter fraction (motion blur) and the
        white-balance drift's amplitude."""
        steps = np.flatnonzero(np.diff(self.gains) != 0) + 1
        return {"exposure_steps": [[int(i), float(self.gains[i])] for i in steps],
                "defocused_frames": np.flatnonzero(self.defocus > 0.3).tolist(), "rotation_flag": config.video_rotation_flag,
                "rolling_shutter_s": config.video_rolling_shutter, "shutter": config.video_shutter,
                "white_balance_drift": config.white_balance_drift}  # fmt: skip


def _flag_rotation(landscape: Path, out: Path) -> None:
    """Remux ``landscape`` (the portrait clip turned 90° clockwise) into ``out`` with a display
    rotation of 90° (counter-clockwise), so players — and ffmpeg — show it portrait; as phones store clips."""
    import subprocess

    import imageio_ffmpeg

    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-display_rotation", "90", "-i", str(landscape),
                    "-c", "copy", str(out)], check=True)  # fmt: skip
    landscape.unlink()


def _sfm_points(scene: SceneMeshes, config: SynthCaptureConfig, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """``config.points`` points on the garment and mannequin (area-uniform, with noise) and their
    albedo: a stand-in for the sparse SfM cloud."""
    keep = scene.part != 2  # every triangle: garment, mannequin, stand
    tri = scene.triangles[keep]
    v = scene.vertices[tri]  # (T, 3, 3)
    area = torch.linalg.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]).norm(dim=1).numpy()
    pick = rng.choice(len(tri), size=config.points, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(config.points)), rng.random(config.points)
    bary = torch.from_numpy(np.stack([1 - r1, r1 * (1 - r2), r1 * r2], 1))
    pts = (bary[:, :, None] * v[pick]).sum(1)
    normals = torch.nn.functional.normalize((bary[:, :, None] * scene.normals[tri[pick]]).sum(1), dim=1)
    colours = scene.albedo(pts.numpy(), normals.numpy(), scene.part[keep][pick].numpy(), config.mannequin_colour)
    return pts + torch.from_numpy(rng.normal(0, config.point_noise, pts.shape)), torch.from_numpy(colours)


def _write_video(path: Path, frames: list[torch.Tensor], fps: int) -> None:
    from splatwear.tryon import VideoWriter

    with VideoWriter(path, fps) as video:
        for frame in frames:
            video.write((frame.clamp(0, 1).numpy() * 255 + 0.5).astype(np.uint8))
