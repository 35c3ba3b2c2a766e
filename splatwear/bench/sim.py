"""``splatwear bench sim``: XPBD cloth cost and quality for 1, 2 and 3 layered garments.

Each case dresses the rest body in garments (inner → outer), plays the procedural walk (with
its blend-in from rest) and reports the median wall time of :meth:`ClothSolver.step` per
1/40 s frame after warm-up (lowest of ``--repeats`` replays: the machine is shared), and,
sampled every ``--sample-every`` frames of the first replay: mean edge strain,
the fraction of particles inside a capsule (deeper than the collision thickness) and the
fraction of outer-garment particles inside the garment just beneath. Every case runs with the
layer springs on and off. On the CPU each case is also timed with ``sim.cpu_threads`` = 1 (the
solver on the calling thread only), its replays alternated with the two-thread ones, and the
final positions of the two compared. Garments come from the sample wardrobe (built into the cache on
first use), or from the procedural meshes of its items when the wardrobe cannot be built.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "cloth simulation: ms per frame, stretch, tunnelling, layer penetration (1-3 garments, springs on/off)"

# inner → outer, sample-wardrobe names; bad_books + longsleeve is the "two garments of ~2000
# particles" target case.
TARGET_MS = 10.0  # issue 17 (was 15, issue 4): two garments of ~2000 particles, one 1/40 s frame on this CPU
OUTFITS = (("bad_books",), ("bad_books", "longsleeve"), ("bad_books", "hoodie"), ("singlet", "bad_books", "hoodie"), ("singlet", "bad_books", "fur_vest"))


@dataclass
class SimBenchOptions:
    """What ``splatwear bench sim`` times (the command-line options; see ``--help``)."""

    device: str = "cpu"
    frames: int = 120  # frames timed per case after warm-up (3 s)
    warmup: int = 5  # untimed frames first (graph capture, caches)
    sample_every: int = 10  # quality metrics every N frames
    repeats: int = 2  # timed replays per case; the lowest median is reported
    outfits: str | None = None  # ';'-separated outfits of ','-separated sample garments (None: OUTFITS)
    one_thread: bool = True  # CPU: also time each case with sim.cpu_threads = 1, replays alternated


def add_arguments(parser) -> None:
    d = SimBenchOptions()
    parser.add_argument("--frames", type=number(int, 1), default=d.frames, help="frames to time per case after warm-up (default 120 = 3 s)")
    parser.add_argument("--warmup", type=number(int, 0), default=d.warmup, help="untimed frames first (graph capture, caches)")
    parser.add_argument("--sample-every", type=number(int, 1), default=d.sample_every, help="quality metrics every N frames")
    parser.add_argument("--repeats", type=number(int, 1), default=d.repeats, help="timed replays per case; the lowest median is reported (default 2)")
    parser.add_argument(
        "--outfits", default=d.outfits,
        help="';'-separated outfits of ','-separated sample garments, inner first (default: "
        + "; ".join(",".join(o) for o in OUTFITS) + ")",
    )
    parser.add_argument("--no-one-thread", dest="one_thread", action="store_false",
                        help="do not also time each case with sim.cpu_threads = 1 (CPU)")


def options_from_args(args) -> SimBenchOptions:
    """The parsed command line as :class:`SimBenchOptions`."""
    return fill_options(SimBenchOptions, args)



def _wardrobe(config):
    """``({name: path}, None)`` of the built sample wardrobe, or ``(None, reason)`` when it cannot be built."""
    from splatwear.errors import SplatwearError
    from splatwear.garment import sample_wardrobe

    try:
        return sample_wardrobe(scale="cpu", config=config.garment, body_config=config.body), None
    except SplatwearError as exc:
        print(f"sample wardrobe unavailable ({exc}); using the procedural meshes of its items")
        return None, str(exc)


def _garments(names, wardrobe, config, body):
    """[(name, vertices, triangles, material)] of sample-wardrobe garments (inner → outer): the
    built assets, or without a wardrobe the procedural meshes of the same items (same kind and
    vertex count, no Gaussians)."""
    from splatwear.errors import SplatwearError
    from splatwear.garment import KIND_SHAPES, WARDROBE, load_garment

    items = {item.name: item for item in WARDROBE}
    missing = [n for n in names if n not in items]
    if missing:
        raise SplatwearError(f"bench sim: unknown sample garment(s) {missing} (known: {', '.join(items)})")
    if wardrobe is not None:
        loaded = [load_garment(wardrobe[n]) for n in names]
        return [(g.name, g.vertices, g.triangles, g.material) for g in loaded]
    from splatwear.garment.procedural import BodySurface, garment_mesh, looseness_for

    surface = BodySurface(body)
    out = []
    for name in names:
        kind = items[name].kind
        v, f, _ = garment_mesh(surface, kind, looseness_for(kind), config.garment, target_vertices=items[name].vertices)
        out.append((name, v, f, KIND_SHAPES[kind].material()))
    return out


def _walk_joints(body, frames: int, config):
    from splatwear.motion.procedural import walk
    from splatwear.motion import Skeleton

    sk = Skeleton.from_rest(body.bone_names, body.bone_parents, body.rest_joints.cpu().numpy(), body.rest_vertices.cpu().numpy())
    clip = walk(sk, fps=1.0 / config.sim.dt).with_blend_in(config.motion.blend_in_seconds)
    index = [clip.frame_index(k) for k in range(frames)]
    joints = []
    for start in range(0, frames, 64):  # batched posing, in chunks to bound memory
        chunk = index[start : start + 64]
        joints.append(body.pose(clip.rotations[chunk], clip.root_translation[chunk]).joints)
    import torch

    return torch.cat(joints)


def _replay(body, garments, joints, sim_config, device, options, measure: bool):
    """One replay of the clip: (solver, wall times, process CPU times (all threads), metric samples)."""
    from splatwear.device import synchronize
    from splatwear.sim import ClothSolver

    outfit = [SimpleNamespace(name=n, vertices=v, triangles=f, material=m) for n, v, f, m in garments]
    solver = ClothSolver(outfit, body.capsules, sim_config, device, rest_joints=body.rest_joints)
    times, cpu_times, samples = [], [], []
    previous = body.rest_joints
    for k in range(len(joints)):
        synchronize(device)
        t0, c0 = time.perf_counter(), time.process_time()
        solver.step(previous, joints[k])
        synchronize(device)
        if k >= options.warmup:
            times.append(time.perf_counter() - t0)
            cpu_times.append(time.process_time() - c0)
            if measure and (k - options.warmup) % options.sample_every == 0:
                samples.append((solver.stretch(), solver.tunnel_fraction(joints[k]), solver.layer_penetration_fraction()))
        previous = joints[k]
    return solver, times, cpu_times, samples


def _run_case(body, garments, joints, sim_config, device, options):
    """Quality metrics from the first replay; times: the lowest per-replay median of ``--repeats``
    replays, and the same with one solver thread (replays alternated) where that is compared."""
    import torch

    one = dataclasses.replace(sim_config, cpu_threads=1)
    compare = options.one_thread and device == "cpu" and sim_config.cpu_threads > 1
    solver, times, cpu_times, samples = _replay(body, garments, joints, sim_config, device, options, measure=True)
    runs = {"main": [(times, cpu_times)], "one": []}
    final = {"main": solver.positions.clone()}
    schedule = []  # after the first replay: one thread, two threads, … alternated, --repeats of each
    for r in range(options.repeats):
        schedule += [("one", one)] * compare + [("main", sim_config)] * (r < options.repeats - 1)
    for key, cfg in schedule:
        s, t, c, _ = _replay(body, garments, joints, cfg, device, options, measure=False)
        runs[key].append((t, c))
        if key not in final:
            final[key] = s.positions.clone()
    def best(key):
        medians = [np.median(t) for t, _ in runs[key]]
        k = int(np.argmin(medians))
        t, c = runs[key][k]
        return medians, float(medians[k]), float(np.percentile(t, 90)), float(np.median(c))
    medians, wall, p90, cpu = best("main")
    stretch, tunnel, layer = (float(np.mean(col)) for col in zip(*samples))
    case = {
        "garments": [name for name, *_ in garments],
        "layer_springs": sim_config.layer_springs,
        "particles": solver.num_particles,
        "constraints": solver.num_constraints,
        "colours": len(solver.colour_ranges),
        "cpu_threads": sim_config.cpu_threads if device == "cpu" else None,
        "thread_shares": solver.thread_shares,
        "ms_per_frame_median": round(1e3 * wall, 3),
        "ms_per_frame_p90": round(1e3 * p90, 3),
        "cpu_ms_per_frame_median": round(1e3 * cpu, 3),
        "ms_per_frame_median_per_replay": [round(1e3 * float(m), 3) for m in medians],
        "stretch_mean": round(stretch, 5),
        "tunnel_fraction": round(tunnel, 5),
        "layer_penetration_fraction": round(layer, 5),
        "rollbacks": solver.rollbacks,
    }
    if compare:
        one_medians, one_wall, _, one_cpu = best("one")
        case.update({
            "one_thread_ms_per_frame_median": round(1e3 * one_wall, 3),
            "one_thread_cpu_ms_per_frame_median": round(1e3 * one_cpu, 3),
            "one_thread_ms_per_frame_median_per_replay": [round(1e3 * float(m), 3) for m in one_medians],
            "one_thread_same_positions": bool(torch.equal(final["main"], final["one"])),
        })
    return case


def run(options: SimBenchOptions, config) -> dict:
    from splatwear.body import Body

    outfits = OUTFITS if not options.outfits else tuple(tuple(k.strip() for k in o.split(",")) for o in options.outfits.split(";"))
    body = Body(config.body, device=options.device)
    frames = options.warmup + options.frames
    joints = _walk_joints(body, frames, config)
    wardrobe, failure = _wardrobe(config)
    source = "sample wardrobe (cpu scale)" if wardrobe is not None else f"procedural meshes of the sample-wardrobe items (wardrobe build failed: {failure})"
    cases = []
    for names in outfits:
        garments = _garments(names, wardrobe, config, body)
        for springs in (True, False):
            sim_config = dataclasses.replace(config.sim, layer_springs=springs)
            case = _run_case(body, garments, joints, sim_config, options.device, options)
            print(f"{'+'.join(case['garments'])} springs {'on' if springs else 'off'}: {case['particles']} particles, "
                  f"{case['ms_per_frame_median']:.1f} ms/frame ({case['cpu_ms_per_frame_median']:.1f} ms CPU"
                  + (f"; one thread {case['one_thread_ms_per_frame_median']:.1f}" if "one_thread_ms_per_frame_median" in case else "") + "), "
                  f"tunnel {case['tunnel_fraction']:.2%}, layer penetration {case['layer_penetration_fraction']:.2%}, rollbacks {case['rollbacks']}")
            cases.append(case)
    import os

    return {
        "device": options.device,
        "machine": machine_summary(options.device),
        "load_average_1min_after": round(os.getloadavg()[0], 2),
        "substeps": config.sim.substeps,
        "dt": config.sim.dt,
        "frames": options.frames,
        "repeats": options.repeats,
        "motion": f"procedural walk after a {config.motion.blend_in_seconds:g} s blend-in from rest",
        "garment_source": source,
        "cases": cases,
    }


def _shares(shares) -> str:
    """'a, b \\| c' for the two-thread frame's shares, 'no' where the substeps stay on one thread."""
    return "no" if not shares else " \\| ".join(", ".join(names) for names in shares)


def to_markdown(result: dict) -> str:
    lines = [
        "# Cloth simulation benchmark",
        "",
        f"`splatwear bench sim` — {result['machine']}.",
        f"{result['substeps']} substeps per {result['dt']:.4f} s frame, {result['frames']} timed frames of a {result['motion']}, "
        f"replayed {result['repeats']}× per case (times: the replay with the lowest median; quality: the first replay); "
        f"garments from the {result['garment_source']}. "
        f"Machine load (1-min average) at the end of the run: {result['load_average_1min_after']} — other jobs share the cores, so wall times are upper bounds; "
        "CPU ms/frame is the process CPU time of all threads (Warp runs CPU kernels on the thread that launches them; with `sim.cpu_threads` = 2 the solver runs "
        "the layer query, and the inner garments' substeps where the outfit splits evenly (the split column), on a second thread): the work, which exceeds an idle machine's wall time by the overlapped part.",
        "Stretch = mean |L/L₀ − 1| over edges; tunnel = particles inside a capsule (deeper than the collision thickness); "
        "layer penetration = outer-garment particles inside the garment beneath. Quality columns are means over frames sampled every few frames.",
        "",
        "| garments (inner → outer) | layer springs | particles | substeps split (inner \\| outer) | ms/frame (median) | ms/frame (p90) | CPU ms/frame, all threads (median) "
        "| one thread: ms/frame (median) | two threads / one | same positions | stretch | tunnel | layer penetration | rollbacks |",
        "|---|---|---:|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    target = [c for c in result["cases"] if c["garments"] == list(OUTFITS[1]) and c["layer_springs"]]
    if target:
        t = target[0]
        def verdict(ms: float) -> str:
            return "meets it" if ms <= TARGET_MS else f"misses by {ms - TARGET_MS:.2f} ms"

        lines[3:3] = [
            f"Target: ≤ {TARGET_MS:g} ms per frame for two garments of ~2000 particles each with layer springs "
            f"({' + '.join(OUTFITS[1])}, {t['particles']} particles): {t['ms_per_frame_median']:.2f} ms median wall, "
            f"{t['cpu_ms_per_frame_median']:.2f} ms CPU (all threads) — wall {verdict(t['ms_per_frame_median'])}"
            + (f"; with one solver thread, in the same run, {t['one_thread_ms_per_frame_median']:.2f} ms ({verdict(t['one_thread_ms_per_frame_median'])}). "
               if "one_thread_ms_per_frame_median" in t else ". ")
            + "Repeated runs on the shared machine vary by about ±30 %.",
            "",
        ]
    for c in result["cases"]:
        one = c.get("one_thread_ms_per_frame_median")
        compared = (f"{one:.2f} | {c['ms_per_frame_median'] / one:.2f} | {'yes' if c['one_thread_same_positions'] else '**no**'}"
                    if one else " |  | ")
        lines.append(
            f"| {', '.join(c['garments'])} | {'on' if c['layer_springs'] else 'off'} | {c['particles']} | {_shares(c.get('thread_shares'))} | {c['ms_per_frame_median']:.2f} | "
            f"{c['ms_per_frame_p90']:.2f} | {c['cpu_ms_per_frame_median']:.2f} | {compared} | {c['stretch_mean']:.2%} | {c['tunnel_fraction']:.2%} | "
            f"{c['layer_penetration_fraction']:.2%} | {c['rollbacks']} |"
        )
    return "\n".join(lines) + "\n"
