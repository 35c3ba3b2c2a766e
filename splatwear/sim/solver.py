"""XPBD cloth of a whole outfit in one particle system (paper §3.4); design notes in docs/cloth.md.

    solver = ClothSolver(garments, capsules, SimConfig(), device="cpu", rest_joints=body.rest_joints)
    positions = solver.step(joints_start, joints_end)     # (P,3) torch view, advanced by one dt

``garments`` is the inner → outer layer order: a list of ``(vertices (V,3), triangles (F,3),
material)`` tuples or objects with ``vertices``, ``triangles``, ``material`` (and ``name``),
e.g. :class:`splatwear.garment.Garment`. ``capsules`` has ``radius_a``, ``radius_b`` (C,) metres
and ``endpoints(joints (B,3)) -> (C,2,3)`` (:attr:`splatwear.body.Body.capsules`); a frame's
capsule ends are computed from its start and end joints and interpolated across the substeps.

The host-side part (checks, topology, constraints and their colouring) is
:class:`splatwear.sim.model.ClothModel` (:attr:`ClothSolver.model`); this module is the
device side: the Warp state and the stepping.
"""

from __future__ import annotations

import logging
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch

from splatwear.config import SimConfig
from splatwear.core import init_warp, warp_device
from splatwear.errors import SplatwearError
from splatwear.sim.model import ClothModel
from splatwear.sim.prepare import check_fit, pack_distance_constraints, spatial_order

__all__ = ["ClothSolver", "SimulationWarning"]

log = logging.getLogger(__name__)


class SimulationWarning(RuntimeWarning):
    """A frame produced NaN or runaway velocities and was rolled back."""


@dataclass(frozen=True)
class _Share:
    """The particles, constraints and layer springs one launch sequence steps: [start, stop) ranges
    of the internal particle order, the packed constraints and the layer-spring arrays.
    ``recorded_springs``: springs whose inner garment belongs to the other share of a two-thread
    frame (they read its per-substep record, before the share's other springs). ``waist``: the
    range of its waistband particles (the waist attachment)."""

    particles: tuple[int, int]
    constraints: tuple[int, int]
    springs: tuple[int, int]
    recorded_springs: tuple[int, int] = (0, 0)
    waist: tuple[int, int] = (0, 0)


class ClothSolver:
    """All garments of an outfit as one XPBD particle system, colliding with body capsules.

    State lives on ``device`` as Warp arrays, each garment's particles stored internally in a
    locality order (:func:`~splatwear.sim.prepare.locality_order`); :attr:`positions` (P,3) is a
    torch view of the Warp buffer that holds them in the garments' own vertex order (one gather
    launch per frame). Garment g owns particles ``garment_slices[g]``.
    Stepping allocates no Warp memory: the frame's capsule ends (a few small torch ops on the
    joints) are copied into fixed buffers and the substeps replay a captured Warp graph. A frame whose particles become non-finite or faster than
    ``config.max_speed`` over the frame (farther than max_speed · dt from its start) is rolled back to the last good frame (velocities zeroed), counted in
    :attr:`rollbacks`, logged (the first one as a warning, later ones at debug level) and reported
    with a :class:`SimulationWarning`.
    """

    def __init__(self, garments, capsules, config: SimConfig | None = None, device: str = "cpu", rest_joints=None):
        wp = init_warp()
        from splatwear.sim import kernels  # imports Warp: only once a solver exists

        self._wp, self._kernels = wp, kernels
        self.config = config = config or SimConfig()
        self.model = model = ClothModel.build(garments, capsules, config)
        self.device = device
        self._wp_device = wp.get_device(warp_device(device))
        self._torch_device = torch.device(device)
        self._capsules = capsules
        self._fit_checked = False
        self._waist_binding = None  # (anchor (W,3), outward normal (W,3)) in the pelvis frame, torch, bound at the fit check
        self._num_joints = None if rest_joints is None else int(rest_joints.shape[0])
        if rest_joints is not None:
            self._check_fit(rest_joints)
        self.names, self.materials = model.names, model.materials
        self.garment_slices, self.colour_ranges = model.garment_slices, model.colour_ranges
        self.num_particles, self.num_constraints = model.num_particles, model.num_constraints
        self._h = model.substep
        self._to_internal_np = model.to_internal
        if config.color_launches == "auto":
            self._fused_colours = not self._wp_device.is_cuda
        else:
            self._fused_colours = config.color_launches == "fused"
        self._upload_particles()
        self._upload_capsules()
        self._upload_layers()
        self._upload_waist()
        self._upload_health()
        self._graphs: dict = {}  # name → the Warp graph of one part of a frame's launches (graph_capture)
        self.cpu_threads = config.cpu_threads  # CPU: 2 runs parts of a frame on a second thread (same results; see step)
        self._second_thread: ThreadPoolExecutor | None = None  # created on first use
        self._plan_shares()
        self._parts = self._graph_parts()
        self._last_joints = None  # joints_end of the last step (its capsule ends are in _ends1)
        self._rollbacks = 0
        self.frame = 0
        self.positions = wp.to_torch(self._out)  # (P,3) float32 view, garments' vertex order
        self._publish()

    # ------------------------------------------------------------------ device buffers
    def _f32(self, values):
        return self._wp.array(np.asarray(values, dtype=np.float32), dtype=float, device=self._wp_device)

    def _upload_particles(self) -> None:
        """Particle state (positions, velocities, the last good frame) and the colour-sorted constraints."""
        wp = self._wp
        m, dev = self.model, self._wp_device
        self._rest_positions = wp.array(m.rest, dtype=wp.vec3, device=dev)
        self._x = wp.array(m.rest, dtype=wp.vec3, device=dev)
        self._x_prev = wp.zeros_like(self._x)
        self._v = wp.zeros_like(self._x)
        self._x_good = wp.array(m.rest, dtype=wp.vec3, device=dev)
        self._out = wp.zeros_like(self._x)
        self._to_internal = wp.array(m.to_internal.astype(np.int32), dtype=int, device=dev)
        self._inv_mass = self._f32(1.0 / m.mass)
        self._damp = self._f32(m.damp)
        self._mu_s = self._f32(m.mu_static)
        self._mu_k = self._f32(m.mu_kinetic)
        # Fused (CPU) launches sweep the constraints garment by garment, each garment's in colour order: the
        # same updates in the same order per particle as colour by colour (garments share no particle),
        # and a garment's constraints are one range (the two-thread frame cuts the outfit between garments).
        garment = np.searchsorted([g.start for g in m.garment_slices], m.pairs[:, 0], side="right") - 1
        order = np.argsort(garment, kind="stable") if self._fused_colours else np.arange(m.num_constraints)
        ends = np.cumsum(np.bincount(garment, minlength=len(m.garment_slices)))
        self._garment_constraints = [(int(a), int(b)) for a, b in zip(np.concatenate([[0], ends[:-1]]), ends)]
        self._constraints = pack_distance_constraints(m.pairs[order], m.rest_length[order], m.alpha_tilde[order], (1.0 / m.mass).astype(np.float32), dev)
        self._lam = wp.zeros(m.num_constraints, dtype=float, device=dev)
        self._depth = wp.zeros(m.num_particles, dtype=float, device=dev)
        self._contact = wp.zeros(m.num_particles, dtype=int, device=dev)  # pushed by a capsule in the last substep

    def _upload_capsules(self) -> None:
        """Capsule ends at the frame's start/end and every substep boundary, bounds, per-particle candidates."""
        wp = self._wp
        dev, num_capsules, P = self._wp_device, len(self.model.capsule_radii[0]), self.model.num_particles
        self._ends0 = wp.zeros(2 * num_capsules, dtype=wp.vec3, device=dev)  # capsule c: ends[2c], ends[2c+1]
        self._ends1 = wp.zeros(2 * num_capsules, dtype=wp.vec3, device=dev)
        self._ends0_t, self._ends1_t = wp.to_torch(self._ends0), wp.to_torch(self._ends1)
        self._axes_sub = wp.zeros((self.config.substeps + 1, num_capsules), dtype=self._kernels.CapsuleAxis, device=dev)  # per substep boundary
        self._bounds = wp.zeros(num_capsules, dtype=wp.vec4, device=dev)
        self._ends_mid = wp.zeros(2 * num_capsules, dtype=wp.vec3, device=dev)
        self._slack = wp.zeros(num_capsules, dtype=float, device=dev)
        self._rad_a = self._f32(self.model.capsule_radii[0])
        self._rad_b = self._f32(self.model.capsule_radii[1])
        self._kmax = kmax = max(1, min(self.config.capsule_candidates, num_capsules))
        self._cand = wp.zeros(P * kmax, dtype=int, device=dev)  # particle i: [i kmax, (i + 1) kmax)
        self._cand_dist = wp.zeros(P * kmax, dtype=float, device=dev)
        self._cand_count = wp.zeros(P, dtype=int, device=dev)
        self._travel_dt = self._f32(self.model.travel_dt)  # s: each particle's frame-start speed widens its candidate margin by this
        self._block_size = self.config.capsule_block_size
        self._block_order = wp.array(spatial_order(self.model.rest).astype(np.int32), dtype=int, device=dev)
        num_blocks = -(-P // self._block_size)
        self._block_capsules = wp.zeros(num_blocks * num_capsules, dtype=int, device=dev)  # block b: [b C, b C + count)
        self._block_count = wp.zeros(num_blocks, dtype=int, device=dev)

    def _upload_layers(self) -> None:
        """Layer springs: a Warp BVH per inner garment over its slice of the positions, and the spring state."""
        wp = self._wp
        dev, layers = self._wp_device, self.model.layer_topology(self.config.layer_search_radius, self.config.waist_spring_free)
        self._layer_enabled = self.config.layer_springs and layers is not None
        self._meshes = []
        if layers is None:
            return
        for g in range(len(self.model.meshes) - 1):
            part = self.garment_slices[g]
            indices = wp.array(self.model.meshes[g][1].astype(np.int32).ravel(), dtype=int, device=dev)
            self._meshes.append(wp.Mesh(points=self._x[part.start : part.stop], indices=indices))
        n = len(layers["particles"])
        self._layer_particles = wp.array(layers["particles"].astype(np.int32), dtype=int, device=dev)
        self._layer_slot = wp.array(layers["slot"].astype(np.int32), dtype=int, device=dev)
        self._layer_spared = wp.array(layers["spared"].astype(np.int32), dtype=int, device=dev)
        self._layer_slots = layers["slot"]  # host copy: which garment each spring reads (the two-thread plan)
        self._mesh_ids = wp.array(np.array([m.id for m in self._meshes], dtype=np.uint64), dtype=wp.uint64, device=dev)
        self._inner_tris = wp.array(layers["inner_triangles"].astype(np.int32), dtype=wp.vec3i, device=dev)
        self._inner_tri_offset = wp.array(layers["triangle_offset"].astype(np.int32), dtype=int, device=dev)
        self._layer_tri = wp.full(n, wp.vec3i(-1, -1, -1), dtype=wp.vec3i, device=dev)
        self._layer_bary = wp.zeros(n, dtype=wp.vec2, device=dev)
        self._layer_lam = wp.zeros(n, dtype=float, device=dev)
        self._layer_dist = wp.zeros(n, dtype=float, device=dev)

    def _upload_waist(self) -> None:
        """The waist attachment's buffers: waistband particles, anchors and body normals at the
        frame's start and end (torch views, filled by :meth:`_set_capsule_ends`), λ."""
        wp = self._wp
        dev, particles = self._wp_device, self.model.waist_particles
        self._waist_count = len(particles)
        if not self._waist_count:
            return
        self._waist_particles = wp.array(particles.astype(np.int32), dtype=int, device=dev)
        self._anchors = [wp.zeros(self._waist_count, dtype=wp.vec3, device=dev) for _ in range(4)]  # anchors0, anchors1, normals0, normals1
        self._anchors_t = [wp.to_torch(a) for a in self._anchors]
        self._waist_lam = wp.zeros(self._waist_count, dtype=float, device=dev)

    def _upload_health(self) -> None:
        """The frame health flags and, on CUDA, the ring of pinned host slots its reports are read from."""
        wp = self._wp
        dev = self._wp_device
        self._bad = wp.zeros(2, dtype=int, device=dev)  # the frame's flag: one slot per thread that steps it (apply_health takes the max)
        self._bad_outer = self._bad[1:]  # the two-thread frame's outer share (CPU atomics are not atomic across threads)
        self._rolled_back_flag = wp.zeros(1, dtype=int, device=dev)  # the last frame was rolled back
        self._report = wp.zeros(2, dtype=int, device=dev)  # (flag, restored) of the last frame
        self._report_host = wp.zeros((4, 2), dtype=int, device="cpu", pinned=dev.is_cuda)
        self._pending_reports: list = []  # (frame, ring slot, wp.Event), oldest first
        self._report_slot = 0

    # ------------------------------------------------------------------ set-up helpers
    def _capsule_ends(self, joints):
        """Capsule end points (C,2,3) torch for joints (B,3) (torch or array-like)."""
        if not isinstance(joints, torch.Tensor):
            joints = torch.as_tensor(np.asarray(joints, dtype=np.float32))
        if joints.ndim != 2 or joints.shape[1] != 3 or (self._num_joints is not None and joints.shape[0] != self._num_joints):
            expected = f"({self._num_joints},3)" if self._num_joints is not None else "(B,3)"
            raise SplatwearError(f"joints must be {expected}, got shape {tuple(joints.shape)}")
        if not bool(torch.isfinite(joints).all()):
            raise SplatwearError("joints contain NaN or infinite values")
        device = self._capsules.radius_a.device if hasattr(self._capsules.radius_a, "device") else joints.device
        return self._capsules.endpoints(joints.to(device=device, dtype=torch.float32))

    def _check_fit(self, joints) -> None:
        ends = self._capsule_ends(joints).detach().cpu().numpy().astype(np.float64)
        capsule_ends = (ends[:, 0], ends[:, 1], *self.model.capsule_radii)
        for (verts, tris), name in zip(self.model.rest_meshes, self.model.names):
            check_fit(verts, tris, capsule_ends, name, self.config)
        if len(self.model.waist_particles):
            self._bind_waist(joints)
        self._fit_checked = True

    def _bind_waist(self, joints) -> None:
        """Anchor the waistband at the rest ``joints``: each particle's rest position and the
        outward normal of the nearest waist capsule (``config.waist_capsules``) there, both in the
        pelvis frame (:meth:`_pelvis_frame`; docs/cloth.md)."""
        names = list(getattr(self._capsules, "names", ()))
        waist = [names.index(n) for n in self.config.waist_capsules if n in names]
        missing = [n for n in self.config.waist_frame_capsules if n not in names]
        if not waist or missing or not hasattr(self._capsules, "joint_a"):
            raise SplatwearError(
                f"garments held by the waist need the body's waist capsules ({', '.join(self.config.waist_capsules)}; sim.waist_capsules) "
                f"and the pelvis frame's ({', '.join(self.config.waist_frame_capsules)}; sim.waist_frame_capsules) with their joints (joint_a); "
                f"these capsules have {', '.join(names) or 'no names'}")
        self._pelvis_joints = [int(self._capsules.joint_a[names.index(n)]) for n in self.config.waist_frame_capsules]
        ends = self._capsule_ends(joints).double()
        p = torch.as_tensor(self.model.rest[self.model.waist_particles], dtype=torch.float64, device=ends.device)
        a, ab = ends[waist, 0], ends[waist, 1] - ends[waist, 0]
        t = (((p[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)  # (W, K)
        q = a[None] + t[..., None] * ab[None]
        radius_a, radius_b = (torch.as_tensor(r, device=ends.device)[waist] for r in self.model.capsule_radii)
        nearest = ((p[:, None] - q).norm(dim=-1) - (radius_a * (1 - t) + radius_b * t)).argmin(dim=1)
        outward = torch.nn.functional.normalize(p - q[torch.arange(len(p), device=ends.device), nearest], dim=-1)
        origin, frame = (v.double() for v in self._pelvis_frame(joints, ends.device))
        if not bool(torch.isfinite(frame).all()):
            raise SplatwearError(f"sim.waist_frame_capsules {self.config.waist_frame_capsules}: their first joints are in a line; the pelvis frame needs a third point off the hips' line")
        self._waist_binding = (((p - origin) @ frame.T).float(), (outward @ frame.T).float())

    def _pelvis_frame(self, joints, device):
        """(origin (3,), frame (3,3) rows: sideways, up, forward) of the pelvis at ``joints``
        (B,3): the first joints of ``config.waist_frame_capsules`` — the lower spine's root o and
        the hips l, r (all three move rigidly with the pelvis): sideways = unit(l − r), up = the
        unit part of o − (l + r)/2 across it, forward = sideways × up."""
        joints = torch.as_tensor(joints if isinstance(joints, torch.Tensor) else np.asarray(joints, dtype=np.float32)).to(device=device, dtype=torch.float32)
        origin, left, right = (joints[j] for j in self._pelvis_joints)
        side = torch.nn.functional.normalize(left - right, dim=0)
        up = origin - 0.5 * (left + right)
        up = up - (up @ side) * side
        up = up / torch.where(up.norm() > 1e-4, up.norm(), torch.nan)  # NaN (refused at binding) where o is on the hips' line
        return origin, torch.stack((side, up, torch.linalg.cross(side, up)))

    def _waist_anchors(self, joints):
        """The waistband's anchors (W,3) and body normals (W,3) at ``joints`` (B,3), torch."""
        local, normal = self._waist_binding
        origin, frame = self._pelvis_frame(joints, self._ends1_t.device)
        return origin + local @ frame, normal @ frame

    # ------------------------------------------------------------------ public API
    def reset(self) -> None:
        """Back to the rest garments, at rest (velocities zero)."""
        wp = self._wp
        wp.copy(self._x, self._rest_positions)
        self._v.zero_()
        self._contact.zero_()
        wp.copy(self._x_good, self._rest_positions)
        self.frame = 0
        self._publish()

    def set_capsule_radii(self, radius_a, radius_b) -> None:
        """Replace the capsule radii (C,) m in place (a body that changes shape between frames,
        e.g. :mod:`splatwear.garment.drape`); the next :meth:`step` collides with them."""
        for array, values in ((self._rad_a, radius_a), (self._rad_b, radius_b)):
            values = np.asarray(values.detach().cpu() if isinstance(values, torch.Tensor) else values, dtype=np.float32)
            if values.shape != (array.shape[0],) or not np.isfinite(values).all() or (values < 0).any():
                raise SplatwearError(f"capsule radii must be ({array.shape[0]},) finite and ≥ 0, got shape {values.shape}")
            array.assign(values)

    def step(self, joints_start, joints_end, beside=None):
        """Advance one frame (``config.dt``) in ``config.substeps`` substeps; returns :attr:`positions`.

        ``joints_start``, ``joints_end`` (B,3): joint positions at the frame's start and end; the
        capsules follow their linear interpolation across the substeps.

        ``beside``: optional work of the caller's that reads nothing the solver writes (e.g. the
        body's skinning for the frame's render), run during the substeps on the second thread with
        :attr:`cpu_threads` = 2 — after the inner share when the outfit is split, whose substeps end
        before the outer share's — else on the caller after them. It is done (its error raised)
        when :meth:`step` returns.

        On the CPU with :attr:`cpu_threads` = 2 (``config.cpu_threads``; a caller whose own threads
        keep the cores busy already sets 1 between steps) two parts of the frame run on a second
        thread, with the same results bit for bit (tested):

        * the set-up: ``layer_query_second_share`` of the layer query (:meth:`_start_layer_setup`)
          beside the capsule ends and candidates, then the rest of the query here — they only read
          the frame-start positions, and each writes its own buffers or its own range of them;
        * the substeps (:meth:`_split_substeps`), where the outfit can be cut into two balanced
          shares (:meth:`_plan_shares`): the inner garments on the second thread, the outer ones
          here. Nothing of the outer garments acts on the inner ones; the first outer garment's
          layer springs read the garment just inside it from the positions the second thread
          records at each substep, as the one-thread frame's springs see them, and each outer
          substep waits for that record. Garments share no particle or constraint, and each
          thread has its own slot of the health flag.

        Every part's graph is recorded at the first step, before any of this (:meth:`_record_graphs`).
        """
        wp = self._wp
        if not self._fit_checked:
            self._check_fit(joints_start)
        if self.config.graph_capture and not self._graphs:
            self._record_graphs()
        layers = self._start_layer_setup()
        try:
            self._set_capsule_ends(joints_start, joints_end)
            self._replay("capsules")
            if layers is not None:  # this thread's share of the layer query
                self._replay("layers_first")
        finally:
            if layers is not None:  # the layer query ran on the second thread: wait for it (and see its errors)
                layers.result()
        if self._can_split and self.cpu_threads >= 2:
            self._split_substeps(beside)
            self._replay("finish")
        elif beside is not None and self.cpu_threads >= 2 and not self._wp_device.is_cuda:
            work = self._submit(beside)
            try:
                self._replay("substeps")
            finally:
                work.result()
        else:
            self._replay("substeps")
            if beside is not None:
                beside()
        self._report_health()
        if self._wp_device.is_cuda:  # consumers read positions on torch's stream: it waits for Warp's
            wp.stream_from_torch(self._torch_device).wait_stream(self._wp_device.stream)
        self.frame += 1
        return self.positions

    def _set_capsule_ends(self, joints_start, joints_end) -> None:
        """The frame's capsule ends at its start and end (torch ops on the joints) into the fixed buffers."""
        wp = self._wp
        joints_start = torch.as_tensor(joints_start)
        chained = self._last_joints is not None and joints_start.shape == self._last_joints.shape and torch.equal(joints_start.to(self._last_joints), self._last_joints)
        if chained:
            self._ends0_t.copy_(self._ends1_t)  # the usual chain: this frame starts where the last one ended
        else:
            self._ends0_t.copy_(self._capsule_ends(joints_start).reshape(-1, 3))
        self._ends1_t.copy_(self._capsule_ends(joints_end).reshape(-1, 3))
        if self._waist_count:
            anchors0, anchors1, normals0, normals1 = self._anchors_t
            if chained:
                anchors0.copy_(anchors1)
                normals0.copy_(normals1)
            else:
                for buffer, value in zip((anchors0, normals0), self._waist_anchors(joints_start)):
                    buffer.copy_(value)
            for buffer, value in zip((anchors1, normals1), self._waist_anchors(joints_end)):
                buffer.copy_(value)
        if self._wp_device.is_cuda:  # the copies ran on torch's stream; Warp's waits for them (no host sync)
            self._poll_reports()
            self._wp_device.stream.wait_stream(wp.stream_from_torch(self._torch_device))
        if self._num_joints is None:
            self._num_joints = int(joints_start.shape[0])
        if self._last_joints is None:
            self._last_joints = torch.empty((self._num_joints, 3), dtype=torch.float32, device=self._ends1_t.device)
        self._last_joints.copy_(torch.as_tensor(joints_end))

    def _graph_parts(self) -> dict:
        """Name → launch method of every part of a frame that runs as one unit (a Warp graph with
        ``config.graph_capture``): the capsule set-up, the layer query, the one-thread substeps,
        and the two-thread frame's substeps of each share and its end."""
        parts = {"capsules": self._capsule_setup, "substeps": self._frame_launches}
        if self._layer_enabled:
            springs = len(self._layer_tri)
            cut = round(self.config.layer_query_second_share * springs)
            parts["layers"] = lambda: self._query_layers(0, springs)
            parts["layers_second"] = lambda: self._query_layers(0, cut)
            parts["layers_first"] = lambda: self._query_layers(cut, springs)
        if self._can_split:
            for s in range(self.config.substeps):
                parts["inner", s] = lambda s=s: self._share_substep(self._inner, s)
                parts["outer", s] = lambda s=s: self._share_substep(self._outer, s)
            parts["finish"] = self._finish
        return parts

    def _record_graphs(self) -> None:
        """Record every part's graph (recording runs nothing), all at the first step: CPU graph
        capture is process-global, so it must not overlap launches of other threads — the
        solver's own second thread, or a caller's that later switches :attr:`cpu_threads`."""
        wp = self._wp
        for name, launches in self._parts.items():
            with wp.ScopedCapture(device=self._wp_device, force_module_load=True) as capture:
                launches()
            self._graphs[name] = capture.graph

    def _replay(self, name) -> None:
        """Run part ``name``: its recorded graph, or its launches without ``config.graph_capture``."""
        if self.config.graph_capture:
            self._wp.capture_launch(self._graphs[name])
        else:
            self._parts[name]()

    def _submit(self, work):
        """Run ``work`` on the solver's second thread; returns its future."""
        if self._second_thread is None:
            self._second_thread = ThreadPoolExecutor(1, thread_name_prefix="splatwear-sim")
        return self._second_thread.submit(work)

    def _start_layer_setup(self):
        """Start the frame's layer query (each outer particle's nearest inner triangle at the
        frame-start positions), the inner garments' BVHs refit to them first (Mesh.refit is not
        captured in a graph): with two threads (see :meth:`step`) ``layer_query_second_share`` of
        it on the second thread, returning its future (the caller runs the rest, "layers_first",
        after the capsule set-up); else all of it at once, returning None."""
        if not self._layer_enabled:
            return None
        for mesh in self._meshes:
            mesh.refit()
        if self.cpu_threads >= 2 and not self._wp_device.is_cuda:
            return self._submit(lambda: self._replay("layers_second"))
        self._replay("layers")
        return None

    def _split_substeps(self, beside=None) -> None:
        """The substeps as two shares (see :meth:`step`): the inner one on the second thread, the
        outer one here, each of its substeps once the inner share has recorded it; then ``beside``
        on the second thread (its queue runs in order)."""
        recorded = threading.Semaphore(0) if self._layer_enabled else None
        inner = self._submit(lambda: self._run_share(self._inner, "inner", recorded=recorded))
        extra = self._submit(beside) if beside is not None else None
        try:
            self._run_share(self._outer, "outer", needs=recorded)
        finally:
            inner.result()
            if extra is not None:
                extra.result()

    def _frame_launches(self) -> None:
        """Every launch of a one-thread frame after its set-up: the substeps, then :meth:`_finish`."""
        self._substeps()
        self._finish()

    def _finish(self) -> None:
        """The end of a frame: the health rule and the gather into :attr:`positions`."""
        self._apply_health()
        self._publish()

    def _publish(self) -> None:
        """Refresh :attr:`positions` from the internal state."""
        wp, K = self._wp, self._kernels
        wp.launch(K.gather_positions, dim=self.num_particles, inputs=[self._x, self._to_internal], outputs=[self._out], device=self._wp_device)

    # ------------------------------------------------------------------ per frame
    def _capsule_setup(self) -> None:
        """The frame's capsule axes at every substep boundary and each particle's candidate capsules."""
        wp, K = self._wp, self._kernels
        cfg = self.config
        wp.launch(K.interpolate_capsule_axes, dim=self._axes_sub.shape, inputs=[self._ends0, self._ends1], outputs=[self._axes_sub], device=self._wp_device)
        wp.launch(K.capsule_bounds, dim=len(self._rad_a), inputs=[self._ends0, self._ends1, self._rad_a, self._rad_b],
                  outputs=[self._ends_mid, self._slack, self._bounds], device=self._wp_device)
        margin = cfg.capsule_margin + cfg.collision_thickness
        wp.launch(K.block_capsule_candidates, dim=len(self._block_count), inputs=[self._x, self._block_order, self._block_size, self._ends_mid, self._slack, self._bounds, self._rad_a, self._rad_b, margin, self._v, self._travel_dt],
                  outputs=[self._block_capsules, self._block_count], device=self._wp_device)
        wp.launch(
            K.find_capsule_candidates,
            dim=self.num_particles,
            inputs=[self._x, self._ends_mid, self._slack, self._rad_a, self._rad_b, margin, self._v, self._travel_dt,
                    self._block_order, self._block_size, self._block_capsules, self._block_count, self._kmax],
            outputs=[self._cand, self._cand_dist, self._cand_count],
            device=self._wp_device,
        )

    def _query_layers(self, start: int, stop: int) -> None:
        """Layer springs [start, stop): each one's nearest inner triangle (the inner meshes refit beforehand)."""
        if stop <= start:
            return
        wp, K = self._wp, self._kernels
        wp.launch(
            K.query_layer_triangles,
            dim=stop - start,
            inputs=[self._x, self._layer_particles, self._layer_slot, self._layer_spared, self._mesh_ids, self._inner_tris, self._inner_tri_offset,
                    self.config.layer_search_radius, start],
            outputs=[self._layer_tri, self._layer_bary],
            device=self._wp_device,
        )

    def _plan_shares(self) -> None:
        """The whole outfit as one share, and the two shares of the two-thread frame: garments
        0…k−1 (``_inner``) and k…G−1 (``_outer``), the cut k the one that balances their
        particles best. Garment k's layer springs read their inner garments (k − 1, or one below
        it where k − 1 does not reach) from the record the inner share writes at every substep.
        No split (``_can_split`` False) where the larger share would hold more than
        ``config.split_balance`` of the particles (a thread then mostly waits for the other, and
        the split costs more than it saves), nor where a spring of a garment past k reads a
        garment before k (it would read the other thread's garments while they move)."""
        wp, dev = self._wp, self._wp_device
        P, G = self.num_particles, len(self.garment_slices)
        springs = len(self._layer_tri) if self._layer_enabled else 0
        self._whole = _Share((0, P), (0, self.num_constraints), (0, springs), waist=(0, self._waist_count))
        self._can_split = False
        if G < 2 or not self._fused_colours or self.config.iterations != 1 or dev.is_cuda:
            return
        starts = [g.start for g in self.garment_slices]
        cut = min(range(1, G), key=lambda k: max(starts[k], P - starts[k]))
        if max(starts[cut], P - starts[cut]) > self.config.split_balance * P:
            return
        split, first_outer = starts[cut], starts[1]  # layer spring j is particle first_outer + j
        c_cut = self._garment_constraints[cut][0]
        s_cut = split - first_outer if springs else 0  # springs of garments 1…k−1 | k…G−1
        s_rec = self.garment_slices[cut].stop - first_outer if springs else 0  # garment k's springs end here
        if springs and (self._layer_slots[s_rec:] < cut).any():
            return  # a spring of a garment past k reads the inner share (a top over a bottom over a top): one thread
        self._can_split, self._cut = True, cut
        w_cut = int(np.searchsorted(self.model.waist_particles, split))
        self._inner = _Share((0, split), (0, c_cut), (0, s_cut), waist=(0, w_cut))
        self._outer = _Share((split, P), (c_cut, self.num_constraints), (s_rec, springs), recorded_springs=(s_cut, s_rec), waist=(w_cut, self._waist_count))
        if not self._layer_enabled:
            return
        # Per substep s, the inner garments garment k's springs read (k − 1, and any below it that k
        # lies on directly), now and at the substep's start, as the one-thread frame's springs see them;
        # rows indexed like the particles.
        self._record_range = (starts[int(self._layer_slots[s_cut:s_rec].min())], split)
        self._record_x = wp.zeros((self.config.substeps, split), dtype=wp.vec3, device=dev)
        self._record_x_prev = wp.zeros((self.config.substeps, split), dtype=wp.vec3, device=dev)

    def _substeps(self) -> None:
        """The launches of one frame on one thread: predict once, then per substep distance (one
        launch per colour, or one over all colours), layer springs, and capsules fused with the next
        prediction."""
        wp, K = self._wp, self._kernels
        cfg, dev = self.config, self._wp_device
        ranges = [(0, self.num_constraints)] if self._fused_colours else self.colour_ranges
        self._launch_predict(self._whole)
        for s in range(cfg.substeps):
            for it in range(cfg.iterations):
                first = 1 if it == 0 else 0
                for start, stop in ranges:
                    if cfg.iterations == 1:  # one sweep never reads λ back
                        wp.launch(K.solve_distance_sweep, dim=stop - start, inputs=[self._x, self._constraints, start], device=dev)
                    else:
                        wp.launch(K.solve_distance, dim=stop - start, inputs=[self._x, self._constraints, self._lam, first, start], device=dev)
                self._launch_waist(self._whole, s, first)
                if self._layer_enabled:
                    self._launch_springs(self._whole.springs, self._x, self._x_prev, first)
            self._launch_collide(self._whole, s, self._bad)

    def _share_substep(self, share: _Share, s: int) -> None:
        """Substep ``s`` of one share of the two-thread frame (the inner garments, or the outer ones).

        The inner share, after its constraints and springs, records garment k − 1's positions;
        the outer share's first garment's springs read that record of substep ``s``, then its
        other garments' springs read the live positions, in the one-thread frame's order (see
        :meth:`step`)."""
        wp = self._wp
        inner = share is self._inner
        if s == 0:
            self._launch_predict(share)
        self._launch_sweep(share)
        self._launch_waist(share, s, 1)
        if share.recorded_springs[1] > share.recorded_springs[0]:
            self._launch_springs(share.recorded_springs, self._record_x[s], self._record_x_prev[s], 1)
        if share.springs[1] > share.springs[0]:
            self._launch_springs(share.springs, self._x, self._x_prev, 1)
        if self._layer_enabled and inner:
            start, stop = self._record_range
            wp.copy(self._record_x[s], self._x, dest_offset=start, src_offset=start, count=stop - start)
            wp.copy(self._record_x_prev[s], self._x_prev, dest_offset=start, src_offset=start, count=stop - start)
        self._launch_collide(share, s, self._bad if inner else self._bad_outer)

    def _run_share(self, share: _Share, name: str, recorded=None, needs=None) -> None:
        """All substeps of ``share`` (graphs ``(name, s)``). ``recorded`` is released once per
        substep done (all of them if one fails, so that no waiter hangs); ``needs`` is acquired
        before each substep."""
        done = 0
        try:
            for s in range(self.config.substeps):
                if needs is not None:
                    needs.acquire()
                self._replay((name, s))
                if recorded is not None:
                    recorded.release()
                done += 1
        finally:
            if recorded is not None and done < self.config.substeps:
                recorded.release(self.config.substeps - done)

    def _launch_predict(self, share: _Share) -> None:
        """The frame's first prediction of the share's particles."""
        wp, cfg = self._wp, self.config
        start, stop = share.particles
        wp.launch(self._kernels.predict, dim=stop - start,
                  inputs=[self._x, self._x_prev, self._v, self._inv_mass, self._damp, wp.vec3(0.0, cfg.gravity, 0.0), self._h, start], device=self._wp_device)

    def _launch_sweep(self, share: _Share) -> None:
        """One λ-free sweep over the share's constraints (fused launches: their order is the colours')."""
        start, stop = share.constraints
        self._wp.launch(self._kernels.solve_distance_sweep, dim=stop - start, inputs=[self._x, self._constraints, start], device=self._wp_device)

    def _launch_waist(self, share: _Share, s: int, first_iteration: int) -> None:
        """Substep ``s``'s waist attachment of the share's waistband particles (anchors at its end)."""
        start, stop = share.waist
        if stop <= start:
            return
        cfg = self.config
        self._wp.launch(self._kernels.solve_waist, dim=stop - start,
                        inputs=[self._x, self._inv_mass, self._waist_particles, *self._anchors, (s + 1) / cfg.substeps, cfg.waist_slip, cfg.waist_gap,
                                cfg.waist_compliance / (self._h * self._h), self._waist_lam, first_iteration, start], device=self._wp_device)

    def _launch_springs(self, springs_range: tuple[int, int], inner_x, inner_x_prev, first_iteration: int) -> None:
        """Layer springs [start, stop), their triangles read from ``inner_x`` and ``inner_x_prev``."""
        wp, K, cfg = self._wp, self._kernels, self.config
        start, stop = springs_range
        springs = [self._x, self._x_prev, inner_x, inner_x_prev, self._inv_mass, self._layer_particles, self._layer_tri, self._layer_bary,
                   self._contact, self._mu_s, self._mu_k, cfg.layer_thickness, cfg.max_depenetration, cfg.layer_compliance / (self._h * self._h)]
        if cfg.iterations == 1:  # λ starts at 0 and is never read back
            wp.launch(K.solve_layer_sweep, dim=stop - start, inputs=[*springs, start], device=self._wp_device)
        else:
            wp.launch(K.solve_layer, dim=stop - start, inputs=[*springs, self._layer_lam, first_iteration, start], device=self._wp_device)

    def _launch_collide(self, share: _Share, s: int, bad) -> None:
        """Substep ``s``'s capsule pass of the share's particles; ``bad``: the health-flag slot it may raise."""
        wp, cfg = self._wp, self.config
        start, stop = share.particles
        wp.launch(
            self._kernels.collide_capsules,
            dim=stop - start,
            inputs=[self._x, self._x_prev, self._v, self._inv_mass, self._damp, self._axes_sub[s], self._axes_sub[s + 1], self._rad_a,
                    self._rad_b, self._cand, self._kmax, self._cand_count, self._mu_s, self._mu_k, cfg.collision_thickness, cfg.max_depenetration,
                    self._h, cfg.max_speed * cfg.dt, wp.vec3(0.0, cfg.gravity, 0.0), 1 if s + 1 < cfg.substeps else 0, self._x_good,
                    self._contact, bad, start],
            device=self._wp_device,
        )

    @property
    def thread_shares(self) -> tuple[list[str], list[str]] | None:
        """The garment names of the two-thread frame's shares (inner, outer), or None where the
        substeps run on one thread (one garment, an unbalanced outfit, CUDA; see ``split_balance``)."""
        if not self._can_split:
            return None
        return list(self.names[: self._cut]), list(self.names[self._cut :])

    @property
    def last_joints(self) -> torch.Tensor | None:
        """The joints (B,3) the last :meth:`step` ended at (its capsules: the diagnostics' body), or None before any."""
        return self._last_joints

    @property
    def rollbacks(self) -> int:
        """Frames rolled back so far (on CUDA this waits for the last frames' reports)."""
        self._poll_reports(wait=True)
        return self._rollbacks

    def _apply_health(self) -> None:
        """Health check of the frame just simulated, on the device (:func:`apply_health`).

        A non-finite position (flag 2) restores the last good positions. A runaway speed (flag 1)
        does too — unless the previous frame was rolled back already: restoring again would
        freeze the cloth while the body moves on (every later frame starting from the same stale
        state), so a second runaway in a row keeps the new, finite positions instead. Either way
        velocities are zeroed. The host learns of it from a 2-int report: at once on the CPU; on
        CUDA from an asynchronous copy read at a later step (no sync in the frame loop), when it
        counts :attr:`rollbacks` and emits a warning.
        """
        wp, K = self._wp, self._kernels
        dev = self._wp_device
        wp.launch(K.apply_health, dim=self.num_particles, inputs=[self._bad, self._rolled_back_flag, self._x, self._x_good, self._v], device=dev)
        wp.launch(K.close_health, dim=1, inputs=[self._bad, self._rolled_back_flag, self._report], device=dev)

    def _report_health(self) -> None:
        """The host's side of :meth:`_apply_health`: read the frame's report (CPU) or queue its copy (CUDA)."""
        wp = self._wp
        dev = self._wp_device
        if not dev.is_cuda:
            self._record_report(self.frame, self._report.numpy())
            return
        if len(self._pending_reports) == len(self._report_host):
            self._poll_reports(wait=True)  # the ring is full: the oldest copy is long done by now
        slot = self._report_slot
        self._report_slot = (slot + 1) % len(self._report_host)
        wp.copy(self._report_host[slot], self._report)
        self._pending_reports.append((self.frame, slot, dev.stream.record_event()))

    def _poll_reports(self, wait: bool = False) -> None:
        """CUDA: read the health reports whose copies are done (all of them with ``wait``)."""
        wp = self._wp
        while self._pending_reports:
            frame, slot, event = self._pending_reports[0]
            if not wait and not event.is_complete:
                return
            wp.synchronize_event(event)
            self._pending_reports.pop(0)
            self._record_report(frame, self._report_host.numpy()[slot])

    def _record_report(self, frame: int, report) -> None:
        flag, restored = int(report[0]), int(report[1])
        if flag == 0:
            return
        self._rollbacks += 1
        cause = "non-finite positions" if flag >= 2 else f"speed above {self.config.max_speed} m/s"
        action = "rolled back to the last good frame" if restored else "kept the new positions (second runaway in a row)"
        message = f"cloth frame {frame}: {cause}; {action}, velocities zeroed ({self._rollbacks} rollback(s) so far)"
        if self._rollbacks == 1:  # one line, not one a frame: later ones are counted in rollbacks
            log.warning("%s; later ones are counted (ClothSolver.rollbacks) and logged at debug level", message)
        else:
            log.debug(message)
        # One text per cause and action, so Python's default filter shows each once per call site.
        warnings.warn(f"cloth {cause}: {action}, velocities zeroed", SimulationWarning, stacklevel=4)

    # ------------------------------------------------------------------ diagnostics (not for the hot path)
    def stretch(self) -> float:
        """Mean edge strain |L/L₀ − 1| over every garment's stretch edges, at the current positions."""
        x = self._x.numpy().astype(np.float64)
        strains = [np.abs(np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1) / r - 1.0) for e, r in zip(self.model.stretch_pairs, self.model.stretch_rest)]
        return float(np.concatenate(strains).mean())

    def capsule_depths(self, joints) -> np.ndarray:
        """Signed distance (P,) m of each particle to the nearest capsule surface at ``joints`` (B,3); < 0 inside."""
        wp, K = self._wp, self._kernels
        ends = self._capsule_ends(joints).detach().cpu().numpy().reshape(-1, 3)
        e = wp.array(ends.astype(np.float32), dtype=wp.vec3, device=self._wp_device)
        wp.launch(K.capsule_depths, dim=self.num_particles, inputs=[self._x, e, self._rad_a, self._rad_b],
                  outputs=[self._depth], device=self._wp_device)
        return self._depth.numpy()[self._to_internal_np]

    def waist_slip(self) -> tuple[np.ndarray, np.ndarray]:
        """How far each waistband particle (``model.waist_particles`` order) is from its anchor,
        the point of the body surface it is tied to, at the end of the last step (0 at rest):
        (along (W,) m, the slip along the surface; out (W,) m, off the surface, < 0 pressed in)."""
        if not self._waist_count:
            return np.zeros(0), np.zeros(0)
        if self.frame:
            anchors, normals = self._anchors[1].numpy(), self._anchors[3].numpy()
            normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
        else:
            anchors, normals = self.model.rest[self.model.waist_particles], np.zeros((self._waist_count, 3))
        d = self._x.numpy()[self.model.waist_particles] - anchors
        out = np.einsum("wj,wj->w", d, normals)
        return np.linalg.norm(d - normals * out[:, None], axis=1), out

    def speeds(self) -> np.ndarray:
        """Particle speeds (P,) m/s at the end of the last substep, garments' vertex order."""
        v = self._v.numpy()[self._to_internal_np]
        return np.linalg.norm(v, axis=1)

    def tunnel_fraction(self, joints) -> float:
        """Fraction of particles inside a capsule itself, i.e. deeper than the collision thickness."""
        return float(np.mean(self.capsule_depths(joints) < 0.0))

    def layer_signed_distances(self) -> np.ndarray:
        """Signed distance (P − V₀,) m of every outer-garment particle (vertex order) to the garment just inside it.

        Sign from the inner garment's angle-weighted pseudo-normal (< 0: inside it);
        ``layer_search_radius`` + 1 where no inner triangle lies within ``layer_search_radius``.
        """
        wp, K = self._wp, self._kernels
        if len(self._meshes) == 0:
            return np.zeros(0)
        for mesh in self._meshes:
            mesh.refit()
        wp.launch(K.layer_signed_distances, dim=len(self._layer_dist),
                  inputs=[self._x, self._layer_particles, self._layer_slot, self._mesh_ids, self.config.layer_search_radius],
                  outputs=[self._layer_dist], device=self._wp_device)
        first = self.garment_slices[1].start
        return self._layer_dist.numpy()[self._to_internal_np[first:] - first]

    def layer_penetration_fraction(self) -> float:
        """Fraction of outer-garment particles inside the garment just inside them (0 for one garment)."""
        d = self.layer_signed_distances()
        return float(np.mean(d < 0.0)) if len(d) else 0.0

