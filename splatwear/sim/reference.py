"""Plain numpy twins of the kernels in :mod:`splatwear.sim.kernels` (slow; tests only).

Each function takes and returns numpy arrays (float64 is fine) with the kernel's argument
names, has the name of the kernel it checks (:func:`apply_health` covers ``close_health``
too) and processes elements one after the other in index order, so a kernel launched per
colour (or over all colours on the CPU) must match it up to float32 rounding.
"""

from __future__ import annotations

import numpy as np

from splatwear.core import closest_points_on_triangles

__all__ = [
    "segment_param",
    "capsule_surface_distance",
    "friction",
    "predict",
    "solve_distance",
    "apply_health",
    "solve_waist",
    "solve_layer",
    "collide_capsules",
    "interpolate_capsule_axes",
    "block_capsule_candidates",
    "find_capsule_candidates",
    "query_layer_triangles",
    "gather_positions",
]


def segment_param(p, a, b) -> float:
    """t ∈ [0, 1] of the point of segment ab closest to p."""
    ab = b - a
    den = ab @ ab
    return float(np.clip((p - a) @ ab / den, 0.0, 1.0)) if den > 1e-12 else 0.0


def capsule_surface_distance(p, a, b, ra, rb) -> float:
    """Signed distance of p to the tapered capsule (a, ra)–(b, rb)."""
    t = segment_param(p, a, b)
    return float(np.linalg.norm(p - (a + (b - a) * t)) - (ra + (rb - ra) * t))


def predict(x, v, inv_mass, damp, gravity, h):
    """x_prev = x; x ← x + (v + g h)·damp·h for particles with inverse mass > 0. Returns (x, x_prev)."""
    x_prev = x.copy()
    moving = inv_mass > 0
    x = x.copy()
    x[moving] += (v[moving] + np.asarray(gravity) * h) * damp[moving, None] * h
    return x, x_prev


def solve_distance(x, inv_mass, pairs, rest, alpha_tilde, lam, first_iteration):
    """XPBD distance constraints projected sequentially in index order. Returns (x, lam)."""
    x, lam = x.copy(), lam.copy()
    for c, (i, j) in enumerate(pairs):
        wsum = inv_mass[i] + inv_mass[j] + alpha_tilde[c]
        if wsum <= 0:
            continue
        d = x[i] - x[j]
        length = np.linalg.norm(d)
        if length < 1e-9:
            continue
        lam0 = 0.0 if first_iteration else lam[c]
        dlam = (-(length - rest[c]) - alpha_tilde[c] * lam0) / wsum
        lam[c] = lam0 + dlam
        n = d / length
        x[i] += n * inv_mass[i] * dlam
        x[j] -= n * inv_mass[j] * dlam
    return x, lam


def friction(p, rel, n, push, mu_static, mu_kinetic):
    """Coulomb friction of a contact that moved p by ``push`` along n (see the kernel)."""
    tang = rel - n * (rel @ n)
    tl = np.linalg.norm(tang)
    if tl < mu_static * push:
        return p - tang
    if tl > 0:
        return p - tang * min(mu_kinetic * push / tl, 1.0)
    return p


def solve_waist(x, inv_mass, particles, anchors0, anchors1, normals0, normals1, f, slip, gap, alpha_tilde, lam, first_iteration):
    """Waist attachment: each waistband particle pulled back within its slip allowance of its
    anchor (see the kernel). Returns (x, lam)."""
    x, lam = x.copy(), lam.copy()
    for k, i in enumerate(particles):
        w = inv_mass[i]
        if w <= 0:
            continue
        anchor = anchors0[k] * (1 - f) + anchors1[k] * f
        n = normals0[k] * (1 - f) + normals1[k] * f
        n = n / np.linalg.norm(n)
        d = x[i] - anchor
        dn = d @ n
        dt = d - n * dn
        r = d - n * min(dn, gap) - dt * min(1.0, slip / max(np.linalg.norm(dt), 1e-30))
        c = np.linalg.norm(r)
        if c < 1e-9:
            continue
        lam0 = 0.0 if first_iteration else lam[k]
        dlam = (-c - alpha_tilde * lam0) / (w + alpha_tilde)
        lam[k] = lam0 + dlam
        x[i] = x[i] + r * (w * dlam / c)
    return x, lam


def solve_layer(x, x_prev, inv_mass, particles, tri, bary, contact, mu_static, mu_kinetic, thickness, max_depenetration, alpha_tilde, lam, first_iteration,
                inner_x=None, inner_x_prev=None):
    """One-sided layer springs with friction, skipped for particles in capsule contact (see the kernel).
    The triangles' vertices come from ``inner_x`` / ``inner_x_prev`` (default: ``x`` as it is
    being updated, and ``x_prev``). Returns (x, lam)."""
    x, lam = x.copy(), lam.copy()
    xi = x if inner_x is None else inner_x  # x itself: the triangles see the updates made so far
    pi = x_prev if inner_x_prev is None else inner_x_prev
    for k, i in enumerate(particles):
        a, b, c = tri[k]
        if a < 0 or contact[i] or inv_mass[i] <= 0:
            continue
        u, v = bary[k]
        q = xi[a] * u + xi[b] * v + xi[c] * (1 - u - v)
        nn = np.cross(xi[b] - xi[a], xi[c] - xi[a])
        if np.linalg.norm(nn) < 1e-12:
            continue
        n = nn / np.linalg.norm(nn)
        w = inv_mass[i]
        q_prev = pi[a] * u + pi[b] * v + pi[c] * (1 - u - v)
        nn_prev = np.cross(pi[b] - pi[a], pi[c] - pi[a])
        pen_prev = 0.0
        if np.linalg.norm(nn_prev) > 1e-12:
            pen_prev = max(thickness - (x_prev[i] - q_prev) @ (nn_prev / np.linalg.norm(nn_prev)), 0.0)
        cval = (x[i] - q) @ n - thickness + max(pen_prev - max_depenetration, 0.0)
        lam0 = 0.0 if first_iteration else lam[k]
        lam_new = max(lam0 + (-cval - alpha_tilde * lam0) / (w + alpha_tilde), 0.0)
        dlam = lam_new - lam0
        lam[k] = lam_new
        if dlam <= 0:
            continue
        push = w * dlam
        p = x[i] + n * push
        x[i] = friction(p, (p - x_prev[i]) - (q - q_prev), n, push, mu_static[i], mu_kinetic[i])
    return x, lam


def collide_capsules(x, x_prev, inv_mass, damp, ends_prev, ends_now, radius_a, radius_b,
                     candidates, candidate_count, mu_static, mu_kinetic, thickness,
                     max_depenetration, h, max_travel, gravity, predict_next, x_good):
    """Capsule push-out, friction, velocity, health flag and optional next prediction (see the kernel).

    ends_prev, ends_now (C,2,3): capsule end points at the substep's start and end; x_good (N,3)
    the frame-start positions the runaway test measures ``max_travel`` (m) from. Returns
    (x, x_prev, v, contact, bad); v is zero unless ``predict_next`` = 0.
    """
    x, x_prev = x.copy(), x_prev.copy()
    v = np.zeros_like(x)
    contact = np.zeros(len(x), dtype=np.int64)
    bad = 0
    for i in range(len(x)):
        p, pp = x[i].copy(), x_prev[i].copy()
        if inv_mass[i] > 0:
            for k in range(candidate_count[i]):
                c = candidates[i, k]
                a1, b1 = ends_now[c]
                a0, b0 = ends_prev[c]
                ra, rb = radius_a[c], radius_b[c]
                t = segment_param(p, a1, b1)
                q = a1 + (b1 - a1) * t
                d = np.linalg.norm(p - q)
                reach = ra + (rb - ra) * t + thickness
                if d >= reach:
                    continue
                if d > 1e-9:
                    n = (p - q) / d
                else:
                    axis = b1 - a1
                    n = np.cross(axis, [1.0, 0.0, 0.0])
                    if np.linalg.norm(n) < 1e-9 * np.linalg.norm(axis) + 1e-12:
                        n = np.cross(axis, [0.0, 0.0, 1.0])
                    n = n / np.linalg.norm(n)
                t0 = segment_param(pp, a0, b0)
                start_side = pp - (a0 + (b0 - a0) * t0)
                pen_prev = max(thickness + ra + (rb - ra) * t0 - np.linalg.norm(start_side), 0.0)
                residual = max(pen_prev - max_depenetration, 0.0)
                push = (reach - d) - residual
                if start_side @ (p - q) < 0:  # crossed the axis: leave on the side it came from
                    axis = b1 - a1
                    side = start_side - axis * (start_side @ axis) / (axis @ axis) if axis @ axis > 1e-18 else start_side
                    if np.linalg.norm(side) > 1e-9:
                        n = side / np.linalg.norm(side)
                        push = reach - (p - q) @ n - residual
                if push <= 0:
                    continue
                contact[i] = 1
                p = p + n * push
                p = friction(p, (p - pp) - (q - (a0 + (b0 - a0) * t)), n, push, mu_static[i], mu_kinetic[i])
        vel = (p - pp) / h
        if not predict_next:  # stored at the frame's last substep only (zero here otherwise)
            v[i] = vel
        if not predict_next and not np.isfinite(p).all():  # checked at the frame's last substep
            bad = 2
        elif not predict_next and (p - x_good[i]) @ (p - x_good[i]) > max_travel**2:
            bad = max(bad, 1)
        if predict_next and inv_mass[i] > 0:
            x_prev[i] = p
            x[i] = p + (vel + np.asarray(gravity) * h) * damp[i] * h
        else:
            x_prev[i] = pp
            x[i] = p
    return x, x_prev, v, contact, bad


def interpolate_capsule_axes(ends0, ends1, substeps):
    """Capsule axes at each substep boundary s of ``substeps``, the ends (2C,3) interpolated as
    ends0 (1 − s/S) + ends1 s/S: (a (S+1,C,3), ab = b − a (S+1,C,3), den = |ab|² (S+1,C))."""
    f = np.arange(substeps + 1)[:, None, None] / substeps
    ends = ends0[None] * (1 - f) + ends1[None] * f
    a, ab = ends[:, 0::2], ends[:, 1::2] - ends[:, 0::2]
    return a, ab, (ab**2).sum(axis=-1)


def find_capsule_candidates(x, ends0, ends1, radius_a, radius_b, margin, kmax, travel=None):
    """Per particle, up to kmax capsule indices, nearest first by the distance d to the mid-frame
    capsule, among those with d < margin + travel + slack (largest end displacement from
    mid-frame; ``travel`` (N,) m = |v| dt, default 0)."""
    travel = np.zeros(len(x)) if travel is None else travel
    mid = 0.5 * (ends0 + ends1)
    slack = np.linalg.norm(ends1 - mid, axis=2).max(axis=1)
    out = []
    for p, extra in zip(x, travel):
        found = []
        for c in range(len(radius_a)):
            d = capsule_surface_distance(p, mid[c, 0], mid[c, 1], radius_a[c], radius_b[c])
            if d < margin + extra + slack[c]:
                found.append((d, c))
        found.sort(key=lambda item: item[0])  # stable: ties keep capsule order
        out.append([c for _, c in found[:kmax]])
    return out


def block_capsule_candidates(x, block_order, ends0, ends1, radius_a, radius_b, margin, block_size, travel=None):
    """Per block of ``block_size`` particles consecutive in ``block_order``, the capsule indices
    (ascending) not ruled out for all of them: o the centre of the block's bounding box, R its
    farthest particle; a capsule stays when its mid-frame bounding sphere (centre s, radius r_s)
    has |o − s| < r_s + R + limit and d(o) − L R < limit, limit = margin + the block's largest
    ``travel`` (N,) m (default 0) + slack + 1e-5, L = √(1 + (r_b − r_a)²/|b − a|²)."""
    travel = np.zeros(len(x)) if travel is None else travel
    mid = 0.5 * (ends0 + ends1)
    slack = np.linalg.norm(ends1 - mid, axis=2).max(axis=1)
    length2 = np.maximum(((mid[:, 1] - mid[:, 0]) ** 2).sum(axis=1), 1e-12)
    lipschitz = np.sqrt(1.0 + (radius_b - radius_a) ** 2 / length2)
    sphere_centre = mid.mean(axis=1)
    sphere_radius = 0.5 * np.sqrt(length2) + np.maximum(radius_a, radius_b)
    out = []
    for start in range(0, len(x), block_size):
        block = x[block_order[start : start + block_size]]
        centre = 0.5 * (block.min(axis=0) + block.max(axis=0))
        radius = np.linalg.norm(block - centre, axis=1).max()
        limit = margin + travel[block_order[start : start + block_size]].max() + slack + 1e-5
        near = np.linalg.norm(centre - sphere_centre, axis=1) < sphere_radius + radius + limit
        out.append([c for c in range(len(radius_a)) if near[c] and
                    capsule_surface_distance(centre, mid[c, 0], mid[c, 1], radius_a[c], radius_b[c]) - lipschitz[c] * radius < limit[c]])
    return out


def query_layer_triangles(points, vertices, triangles, max_distance, spared=None):
    """Brute-force nearest triangle of each point: (distance (N,), closest point (N,3)); inf where
    none within max_distance or where ``spared`` (N,) bool is set."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles, dtype=np.int64)]
    p = np.asarray(points, dtype=np.float64)
    q, _ = closest_points_on_triangles(p[:, None, :], tri[None, :, 0], tri[None, :, 1], tri[None, :, 2])
    d = np.linalg.norm(q - p[:, None, :], axis=-1)
    best = d.argmin(axis=1)
    rows = np.arange(len(p))
    dist, closest = d[rows, best], q[rows, best]
    far = dist >= max_distance
    if spared is not None:
        far = far | np.asarray(spared, dtype=bool)
    return np.where(far, np.inf, dist), np.where(far[:, None], 0.0, closest)


def gather_positions(x, to_internal):
    """out[i] = x[to_internal[i]]."""
    return x[to_internal]


def apply_health(flag, rolled_back, x, x_good, v):
    """End-of-frame health rule (kernels.apply_health + close_health). Returns
    (x, x_good, v, (flag, restored), rolled_back)."""
    x, x_good, v = x.copy(), x_good.copy(), v.copy()
    if flag == 0:
        return x, x.copy(), v, (0, 0), 0
    restored = int(flag >= 2 or not rolled_back)
    if restored:
        x = x_good.copy()
    else:
        x_good = x.copy()
    return x, x_good, np.zeros_like(v), (flag, restored), 1
