"""Write ``solver_golden.npz``: a short cloth run whose positions the solver must reproduce bit for bit.

Three nested sleeves on a tapered arm that starts partly inside the inner sleeve and bobs by
3 cm every frame (capsule contacts, starting penetration, layer springs on two layers), 16
frames. The inputs are stored with the result (float32), so the test does not depend on how
the scene generator rounds. Regenerate only when the solver's arithmetic is meant to change
(``PYTHONPATH=. python tests/data/sim/make_solver_golden.py``); the committed file was made by
the solver of commit d6bdd1e (before the issue-17 second-round speed-ups).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
FRAMES = 16


def run(garments, joints, frames: int = FRAMES) -> np.ndarray:
    """Positions (P,3) after ``frames`` frames, the joints alternating between rest and raised by 3 cm."""
    sys.path.insert(0, str(HERE.parents[1] / "sim"))
    from cloth_scenes import CapsuleSet

    from splatwear.config import SimConfig
    from splatwear.sim import ClothSolver

    capsules = CapsuleSet.of([(0, 1)], [(0.065, 0.045)])
    moving = joints + torch.tensor([0.0, 0.03, 0.0])
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    for f in range(frames):
        solver.step(joints if f % 2 else moving, moving if f % 2 else joints)
    return solver.positions.numpy().copy()


def main() -> None:
    sys.path.insert(0, str(HERE.parents[1] / "sim"))
    from cloth_scenes import sleeve_scene

    garments, _, joints = sleeve_scene(layers=3, around=16, rows=6)
    garments = [(v.astype(np.float32), f.astype(np.int32), {}) for v, f, _ in garments]
    positions = run(garments, joints)
    arrays = {"joints": joints.numpy(), "positions": positions}
    for g, (v, f, _) in enumerate(garments):
        arrays[f"vertices{g}"], arrays[f"triangles{g}"] = v, f
    np.savez_compressed(HERE / "solver_golden.npz", **arrays)
    print(f"wrote {HERE / 'solver_golden.npz'}: {len(positions)} particles after {FRAMES} frames")


if __name__ == "__main__":
    main()
