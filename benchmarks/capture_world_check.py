"""A capture build's world stage against a synthetic clip's truth (benchmarks/capture_mannequins.md).

    python benchmarks/capture_world_check.py WORK CLIP

WORK: the build's work folder (``dataset/`` and ``world.json``: what ``bench capture
--mannequins`` leaves under ``--work``); CLIP: the ``capture synth --video`` folder
(``truth.json``). The truth's similarity from the SfM frame into the clip's true frame is the
least-squares one (Umeyama) taking the posed frames' SfM camera centres onto the true ones; the
build's is compared with it: scale over the truth's, the yaw and the tilt left, the cameras' median
distance from their true centres, and the share of the orbited points outside the garment masks.
"""

from __future__ import annotations

import json
import sys

import numpy as np


def true_similarity(sfm: np.ndarray, true: np.ndarray):
    """Least-squares similarity (Umeyama) with s R sfm + t ≈ true, both (N, 3)."""
    from splatwear.capture.world import Similarity

    ms, mt = sfm.mean(0), true.mean(0)
    u, singular, vt = np.linalg.svd((true - mt).T @ (sfm - ms) / len(sfm))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ d @ vt
    scale = float(np.trace(np.diag(singular) @ d) / ((sfm - ms) ** 2).sum(1).mean())
    return Similarity(scale, rotation, mt - scale * rotation @ ms)


def check(work: str, clip: str) -> dict:
    import torch

    from splatwear.capture.build import _orbited_points
    from splatwear.capture.dataset import load_dataset
    from splatwear.capture.trainer import inside_masks
    from splatwear.capture.world import Similarity
    from splatwear.config import Config

    data = load_dataset(f"{work}/dataset")
    truth = json.loads(open(f"{clip}/truth.json").read())
    world = json.loads(open(f"{work}/world.json").read())

    def centre(viewmat) -> np.ndarray:
        v = np.asarray(viewmat, dtype=np.float64)
        return -v[:3, :3].T @ v[:3, 3]

    sfm = np.stack([v.camera.centre.double().numpy() for v in data.views])
    true = np.stack([centre(truth["video"]["cameras"][int(v.name)]["viewmat"]) for v in data.views])
    ideal, sim = true_similarity(sfm, true), Similarity.from_dict(world["similarity"])
    error = ideal.inverse().then(sim)  # the true frame → the build's world
    points = _orbited_points(data, Config())
    outside = ~inside_masks(points, data.views, 0.5).numpy()
    body = world.get("mannequin") or {}
    return {"scale_over_truth": round(sim.scale / ideal.scale, 4),
            "yaw_off_deg": round(float(np.degrees(np.arctan2(error.rotation[0, 2], error.rotation[2, 2]))), 1),
            "tilt_left_deg": round(float(np.degrees(np.arccos(min(1.0, error.rotation[1, 1])))), 1),
            "camera_error_median_mm": round(float(1000 * np.median(np.linalg.norm(sim.points(sfm) - true, axis=1))), 1),
            "orbited_points": int(len(points)), "outside_garment_masks": int(outside.sum()),
            "aligned_points": world["points"], "icp_tilt_deg": world.get("tilt_deg"),
            "body_fit": "not run" if not body else ("accepted" if body["accepted"] else "not accepted"),
            "body_fit_rms_mm": None if not body else [round(1000 * body[k], 2) for k in ("trimmed_rms_before_m", "trimmed_rms_start_refined_m", "trimmed_rms_after_m")],
            "body_fit_height_m": body.get("height_m"), "body_fit_phenotype": body.get("phenotype"),
            "true_height_m": truth["mannequin"]["height_m"], "true_phenotype": truth["mannequin"]["body"]}  # fmt: skip


if __name__ == "__main__":
    print(json.dumps(check(sys.argv[1], sys.argv[2]), indent=1))
