"""The shared Warp functions of splatwear.core.kernels against their numpy/torch references."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.core import quat_to_matrix, triangle_normals
from splatwear.core.warp import init_warp, warp_device

wp = pytest.importorskip("warp")
init_warp()

from splatwear.core import kernels as K  # noqa: E402


@wp.kernel
def _normals_kernel(v: wp.array(dtype=wp.vec3), t: wp.array(dtype=wp.vec3i), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    out[i] = K.triangle_normal(v[t[i][0]], v[t[i][1]], v[t[i][2]])


@wp.kernel
def _rotations_kernel(q: wp.array(dtype=wp.vec4), out: wp.array(dtype=wp.mat33)):
    i = wp.tid()
    out[i] = K.quat_to_matrix(q[i])


def test_triangle_normal_matches_reference(device):
    rng = np.random.default_rng(0)
    v = rng.normal(size=(40, 3)).astype(np.float32)
    t = rng.integers(0, 40, size=(60, 3)).astype(np.int32)
    t[0] = (3, 3, 5)  # degenerate: zero normal
    out = wp.zeros(len(t), dtype=wp.vec3, device=warp_device(device))
    wp.launch(_normals_kernel, dim=len(t), inputs=[wp.array(v, dtype=wp.vec3, device=warp_device(device)),
              wp.array(t, dtype=wp.vec3i, device=warp_device(device))], outputs=[out], device=warp_device(device))  # fmt: skip
    expected = triangle_normals(v.astype(np.float64), t.astype(np.int64))
    np.testing.assert_allclose(out.numpy(), expected, atol=2e-5)
    assert np.all(out.numpy()[0] == 0.0)
    torch_normals = triangle_normals(torch.from_numpy(v).double(), torch.from_numpy(t).long())
    np.testing.assert_allclose(torch_normals.numpy(), expected, atol=1e-12)


def test_quat_to_matrix_matches_reference(device):
    rng = np.random.default_rng(1)
    q = (rng.normal(size=(50, 4)) * rng.uniform(0.2, 3.0, size=(50, 1))).astype(np.float32)  # not unit
    out = wp.zeros(len(q), dtype=wp.mat33, device=warp_device(device))
    wp.launch(_rotations_kernel, dim=len(q), inputs=[wp.array(q, dtype=wp.vec4, device=warp_device(device))], outputs=[out], device=warp_device(device))
    expected = quat_to_matrix(q.astype(np.float64))  # scipy path
    np.testing.assert_allclose(out.numpy(), expected, atol=2e-6)
    np.testing.assert_allclose(quat_to_matrix(torch.from_numpy(q).double()).numpy(), expected, atol=1e-12)  # torch path
