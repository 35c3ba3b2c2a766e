"""``splatwear bench body``: what posing the avatar costs, and how well its capsules fit.

Times :meth:`splatwear.body.Body.pose` (forward kinematics + sparse linear blend skinning), with
and without its triangle normals, for one frame and for a batch of frames, as the median over repeats after
warm-up, next to anny's own forward pass on the same deltas. Random poses: every bone turned by
up to 0.5 rad about a random axis (fixed seed).
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

__all__ = ["DESCRIPTION", "add_arguments", "run", "to_markdown", "BodyBenchOptions", "options_from_args"]

DESCRIPTION = "posing cost of the body (ms per frame, single and batched) and capsule fit"


@dataclass
class BodyBenchOptions:
    """What ``splatwear bench body`` times (the command-line options; see ``--help``)."""

    device: str = "cpu"
    frames: int = 64  # frames per batched call
    repeats: int = 20  # timed repeats; the median is reported
    warmup: int = 3  # untimed calls first
    threads: int = 1  # torch CPU threads while timing


def add_arguments(parser) -> None:
    d = BodyBenchOptions()
    parser.add_argument("--frames", type=number(int, 1), default=d.frames, help="frames per batched call (default 64)")
    parser.add_argument("--repeats", type=number(int, 1), default=d.repeats, help="timed repeats; the median is reported (default 20)")
    parser.add_argument("--warmup", type=number(int, 0), default=d.warmup, help="untimed calls first (default 3)")
    parser.add_argument(
        "--threads", type=int, default=d.threads, help="torch CPU threads while timing (default 1: steady on a shared machine)"
    )


def options_from_args(args) -> BodyBenchOptions:
    """The parsed command line as :class:`BodyBenchOptions`."""
    return fill_options(BodyBenchOptions, args)



def _median_ms(fn, repeats: int, warmup: int, device: str) -> float:
    from splatwear.device import synchronize

    for _ in range(warmup):
        fn()
    synchronize(device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        synchronize(device)
        times.append((time.perf_counter() - start) * 1000.0)
    return statistics.median(times)


def _random_rotations(frames: int, bones: int, seed: int = 0):
    import numpy as np
    import torch
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(frames * bones, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(0.0, 0.5, size=(frames * bones, 1))
    matrices = Rotation.from_rotvec(axis * angle).as_matrix().reshape(frames, bones, 3, 3)
    return torch.tensor(matrices, dtype=torch.float32)


def run(options: BodyBenchOptions, config) -> dict:
    import torch

    from splatwear.body import ANNY_TO_WORLD, Body, load_anny_model
    from splatwear.body.capsules import fit_capsules
    from splatwear.errors import SplatwearError

    if options.frames < 1 or options.repeats < 1 or options.warmup < 0 or options.threads < 1:
        raise SplatwearError("bench body: --frames, --repeats and --threads must be ≥ 1, --warmup ≥ 0")
    torch.set_num_threads(options.threads)
    device = options.device
    load_before = os.getloadavg()[0]
    load_anny_model()
    start = time.perf_counter()
    body = Body(config.body, device=device)
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    fit_capsules(
        body.rest_vertices.cpu().double().numpy(),
        body.rest_joints.cpu().double().numpy(),
        body.vertex_part.cpu().numpy(),
        body.skin.cpu().numpy(),
        body.bone_names,
        config.body.capsule_cover_tolerance,
    )
    fit_s = time.perf_counter() - start

    rotations = _random_rotations(options.frames, body.num_bones).to(device)
    translation = torch.zeros((options.frames, 3), device=device)
    single = rotations[0]
    with torch.no_grad():
        ours_single = _median_ms(lambda: body.pose(single), options.repeats, options.warmup, device)
        ours_batch = _median_ms(lambda: body.pose(rotations, translation), options.repeats, options.warmup, device)
        joints_single = _median_ms(lambda: body.pose_joints(single), options.repeats, options.warmup, device)
        normals_single = _median_ms(lambda: body.pose(single).triangle_normals, options.repeats, options.warmup, device)
        normals_batch = _median_ms(
            lambda: body.pose(rotations, translation).triangle_normals, options.repeats, options.warmup, device
        )

        # anny's own forward pass (rest shape recomputed from the phenotype each call, its skinning).
        model = load_anny_model()
        C = torch.tensor(ANNY_TO_WORLD, dtype=model.dtype)
        deltas = torch.eye(4, dtype=model.dtype).repeat(options.frames, body.num_bones, 1, 1)
        deltas[..., :3, :3] = C.T @ rotations.cpu().to(model.dtype) @ C
        anny_single = _median_ms(lambda: model(pose_parameters=deltas[:1]), options.repeats, options.warmup, "cpu")
        anny_batch = _median_ms(lambda: model(pose_parameters=deltas), options.repeats, options.warmup, "cpu")

    fit = body.capsule_fit()
    return {
        "machine": machine_summary(device),
        "device": device,
        "torch_threads": torch.get_num_threads(),
        "load_average": [load_before, os.getloadavg()[0]],
        "vertices": body.num_vertices,
        "triangles": body.num_triangles,
        "bones": body.num_bones,
        "capsules": len(body.capsules),
        "frames": options.frames,
        "repeats": options.repeats,
        "build_s": build_s,
        "capsule_fit_s": fit_s,
        "pose_single_ms": ours_single,
        "pose_batch_ms": ours_batch,
        "pose_batch_ms_per_frame": ours_batch / options.frames,
        "pose_joints_single_ms": joints_single,
        "pose_normals_single_ms": normals_single,
        "pose_normals_batch_ms": normals_batch,
        "anny_single_ms": anny_single,
        "anny_batch_ms_per_frame": anny_batch / options.frames,
        "anny_dtype": str(model.dtype).replace("torch.", ""),
        "capsule_tolerance_m": config.body.capsule_cover_tolerance,
        "capsule_fit": fit,
    }


def to_markdown(result: dict) -> str:
    frames = result["frames"]
    lines = [
        "# Body posing cost (`splatwear bench body`)",
        "",
        f"{result['machine']} · torch threads {result['torch_threads']} · "
        f"1-min load average {result['load_average'][0]:.1f} before, {result['load_average'][1]:.1f} after "
        "(other jobs share the cores: quote ratios, not absolute times)",
        "",
        f"anny default body: {result['vertices']} vertices, {result['triangles']} triangles, "
        f"{result['bones']} bones, {result['capsules']} capsules. `Body(...)` built in {result['build_s']:.1f} s "
        f"(anny already loaded; capsules from the disk cache when present), a fresh capsule fit takes "
        f"{result['capsule_fit_s']:.1f} s. Random poses (each bone up to 0.5 rad), median of "
        f"{result['repeats']} repeats after warm-up.",
        "",
        "| call | ms per call | ms per frame |",
        "|---|---:|---:|",
        f"| `Body.pose`, 1 frame | {result['pose_single_ms']:.2f} | {result['pose_single_ms']:.2f} |",
        f"| `Body.pose`, {frames} frames | {result['pose_batch_ms']:.1f} | {result['pose_batch_ms_per_frame']:.2f} |",
        f"| `Body.pose_joints` (FK only), 1 frame | {result['pose_joints_single_ms']:.2f} | {result['pose_joints_single_ms']:.2f} |",
        f"| `Body.pose` + `triangle_normals`, 1 frame | {result['pose_normals_single_ms']:.2f} | {result['pose_normals_single_ms']:.2f} |",
        f"| `Body.pose` + `triangle_normals`, {frames} frames | {result['pose_normals_batch_ms']:.1f} | {result['pose_normals_batch_ms'] / frames:.2f} |",
        f"| anny forward ({result['anny_dtype']}, CPU), 1 frame | {result['anny_single_ms']:.2f} | {result['anny_single_ms']:.2f} |",
        f"| anny forward ({result['anny_dtype']}, CPU), {frames} frames | {result['anny_batch_ms_per_frame'] * frames:.1f} | {result['anny_batch_ms_per_frame']:.2f} |",
        "",
        "`Body.pose` = input checks + forward kinematics + sparse linear blend skinning (vertices, joints),"
        " float32, in our world; `triangle_normals` are computed on first access. anny's forward (no"
        " normals) also rebuilds the shaped rest mesh every call.",
        "",
        f"## Capsule fit at rest (tolerance {result['capsule_tolerance_m'] * 100:.0f} cm)",
        "",
        "| part | skin vertices | within r + tol (own capsules) | within r + tol (any capsule) | outside all capsules | median gap |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for part, row in result["capsule_fit"].items():
        lines.append(
            f"| {part} | {row['vertices']} | {row['covered']:.1%} | {row['covered_any']:.1%} | "
            f"{row['inside']:.1%} | {row['median_gap'] * 1000:.1f} mm |"
        )
    lines.append("")
    return "\n".join(lines)
