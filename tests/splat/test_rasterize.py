"""The Warp rasterizer against the dense torch reference and against closed-form footprints."""

from __future__ import annotations

import math

import pytest
import torch

from splatwear.config import RenderConfig
from splatwear.errors import SplatwearError
from splatwear.splat.camera import intrinsics_from_fov, look_at, resolve_camera
from splatwear.splat.gaussians import covariances_from
from splatwear.splat.rasterize import Rasterizer, prepare_inputs, rasterize
from splatwear.splat import reference
from splatwear.splat.sh import eval_sh

W, H = 40, 34  # not tile multiples: edge tiles are partial
EYE = (0.4, -0.3, -2.0)  # camera centre of the random scenes, looking at the origin


def random_scene(seed: int, n: int = 60, degree: int = 3, device: str = "cpu") -> dict:
    """Gaussians around the origin, some behind the camera or off-screen, of mixed sizes."""
    gen = torch.Generator().manual_seed(seed)
    means = torch.randn(n, 3, generator=gen) * torch.tensor([0.5, 0.4, 0.6])
    eye = torch.tensor(EYE)
    # Behind the camera, off-screen, and 5 mm in front of the camera (inside the near plane).
    means[:3] = torch.stack([eye * 1.25, torch.tensor([3.0, 0.0, 0.0]), eye - 0.005 * eye / eye.norm()])
    scene = {
        "means": means,
        "quats": torch.randn(n, 4, generator=gen),
        "scales": 0.01 + 0.08 * torch.rand(n, 3, generator=gen),
        "opacities": torch.rand(n, generator=gen),
        "sh": 0.4 * torch.randn(n, (degree + 1) ** 2, 3, generator=gen),
    }
    return {k: v.to(device) for k, v in scene.items()}


def camera_args(kind: str) -> dict:
    view = look_at(EYE, (0.0, 0.0, 0.0))
    if kind == "perspective":
        return {"viewmat": view, "K": intrinsics_from_fov(W, H, 55.0), "camera": "perspective"}
    return {"viewmat": view, "K": None, "camera": "orthographic", "ortho_extent": (0.9, 0.8)}


def render_both(scene, cam, config=None, device="cpu", **kw):
    rast = Rasterizer(device, config or RenderConfig())
    ours = {k: v.clone() for k, v in rast.render(**scene, **cam, width=W, height=H, **kw).items()}
    ref = reference.rasterize(**scene, **cam, width=W, height=H, **kw)
    return ours, ref


def assert_images_match(ours, ref):
    for key in ("rgb", "alpha", "final_T"):
        assert (ours[key] - ref[key]).abs().max().item() <= 1e-3, key
    assert (ours["depth"] - ref["depth"]).abs().max().item() <= 1e-3 * ref["depth"].abs().max().clamp(min=1.0).item()
    for key in ("dominant_id", "last_id"):
        assert (ours[key] == ref[key]).float().mean().item() >= 0.99, key


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_matches_reference(device, kind, degree):
    scene = random_scene(seed=degree, device=device)
    ours, ref = render_both(scene, camera_args(kind), device=device, sh_degree=degree, background=(0.2, 0.5, 0.9))
    assert ref["alpha"].gt(0).float().mean() > 0.2  # the scene covers a good part of the image
    assert ref["dominant_id"].max() >= 3  # culled Gaussians 0..2 aside, others are drawn
    assert_images_match(ours, ref)
    for culled in (0, 2):  # behind the camera / in front of the near plane
        assert not (ours["dominant_id"] == culled).any() and not (ours["last_id"] == culled).any()


@pytest.mark.parametrize("order", ["tile", "pixel"])
def test_both_loop_orders_match_reference(device, order):
    scene = random_scene(seed=11, n=90, device=device)
    ours, ref = render_both(scene, camera_args("perspective"), RenderConfig(composite=order), device=device)
    assert_images_match(ours, ref)


def test_cpu_threads_share_tiles_without_changing_the_image():
    scene = random_scene(seed=13, n=120)
    cam = camera_args("perspective")
    one = Rasterizer("cpu", RenderConfig(cpu_threads=1)).render(**scene, **cam, width=W, height=H)
    three = Rasterizer("cpu", RenderConfig(cpu_threads=3)).render(**scene, **cam, width=W, height=H)
    for key, value in one.items():
        assert torch.equal(three[key], value), key


def test_saturated_pixels_stop_like_the_reference(device):
    """A stack of opaque Gaussians drives T below 1e-4: the early stop (and what it leaves out)
    must match, in both loop orders."""
    gen = torch.Generator().manual_seed(21)
    n = 40
    stack = {
        "means": torch.tensor([0.0, 0.0, 0.0]) + 0.05 * torch.randn(n, 3, generator=gen),
        "quats": torch.randn(n, 4, generator=gen),
        "scales": 0.25 + 0.05 * torch.rand(n, 3, generator=gen),
        "opacities": 0.85 + 0.14 * torch.rand(n, generator=gen),
        "sh": 0.4 * torch.randn(n, 4, 3, generator=gen),
    }
    stack = {k: v.to(device) for k, v in stack.items()}
    for order in ("tile", "pixel"):
        ours, ref = render_both(stack, camera_args("perspective"), RenderConfig(composite=order), device=device)
        assert (ref["final_T"] < 1e-3).float().mean() > 0.1  # many pixels stopped early
        assert_images_match(ours, ref)


def test_projection_kernel_matches_reference(device):
    scene = random_scene(seed=5, device=device)
    cam = camera_args("perspective")
    rast = Rasterizer(device)
    rast.render(**scene, **cam, width=W, height=H)
    inputs = prepare_inputs(scene["means"], scene["quats"], scene["scales"], scene["opacities"], scene["sh"])
    proj = reference.project_gaussians(inputs, resolve_camera(cam["viewmat"], cam["K"], W, H), RenderConfig())
    n = scene["means"].shape[0]
    drawn = torch.from_numpy(rast._touched.numpy()[:n]).to(device) > 0
    assert drawn.sum() > n // 2 and bool((proj["valid"] | ~drawn).all())
    splats = rast._splats.numpy()[:n]
    for name in ("xy", "conic", "depth", "colour"):
        ours = torch.from_numpy(splats[name].copy()).to(device)[drawn]
        torch.testing.assert_close(ours, proj[name][drawn], rtol=1e-4, atol=1e-4, msg=name)


def test_tile_lists_are_depth_sorted_footprint_overlaps(device):
    scene = random_scene(seed=6, device=device)
    rast = Rasterizer(device)
    out = rast.render(**scene, **camera_args("perspective"), width=W, height=H)
    n = scene["means"].shape[0]
    splats = rast._splats.numpy()[:n]
    rect = splats["rect"] // 16 + [0, 0, 1, 1]  # half-open tile rectangle
    depth = splats["depth"]
    start, end, values = (t.cpu().numpy() for t in rast.tile_lists())
    touched = rast._touched.numpy()[:n]
    tiles_x = math.ceil(W / 16)
    for tile in range(tiles_x * math.ceil(H / 16)):
        tx, ty = tile % tiles_x, tile // tiles_x
        expected = [g for g in range(n) if touched[g] and rect[g][0] <= tx < rect[g][2] and rect[g][1] <= ty < rect[g][3]]
        expected.sort(key=lambda g: (depth[g], g))
        assert values[start[tile] : end[tile]].tolist() == expected
    # last_slot points into the pixel's tile run, at the last composited Gaussian.
    slot, last = rast.last_slot.cpu().numpy(), out["last_id"].cpu().numpy()
    assert (slot >= 0).sum() > 100 and ((slot >= 0) == (last >= 0)).all()
    rows, cols = (slot >= 0).nonzero()
    tiles = (rows // 16) * tiles_x + cols // 16
    assert ((start[tiles] <= slot[rows, cols]) & (slot[rows, cols] < end[tiles])).all()
    assert (values[slot[rows, cols]] == last[rows, cols]).all()


def test_isotropic_gaussian_footprint_is_analytic(device):
    """One isotropic Gaussian on the optical axis: centre at (cx, cy), 1σ radius² = (f·s/z)² + 0.3."""
    f, cx, cy, s, z, o = 30.0, 19.3, 16.8, 0.05, 2.0, 0.5
    K = torch.tensor([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    scene = {
        "means": torch.tensor([[0.0, 0.0, z]]),
        "quats": torch.tensor([[0.3, -0.5, 0.2, 0.7]]),
        "scales": torch.full((1, 3), s),
        "opacities": torch.tensor([o]),
        "sh": torch.zeros(1, 1, 3),
    }
    scene = {k: v.to(device) for k, v in scene.items()}
    out = rasterize(**scene, viewmat=torch.eye(4), K=K, width=W, height=H)
    sigma2 = (f * s / z) ** 2 + 0.3
    rows, cols = torch.meshgrid(torch.arange(H), torch.arange(W), indexing="ij")
    d2 = ((cols + 0.5 - cx) ** 2 + (rows + 0.5 - cy) ** 2).float().to(device)
    expected = o * torch.exp(-0.5 * d2 / sigma2)
    inside = (d2 <= 9.0 * sigma2) & (expected >= 1.0 / 255.0)
    expected = torch.where(inside, expected, torch.zeros_like(expected))
    torch.testing.assert_close(out["alpha"], expected, atol=2e-6, rtol=1e-5)
    assert out["dominant_id"][inside].eq(0).all() and out["dominant_id"][~inside].eq(-1).all()
    torch.testing.assert_close(out["depth"][inside], torch.full_like(out["depth"][inside], z))
    torch.testing.assert_close(out["rgb"][..., 0], 0.5 * out["alpha"])  # colour 0.5 (zero SH), black background


def test_off_axis_centre_is_the_projected_mean(device):
    K = intrinsics_from_fov(W, H, 50.0)
    mean = torch.tensor([[0.31, -0.17, 2.2]])
    scene = {
        "means": mean,
        "quats": torch.tensor([[1.0, 0.0, 0.0, 0.0]]),
        "scales": torch.full((1, 3), 0.15),
        "opacities": torch.tensor([0.3]),
        "sh": torch.zeros(1, 1, 3),
    }
    scene = {k: v.to(device) for k, v in scene.items()}
    alpha = rasterize(**scene, viewmat=torch.eye(4), K=K, width=W, height=H)["alpha"].cpu()
    rows, cols = torch.meshgrid(torch.arange(H) + 0.5, torch.arange(W) + 0.5, indexing="ij")
    centroid = torch.stack([(alpha * cols).sum(), (alpha * rows).sum()]) / alpha.sum()
    u = K[0, 0] * mean[0, 0] / mean[0, 2] + K[0, 2]
    v = K[1, 1] * mean[0, 1] / mean[0, 2] + K[1, 2]
    assert torch.allclose(centroid, torch.stack([u, v]), atol=0.05)


def test_background_and_transmittance(device):
    scene = random_scene(seed=3, device=device)
    cam = camera_args("perspective")
    a = rasterize(**scene, **cam, width=W, height=H, background=(0.0, 0.0, 0.0))
    b = rasterize(**scene, **cam, width=W, height=H, background=torch.tensor([1.0, 0.5, 0.25]))
    delta = torch.tensor([1.0, 0.5, 0.25], device=device)
    torch.testing.assert_close(b["rgb"] - a["rgb"], a["final_T"][..., None] * delta, atol=1e-6, rtol=0)
    torch.testing.assert_close(a["alpha"], 1.0 - a["final_T"])


@pytest.mark.parametrize("n", [0, 4])
def test_empty_or_all_culled_scene_is_background(device, n):
    scene = random_scene(seed=0, n=4, device=device)
    scene = {k: v[:n] for k, v in scene.items()}
    scene["means"] = scene["means"] * 0 + torch.tensor([0.0, 0.0, -5.0], device=device)  # all behind the camera
    out = rasterize(**scene, **camera_args("perspective"), width=W, height=H, background=(0.1, 0.2, 0.3))
    assert torch.equal(out["rgb"], torch.tensor([0.1, 0.2, 0.3], device=device).expand(H, W, 3))
    assert out["alpha"].eq(0).all() and out["depth"].eq(0).all() and out["final_T"].eq(1).all()
    assert out["dominant_id"].eq(-1).all() and out["last_id"].eq(-1).all()
    assert out["dominant_id"].dtype == torch.int64


def test_view_dirs_override_sets_the_sh_direction(device):
    scene = random_scene(seed=4, n=30, degree=2, device=device)
    cam = camera_args("perspective")
    default = rasterize(**scene, **cam, width=W, height=H)
    centre = torch.tensor(resolve_camera(cam["viewmat"], cam["K"], W, H).centre, device=device)
    same = rasterize(**scene, **cam, width=W, height=H, view_dirs=scene["means"] - centre)
    torch.testing.assert_close(same["rgb"], default["rgb"], atol=1e-5, rtol=0)
    dirs = torch.nn.functional.normalize(torch.randn(30, 3, generator=torch.Generator().manual_seed(1)), dim=-1).to(device)
    moved = rasterize(**scene, **cam, width=W, height=H, view_dirs=dirs)
    assert (moved["rgb"] - default["rgb"]).abs().max() > 0.05
    # Precomputed colours (degree-0 SH giving eval_sh(sh, dirs)) render the same image.
    colour = eval_sh(scene["sh"], dirs)
    baked = dict(scene, sh=((colour - 0.5) / 0.28209479177387814)[:, None, :])
    torch.testing.assert_close(moved["rgb"], rasterize(**baked, **cam, width=W, height=H)["rgb"], atol=1e-5, rtol=0)


def test_config_sh_off_renders_degree_zero(device):
    scene = random_scene(seed=12, n=30, degree=3, device=device)
    cam = camera_args("perspective")
    off = Rasterizer(device, RenderConfig(sh=False)).render(**scene, **cam, width=W, height=H)
    torch.testing.assert_close(off["rgb"], rasterize(**scene, **cam, width=W, height=H, sh_degree=0)["rgb"])


def test_covars_path_equals_quats_scales(device):
    scene = random_scene(seed=8, device=device)
    cam = camera_args("perspective")
    a = rasterize(**scene, **cam, width=W, height=H)
    covars = covariances_from(scene["quats"], torch.log(scene["scales"]))
    b = rasterize(**dict(scene, quats=None, scales=None), **cam, width=W, height=H, covars=covars)
    for key in ("rgb", "alpha", "depth"):
        torch.testing.assert_close(a[key], b[key], atol=1e-5, rtol=1e-5)
    assert (a["dominant_id"] == b["dominant_id"]).float().mean() >= 0.99


def test_rigid_motion_of_scene_and_camera_leaves_the_image(device):
    """Rotate + translate the world (means, covariances F Σ Fᵀ with F = Q) and the camera with
    it; SH directions rotated back into the rest frame (what skinning supplies) → same image."""
    from splatwear.splat.camera import camera_centre
    from splatwear.core import quat_to_matrix

    scene = random_scene(seed=14, n=50, degree=3, device=device)
    cam = camera_args("perspective")
    before = rasterize(**scene, **cam, width=W, height=H)
    q = quat_to_matrix(torch.tensor([0.8, 0.3, -0.4, 0.2])).to(device)
    shift = torch.tensor([0.3, -1.0, 2.0], device=device)
    motion = torch.eye(4, device=device)
    motion[:3, :3], motion[:3, 3] = q, shift
    means = scene["means"] @ q.T + shift
    covars = q @ covariances_from(scene["quats"], torch.log(scene["scales"])) @ q.T
    viewmat = cam["viewmat"].to(device) @ torch.linalg.inv(motion)
    dirs = (means - camera_centre(viewmat)) @ q  # Qᵀ d per row
    moved = rasterize(
        means, None, None, scene["opacities"], scene["sh"], viewmat, cam["K"], W, H, view_dirs=dirs, covars=covars
    )
    for key in ("rgb", "alpha", "final_T"):
        torch.testing.assert_close(moved[key], before[key], atol=2e-4, rtol=0)
    assert (moved["dominant_id"] == before["dominant_id"]).float().mean() >= 0.99


def test_orthographic_extent_equals_pixels_per_metre_K(device):
    scene = random_scene(seed=9, device=device)
    view = camera_args("orthographic")["viewmat"]
    a = rasterize(**scene, viewmat=view, K=None, width=W, height=H, camera="orthographic", ortho_extent=(0.8, 0.5))
    K = torch.tensor([[W / 1.6, 0.0, W / 2], [0.0, H / 1.0, H / 2], [0.0, 0.0, 1.0]])
    b = rasterize(**scene, viewmat=view, K=K, width=W, height=H, camera="orthographic")
    torch.testing.assert_close(a["rgb"], b["rgb"], atol=1e-5, rtol=0)


def test_buffers_reused_across_sizes_give_fresh_results(device):
    rast = Rasterizer(device)
    small, big = random_scene(seed=1, n=20, device=device), random_scene(seed=2, n=200, device=device)
    cam = camera_args("perspective")
    rast.render(**big, **cam, width=W + 20, height=H + 10)
    again = {k: v.clone() for k, v in rast.render(**small, **cam, width=W, height=H).items()}
    fresh = Rasterizer(device).render(**small, **cam, width=W, height=H)
    for key, value in fresh.items():
        assert torch.equal(again[key], value), key


@pytest.mark.parametrize(
    "change, message",
    [
        ({"quats": torch.zeros(5, 3)}, "quats"),
        ({"sh": torch.zeros(6, 5, 3)}, "sh"),
        ({"opacities": torch.zeros(6, 1)}, "opacities"),
        ({"quats": None}, "covars"),
    ],
)
def test_bad_inputs_raise_clear_errors(change, message):
    scene = dict(random_scene(seed=0, n=6), **change)
    with pytest.raises(SplatwearError, match=message):
        rasterize(**scene, **camera_args("perspective"), width=W, height=H)


def test_bad_camera_raises():
    scene = random_scene(seed=0, n=6)
    with pytest.raises(SplatwearError, match="sh_degree"):
        rasterize(**scene, **camera_args("perspective"), width=W, height=H, sh_degree=4)
    with pytest.raises(SplatwearError, match="camera"):
        rasterize(**scene, viewmat=torch.eye(4), K=torch.eye(3), width=W, height=H, camera="fisheye")
    with pytest.raises(SplatwearError, match="ortho_extent"):
        rasterize(**scene, viewmat=torch.eye(4), K=None, width=W, height=H, camera="orthographic", ortho_extent=(1.0, -1.0))
    with pytest.raises(SplatwearError, match="viewmat"):
        rasterize(**scene, viewmat=torch.eye(3), K=torch.eye(3), width=W, height=H)


def test_look_at_axes_are_opencv():
    view = look_at((0.0, 1.0, 3.0), (0.0, 1.0, 0.0))  # on +Z looking at −Z, Y up
    rot = view[:3, :3]
    assert torch.allclose(rot @ rot.T, torch.eye(3), atol=1e-6)
    assert torch.allclose(rot[2], torch.tensor([0.0, 0.0, -1.0]))  # forward
    assert torch.allclose(rot[1], torch.tensor([0.0, -1.0, 0.0]))  # screen y is down
    assert torch.allclose(rot[0], torch.tensor([1.0, 0.0, 0.0]), atol=1e-6)  # screen x is right: +X world
    assert torch.allclose(view[:3, :3] @ torch.tensor([0.0, 1.0, 3.0]) + view[:3, 3], torch.zeros(3), atol=1e-6)


def test_kernels_compile_for_cuda(tmp_path):
    """The CUDA path of the one kernel source compiles (ahead of time, sm_90 PTX via Warp's NVRTC),
    so machines without a GPU still check it."""
    import warp as wp

    import splatwear.splat.kernels as kernels

    artifacts = wp.compile_aot_module(kernels, arch=90, module_dir=tmp_path, use_ptx=True)
    assert artifacts and all(p.is_file() and p.stat().st_size > 0 for p in artifacts)


def test_bench_render_command_writes_tables_and_png(tmp_path):
    import json

    from splatwear.cli import main

    out = tmp_path / "render.json"
    argv = ["bench", "render", "--device", "cpu", "--sizes", "3000", "--resolutions", "64", "--repeats", "1"]
    assert main([*argv, "--skip-skinning", "--json", str(out), "--md", str(tmp_path / "render.md")]) == 0
    result = json.loads(out.read_text())
    (case,) = result["cases"]
    assert case["gaussians"] == 3000 and case["resolution"] == 64 and case["intersections"] > 0
    assert case["ms_1_thread"] > 0 and set(case["stages_cpu_ms"]) == {"project", "sort_depth", "bin", "sort_tiles", "ranges", "composite"}
    assert "| 3,000 | 64² |" in (tmp_path / "render.md").read_text()
    import imageio.v3 as iio

    image = iio.imread(result["png"])
    assert image.shape == (512, 512, 3) and image.min() < 100 and image.max() == 255  # garment on white
