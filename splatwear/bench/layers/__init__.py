"""``splatwear bench layers``: quality and cost of the layer resolution, per method.

Methods: the paper's ablation (naive, single_view_visible, single_view_processed), Algorithm 1
as docs/design.md reads it (``ours_paper``), ``ours`` (ours_paper with the ``LayerConfig``
extensions as configured), the candidate extension sets ``ours`` is chosen from, and the
paper's Fig. 8 level-set baselines (``levelset_inside`` = A, ``levelset_exact`` = B).

Two scene sets with the same metrics, so that nothing reported is tuned on what it reports:

- the **tuning set** picks the level-set offsets (a grid, best mean leak + hole) and the
  candidate extension set (best mean leak + hole + positive flicker);
- the **held-out set** (other garments, seeds, cameras and motions) is what is reported.

Scenes (``--scene sample``, the anny body with sample-wardrobe garments):

- *bumps*: body at rest, the second-outermost garment pushed out through the outermost by
  smooth bumps and narrow spikes along its normals (1–4 cm beyond it); seeds × cameras around
  the avatar, each frame on its own (history cleared);
- *posed bumps*: the same on simulated states of a motion (springs on), e.g. walk frames with the
  arms down against the torso;
- *sequence*: garments simulated through :class:`splatwear.tryon.session.Session` with the
  cloth–cloth layer springs on (the correct state) and off; the outermost garment of the
  springs-on run with the inner garments of the springs-off run; a static camera; leak scored
  only where the correct image shows the outermost garment (leak and hole); flicker = label changes between
  consecutive frames minus the correct sequence's (docs/design.md).

``--part sequence --sequence-garments singlet,PATH.garment,fur_vest``: only one sequence of the
given outfit (sample names or ``.garment`` paths, e.g. an imported or captured garment; inner →
outer), every ablation method and ``ours`` scored on it (no tuning: the level-set baselines,
whose offsets come from the tuning set, are left out).

``--part lower``: the outfits with a bottom (issue 31; ``scenes.LOWER_BODY``): bumps on
singlet < jeans < bad_books (the tee over the waistband) and singlet < bad_books < jeans (tucked
in), jeans < skirt (the sample jeans are cut 1 cm off the skin) and four layers, scored like the held-out bump scenes with every reported
method (level-set offsets and ``ours``' extensions as configured: no tuning). Bumps only where the outer
garment covers the inner one (``--lower-bumps covered``, default): a bump of the tee above the jeans'
rim goes into the open, not through the jeans, and the unbumped truth is then not the right picture
of it (``near`` keeps it, as the upper held-out scenes do).

``--scene synthetic``: bumps on the stand-in avatar of :mod:`splatwear.layers.synthetic`
(tuning and held-out sets differ in seeds and cameras).

Scoring: Gaussian renders (:func:`splatwear.splat.rasterize`; a pixel's label is the layer of its
dominant Gaussian where alpha ≥ 0.5; docs/design.md's leak/hole), and on the held-out bumps also
triangle-label renders (the visibility decision alone). Pictures (``--png``): per method a strip
of the same held-out frames, leaking pixels red and holes blue.

Cost: median wall-clock ms per frame of each stage on the scene's penetrated state, the calling
thread's CPU time, and ours vs ours_paper interleaved frame by frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from splatwear.bench.layers.report import to_markdown
from splatwear.bench.layers.scenes import SampleScene, SyntheticScene
from splatwear.bench.layers.scoring import CANDIDATES, LEVELSETS, REPORTED, RIG_VARIANTS, ChangeRate, cost, flicker, lower_body_part, quality, sequence_part
from splatwear.errors import SplatwearError
from splatwear.bench.registry import machine_summary
from splatwear.parsing import number

__all__ = ["DESCRIPTION", "LayersBenchOptions", "add_arguments", "options_from_args", "run", "to_markdown",
           "REPORTED", "CANDIDATES", "RIG_VARIANTS", "LEVELSETS", "ChangeRate", "flicker"]  # fmt: skip

DESCRIPTION = "layer resolution: leak/hole/flicker per method (tuning vs held-out scenes), level-set baselines, and cost"


@dataclass
class LayersBenchOptions:
    """What ``splatwear bench layers`` measures (the command-line options; see ``--help``)."""

    device: str | None = None  # None: cuda when available
    part: str = "all"  # all | quality | cost | sequence | lower
    scene: str = "sample"  # sample | synthetic
    resolutions: tuple[int, ...] = (128, 256, 512)  # cost: square layer resolutions
    strategies: tuple[str, ...] = ("kbuffer", "peel")  # cost: rasterizer strategies
    triangles: int = 35_000  # synthetic scene size
    frames: int = 20  # cost: timed frames per setting after 2 warm-up frames
    threads: int | None = None  # cost: rasterizer CPU threads (None: layers.cpu_threads)
    sequence_frames: int = 16
    sequence_warmup: int = 20
    seeds: int = 2
    cameras: int = 6
    layer_resolution: int | None = None  # None: layers.resolution_cpu / _paper
    eval_resolution: int | None = None  # None: 2 × the layer resolution
    gaussians: int = 60_000  # synthetic scene: Gaussians sampled on its triangles
    png: str | None = None  # folder for the per-method strips
    sequence_garments: tuple[str, ...] = ()  # --part sequence: the outfit, inner → outer (names or .garment paths)
    sequence_clip: str = "walk"  # --part sequence: the motion clip
    sequence_azimuth: float = 30.0  # --part sequence: the fixed camera's azimuth, degrees
    lower_bumps: str = "covered"  # --part lower: bumps only where the outer garment covers the inner one (a penetration, the truth known), or wherever it is near (as the upper held-out scenes)


def add_arguments(parser) -> None:
    d = LayersBenchOptions()
    parser.add_argument("--resolutions", default=",".join(map(str, d.resolutions)), help="comma-separated square resolutions (default 128,256,512)")
    parser.add_argument("--strategies", default=",".join(d.strategies), help="rasterizer strategies to time (kbuffer, peel)")
    parser.add_argument("--triangles", type=number(int, 1), default=d.triangles, help="synthetic scene size (default 35000)")
    parser.add_argument("--frames", type=number(int, 1), default=d.frames, help="timed frames per setting after 2 warm-up frames")
    parser.add_argument("--threads", type=number(int, 1), default=d.threads, help="CPU threads for the rasterizer (default: layers.cpu_threads)")
    parser.add_argument("--part", choices=("all", "quality", "cost", "sequence", "lower"), default=d.part,
                        help="what to measure (default all; sequence: one simulated sequence of --sequence-garments; lower: the outfits with a bottom)")
    parser.add_argument("--sequence-frames", type=number(int, 1), default=d.sequence_frames, help="scored frames per simulated sequence (default 16; the arm raise 16 more)")
    parser.add_argument("--sequence-warmup", type=number(int, 0), default=d.sequence_warmup, help="frames simulated before scoring (default 20; the arm raise 10 more)")
    parser.add_argument("--seeds", type=number(int, 1), default=d.seeds, help="tuning bumps: penetration seeds (default 2; held-out bump scenes use 2 others)")
    parser.add_argument("--cameras", type=number(int, 1), default=d.cameras, help="bump scenes: user cameras around the avatar per seed (default 6)")
    parser.add_argument("--layer-resolution", type=number(int, 16), default=d.layer_resolution, help="layer-resolution R for the quality part (default: layers.resolution_cpu / _paper)")
    parser.add_argument("--eval-resolution", type=number(int, 16), default=d.eval_resolution, help="Gaussian-render resolution for scoring (default: 2 × the layer resolution)")
    parser.add_argument("--gaussians", type=number(int, 1), default=d.gaussians, help="synthetic scene: Gaussians sampled on its triangles (default 60000)")
    parser.add_argument("--scene", choices=("sample", "synthetic"), default=d.scene,
                        help="the anny body with sample-wardrobe garments (default), or the synthetic stand-in")
    parser.add_argument("--png", metavar="DIR", default=d.png, help="write per-method strips (leak red, holes blue) of held-out frames here")
    parser.add_argument("--sequence-garments", default=",".join(d.sequence_garments), metavar="A,B,...",
                        help="--part sequence: the outfit inner → outer, sample names or .garment paths (e.g. singlet,mine.garment,fur_vest)")
    parser.add_argument("--sequence-clip", default=d.sequence_clip, help="--part sequence: motion clip (default walk)")
    parser.add_argument("--sequence-azimuth", type=float, default=d.sequence_azimuth, help="--part sequence: camera azimuth in degrees (default 30)")
    parser.add_argument("--lower-bumps", choices=("near", "covered"), default=d.lower_bumps,
                        help="--part lower: bump the inner garment only where the outer one covers it (covered, default: every bump a penetration) or wherever it lies within 5 cm of it (near, as the upper held-out scenes: above a rim too, where the unbumped truth is no longer the right picture)")


def options_from_args(args) -> LayersBenchOptions:
    """The parsed command line as :class:`LayersBenchOptions` (``--resolutions`` and
    ``--strategies`` split at commas)."""
    try:
        resolutions = tuple(int(r) for r in str(args.resolutions).split(",") if r.strip())
    except ValueError:
        raise SplatwearError(f"--resolutions: expected comma-separated integers, got {args.resolutions!r}") from None
    strategies = tuple(s.strip() for s in str(args.strategies).split(",") if s.strip())
    garments = tuple(g.strip() for g in str(args.sequence_garments).split(",") if g.strip())
    return LayersBenchOptions(
        device=getattr(args, "device", None), part=args.part, scene=args.scene, resolutions=resolutions, strategies=strategies,
        triangles=args.triangles, frames=args.frames, threads=args.threads, sequence_frames=args.sequence_frames,
        sequence_warmup=args.sequence_warmup, seeds=args.seeds, cameras=args.cameras, layer_resolution=args.layer_resolution,
        eval_resolution=args.eval_resolution, gaussians=args.gaussians, png=args.png,
        sequence_garments=garments, sequence_clip=args.sequence_clip, sequence_azimuth=args.sequence_azimuth,
        lower_bumps=args.lower_bumps,
    )  # fmt: skip


def run(options: LayersBenchOptions, config) -> dict:
    """Measure what ``options`` asks for; a JSON-ready dict (:func:`to_markdown` renders it)."""
    from splatwear.device import resolve_device

    device = resolve_device(options.device)
    if options.frames < 1 or options.seeds < 1 or options.cameras < 1:
        raise SplatwearError("--frames, --seeds and --cameras must be ≥ 1")
    if options.sequence_frames < 2 or options.sequence_warmup < 0:
        raise SplatwearError("--sequence-frames must be ≥ 2 and --sequence-warmup ≥ 0")
    if options.part == "sequence" and (len(options.sequence_garments) < 2 or options.scene != "sample"):
        raise SplatwearError("--part sequence needs --sequence-garments with at least two garments (inner → outer) on --scene sample")
    start = time.perf_counter()
    result = {"machine": machine_summary(device), "layers": config.layers.layers}
    cfg = config.layers
    res = options.layer_resolution or (cfg.resolution_cpu if device == "cpu" else cfg.resolution_paper)
    eval_res = options.eval_resolution or 2 * res
    if options.part in ("sequence", "lower"):
        from splatwear.body import Body

        if options.scene != "sample":
            raise SplatwearError(f"--part {options.part} runs on --scene sample")
        part = sequence_part if options.part == "sequence" else lower_body_part
        result.update(part(options, config, device, Body(config.body), res, eval_res))
        result["bench_seconds"] = round(time.perf_counter() - start, 1)
        return result
    if options.scene == "sample":
        from splatwear.body import Body

        body = Body(config.body)
        cost_scene = SampleScene(("singlet", "longsleeve"), eval_res, device, config, body)
    else:
        body = None
        cost_scene = SyntheticScene(options.triangles, options.gaussians, eval_res, device)
    if options.part in ("all", "quality"):
        result.update(quality(options, config, device, body, cost_scene, res, eval_res))
    if options.part in ("all", "cost"):
        result.update(cost(options, config, device, cost_scene))
    result["bench_seconds"] = round(time.perf_counter() - start, 1)
    return result
