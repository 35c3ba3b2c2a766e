"""Warp kernels of the XPBD cloth solver (:class:`splatwear.sim.ClothSolver` launches them).

Every kernel has a plain numpy twin in :mod:`splatwear.sim.reference`, compared in
``tests/sim/test_sim_kernels.py``. Units: metres, seconds, kilograms; ``h`` is the substep length.

One substep is three launches (``predict`` runs once per frame; later substeps' predictions
are fused into the previous substep's ``collide_capsules``)::

    predict            x_prev ← x;  v ← (v + g h)·damp;  x ← x + v h
    solve_distance     XPBD distance constraints (stretch edges and bending pairs), colour order
    solve_waist        waist attachment: each waistband particle back within its slip allowance of an
                       anchor moving with the waist capsules (garments held by the waist only)
    solve_layer        one-sided layer springs: outer particle ≥ thickness outside its inner triangle
                       (solve_layer_sweep: the same without λ, for one iteration per substep)
    collide_capsules   capsule push-out + static/kinetic friction, then v ← (x − x_prev)/h, NaN
                       check, and the next substep's predict

Per frame, ``interpolate_capsule_axes`` places the capsules at every substep boundary,
``capsule_bounds``, ``block_capsule_candidates`` and ``find_capsule_candidates`` pick the few
capsules near each particle and ``query_layer_triangles`` the nearest inner-garment triangle
of each outer particle.
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})  # the solver never differentiates: no adjoint code (halves the CPU compile)

__all__ = [
    "predict",
    "DistanceConstraint",
    "solve_distance",
    "solve_distance_sweep",
    "solve_waist",
    "solve_layer",
    "solve_layer_sweep",
    "collide_capsules",
    "CapsuleAxis",
    "interpolate_capsule_axes",
    "capsule_bounds",
    "block_capsule_candidates",
    "find_capsule_candidates",
    "query_layer_triangles",
    "capsule_depths",
    "layer_signed_distances",
    "gather_positions",
    "apply_health",
    "close_health",
]


@wp.func
def unwrapped(i: int) -> int:
    """Index i ≥ 0 as it is, with the sign bit cleared: the CPU compiler then knows i ≥ 0 and
    drops the negative-index wrap Warp generates for every array access (~10 % of a
    distance sweep). Only for indices that are never negative (particle and constraint ids)."""
    return i & 0x7FFFFFFF


@wp.func
def segment_param(p: wp.vec3, a: wp.vec3, b: wp.vec3) -> float:
    """t ∈ [0, 1] of the point of segment ab closest to p."""
    ab = b - a
    den = wp.dot(ab, ab)
    t = float(0.0)
    if den > 1.0e-12:
        t = wp.clamp(wp.dot(p - a, ab) / den, 0.0, 1.0)
    return t


@wp.struct
class CapsuleAxis:
    """A capsule's axis at one substep boundary: end a (m), ``ab`` = b − a and ``den`` = |ab|²,
    computed once per frame (:func:`interpolate_capsule_axes`) instead of per particle and substep."""

    a: wp.vec3
    ab: wp.vec3
    den: float


@wp.func
def axis_param(p: wp.vec3, axis: CapsuleAxis) -> float:
    """:func:`segment_param` of p on ``axis`` (the same arithmetic, from the stored ab and |ab|²)."""
    t = float(0.0)
    if axis.den > 1.0e-12:
        t = wp.clamp(wp.dot(p - axis.a, axis.ab) / axis.den, 0.0, 1.0)
    return t


@wp.func
def friction(p: wp.vec3, rel: wp.vec3, n: wp.vec3, push: float, mu_static: float, mu_kinetic: float) -> wp.vec3:
    """Coulomb friction of a contact that moved p by ``push`` (m) along the normal n: the
    tangential part of ``rel`` (p's motion over the substep relative to the surface) is
    cancelled when shorter than μ_s·push, else shortened by μ_k·push. Returns the new p."""
    tang = rel - n * wp.dot(rel, n)
    tl = wp.length(tang)
    if tl < mu_static * push:
        return p - tang
    if tl > 0.0:
        return p - tang * wp.min(mu_kinetic * push / tl, 1.0)
    return p


@wp.func
def capsule_surface_distance(p: wp.vec3, a: wp.vec3, b: wp.vec3, ra: float, rb: float) -> float:
    """Signed distance of p to the tapered capsule (a, ra)–(b, rb): |p − axis point| − r(t)."""
    t = segment_param(p, a, b)
    q = a + (b - a) * t
    return wp.length(p - q) - (ra + (rb - ra) * t)


@wp.kernel
def predict(
    x: wp.array(dtype=wp.vec3),
    x_prev: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    damp: wp.array(dtype=float),
    gravity: wp.vec3,
    h: float,
    offset: int,
):
    """Explicit prediction of particle ``offset`` + tid; ``damp`` is the per-substep velocity
    factor of the particle's garment."""
    i = unwrapped(wp.tid() + offset)
    p = x[i]
    x_prev[i] = p
    if inv_mass[i] > 0.0:
        vel = (v[i] + gravity * h) * damp[i]
        x[i] = p + vel * h


@wp.struct
class DistanceConstraint:
    """One XPBD distance constraint with its per-frame constants folded in (32 bytes, one read):
    particles ``i``, ``j``, rest length (m), α̃ = α/h², ``inv_wsum`` = 1/(w_i + w_j + α̃) (0 when
    that sum is ≤ 0: the constraint is inert) and the inverse masses w_i, w_j."""

    i: wp.int32
    j: wp.int32
    rest: float
    alpha_tilde: float
    inv_wsum: float
    wi: float
    wj: float
    pad: float


@wp.func
def apply_distance(x: wp.array(dtype=wp.vec3), k: DistanceConstraint, d: wp.vec3, length: float, dlam: float):
    """Move constraint k's particles by Δλ along d = x_i − x_j: x_i += w_i Δλ d/|d|, x_j −= w_j Δλ d/|d|."""
    step = dlam / length
    i = unwrapped(k.i)
    j = unwrapped(k.j)
    x[i] = x[i] + d * (k.wi * step)
    x[j] = x[j] - d * (k.wj * step)


@wp.kernel
def solve_distance(
    x: wp.array(dtype=wp.vec3),
    constraints: wp.array(dtype=DistanceConstraint),
    lam: wp.array(dtype=float),
    first_iteration: int,
    offset: int,
):
    """XPBD distance constraint C = |x_i − x_j| − L (Macklin et al. 2016), with λ (iterations > 1).

    Δλ = (−C − α̃ λ) / (w_i + w_j + α̃),  x_i += w_i Δλ n,  x_j −= w_j Δλ n,  α̃ = α / h²
    (n = d/|d|, applied as d·(Δλ/|d|): one division). λ accumulates over the iterations of one
    substep (``first_iteration`` = 1 starts it at 0). One iteration per substep never reads λ
    back: :func:`solve_distance_sweep` is that case without λ.
    Constraint ``offset + tid``: launched once per colour (CUDA) or once over all colours in
    colour order (CPU, where a launch is a serial loop) — both give the same result because
    the constraints of one colour share no particle.
    """
    c = unwrapped(wp.tid() + offset)
    k = constraints[c]
    d = x[unwrapped(k.i)] - x[unwrapped(k.j)]
    length = wp.length(d)
    if length < 1.0e-9:
        return
    lam0 = float(0.0)
    if first_iteration == 0:
        lam0 = lam[c]
    dlam = (-(length - k.rest) - k.alpha_tilde * lam0) * k.inv_wsum
    lam[c] = lam0 + dlam
    apply_distance(x, k, d, length, dlam)


@wp.kernel
def solve_distance_sweep(x: wp.array(dtype=wp.vec3), constraints: wp.array(dtype=DistanceConstraint), offset: int):
    """:func:`solve_distance` for one iteration per substep (the default): λ starts at 0 and is
    never read back, so Δλ = −C / (w_i + w_j + α̃) — the same value bit for bit (−C − α̃·0 = −C)
    without the λ array or its branches (~5 % of a sweep on the CPU)."""
    k = constraints[unwrapped(wp.tid() + offset)]
    d = x[unwrapped(k.i)] - x[unwrapped(k.j)]
    length = wp.length(d)
    if length < 1.0e-9:
        return
    apply_distance(x, k, d, length, -(length - k.rest) * k.inv_wsum)


@wp.kernel
def solve_waist(
    x: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    particles: wp.array(dtype=int),
    anchors0: wp.array(dtype=wp.vec3),
    anchors1: wp.array(dtype=wp.vec3),
    normals0: wp.array(dtype=wp.vec3),
    normals1: wp.array(dtype=wp.vec3),
    f: float,
    slip: float,
    gap: float,
    alpha_tilde: float,
    lam: wp.array(dtype=float),
    first_iteration: int,
    offset: int,
):
    """Waist attachment of waistband particle i = ``particles[k]``, k = ``offset`` + tid.

    Its anchor A and the body's outward normal n there move from the frame's start (``anchors0``,
    ``normals0``) to its end (``anchors1``, ``normals1``): A = (1 − f) A₀ + f A₁, n the normalised
    blend, f = (s + 1)/S at substep s. With d = x − A split into d_n = d·n and d_t = d − d_n n,
    the allowed point is T = A + min(d_n, gap) n + d_t min(1, slip/|d_t|): the band slides up to
    ``slip`` along the surface and lifts up to ``gap`` off it for free (inward, the capsules stop
    it). C = |x − T| ≥ 0 is an XPBD distance constraint to the kinematic T:
    Δλ = (−C − α̃ λ)/(w + α̃), x += w Δλ (x − T)/C. λ accumulates over a substep's iterations
    (``first_iteration`` = 1 starts it at 0). Particles are independent: order does not matter."""
    k = unwrapped(wp.tid() + offset)
    i = unwrapped(particles[k])
    w = inv_mass[i]
    if w <= 0.0:
        return
    anchor = anchors0[k] * (1.0 - f) + anchors1[k] * f
    n = wp.normalize(normals0[k] * (1.0 - f) + normals1[k] * f)
    p = x[i]
    d = p - anchor
    dn = wp.dot(d, n)
    dt = d - n * dn
    tl = wp.length(dt)
    scale = float(1.0)
    if tl > slip:
        scale = slip / tl
    r = d - n * wp.min(dn, gap) - dt * scale
    c = wp.length(r)
    lam0 = float(0.0)
    if first_iteration == 0:
        lam0 = lam[k]
    if c < 1.0e-9:
        return
    dlam = (-c - alpha_tilde * lam0) / (w + alpha_tilde)
    lam[k] = lam0 + dlam
    x[i] = p + r * (w * dlam / c)


@wp.func
def layer_spring(
    k: int,
    x: wp.array(dtype=wp.vec3),
    x_prev: wp.array(dtype=wp.vec3),
    inner_x: wp.array(dtype=wp.vec3),
    inner_x_prev: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    particles: wp.array(dtype=int),
    tri: wp.array(dtype=wp.vec3i),
    bary: wp.array(dtype=wp.vec2),
    contact: wp.array(dtype=int),
    mu_static: wp.array(dtype=float),
    mu_kinetic: wp.array(dtype=float),
    thickness: float,
    max_depenetration: float,
    alpha_tilde: float,
    lam0: float,
) -> float:
    """One-sided layer spring of outer particle k against its inner triangle (a, b, c).

    q = u a + v b + (1 − u − v) c (barycentrics from the frame's nearest-triangle query),
    n = normalize((b − a) × (c − a)) (outward winding), C = (x − q)·n − thickness ≥ 0.
    Penetration that existed at the substep's start (the same C at x_prev) is removed at most
    ``max_depenetration`` per substep, as for capsules: C ≥ −max(pen_prev − max_depenetration, 0).
    A particle that a capsule pushed in the previous substep (``contact``) gets no layer spring:
    where layers are pinched between body capsules (an armpit) the body wins, instead of the two
    projections ratcheting the cloth sideways.
    Only the outer particle moves (the inner garment acts as kinematic here), so particles are
    independent and the launch order does not matter. λ is clamped to pushes (λ ≥ 0).
    The residual is ≥ 0, so a particle already ``thickness`` outside (with λ = 0) is done before
    the substep-start terms are read: the same result, for most particles at less cost.
    The triangle's vertices are read from ``inner_x`` (now) and ``inner_x_prev`` (the substep's
    start), indexed like ``x``: ``x`` and ``x_prev`` themselves, or the inner garment's positions
    of this substep recorded by another thread (the solver's two-thread frame).
    Friction (:func:`friction`): the tangential motion of x relative to q over the substep is
    cancelled when below μ_s·Δn and otherwise reduced by μ_k·Δn, Δn the normal correction.
    Spring k with λ accumulated so far ``lam0``: moves its particle's x and returns the new λ,
    or −1 when the spring is inactive (no triangle, capsule contact, pinned, degenerate
    triangle: λ is left as it is).
    """
    t = tri[k]
    if t[0] < 0:
        return -1.0
    i = unwrapped(particles[k])
    if contact[i] != 0:
        return -1.0
    w = inv_mass[i]
    if w <= 0.0:
        return -1.0
    ta = unwrapped(t[0])
    tb = unwrapped(t[1])
    tc = unwrapped(t[2])
    uv = bary[k]
    u = uv[0]
    vb = uv[1]
    xa = inner_x[ta]
    xb = inner_x[tb]
    xc = inner_x[tc]
    q = xa * u + xb * vb + xc * (1.0 - u - vb)
    nn = wp.cross(xb - xa, xc - xa)
    nl = wp.length(nn)
    if nl < 1.0e-12:
        return -1.0
    n = nn / nl
    p = x[i]
    gap = wp.dot(p - q, n) - thickness
    if gap >= 0.0 and lam0 == 0.0:
        # C = gap + (a residual ≥ 0) ≥ 0 and no push accumulated: λ stays 0, nothing moves —
        # the usual case, decided without the substep-start terms below (~40 % of the launch)
        return 0.0
    pa = inner_x_prev[ta]
    pb = inner_x_prev[tb]
    pc = inner_x_prev[tc]
    q_prev = pa * u + pb * vb + pc * (1.0 - u - vb)
    pen_prev = float(0.0)
    nn_prev = wp.cross(pb - pa, pc - pa)
    npl = wp.length(nn_prev)
    if npl > 1.0e-12:
        pen_prev = wp.max(thickness - wp.dot(x_prev[i] - q_prev, nn_prev / npl), 0.0)
    c_val = gap + wp.max(pen_prev - max_depenetration, 0.0)
    dlam = (-c_val - alpha_tilde * lam0) / (w + alpha_tilde)
    lam_new = wp.max(lam0 + dlam, 0.0)
    dlam = lam_new - lam0
    if dlam <= 0.0:
        return lam_new
    push = w * dlam
    p = p + n * push
    x[i] = friction(p, (p - x_prev[i]) - (q - q_prev), n, push, mu_static[i], mu_kinetic[i])
    return lam_new


@wp.kernel
def solve_layer(
    x: wp.array(dtype=wp.vec3),
    x_prev: wp.array(dtype=wp.vec3),
    inner_x: wp.array(dtype=wp.vec3),
    inner_x_prev: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    particles: wp.array(dtype=int),
    tri: wp.array(dtype=wp.vec3i),
    bary: wp.array(dtype=wp.vec2),
    contact: wp.array(dtype=int),
    mu_static: wp.array(dtype=float),
    mu_kinetic: wp.array(dtype=float),
    thickness: float,
    max_depenetration: float,
    alpha_tilde: float,
    lam: wp.array(dtype=float),
    first_iteration: int,
    offset: int,
):
    """:func:`layer_spring` of outer particle k = ``offset`` + tid, λ accumulated in ``lam`` over
    the iterations of a substep (``first_iteration`` = 1 starts it at 0)."""
    k = unwrapped(wp.tid() + offset)
    lam0 = float(0.0)
    if first_iteration == 0:
        lam0 = lam[k]
    lam_new = layer_spring(k, x, x_prev, inner_x, inner_x_prev, inv_mass, particles, tri, bary, contact, mu_static, mu_kinetic, thickness, max_depenetration, alpha_tilde, lam0)
    if lam_new != -1.0:  # −1: inactive, λ left as it is
        lam[k] = lam_new


@wp.kernel
def solve_layer_sweep(
    x: wp.array(dtype=wp.vec3),
    x_prev: wp.array(dtype=wp.vec3),
    inner_x: wp.array(dtype=wp.vec3),
    inner_x_prev: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    particles: wp.array(dtype=int),
    tri: wp.array(dtype=wp.vec3i),
    bary: wp.array(dtype=wp.vec2),
    contact: wp.array(dtype=int),
    mu_static: wp.array(dtype=float),
    mu_kinetic: wp.array(dtype=float),
    thickness: float,
    max_depenetration: float,
    alpha_tilde: float,
    offset: int,
):
    """:func:`solve_layer` for one iteration per substep (the default): λ starts at 0 and is
    never read back, so no λ array (the same positions bit for bit)."""
    layer_spring(unwrapped(wp.tid() + offset), x, x_prev, inner_x, inner_x_prev, inv_mass, particles, tri, bary, contact, mu_static, mu_kinetic, thickness, max_depenetration, alpha_tilde, 0.0)


@wp.kernel
def collide_capsules(
    x: wp.array(dtype=wp.vec3),
    x_prev: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    inv_mass: wp.array(dtype=float),
    damp: wp.array(dtype=float),
    axes_prev: wp.array(dtype=CapsuleAxis),
    axes_now: wp.array(dtype=CapsuleAxis),
    radius_a: wp.array(dtype=float),
    radius_b: wp.array(dtype=float),
    candidates: wp.array(dtype=int),
    max_candidates: int,
    candidate_count: wp.array(dtype=int),
    mu_static: wp.array(dtype=float),
    mu_kinetic: wp.array(dtype=float),
    thickness: float,
    max_depenetration: float,
    h: float,
    max_travel: float,
    gravity: wp.vec3,
    predict_next: int,
    x_good: wp.array(dtype=wp.vec3),
    contact: wp.array(dtype=int),
    bad: wp.array(dtype=int),
    offset: int,
):
    """Capsule collisions with friction, the velocity update, the health check and (when
    ``predict_next`` = 1) the next substep's :func:`predict` of particle i = ``offset`` + tid,
    fused into one pass.

    Capsule c's axis is ``axes_now[c]`` at the substep's end and ``axes_prev[c]`` at its start
    (rows of :func:`interpolate_capsule_axes`). For each candidate
    capsule (``candidates[i K + k]``, k < ``candidate_count[i]``, K = ``max_candidates``:
    the flat rows of :func:`find_capsule_candidates`), with axis point q(t) and radius r(t): pen = r + thickness − |x − q|.
    If pen > 0 the particle moves out along the shortest way n = (x − q)/|x − q| — unless it
    crossed the capsule's axis during the substep (x − q and x_prev − q_prev point to opposite
    sides), when it leaves on the side it came from (n = that side's direction perpendicular
    to the axis, push to the plane at distance r + thickness), so cloth pinched between
    capsules is not shoved through a limb. Depth that
    already existed at the substep's start (x_prev against the previous capsule, pen_prev) is
    removed at most ``max_depenetration`` per substep, so particles starting inside a capsule
    leave it at ≤ max_depenetration / h instead of exploding (and a push fighting the cloth's
    own constraints settles into an equilibrium rather than pumping velocity).
    Friction against the capsule's axis motion as in :func:`solve_layer`.
    ``contact[i]`` = 1 when any capsule pushed the particle in this substep, else 0.
    Then v = (x − x_prev)/h, stored in ``v`` only at the frame's last substep (``predict_next``
    = 0; the earlier substeps' predictions use it directly). There a non-finite
    position sets ``bad[0]`` to 2 (a NaN from any substep is still there: every update of a NaN
    particle, and of its constraint partners, stays NaN) and a particle farther than
    ``max_travel`` (= max_speed · dt) from where the frame started (``x_good``: the frame-start
    positions) sets it to 1 — a runaway moves fast over the whole frame, while one substep's
    velocity alone also spikes when cloth pinched between two capsules snaps back (measured:
    29.6 m/s for one substep of a sleeve whose frame-average speed was 1.9 m/s).
    """
    i = unwrapped(wp.tid() + offset)
    p = x[i]
    pp = x_prev[i]
    w = inv_mass[i]
    touched = int(0)
    if w > 0.0:
        for k in range(candidate_count[i]):
            c = unwrapped(candidates[i * max_candidates + k])
            now = axes_now[c]
            a1 = now.a
            ab1 = now.ab
            ra = radius_a[c]
            rb = radius_b[c]
            t = axis_param(p, now)
            q = a1 + ab1 * t
            diff = p - q
            reach = ra + (rb - ra) * t + thickness
            d2 = wp.dot(diff, diff)
            if d2 < reach * reach:
                d = wp.sqrt(d2)
                pen = reach - d
                n = wp.vec3(0.0)
                if d > 1.0e-9:
                    n = diff / d
                else:
                    n = wp.cross(ab1, wp.vec3(1.0, 0.0, 0.0))
                    if wp.length(n) < 1.0e-9 * wp.length(ab1) + 1.0e-12:
                        n = wp.cross(ab1, wp.vec3(0.0, 0.0, 1.0))
                    n = wp.normalize(n)
                before = axes_prev[c]
                a0 = before.a
                ab0 = before.ab
                t0 = axis_param(pp, before)
                start_side = pp - (a0 + ab0 * t0)
                pen_prev = wp.max(thickness + ra + (rb - ra) * t0 - wp.length(start_side), 0.0)
                residual = wp.max(pen_prev - max_depenetration, 0.0)
                push = pen - residual
                if wp.dot(start_side, diff) < 0.0:
                    # crossed the axis during the substep: leave on the side it came from
                    al = wp.length(ab1)
                    side = start_side
                    if al > 1.0e-9:
                        side = start_side - ab1 * (wp.dot(start_side, ab1) / (al * al))
                    sl = wp.length(side)
                    if sl > 1.0e-9:
                        n = side / sl
                        push = reach - wp.dot(diff, n) - residual
                if push > 0.0:
                    touched = 1
                    p = p + n * push
                    surface_motion = q - (a0 + ab0 * t)
                    p = friction(p, (p - pp) - surface_motion, n, push, mu_static[i], mu_kinetic[i])
    contact[i] = touched
    vel = (p - pp) * (1.0 / h)
    if predict_next == 0:  # a NaN never heals (every update of a NaN particle stays NaN): the last substep sees it
        v[i] = vel  # read only by the next frame's predict (earlier substeps predict from vel here)
        if not wp.isfinite(p):
            wp.atomic_max(bad, 0, 2)
        elif wp.length_sq(p - x_good[i]) > max_travel * max_travel:
            wp.atomic_max(bad, 0, 1)
    if predict_next != 0 and w > 0.0:
        x_prev[i] = p
        x[i] = p + (vel + gravity * h) * damp[i] * h
    else:
        x_prev[i] = pp
        x[i] = p


@wp.kernel
def interpolate_capsule_axes(ends0: wp.array(dtype=wp.vec3), ends1: wp.array(dtype=wp.vec3), out: wp.array2d(dtype=CapsuleAxis)):
    """Per frame: ``out[s, c]`` = capsule c's axis (:class:`CapsuleAxis`) at substep boundary s
    of S = out.shape[0] − 1, its ends ``ends[2c]``, ``ends[2c + 1]`` linearly between the
    frame's start (``ends0``, s = 0) and end (``ends1``, s = S)."""
    s, c = wp.tid()
    f = float(s) / float(out.shape[0] - 1)
    a = ends0[2 * c] * (1.0 - f) + ends1[2 * c] * f
    b = ends0[2 * c + 1] * (1.0 - f) + ends1[2 * c + 1] * f
    ab = b - a
    axis = CapsuleAxis()
    axis.a = a
    axis.ab = ab
    axis.den = wp.dot(ab, ab)
    out[s, c] = axis


@wp.kernel
def capsule_bounds(
    ends0: wp.array(dtype=wp.vec3),
    ends1: wp.array(dtype=wp.vec3),
    radius_a: wp.array(dtype=float),
    radius_b: wp.array(dtype=float),
    mid: wp.array(dtype=wp.vec3),
    slack: wp.array(dtype=float),
    bounds: wp.array(dtype=wp.vec4),
):
    """Per frame, capsule c: its mid-frame ends ``mid[2c], mid[2c+1]`` = (ends0 + ends1)/2, the
    largest distance ``slack[c]`` an end moves from there during the frame, and a bounding
    sphere ``bounds[c]`` (centre xyz, radius w) of the mid-frame capsule."""
    c = wp.tid()
    a = (ends0[2 * c] + ends1[2 * c]) * 0.5
    b = (ends0[2 * c + 1] + ends1[2 * c + 1]) * 0.5
    mid[2 * c] = a
    mid[2 * c + 1] = b
    slack[c] = wp.max(wp.length(ends1[2 * c] - a), wp.length(ends1[2 * c + 1] - b))
    centre = (a + b) * 0.5
    bounds[c] = wp.vec4(centre[0], centre[1], centre[2], wp.length(b - a) * 0.5 + wp.max(radius_a[c], radius_b[c]))


@wp.kernel
def block_capsule_candidates(
    x: wp.array(dtype=wp.vec3),
    block_order: wp.array(dtype=int),
    block_size: int,
    mid: wp.array(dtype=wp.vec3),
    slack: wp.array(dtype=float),
    bounds: wp.array(dtype=wp.vec4),
    radius_a: wp.array(dtype=float),
    radius_b: wp.array(dtype=float),
    margin: float,
    v: wp.array(dtype=wp.vec3),
    travel_dt: wp.array(dtype=float),
    block_capsules: wp.array(dtype=int),
    block_count: wp.array(dtype=int),
):
    """Per frame, block b of particles ``block_order[b B : min((b + 1) B, P)]`` (B =
    ``block_size``; a spatial order of the rest garments, :func:`~splatwear.sim.prepare.spatial_order`,
    keeps a block compact): the capsules, in index order, that can be a candidate of any of
    them (:func:`find_capsule_candidates`), in ``block_capsules[b C : b C + block_count[b]]``
    (C capsules). Only speed depends on the blocks being compact; their sphere is measured
    at the frame's positions.

    The block's sphere has the centre o of its bounding box and radius R (farthest particle).
    The signed distance d of :func:`capsule_surface_distance` to the mid-frame capsule is
    Lipschitz with constant L = √(1 + (r_b − r_a)²/|b − a|²) (1 in the end caps), so every
    particle of the block has d ≥ d(o) − L R; a capsule with d(o) − L R ≥ margin + slack
    + 10 µm (float rounding) fails every particle's test and is dropped — the particles'
    candidates are exactly those of a search over all capsules. Capsules whose bounding sphere
    (``bounds``, radius r_s) is farther than r_s + R + margin + slack from o are dropped first
    (d ≥ |p − sphere centre| − r_s), without computing d(o). Every margin here is widened by the
    block's largest travel max |v_i| ``travel_dt[i]``, as each particle's own in
    :func:`find_capsule_candidates`."""
    b = wp.tid()
    start = b * block_size
    stop = wp.min(start + block_size, x.shape[0])
    lo = x[unwrapped(block_order[start])]
    hi = lo
    for t in range(start + 1, stop):
        lo = wp.min(lo, x[unwrapped(block_order[t])])
        hi = wp.max(hi, x[unwrapped(block_order[t])])
    centre = (lo + hi) * 0.5
    r2 = float(0.0)
    for t in range(start, stop):
        off = x[unwrapped(block_order[t])] - centre
        r2 = wp.max(r2, wp.dot(off, off))
    radius = wp.sqrt(r2)
    travel = float(0.0)
    for t in range(start, stop):
        i = unwrapped(block_order[t])
        travel = wp.max(travel, wp.length(v[i]) * travel_dt[i])
    num_capsules = radius_a.shape[0]
    count = int(0)
    for c in range(num_capsules):
        limit = margin + travel + slack[c] + 1.0e-5
        sphere = bounds[c]
        off = centre - wp.vec3(sphere[0], sphere[1], sphere[2])
        reach = sphere[3] + radius + limit
        if wp.dot(off, off) < reach * reach:
            a = mid[2 * c]
            e = mid[2 * c + 1]
            ab = e - a
            dr = radius_b[c] - radius_a[c]
            lipschitz = wp.sqrt(1.0 + dr * dr / wp.max(wp.dot(ab, ab), 1.0e-12))
            if capsule_surface_distance(centre, a, e, radius_a[c], radius_b[c]) - lipschitz * radius < limit:
                block_capsules[b * num_capsules + count] = c
                count += 1
    block_count[b] = count


@wp.kernel
def find_capsule_candidates(
    x: wp.array(dtype=wp.vec3),
    mid: wp.array(dtype=wp.vec3),
    slack: wp.array(dtype=float),
    radius_a: wp.array(dtype=float),
    radius_b: wp.array(dtype=float),
    margin: float,
    v: wp.array(dtype=wp.vec3),
    travel_dt: wp.array(dtype=float),
    block_order: wp.array(dtype=int),
    block_size: int,
    block_capsules: wp.array(dtype=int),
    block_count: wp.array(dtype=int),
    max_candidates: int,
    candidates: wp.array(dtype=int),
    candidate_distance: wp.array(dtype=float),
    candidate_count: wp.array(dtype=int),
):
    """Per frame: the (at most K = ``max_candidates``) capsules nearest to each particle i, by the
    signed distance d to the mid-frame capsule (:func:`capsule_bounds`), among those with
    d < margin + |v_i| ``travel_dt[i]`` + slack (ties keep capsule order; v_i the particle's
    frame-start velocity, ``travel_dt`` the frame's length dt for garments whose cloth moves fast
    relative to the body — bottoms, on swinging legs — and 0 for the others, whose candidates are
    pinned bit for bit: cloth moving fast still finds the capsules it will reach), in ``candidates[i K : i K + count]`` (flat
    (P K,) rows: 1-D arrays let Warp's CPU loop use its contiguous fast path).
    The distance is 1-Lipschitz in the end points, so this keeps every capsule whose surface
    comes within ``margin`` of the particle at any time in the frame. Thread t handles
    particle i = ``block_order[t]`` of block t / B and tries only that block's capsules
    (:func:`block_capsule_candidates`). Substeps only test the candidates."""
    t = wp.tid()
    i = unwrapped(block_order[t])
    p = x[i]
    travel = wp.length(v[i]) * travel_dt[i]
    kmax = max_candidates
    row = i * kmax
    b = t / block_size
    block_row = b * radius_a.shape[0]
    count = int(0)
    for n in range(block_count[b]):
        c = unwrapped(block_capsules[block_row + n])
        limit = margin + travel + slack[c]
        d = capsule_surface_distance(p, mid[2 * c], mid[2 * c + 1], radius_a[c], radius_b[c])
        if d < limit:
            # insertion into the sorted list, dropping the farthest when full
            slot = count
            if count < kmax:
                count += 1
            elif d >= candidate_distance[row + kmax - 1]:
                slot = -1
            else:
                slot = kmax - 1
            if slot >= 0:
                while slot > 0 and candidate_distance[row + slot - 1] > d:
                    candidates[row + slot] = candidates[row + slot - 1]
                    candidate_distance[row + slot] = candidate_distance[row + slot - 1]
                    slot -= 1
                candidates[row + slot] = c
                candidate_distance[row + slot] = d
    candidate_count[i] = count


@wp.kernel
def query_layer_triangles(
    x: wp.array(dtype=wp.vec3),
    particles: wp.array(dtype=int),
    layer_slot: wp.array(dtype=int),
    spared: wp.array(dtype=int),
    mesh_ids: wp.array(dtype=wp.uint64),
    inner_triangles: wp.array(dtype=wp.vec3i),
    inner_triangle_offset: wp.array(dtype=int),
    max_distance: float,
    offset: int,
    tri: wp.array(dtype=wp.vec3i),
    bary: wp.array(dtype=wp.vec2),
):
    """Per frame: nearest triangle of the garment just inside, for each outer particle k =
    ``offset`` + tid (a launch covers a range of them; particles are independent).

    ``mesh_ids[layer_slot[k]]`` is the BVH of that inner garment (points = its slice of x,
    refit beforehand); ``inner_triangles`` holds every inner garment's triangles in global
    particle indices, garment g's starting at ``inner_triangle_offset[g]``. Writes the global
    vertex indices of the triangle and (u, v) with q = u a + v b + (1 − u − v) c, or
    tri = (−1, −1, −1) when no triangle is closer than ``max_distance`` or ``spared[k]`` ≠ 0
    (a particle the layer springs leave alone: a bottom's waistband).
    ``tri``/``bary`` on entry (the last frame's answer, or −1) bound the search: the distance to
    that triangle's point at those barycentrics, at today's positions, is at least the nearest
    distance, so the BVH is searched only that far (padded; the full radius if that finds
    nothing) — the same triangle as a search to ``max_distance``, for less traversal.
    """
    k = unwrapped(wp.tid() + offset)
    if spared[k] != 0:
        tri[k] = wp.vec3i(-1, -1, -1)
        return
    slot = layer_slot[k]
    p = x[particles[k]]
    radius = max_distance
    last = tri[k]
    if last[0] >= 0:
        uv = bary[k]
        q = x[last[0]] * uv[0] + x[last[1]] * uv[1] + x[last[2]] * (1.0 - uv[0] - uv[1])
        radius = wp.min(max_distance, wp.length(p - q) * 1.0001 + 1.0e-6)
    res = wp.mesh_query_point_no_sign(mesh_ids[slot], p, radius)
    if not res.result and radius < max_distance:
        res = wp.mesh_query_point_no_sign(mesh_ids[slot], p, max_distance)
    if res.result:
        tri[k] = inner_triangles[inner_triangle_offset[slot] + res.face]
        bary[k] = wp.vec2(res.u, res.v)
    else:
        tri[k] = wp.vec3i(-1, -1, -1)


@wp.kernel
def capsule_depths(
    x: wp.array(dtype=wp.vec3),
    ends: wp.array(dtype=wp.vec3),
    radius_a: wp.array(dtype=float),
    radius_b: wp.array(dtype=float),
    out: wp.array(dtype=float),
):
    """Diagnostics: signed distance of each particle to the nearest capsule surface (m, < 0 inside)."""
    i = wp.tid()
    p = x[i]
    best = float(1.0e30)
    for c in range(radius_a.shape[0]):
        best = wp.min(best, capsule_surface_distance(p, ends[2 * c], ends[2 * c + 1], radius_a[c], radius_b[c]))
    out[i] = best


@wp.kernel
def layer_signed_distances(
    x: wp.array(dtype=wp.vec3),
    particles: wp.array(dtype=int),
    layer_slot: wp.array(dtype=int),
    mesh_ids: wp.array(dtype=wp.uint64),
    max_distance: float,
    out: wp.array(dtype=float),
):
    """Diagnostics: signed distance of each outer particle to the garment just inside it, sign
    from the angle-weighted pseudo-normal (< 0: inside the inner garment); ``max_distance`` + 1
    when no inner triangle is within ``max_distance``."""
    k = wp.tid()
    p = x[particles[k]]
    res = wp.mesh_query_point_sign_normal(mesh_ids[layer_slot[k]], p, max_distance)
    if res.result:
        q = wp.mesh_eval_position(mesh_ids[layer_slot[k]], res.face, res.u, res.v)
        out[k] = res.sign * wp.length(p - q)
    else:
        out[k] = max_distance + 1.0


@wp.kernel
def gather_positions(x: wp.array(dtype=wp.vec3), to_internal: wp.array(dtype=int), out: wp.array(dtype=wp.vec3)):
    """out[i] = x[to_internal[i]]: the solver's locality-ordered state in the garments' vertex order."""
    i = wp.tid()
    out[i] = x[to_internal[i]]


@wp.func
def frame_flag(bad: wp.array(dtype=int)) -> int:
    """The frame's health flag: the largest of the slots in ``bad``."""
    flag = bad[0]
    for j in range(1, bad.shape[0]):
        flag = wp.max(flag, bad[j])
    return flag


@wp.kernel
def apply_health(bad: wp.array(dtype=int), rolled_back: wp.array(dtype=int), x: wp.array(dtype=wp.vec3), x_good: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3)):
    """End of a frame, particle i, on the device (no host read): flag ``bad[0]`` = 0 keeps the
    frame (``x_good`` ← x); 2 (non-finite), or 1 (runaway) when the last frame was not rolled back
    (``rolled_back[0]`` = 0), restores x ← x_good; a second runaway in a row keeps x (x_good ← x).
    Any flag zeroes the velocity. :func:`close_health` then updates the flags. The flag is the
    largest of ``bad``'s slots (one per thread that stepped the frame)."""
    i = wp.tid()
    flag = frame_flag(bad)
    if flag == 0:
        x_good[i] = x[i]
        return
    if flag >= 2 or rolled_back[0] == 0:
        x[i] = x_good[i]
    else:
        x_good[i] = x[i]
    v[i] = wp.vec3(0.0, 0.0, 0.0)


@wp.kernel
def close_health(bad: wp.array(dtype=int), rolled_back: wp.array(dtype=int), report: wp.array(dtype=int)):
    """One thread, after :func:`apply_health`: ``report`` = (the frame's flag, 1 when it restored
    the last good positions), then ``rolled_back[0]`` = (flag ≠ 0) and every flag slot is cleared."""
    flag = frame_flag(bad)
    restored = int(0)
    if flag != 0 and (flag >= 2 or rolled_back[0] == 0):
        restored = 1
    report[0] = flag
    report[1] = restored
    rolled_back[0] = 0
    if flag != 0:
        rolled_back[0] = 1
    for j in range(bad.shape[0]):
        bad[j] = 0
