"""A real capture: 64 photos of a skull (CC BY 4.0, ``tests/data/capture/skull``) with the
COLMAP model pycolmap's SfM made of them, loaded through ``load_dataset`` and fitted briefly."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from splatwear.capture import PosedImages, load_dataset
from splatwear.capture.prepare import automatic_masks
from splatwear.capture.trainer import GaussianTrainer, fit, initial_gaussians, scene_extent
from splatwear.config import CaptureConfig, FitConfig, PrepareConfig
from splatwear.core import Camera

pycolmap = pytest.importorskip("pycolmap")

SKULL = Path(__file__).resolve().parents[1] / "data" / "capture" / "skull"
EXIF_FOCAL_PX = 55.0 / 22.0 * 384  # 55 mm lens on the 22.0 mm wide sensor of a Canon EOS Rebel T3, at 384 px


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """One intra-op thread, as ``fit`` uses: on the shared 2-core machine two threads make the
    per-image undistortion of the loader several times slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def skull():
    return load_dataset(SKULL)


@pytest.fixture(scope="module")
def model():
    return pycolmap.Reconstruction(str(SKULL / "sparse" / "0"))


def test_loads_the_shared_camera_images_and_points(skull, model):
    assert len(skull) == 64 and len(model.cameras) == 1
    assert [v.name for v in skull.views] == sorted(p.stem for p in (SKULL / "images").glob("*.jpg"))
    k0 = skull.views[0].camera.K
    for view in skull.views:
        cam = view.camera
        assert (cam.width, cam.height) == (384, 256) and view.image.shape == (256, 384, 3)
        assert cam.distortion is None  # undistorted on load
        assert torch.equal(cam.K, k0)
        assert 0.0 <= float(view.image.min()) and float(view.image.max()) <= 1.0
    fx, fy, cx, cy = float(k0[0, 0]), float(k0[1, 1]), float(k0[0, 2]), float(k0[1, 2])
    assert fx == fy and (cx, cy) == (192.0, 128.0)
    assert 0.8 * EXIF_FOCAL_PX < fx < 1.2 * EXIF_FOCAL_PX, fx  # SfM's focal length agrees with the lens
    assert skull.points is not None and skull.points.shape == (len(model.points3D), 3) and len(skull.points) > 3000
    assert skull.point_colours.shape == skull.points.shape
    assert 0.0 <= float(skull.point_colours.min()) and float(skull.point_colours.max()) <= 1.0
    # every camera looks at the object: the points' median lies within 10° of each optical axis
    centre = skull.points.median(0).values.double()
    for view in skull.views:
        to_centre = centre - view.camera.centre.double()
        axis = view.camera.viewmat[2, :3].double()
        assert float(axis @ to_centre / to_centre.norm()) > torch.cos(torch.tensor(10.0).deg2rad()), view.name


def test_loaded_cameras_reproject_the_sfm_observations(skull, model):
    """The loader's poses and intrinsics, with COLMAP's radial term put back, land each 3D point
    on the 2D feature SfM measured for it (SfM's own mean error is 0.1 px)."""
    (colmap_cam,) = model.cameras.values()
    k = float(colmap_cam.params[3])
    assert k != 0.0
    xyz = {pid: torch.tensor(p.xyz, dtype=torch.float64) for pid, p in model.points3D.items()}
    views = {v.name: v for v in skull.views}
    errors = []
    for image in model.images.values():
        cam = views[Path(image.name).stem].camera
        distorted = Camera(cam.viewmat.double(), cam.K.double(), cam.width, cam.height, distortion=[k, 0.0, 0.0, 0.0, 0.0])
        observed = [(p.xy, p.point3D_id) for p in image.points2D if p.has_point3D()]
        pixels, z = distorted.project(torch.stack([xyz[pid] for _, pid in observed]))
        assert bool((z > 0).all())
        errors.append((pixels - torch.tensor([list(xy) for xy, _ in observed], dtype=torch.float64)).norm(dim=1))
    errors = torch.cat(errors)
    assert len(errors) > 10000
    assert float(errors.median()) < 0.3 and float(errors.quantile(0.99)) < 2.0, (float(errors.median()), float(errors.quantile(0.99)))


def test_a_short_fit_from_the_sfm_points_raises_heldout_psnr(skull, tmp_path):
    """Quarter-size images (96×64), 56 training / 8 held-out views, 200 iterations, density
    control at 100 (measured: 16.9 → 20.7 dB, SSIM 0.49 → 0.72)."""
    capture = CaptureConfig(holdout_every=8, downscale=4.0)
    config = FitConfig(iterations=200, sh_degree=0, densify_from=100, densify_every=100, eval_every=100,
                       checkpoint_every=0, max_gaussians=6000, heldout_renders=2)  # fmt: skip
    data = skull.downscaled(capture.downscale)
    train, test = data.split(capture.holdout_every)
    assert (len(train), len(test)) == (56, 8) and (test[0].camera.width, test[0].camera.height) == (96, 64)
    _, extent = scene_extent(train)
    start = initial_gaussians(data, train, config, extent, use_masks=False)
    assert torch.equal(start.means, data.points)  # SfM points are the initial Gaussians
    before = GaussianTrainer(start, train, config, extent).evaluate(test)
    result = fit(data, tmp_path / "fit", config, capture, show_progress=False)
    assert result["iterations"] == 200 and result["heldout_views"] == 8
    assert result["psnr_heldout"] > before[0] + 2.5, (before, result["psnr_heldout"])
    assert result["ssim_heldout"] > before[1] + 0.1, (before, result["ssim_heldout"])


def test_geometry_masks_keep_an_object_of_one_material_whole(skull):
    """The skull is one material on a stand, no mannequin: the colour of its top, where a
    mannequin's neck would be, is most of the object, so nothing is split off as mannequin and
    each view's mask holds the whole skull (every 4th view; with the split forced,
    ``mannequin_max_share`` = 1, its top's shades were taken: 11 % of a frame on average, 3 % at least)."""
    views = PosedImages(skull.views[::4], skull.points, skull.point_colours, skull.source, skull.metadata,
                        skull.point_track_lengths, skull.point_errors)  # fmt: skip
    masks, report = automatic_masks(views, PrepareConfig(), "geometry", show_progress=False)
    cover = [float((m >= 0.5).float().mean()) for m in masks]
    assert report["mannequin_clusters"] == 0, report
    assert min(cover) >= 0.1 and sum(cover) / len(cover) >= 0.2, [round(c, 3) for c in cover]  # measured 0.137 / 0.264
