"""The rasterizer's backward pass: Warp kernels against autograd through the dense reference,
gradcheck of the reference in float64, finite differences of the Warp path, densification stats."""

from __future__ import annotations

import pytest
import torch

from splatwear.config import RenderConfig
from splatwear.splat.camera import resolve_camera
from splatwear.splat.gaussians import covariances_from
from splatwear.splat.rasterize import Rasterizer, ScreenStats, prepare_inputs, rasterize
from splatwear.splat import reference

from test_rasterize import H, W, camera_args, random_scene


def loss_weights(h: int, w: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(h, w, 3, generator=gen), torch.randn(h, w, generator=gen)


def gradients(render, scene: dict, cam: dict, dtype, h=H, w=W, **kw) -> dict:
    """Gradients of a fixed random linear loss of rgb and alpha w.r.t. every input + background."""
    leaves = {k: None if v is None else v.to(dtype).clone().requires_grad_(True) for k, v in scene.items()}
    bg = torch.tensor([0.2, 0.5, 0.9], dtype=dtype, requires_grad=True)
    out = render(**leaves, **cam, width=w, height=h, background=bg, **kw)
    wr, wa = loss_weights(h, w)
    ((out["rgb"] * wr.to(dtype)).sum() + (out["alpha"] * wa.to(dtype)).sum()).backward()
    return {k: v.grad for k, v in leaves.items() if v is not None} | {"background": bg.grad}


def assert_close(ours: dict, ref: dict, tol: float = 1e-4) -> None:
    for key, value in ref.items():
        assert value.norm() > 0, key  # the loss depends on every input
        err = ((ours[key].double() - value.double()).norm() / value.double().norm()).item()
        assert err <= tol, f"{key}: relative error {err:.2e}"


@pytest.mark.parametrize("order", ["tile", "pixel"])
@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("degree", [0, 1, 3])
def test_kernel_gradients_match_the_float64_reference(device, order, kind, degree):
    scene = random_scene(seed=20 + degree, n=60, degree=degree, device=device)
    cam = camera_args(kind)
    rast = Rasterizer(device, RenderConfig(composite=order, cpu_threads=2))
    ours = gradients(rast.rasterize, scene, cam, torch.float32)
    ref = gradients(reference.rasterize, {k: v.cpu() for k, v in scene.items()}, cam, torch.float64)
    assert_close({k: v.cpu() for k, v in ours.items()}, ref)


def test_gradients_through_covariances_and_view_directions(device):
    scene = random_scene(seed=31, n=60, degree=2, device=device)
    scene["covars"] = covariances_from(scene.pop("quats"), scene.pop("scales").log())
    scene["quats"] = scene["scales"] = None
    scene["view_dirs"] = torch.randn(60, 3, generator=torch.Generator().manual_seed(1)).to(device)
    ours = gradients(rasterize, scene, camera_args("perspective"), torch.float32)
    ref = gradients(reference.rasterize, {k: None if v is None else v.cpu() for k, v in scene.items()},
                    camera_args("perspective"), torch.float64)  # fmt: skip
    assert set(ours) == {"means", "opacities", "sh", "covars", "view_dirs", "background"}
    assert_close({k: v.cpu() for k, v in ours.items()}, ref)


def test_composite_backward_kernel_matches_autograd_of_the_composite_reference():
    """The compositing kernel alone, and the screen-space statistics, on the kernel's projection."""
    scene = random_scene(seed=5, n=50, degree=1)
    cam_args = camera_args("perspective")
    config = RenderConfig()
    rast = Rasterizer("cpu", config)
    stats = ScreenStats()
    leaves = {k: v.clone().requires_grad_(True) for k, v in scene.items()}
    out = rast.rasterize(**leaves, **cam_args, width=W, height=H, stats=stats)
    wr, wa = loss_weights(H, W)
    ((out["rgb"] * wr).sum() + (out["alpha"] * wa).sum()).backward()
    cam = resolve_camera(cam_args["viewmat"], cam_args["K"], W, H)
    proj = reference.project_gaussians(prepare_inputs(**{k: v.double() for k, v in scene.items()}, keep_graph=True), cam, config)
    proj = {k: v.detach().requires_grad_(v.is_floating_point()) for k, v in proj.items()}
    opac = scene["opacities"].double().requires_grad_(True)
    ref = reference.composite_pixels(proj, opac, torch.zeros(3, dtype=torch.float64), W, H, config)
    ((ref["rgb"] * wr.double()).sum() + (ref["alpha"] * wa.double()).sum()).backward()
    drawn = stats.visible
    assert drawn.sum() >= 20 and not drawn[:3].any()  # culled: behind, off-screen, in front of near
    g = proj["xy"].grad
    err = ((stats.means2d_grad[drawn].double() - g[drawn]).norm() / g[drawn].norm()).item()
    assert err <= 1e-4 and stats.means2d_grad[~drawn].abs().max() == 0
    assert ((leaves["opacities"].grad.double() - opac.grad).norm() / opac.grad.norm()).item() <= 1e-4
    # Radii: extent_sigma √λ_max of the 2D covariance, 0 where not drawn.
    a, b, c = proj["conic"].detach()[drawn].unbind(-1)
    cov = torch.linalg.inv(torch.stack([torch.stack([a, b], -1), torch.stack([b, c], -1)], -2))
    expected = 3.0 * torch.linalg.eigvalsh(cov)[:, 1].sqrt()
    assert torch.allclose(stats.radii[drawn].double(), expected, rtol=1e-4)
    assert stats.radii[~drawn].abs().max() == 0


def test_reference_gradcheck_float64():
    """torch.autograd.gradcheck of the dense reference on a tiny scene (every input, degree 3)."""
    scene = random_scene(seed=3, n=4, degree=3)
    scene["means"][:3] = torch.tensor([[0.1, 0.0, 0.2], [-0.2, 0.1, 0.0], [0.0, -0.15, -0.1]])
    cam = camera_args("perspective")
    names = list(scene)
    tensors = [scene[k].double().requires_grad_(True) for k in names]
    bg = torch.tensor([0.2, 0.5, 0.9], dtype=torch.float64, requires_grad=True)

    probes = torch.randn(3, 8, 10, 4, generator=torch.Generator().manual_seed(9), dtype=torch.float64)

    def fn(*args):  # three random linear functionals of (rgb, alpha): few backward passes
        out = reference.rasterize(**dict(zip(names, args[:-1])), **cam, width=10, height=8, background=args[-1])
        image = torch.cat([out["rgb"], out["alpha"][..., None]], -1)
        return (probes * image).sum((1, 2, 3))

    assert torch.autograd.gradcheck(fn, (*tensors, bg), eps=1e-6, atol=1e-5, rtol=1e-4)


def test_warp_gradients_match_finite_differences():
    """Central differences of the float32 Warp path on single inputs of a tiny scene. The image
    jumps where a pixel crosses a footprint's cut (α_min, 3σ), which finite differences would
    see as a large spurious slope: here the cut is at 5σ with α_min = 1e-6, so jumps are ~1e-6."""
    scene = random_scene(seed=8, n=12, degree=1)
    cam = camera_args("perspective")
    wr, wa = loss_weights(H, W, seed=4)
    rast = Rasterizer("cpu", RenderConfig(extent_sigma=5.0, alpha_min=1e-6))

    def loss(sc):
        out = rast.rasterize(**sc, **cam, width=W, height=H)
        return ((out["rgb"] * wr).sum() + (out["alpha"] * wa).sum()).double()

    leaves = {k: v.clone().requires_grad_(True) for k, v in scene.items()}
    loss(leaves).backward()
    checked = 0
    for name, index, step in [("means", (5, 0), 1e-3), ("means", (7, 2), 1e-3), ("scales", (6, 1), 2e-4),
                              ("quats", (9, 3), 1e-3), ("opacities", (4,), 1e-3), ("sh", (10, 2, 1), 1e-2)]:  # fmt: skip
        plus, minus = {k: v.clone() for k, v in scene.items()}, {k: v.clone() for k, v in scene.items()}
        plus[name][index] += step
        minus[name][index] -= step
        numeric = (loss(plus) - loss(minus)).item() / (2 * step)
        analytic = leaves[name].grad[index].item()
        assert abs(numeric - analytic) <= 0.02 * abs(analytic) + 1e-3, (name, index, numeric, analytic)
        checked += abs(analytic) > 1e-2
    assert checked >= 5  # the probes hit Gaussians that matter


def test_outputs_are_the_same_with_and_without_grad(device):
    scene = random_scene(seed=2, n=60, device=device)
    cam = camera_args("perspective")
    plain = rasterize(**scene, **cam, width=W, height=H, background=(0.1, 0.2, 0.3))
    leaves = {k: v.clone().requires_grad_(True) for k, v in scene.items()}
    graded = rasterize(**leaves, **cam, width=W, height=H, background=(0.1, 0.2, 0.3))
    assert graded["rgb"].requires_grad and graded["alpha"].requires_grad
    for key, value in plain.items():
        assert torch.equal(graded[key].detach(), value), key
    with torch.no_grad():
        assert not rasterize(**leaves, **cam, width=W, height=H)["rgb"].requires_grad


def test_frames_rendered_before_their_backward_keep_their_own_record():
    """Two views rendered with one Rasterizer, then one backward: as two separate passes."""
    scene = random_scene(seed=12, n=40)
    rast = Rasterizer("cpu")
    views = [camera_args("perspective"), camera_args("orthographic")]
    leaves = {k: v.clone().requires_grad_(True) for k, v in scene.items()}
    outs = [rast.rasterize(**leaves, **cam, width=W, height=H) for cam in views]
    sum(o["rgb"].sum() for o in outs).backward()
    together = leaves["means"].grad.clone()
    separate = torch.zeros_like(together)
    for cam in views:
        leaves = {k: v.clone().requires_grad_(True) for k, v in scene.items()}
        rast.rasterize(**leaves, **cam, width=W, height=H)["rgb"].sum().backward()
        separate += leaves["means"].grad
    assert torch.allclose(together, separate, rtol=1e-5, atol=1e-6)


def test_gradients_through_the_gsplat_backend_are_refused():
    from splatwear.errors import SplatwearError

    scene = {k: v.requires_grad_(True) for k, v in random_scene(seed=1, n=5).items()}
    with pytest.raises(SplatwearError, match="backend = 'warp'"):
        Rasterizer("cpu", RenderConfig(backend="gsplat")).rasterize(**scene, **camera_args("perspective"), width=W, height=H)
