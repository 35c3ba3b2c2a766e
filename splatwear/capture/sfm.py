"""Camera poses of chosen frames by structure from motion on the CPU (pycolmap, extra
``capture``).

SIFT features on every frame (one shared camera for video frames, one per photo otherwise),
matching of image pairs, geometric verification, incremental mapping; the model with the most
registered frames is kept and written as a COLMAP binary model (``sparse/0``) beside the frames,
so that :func:`splatwear.capture.dataset.load_colmap` reads it like any COLMAP project.

Pairs: exhaustive for small photo sets; otherwise sequential (each frame with the next
``sequential_overlap`` and with jumps of 2^k frames) plus loop closure by matching every
``loop_every``-th frame with all other such frames (pycolmap's own loop detection needs a
vocabulary-tree file that is not bundled, so this keyframe matching stands in for it). After
mapping, observations that reproject farther than
``final_max_reproj_error`` px are removed and the model gets one more global bundle adjustment.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.capture.dataset import import_pycolmap
from splatwear.config import PrepareConfig
from splatwear.console import quiet_native_output
from splatwear.errors import SplatwearError
from splatwear.progress import progress_bar

__all__ = ["SfmResult", "sequential_pairs", "run_sfm"]


@dataclass
class SfmResult:
    """What SfM recovered: ``model_dir`` (COLMAP binary model), ``registered`` / ``dropped``
    frame names, the mean reprojection error (px), point count, timings (s) and how many
    observations the final filter removed."""

    model_dir: Path
    registered: list[str]
    dropped: list[str]
    reprojection_error: float
    points: int
    timings: dict = field(default_factory=dict)
    removed_observations: int = 0  # observations removed by the final reprojection-error filter

    @property
    def registered_fraction(self) -> float:
        return len(self.registered) / max(1, len(self.registered) + len(self.dropped))


def sequential_pairs(names: list[str], overlap: int, loop_every: int) -> list[tuple[str, str]]:
    """Image pairs for a video: each frame with the next ``overlap`` frames and with the frames
    2^k ahead (k ≥ log2 overlap), plus every ``loop_every``-th frame with every other such frame
    (loop closure). Each unordered pair once, in a stable order."""
    n = len(names)
    pairs: set[tuple[int, int]] = set()
    for i in range(n):
        for d in range(1, overlap + 1):
            if i + d < n:
                pairs.add((i, i + d))
        d = max(1, overlap) * 2
        while i + d < n:
            pairs.add((i, i + d))
            d *= 2
    if loop_every > 0:
        keys = list(range(0, n, loop_every))
        pairs.update((a, b) for j, a in enumerate(keys) for b in keys[j + 1 :])
    return [(names[a], names[b]) for a, b in sorted(pairs)]


def run_sfm(image_dir: Path, names: list[str], work: Path, config: PrepareConfig, video: bool,
            show_progress: bool | None = None) -> SfmResult:  # fmt: skip
    """SfM of the images ``names`` (file names in ``image_dir``) into ``work`` (database and
    ``sparse/0``). ``video``: one shared camera and sequential + loop pairs; otherwise one camera
    per photo and exhaustive pairs up to ``config.exhaustive_below`` photos. COLMAP's log shows
    only with ``--verbose`` (:func:`~splatwear.console.quiet_native_output`; setting
    ``pycolmap.logging.minloglevel`` does not silence it); a bar counts the frames the mapper
    registers."""
    pycolmap = import_pycolmap()
    with quiet_native_output():
        return _run_sfm(pycolmap, image_dir, names, work, config, video, show_progress)


def _run_sfm(pycolmap, image_dir: Path, names: list[str], work: Path, config: PrepareConfig, video: bool,
             show_progress: bool | None) -> SfmResult:  # fmt: skip
    work.mkdir(parents=True, exist_ok=True)
    database = work / "database.db"
    database.unlink(missing_ok=True)
    timings = {}
    t0 = time.perf_counter()
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = config.camera_model
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = config.threads
    extraction.max_image_size = config.sfm_long_side
    extraction.sift.max_num_features = config.max_features
    camera_mode = pycolmap.CameraMode.SINGLE if video else pycolmap.CameraMode.PER_IMAGE
    pycolmap.extract_features(database, image_dir, image_names=names, camera_mode=camera_mode, reader_options=reader,
                              extraction_options=extraction, device=pycolmap.Device.cpu)  # fmt: skip
    timings["features"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = config.threads
    if not video and len(names) <= config.exhaustive_below:
        pycolmap.match_exhaustive(database, matching_options=matching, device=pycolmap.Device.cpu)
        timings["pairing"] = "exhaustive"
    else:
        pairs = sequential_pairs(names, config.sequential_overlap, config.loop_every if video else 0)
        pair_file = work / "pairs.txt"
        pair_file.write_text("".join(f"{a} {b}\n" for a, b in pairs))
        pairing = pycolmap.ImportedPairingOptions()
        pairing.match_list_path = str(pair_file)
        pycolmap.match_image_pairs(database, matching_options=matching, pairing_options=pairing, device=pycolmap.Device.cpu)
        timings["pairing"] = f"sequential + loop, {len(pairs)} pairs"
    timings["matching"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    options = pycolmap.IncrementalPipelineOptions()
    options.num_threads = config.threads
    options.random_seed = 0
    options.mapper.init_min_num_inliers = config.init_min_inliers
    options.mapper.abs_pose_min_num_inliers = config.register_min_inliers
    with progress_bar(len(names), "SfM: registering frames", enabled=show_progress) as bar:
        models = pycolmap.incremental_mapping(database, image_dir, work / "models", options=options,
                                              next_image_callback=lambda: bar.update(1))  # fmt: skip
    timings["mapping"] = time.perf_counter() - t0
    if not models:
        raise SplatwearError(f"SfM registered none of the {len(names)} frames: film the garment with more texture in view, "
                             "slower, and all around")  # fmt: skip
    best = max(models.values(), key=lambda rec: rec.num_reg_images())
    removed = 0
    if config.final_max_reproj_error > 0:
        t0 = time.perf_counter()
        removed = _drop_far_observations(best, config.final_max_reproj_error)
        options = pycolmap.BundleAdjustmentOptions()
        options.print_summary = False
        pycolmap.bundle_adjustment(best, options)
        timings["final_adjustment"] = time.perf_counter() - t0
    model_dir = work / "sparse" / "0"
    model_dir.mkdir(parents=True, exist_ok=True)
    best.write_binary(str(model_dir))
    registered = sorted(im.name for im in best.images.values() if _is_registered(im))
    dropped = [n for n in names if n not in set(registered)]
    return SfmResult(model_dir, registered, dropped, float(best.compute_mean_reprojection_error()), int(best.num_points3D()), timings,
                     removed)  # fmt: skip


def _drop_far_observations(reconstruction, max_error: float) -> int:
    """Remove from ``reconstruction`` every observation whose reprojection error exceeds
    ``max_error`` px (a point left with fewer than two goes); returns how many were removed."""
    far = []
    for point_id, point in reconstruction.points3D.items():
        for element in point.track.elements:
            image = reconstruction.images[element.image_id]
            uv = reconstruction.cameras[image.camera_id].img_from_cam(image.cam_from_world() * point.xyz)
            if uv is None or np.linalg.norm(uv - image.points2D[element.point2D_idx].xy) > max_error:
                far.append((point_id, element.image_id, element.point2D_idx))
    for point_id, image_id, point2d in far:
        if reconstruction.exists_point3D(point_id):
            if reconstruction.points3D[point_id].track.length() <= 2:
                reconstruction.delete_point3D(point_id)
            else:
                reconstruction.delete_observation(image_id, point2d)
    return len(far)


def _is_registered(image) -> bool:
    has_pose = getattr(image, "has_pose", None)
    return bool(has_pose() if callable(has_pose) else has_pose) if has_pose is not None else True
