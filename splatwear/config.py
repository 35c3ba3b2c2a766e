"""Every tunable of splatwear, one dataclass per stage, with the paper's defaults (docs/design.md).

A :class:`Config` can be read from a TOML or JSON file whose tables are the stage names
(``[sim]``, ``[layers]``, ...) and overridden with ``section.field=value`` strings
(the CLI's ``--set``). Unknown sections or fields are errors, never silently ignored.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from splatwear.errors import InputError, SplatwearError

__all__ = [
    "BodyConfig",
    "MotionConfig",
    "GarmentConfig",
    "SimConfig",
    "LayerConfig",
    "RenderConfig",
    "SessionConfig",
    "ImportConfig",
    "CaptureConfig",
    "SynthCaptureConfig",
    "PHONES",
    "with_phone",
    "FitConfig",
    "WebcamConfig",
    "FromVideoConfig",
    "PrepareConfig",
    "CaptureBuildConfig",
    "BatchConfig",
    "DrapeConfig",
    "BodyFitConfig",
    "Config",
    "load_config",
]


@dataclass
class BodyConfig:
    """The avatar: anny phenotype (each in [0, 1], anny's own scale) and visibility."""

    gender: float = 0.5  # anny: 0 male … 1 female (its variations are ordered male, female)
    age: float = 0.5  # anny's age axis (0.5 ≈ 25 years)
    muscle: float = 0.5
    weight: float = 0.5
    height: float = 0.5  # 0.5 ≈ 1.63 m
    proportions: float = 0.5
    # anny local changes (splatwear.body.anny_model.LOCAL_CHANGES), each in [-1, 1], 0 = none:
    # MakeHuman's bust / waist / hips circumference targets (the measurements fit sets them).
    bust_change: float = 0.0
    waist_change: float = 0.0
    hips_change: float = 0.0
    # Body parts whose triangles are always drawn (paper §3.4: head, hands, legs).
    always_visible: tuple[str, ...] = ("head", "hand_l", "hand_r", "thigh_l", "thigh_r", "shin_l", "shin_r", "foot_l", "foot_r")
    capsule_cover_tolerance: float = 0.01  # m: skin vertices should lie within radius + this
    measurements: str = ""  # a measurements TOML (docs/body.md): its fitted shape replaces the nine above (as --body)


@dataclass
class BodyFitConfig:
    """Fitting anny's phenotype to a person's measurements (splatwear.body.fit, docs/body.md)."""

    age_range: tuple[float, float] = (0.5, 1.0)  # anny age values searched: adults (0.5 ≈ 25 years … 1 ≈ 90)
    girth_tolerance_cm: float = 1.5  # a fitted chest / waist / hips this far from the request is reported as missed
    height_tolerance_cm: float = 0.5  # … and the height
    girth_scale_cm: float = 0.5  # residual scales: 1 unit of the least-squares cost per this many cm
    height_scale_cm: float = 0.2
    length_scale_cm: float = 1.0  # inseam, arm (optional: fitted as well as the six phenotypes allow)
    weight_scale_kg: float = 3.0  # anny's mass is volume × 980 kg/m³: the softest of the requests
    prior_weight: float = 0.02  # pull of each phenotype towards 0.5 (keeps unmeasured directions neutral)
    local_prior_weight: float = 1.0  # pull of each local change (bust / waist / hips) towards 0: used where the phenotype falls short
    step: float = 0.01  # finite-difference step in phenotype units
    max_iterations: int = 60  # least-squares residual evaluations (trust-region steps)
    start_iterations: int = 6  # … from each of the female and male starts when the gender is not given
    stop_fraction: float = 0.1  # stop once every requested height / girth is within this × its tolerance
    ftol: float = 1e-6  # relative cost / step change at which the least squares stops otherwise
    local_changes: bool = True  # also fit anny's bust / waist / hips local changes (False: the six phenotype values only)
    cache: bool = True  # keep fitted bodies under $SPLATWEAR_CACHE/bodies, keyed by the measurements


@dataclass
class MotionConfig:
    """Motion playback (splatwear.motion.playback_clip): which clip, looping, blend from rest.
    Clips are resampled to the simulation rate, 1 / ``SimConfig.dt`` (the one frame rate)."""

    blend_in_seconds: float = 1.0  # rest pose → first frame
    loop: bool = True
    clip: str = "walk"  # default clip: a built-in name (splatwear motion list) or a motion file
    joint_map: str = ""  # BVH only: a JSON file of role → joint name for joints not found by name
    show_frames: int = 6  # columns of `splatwear motion show`


@dataclass
class RetargetConfig:
    """BVH retargeting onto the avatar (splatwear.motion.bvh): the source's rest pose, its axes, feet on the floor."""

    rest_frame: int = -1  # file frame (0-based) where the source stands at rest; −1: the zero pose if it stands, else the most T/A-pose-like frame
    standing_tolerance_deg: float = 25.0  # a pose whose legs, hip line and elbows are this close (mean °) to a standing T/A pose stands
    up_snap_deg: float = 25.0  # the rest pose's up (feet → neck) this close to a file axis is taken as that axis
    left_right_margin: float = 0.05  # the thighs must rest this fraction of the hip height apart sideways to tell left from right
    ground_contact: bool = True  # the lowest sole touches y = 0 while a source foot touches its floor (False: one offset per clip)
    contact_height: float = 0.02  # m at the avatar's scale: a source foot point at most this above its rest height touches the floor


@dataclass
class GarmentConfig:
    """Procedural garments and their Gaussians."""

    target_vertices: int = 1800  # paper: 1000–2500 vertices, 2000–5000 triangles
    gaussians_per_garment_cpu: int = 30_000
    gaussians_per_garment_paper: int = 250_000
    body_gaussians_cpu: int = 60_000
    body_gaussians_paper: int = 1_200_000
    max_binding_distance: float = 0.03  # m: Gaussians farther from their triangle fail validation
    remesh_iterations: int = 6  # Botsch–Kobbelt split/collapse/flip/relax rounds
    offset_remesh_iterations: int = 2  # remesh rounds on the offset surface
    remesh_min_angle_deg: float = 15.0  # the remesher's final pass removes triangles with a smaller angle
    bridge_steps: int = 10  # smoothing steps that let the cloth span concave creases (armpits); 0: off
    crotch_bridge_steps: int = 20  # the same for trousers and shorts, whose crotch crease is sharper (shorts: largest dihedral 102° at 10 steps, 77° at 20)
    poisson_candidates: int = 20  # Bridson's k
    disc_sigma: float = 1.1  # Gaussian std in the tangent plane, × the mean spacing √(area / N)
    disc_flatness: float = 0.12  # normal std / tangent std of a surface Gaussian
    disc_opacity: float = 0.95
    fur_length: float = 0.015  # m: fur Gaussians spread up to this far off the surface
    sh_degree: int = 0  # SH degree of procedural Gaussians (higher bands zero)
    min_triangle_angle_deg: float = 1.0  # validation: smaller angles count as degenerate


@dataclass
class SimConfig:
    """XPBD cloth (paper §3.4)."""

    dt: float = 1.0 / 40.0  # s per frame: the one frame rate (motion clips are resampled to 1/dt)
    substeps: int = 30
    gravity: float = -9.81  # m/s², along world Y
    stretch_compliance: float = 1e-8  # m/N
    bend_compliance: float = 1e-5
    mass_per_area: float = 0.15  # kg/m²
    damping: float = 0.02  # fraction of velocity removed per frame
    friction: float = 0.3
    collision_thickness: float = 0.005  # m, cloth-capsule
    layer_thickness: float = 0.004  # m, one-sided spring rest distance to the inner layer
    layer_springs: bool = True  # Fig. 9 ablation switch
    layer_compliance: float = 1e-3  # m/N; stiffer (1e-7) fought pinched armpits into rollback loops
    max_speed: float = 20.0  # m/s; a particle faster over a frame (farther than max_speed · dt from its start) rolls the frame back
    kinetic_friction: float = 0.25  # default kinetic coefficient (friction above is the static one)
    iterations: int = 1  # constraint sweeps per substep (λ accumulates across them)
    capsule_candidates: int = 4  # capsules tested per particle in a substep (nearest, chosen per frame)
    capsule_margin: float = 0.02  # m: capsules whose surface stays farther than this during a frame are skipped
    max_depenetration: float = 0.0005  # m per substep (0.6 m/s): how fast a starting penetration is removed
    layer_search_radius: float = 0.03  # m: inner triangles farther than this get no layer spring
    fit_max_distance: float = 0.2  # m: a rest vertex this far from every capsule is "off the body"
    fit_far_fraction: float = 0.25  # more such vertices than this fraction → the garment does not fit
    fit_inside_fraction: float = 0.5  # more rest vertices inside capsules than this → does not fit
    min_triangle_area: float = 1e-10  # m²: smaller triangles are rejected as degenerate
    graph_capture: bool = True  # record each part of a frame (capsule set-up, layer query, substeps) as a Warp graph (CPU and CUDA)
    cpu_threads: int = 2  # CPU: 2 runs the layer query, and the inner garments' substeps beside the outer ones', on a second thread (same results; a pipelined try-on session, whose threads keep the cores busy already, sets 1)
    layer_query_second_share: float = 0.9  # cpu_threads 2: this fraction of the layer query's springs on the second thread while the first computes the capsule ends and sets up the capsules, then does the rest (the outer garments' springs cost more each; four garments' sim stage 0.9 vs 0.7: 15.35 vs 16.46 ms alternated in one run, docs/cloth.md)
    split_balance: float = 0.65  # cpu_threads 2: the substeps are split only if the larger share holds ≤ this fraction of the particles (73 % was slower than one thread; docs/cloth.md)
    color_launches: str = "auto"  # auto | per_color | fused (CPU: one serial launch in colour order)
    capsule_block_size: int = 16  # particles per block of the exact capsule pre-selection (speed only, same candidates)
    # A garment held by the waist (kind trousers, shorts, skirt): its waistband ring is tied to anchors that move with the pelvis (docs/cloth.md, "Waist attachment")
    waist_capsules: tuple[str, ...] = ("spine_lower", "spine_belly", "buttock_l", "buttock_r", "belly_l", "belly_r", "flank_l", "flank_r")  # the body's surface normal at a waistband vertex: the nearest of these at rest
    waist_frame_capsules: tuple[str, str, str] = ("spine_lower", "thigh_l", "thigh_r")  # their first joints (lower spine's root, left and right hip) carry the pelvis frame the anchors move with
    waist_compliance: float = 1e-4  # m/N: XPBD compliance of the band's elastic pull back to its allowance
    waist_slip: float = 0.01  # m: a waistband vertex moves freely this far along the body surface from its anchor
    waist_gap: float = 0.005  # m: and this far out from the body (inward the capsules stop it)
    waist_spring_free: float = 0.0  # m: a waist-held garment's particles this close to its waistband at rest get no layer spring (0: the band's own; < 0: none) — the garment beneath no longer pushes the band off its anchors
    capsule_travel_holds: tuple[str, ...] = ("waist",)  # garments held so (bottoms, on swinging legs) widen each particle's capsule margin by its own travel |v| dt; tops keep the fixed margin (results pinned bit for bit)


@dataclass
class LayerConfig:
    """Screen-space layer resolution (paper §3.1, Algorithm 1)."""

    views: str = "17"  # rig layout: "17" (paper D), "A", "B", "C", "E" or an integer count (ours_paper; ours takes views_ours)
    layers: int = 5  # k depth-peeling layers
    resolution_cpu: int = 256  # 128² leaves triangles smaller than a pixel unsampled (holes); see benchmarks/layers.md
    resolution_paper: int = 512
    depth_tolerance: float = 0.05  # ε_d, m
    normal_angle_deg: float = 70.0  # a triangle faces the camera when n·to_camera > cos(70°)
    history: int = 3  # m: draw a triangle seen in any of the last m frames
    method: str = "ours"  # ours | ours_paper | naive | single_view_visible | single_view_processed | levelset_inside | levelset_exact
    raster_strategy: str = "kbuffer"  # kbuffer (one pass, atomic-min chain) | peel (k passes); measured in docs/layers.md
    near: float = 0.01  # m: triangles with a vertex nearer the user camera than this are skipped
    frame_margin: float = 1.05  # virtual views frame the avatar's bounding sphere × this
    cpu_threads: int = 1  # CPU only: rasterize groups of views from this many Python threads at once
    # Extensions of method "ours" beyond the reading of Algorithm 1 in docs/design.md ("ours_paper" ignores them); the defaults were chosen
    # on the layer benchmark's tuning scenes (docs/layers.md, benchmarks/layers.md).
    fall_through_bad: bool = True  # a user-view top still in `bad` shows the first non-bad triangle behind it
    history_drops_bad: bool = True  # the m-frame history does not keep a triangle that is in `bad` this frame
    bad_hold: int = 2  # frames a triangle stays in `bad` after it was last marked (triangle-level hysteresis; 0 = off)
    grow_visible: int = 1  # rings of edge neighbours (same layer, not in `bad`) of visible triangles also shown
    flood_rings: int = 4  # ours: rings over which `bad` spreads to edge neighbours lying in front of an outer layer in the user view (a protrusion whose rim Algorithm 1 caught)
    flood_reach: float = 0.12  # m, ours: the flood takes a neighbour lying less than this in front of the outer layer behind it (Algorithm 1 keeps ε_d = depth_tolerance)
    bad_ring: int = 1  # ours, after the flood: rings of every same-layer edge neighbour of a bad triangle that count as bad too (a drawn triangle's Gaussians reach over its hidden neighbour); 1: the tuning set's pick (held out: leak 0.187 → 0.141 %, holes +0.003 pp; docs/layers.md)
    rig_proximity: float = 0.0  # m, ours (0.08 paid before skip_always_visible, no longer; docs/layers.md): the rig's virtual views draw only garment triangles and body triangles with a vertex within about
    # this of a garment vertex (cells of this size, 27-neighbourhood; the user view draws everything; 0 = every triangle); docs/layers.md
    rig_refresh: int = 4  # ours: the virtual views are redrawn in turn, 1/this of them per frame (all after reset()); the others keep their last keys
    views_ours: str = "B"  # ours' rig layout (9 views: as good as the paper's 17 on the held-out scenes, and cheaper; docs/layers.md)
    skip_always_visible: bool = True  # ours: no view draws the always-visible triangles (shown anyway); they seed the growth ring instead; docs/layers.md
    levelset_offsets: tuple[float, ...] = (0.004, 0.012)  # m per garment layer (inner → outer): levelset_inside (Fig. 8 A)
    levelset_offsets_exact: tuple[float, ...] = (0.004, 0.020)  # m per garment layer: levelset_exact (Fig. 8 B)
    # Outfits with a bottom (a waist-held garment; garment/layering.py, docs/layers.md "Across the waist"):
    nest_gap: float = 0.004  # m: where an outer garment covers an inner one at rest, the inner is moved to lie at least this far inside it (the list order says which is tucked)
    nest_reach: float = 0.15  # m: an outer garment covers an inner vertex when the ray from the skin through it meets the outer one within this
    nest_clearance: float = 0.002  # m: a vertex moved inwards stays at least this far from the skin
    nest_taper: float = 0.03  # m: uncovered vertices this close to moved ones follow part of the way (the cloth runs into the waistband, no edge-on step)
    cover_reach: float = 0.06  # m: an always-visible body triangle (legs) stops being so where a ray along the skin normal meets a bottom within this

    @property
    def normal_cos(self) -> float:
        return math.cos(math.radians(self.normal_angle_deg))


@dataclass
class RenderConfig:
    """3DGS splatting."""

    width: int = 512
    height: int = 512
    fov_y_deg: float = 40.0
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    sh: bool = True  # False: degree 0 only
    tile_size: int = 16
    backend: str = "warp"  # warp | gsplat (CUDA only)
    near_plane: float = 0.01  # m: Gaussians with camera z below it are culled
    eps2d: float = 0.3  # px²: low-pass added to the 2D covariance diagonal (3DGS)
    extent_sigma: float = 3.0  # footprint cut at this many σ (Mahalanobis radius)
    alpha_min: float = 1.0 / 255.0  # contributions below it are skipped
    alpha_max: float = 0.99  # per-Gaussian alpha clamp
    transmittance_min: float = 1e-4  # a pixel stops before T would fall to ≤ this
    capacity_growth: float = 1.5  # buffers regrow to this × the needed size
    composite: str = "auto"  # loop order: tile (CPU's best), pixel (GPU's best), auto picks by device
    cpu_threads: int = 0  # CPU compositing threads (disjoint tiles); 0 = all cores
    cull: str = "auto"  # layer-culled Gaussians: gather (skin and draw only the visible: CPU's best) | opacity (skin all, hidden ones drawn with opacity 0: no host reads, CUDA's best) | auto


@dataclass
class SessionConfig:
    """The try-on session (splatwear.tryon) and ``splatwear demo``'s outputs."""

    scale: str = "cpu"  # cpu | paper: Gaussian counts of the sample wardrobe and the body
    camera_mode: str = "orbit"  # orbit (azimuth advances every step) | fixed
    orbit_degrees_per_second: float = 20.0
    camera_azimuth_deg: float = 0.0  # 0: in front of the avatar (on +Z), positive towards +X
    camera_distance: float = 3.0  # m from the target (frames a 1.63 m avatar with raised arms at 40° fov)
    camera_elevation_deg: float = 5.0
    camera_target: tuple[float, float, float] = (0.0, 1.0, 0.0)  # m, world point the camera looks at
    torch_threads: int = 1  # torch intra-op threads while stepping (0: leave torch's setting)
    video_fps: int = 40  # 40 with render_every 1 plays in real time (1/40 s per simulation step)
    render_every: int = 1  # demo: simulation steps (1/40 s) per rendered video frame
    demo_garments: str = "singlet,jeans,bad_books,fur_vest"  # inner → outer: a full outfit (the tee over the jeans' waistband; issue 31)
    demo_motion: str = "walk+arm_raise"  # clips joined with '+' play one after another
    demo_frames: int = 0  # rendered frames (× render_every simulation steps); 0: one pass of the motion
    demo_resolution: tuple[int, int] = (512, 512)  # W, H of the demo video
    transition_seconds: float = 0.5  # blend between joined clips
    contact_frames: int = 8  # frames on the contact sheet
    pipeline: bool = False  # CPU: simulate (and resolve) the next frame on a second thread while this one is skinned and splatted
    pose_batch_frames: int = 8  # the clip's forward kinematics run for this many frames at once, each frame then skinned (one thread: 1 frame 1.09 ms, 8 frames 1.65 ms, 64 frames 8.6 ms: 8 keeps the frame that pays within ~0.6 ms of the others)


@dataclass
class ImportConfig:
    """``splatwear garment import``: meshes from design tools and scans onto the avatar (docs/garment-import.md)."""

    reference_extent: float = 0.8  # m: largest extent of a typical garment; units are picked to come closest
    plausible_extent: tuple[float, float] = (0.25, 2.5)  # m: a garment's largest extent outside this is an error
    neck_drop: float = 0.01  # m: the back neckline sits this far below the neck joint (as the procedural tee)
    waistband_height: float = 0.33  # a bottom's waistband (its mean height) goes here, crotch (0) → shoulder joints (1), as the procedural bottoms' (garment/kinds.py)
    placement_range: float = 0.25  # m: the vertical search moves the garment at most this far from the neckline placement
    placement_step: float = 0.005  # m
    placement_penetration: float = 0.005  # fraction of torso vertices allowed inside the skin when resting on the shoulders
    fit_min_ratio: float = 1.02  # garment / avatar girth at the garment's tightest torso height below this: made for a smaller body, put on one estimated from its girths and draped (garment/made_for.py)
    fit_max_ratio: float = 1.8  # above this even at its tightest: too large
    fit_scale_ease: float = 1.12  # --fit-scale: the tightest girth ratio becomes this
    relax_blend_frames: int = 40  # cloth frames (1/40 s) from the garment's arm pose to the rest pose
    relax_settle_frames: int = 40  # then at rest
    relax_damping: float = 0.1  # fraction of velocity removed per frame while relaxing
    sleeve_min_coordinate: float = 0.3  # arm coordinate (0 shoulder, 1 elbow, 2 wrist) of an opening below which it is an armhole
    long_sleeve_coordinate: float = 1.3  # sleeve ends beyond this are long sleeves
    long_hem_below_crotch: float = 0.02  # m: a hem this far below the crotch makes a dress or coat (a tee's ends above it; DiffAvatar's short dresses 4–8 cm below)
    hood_above_neck: float = 0.15  # m: cloth this far above the neck joint is a hood (one reaches ~0.25 m up, to the crown; a standing collar ~0.1 m: DiffAvatar's long-sleeve shirt 0.11 m)
    max_arm_angle_deg: float = 60.0  # largest arm re-pose used to match the sleeves
    min_piece_fraction: float = 0.01  # loose pieces under this fraction of the area are dropped
    max_source_triangles: int = 10_000_000  # larger files are refused before they are read (memory: ~1 kB per triangle while reading)
    working_triangles: int = 100_000  # denser meshes (scans) are decimated to about this many before placement
    weld_distance: float = 1e-5  # m: vertices nearer than this are one (duplicates, near-duplicates)
    inner_shell_distance: float = 0.01  # m: a piece within this of a larger one (90 % of its vertices) is an inner shell, dropped
    max_hole_perimeter: float = 0.1  # m: holes shorter round than this (and than half the longest opening) are closed
    max_fit_stretch: float = 1.5  # a garment made for a smaller body that would need scaling up more than this to reach fit_scale_ease: refused at once (a child's, or wrong units)
    min_sim_vertices: int = 1000
    max_sim_vertices: int = 2500
    min_angle_deg: float = 10.0  # simulation-mesh quality target (reported when missed)
    default_color: tuple[float, float, float] = (0.45, 0.5, 0.55)  # untextured meshes without vertex colours


@dataclass
class CaptureConfig:
    """Posed-image datasets (splatwear.capture): loading and the held-out split."""

    holdout_every: int = 8  # every n-th view (0, n, 2n, ...) is held out for evaluation; 0: none
    downscale: float = 1.0  # images (and intrinsics) shrunk by this factor on load
    min_mask_coverage: float = 0.001  # a mask marking less than this fraction of its view as garment is empty
    max_empty_masks: float = 0.5  # a capture whose masks are empty in more than this fraction of the views is refused
    max_mask_coverage: float = 0.95  # a mask marking more than this fraction of its view as garment covers the whole frame (refused like empty ones)
    max_mask_jump: float = 2.0  # video: a mask whose garment area differs from the previous frame's by more than this factor jumps
    max_mask_jumps: float = 0.1  # ... and a video whose masks jump in more than this fraction of the steps is refused


@dataclass
class SynthCaptureConfig:
    """``splatwear capture synth``: a phone-style orbit around a garment on a mannequin."""

    long_side: int = 256  # px of the portrait (9:16) image's height
    focal_35mm: float = 26.0  # 35 mm-equivalent focal length (diagonal field of view)
    rings: tuple[float, ...] = (-0.22, 0.05, 0.3)  # camera heights (m) relative to the garment centre
    views_per_ring: int = 24
    distance: float = 0.9  # m from the garment centre's vertical axis
    jitter: float = 0.03  # m, handheld position noise (and 1/2 of it on the aim point)
    roll_deg: float = 4.0  # σ of the camera roll
    exposure_drift: float = 0.03  # amplitude of the slow gain drift over the orbit
    white_balance_drift: float = 0.02  # amplitude of the per-channel gain drift
    noise: float = 0.01  # σ of the sensor noise (image units)
    supersample: int = 2  # render at this many samples per pixel side, then average
    mannequin_colour: tuple[float, float, float] = (0.82, 0.8, 0.76)
    points: int = 3000  # "SfM" points sampled on the garment and mannequin (noisy)
    point_noise: float = 0.003  # m
    video_fps: int = 30  # frame rate of orbit.mp4 (a phone's)
    seed: int = 0
    # --video with video_frames > 0: orbit.mp4 is a continuous handheld orbit (not the stills)
    video_frames: int = 300  # frames of the continuous orbit clip (at video_fps: 10 s); 0: the stills as a clip
    video_long_side: int = 1280  # px, portrait height of orbit.mp4 (720p, as a phone films; frames rendered smaller are upscaled)
    video_render_long_side: int = 640  # px, portrait height the clip's frames are rendered at (the renderer takes ~1 s per 640 px frame on 2 cores)
    video_supersample: int = 1  # samples per pixel side of the clip's frames (motion blur and H.264 soften them anyway)
    video_turns: float = 1.1  # turns around the garment over the clip (> 1: the end overlaps the start)
    video_height_sway: float = 0.12  # m, amplitude of one slow up-and-down over the clip
    video_wander: float = 0.01  # m, σ of the smooth handheld wander of the camera position
    video_shake_deg: float = 0.3  # σ of the smooth handheld aim and roll wander
    video_shutter: float = 0.3  # fraction of the frame interval the shutter is open (motion blur)
    video_blur_samples: int = 5  # samples along each pixel's motion within the shutter time
    video_quality: float = 6.0  # H.264 quality, imageio-ffmpeg's 0 (worst) … 10 (best)
    # harsher phone effects (0 / False: off)
    video_exposure_jumps: int = 0  # sudden auto-exposure steps over the clip (each holds until the next)
    video_exposure_jump: float = 0.25  # relative size of each step (gain × 1 ± this)
    video_defocus_runs: int = 0  # runs of frames where the autofocus hunts (Gaussian defocus blur)
    video_defocus_frames: int = 8  # frames per defocus run
    video_defocus_sigma: float = 2.0  # px (at the clip's size): σ of the defocus blur at a run's middle
    video_rotation_flag: bool = False  # store the portrait clip as landscape pixels + a display rotation, as phones do
    video_rolling_shutter: float = 0.0  # s: sensor readout time across the frame (rolling shutter; phones ~0.01–0.03); 0: global shutter
    video_rolling_samples: int = 5  # camera poses along the readout (columns in between interpolated)
    backdrop: str = "room"  # room (textured plaster box) | plain (a uniform studio backdrop, the keying setup) | cluttered (the room with furniture)
    backdrop_colour: tuple[float, float, float] = (0.32, 0.5, 0.38)  # albedo of the plain backdrop
    # the mannequin (docs/capture.md, "Mannequins"): its body, form, stand and finish
    mannequin_body: str = ""  # its anny shape, "field=value,…" of [body] shape fields (e.g. "gender=0.1,weight=0.7"); "": the avatar's (default) body
    mannequin_form: str = "torso"  # torso (neck, upper arms, no head) | head (torso with a head) | dress_form (torso and neck: armless)
    mannequin_pole: bool = False  # a stand: a steel pole from under the torso to the floor, on a round base
    mannequin_gloss: float = 0.0  # strength of the finish's highlight (Blinn-Phong, white): 0 matte … ~0.6 a glossy shop mannequin
    mannequin_shininess: float = 60.0  # Blinn-Phong exponent of that highlight (higher: smaller, sharper)


PHONES: dict[str, dict[str, Any]] = {  # named phone settings of a synthetic clip (capture synth --phone, bench capture --phone)
    "kind": {},  # the defaults: slow exposure and white-balance drift, noise, motion blur, H.264
    # a harsh phone: 3 auto-exposure jumps (±25 %), 2 autofocus hunts (8 frames, σ 2 px), a 20 ms
    # rolling shutter, ±6 % white-balance drift, portrait stored as landscape + a rotation flag
    "harsh": {"video_exposure_jumps": 3, "video_defocus_runs": 2, "video_rolling_shutter": 0.02,
              "white_balance_drift": 0.06, "video_rotation_flag": True},
}  # fmt: skip


def with_phone(config: SynthCaptureConfig, phone: str) -> SynthCaptureConfig:
    """A copy of ``config`` with the named phone settings of :data:`PHONES` set."""
    if phone not in PHONES:
        raise SplatwearError(f"unknown phone {phone!r} (known: {', '.join(PHONES)})")
    return dataclasses.replace(config, **PHONES[phone])


@dataclass
class FitConfig:
    """``splatwear fit``: 3DGS optimisation (Kerbl et al. 2023 defaults, CPU-sized budget)."""

    iterations: int = 3000
    max_minutes: float = 0.0  # stop at this wall time as well (0: no limit)
    sh_degree: int = 3  # final SH degree
    sh_increase_every: int = 1000  # +1 degree every this many iterations, from 0
    lr_means: float = 1.6e-4  # × scene extent, decayed exponentially to lr_means_final
    lr_means_final: float = 1.6e-6
    lr_sh_dc: float = 2.5e-3
    lr_sh_rest: float = 1.25e-4
    lr_opacity: float = 0.05
    lr_scales: float = 5e-3
    lr_quats: float = 1e-3
    ssim_weight: float = 0.2  # loss = (1 − w)·L1 + w·(1 − SSIM)
    scale_spread_weight: float = 0.01  # ‖max S − min S‖ (per Gaussian, in scene extents)
    scale_median_weight: float = 0.01  # ‖S − med S‖
    background: str = "black"  # black | random (per iteration, outside the masks)
    use_masks: bool = True  # fit the masked garment only when the dataset has masks
    init: str = "auto"  # auto (points if the dataset has them) | points | volume
    init_gaussians: int = 5000  # volume initialisation: samples kept inside the visual hull
    init_opacity: float = 0.1
    init_hull_fraction: float = 0.8  # with masks: initial points kept if inside the mask in this fraction of the views that see them
    densify_from: int = 300
    densify_until_fraction: float = 0.6  # of the iterations
    densify_every: int = 100
    densify_grad_threshold: float = 2e-4  # mean ‖∂L/∂μ₂‖ in NDC units
    percent_dense: float = 0.01  # clone below / split above this × extent (largest scale)
    prune_opacity: float = 0.005
    prune_world_scale: float = 0.1  # × extent
    prune_screen_radius: float = 20.0  # px (largest footprint radius seen since the last density step)
    opacity_reset_every: int = 3000
    max_gaussians: int = 50000
    eval_every: int = 250
    checkpoint_every: int = 500
    heldout_renders: int = 4
    torch_threads: int = 1  # torch intra-op threads while fitting (0: leave torch's setting)
    seed: int = 0


@dataclass
class WebcamConfig:
    """``splatwear webcam``: tracking (BlazePose), landmarks → anny pose, and the live try-on."""

    fov_y_deg: float = 55.0  # assumed vertical field of view of the webcam (typical laptop cameras: 45–60°)
    min_visibility: float = 0.5  # BlazePose visibility below it: the landmark holds its last value
    min_detection_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    one_euro_min_cutoff: float = 1.5  # Hz: One-Euro filter cut-off at rest (lower: smoother, more lag)
    one_euro_beta: float = 0.3  # cut-off growth with speed (higher: less lag on fast moves)
    one_euro_d_cutoff: float = 1.0  # Hz: cut-off of the speed estimate
    elbow_max_deg: float = 150.0  # joint limits of the fitted pose (flexion)
    knee_max_deg: float = 150.0
    spine_max_deg: float = 60.0  # chest relative to pelvis
    neck_max_deg: float = 70.0  # head relative to chest
    hip_cone_deg: float = 85.0  # thigh within this angle of a cone axis 45° forward of straight down
    shoulder_cone_deg: float = 140.0  # upper arm within this angle of the outward (lateral) axis
    straight_limb_deg: float = 35.0  # middle-joint bend below which the bend plane blends into the default pole (from half of it: fully)
    root_min_cutoff: float = 0.5  # Hz: One-Euro cut-off of the avatar's root translation (monocular depth is noisy)
    root_beta: float = 1.0  # 1/(m/s)
    max_root_speed: float = 1.5  # m/s: the root moves at most this fast per simulation step
    max_bone_speed_deg: float = 400.0  # °/s: each bone's delta turns at most this fast per simulation step
    height: float = 0.0  # m, the person's height; 0: from the tracked limb lengths
    render_scale: float = 0.5  # render the garments at this fraction of the input size, upsampled for compositing
    layer_resolution: int = 128  # layer rig views (px per side) for the live try-on
    layer_views: str = "B"  # layer rig layout (LayerConfig.views) for the live try-on: 9 views, half the cost of "17"
    body_gaussians: int = 20_000  # the black occluder body's Gaussians (fewer than the coloured avatar's)
    garment_alpha_min: float = 0.5  # a pixel is a garment pixel when its dominant Gaussian is a garment's and alpha ≥ this
    edge_blur_px: int = 2  # soft alpha edge: box blur radius of the garment mask (output pixels)
    blend_in_seconds: float = 0.5  # rest pose → first tracked pose, so the cloth starts at rest
    max_sim_steps: int = 1  # simulation steps (1/40 s each) per video frame at most; > 1 catches up real time at that many × the sim cost
    garments: str = "bad_books"  # inner → outer
    video_fps: int = 15  # fps of --out when the input's rate is unknown (a webcam)
    pipeline: bool = True  # CPU: simulate and resolve frame k + 1 on a second thread while frame k is skinned, splatted and composited (one frame more latency)


@dataclass
class FromVideoConfig:
    """``splatwear motion from-video``: a clip from a video, tracked offline (splatwear.motion.from_video)."""

    smooth_seconds: float = 0.04  # s, σ of the zero-phase Gaussian over the landmark tracks and the bone rotations (−3 dB at 0.1325 / σ Hz)
    root_smooth_seconds: float = 0.15  # s, σ of the same filter over the root translation (monocular depth is noisy)
    ground_window_seconds: float = 1.0  # s: the lowest sole point within a sliding window of this length touches y = 0
    min_tracked: float = 0.5  # fraction of the frames in which a person must be found (the rest is interpolated)


@dataclass
class PrepareConfig:
    """``splatwear capture prepare``: video/photos → posed, masked frames (docs/capture.md)."""

    frames: int = 250  # frames chosen from a video (spread over the clip)
    long_side: int = 1280  # px: frames are downscaled to this long side (never upscaled)
    sharpness_window: float = 0.5  # fraction of the slot spacing searched around each even slot for the sharpest frame
    duplicate_threshold: float = 0.004  # mean abs difference (at 64 px, [0, 1]) below which a frame repeats the last kept one
    duplicate_fraction: float = 0.25  # ... and below this fraction of the median difference between consecutive chosen frames
    min_frames: int = 20  # fewer usable frames is an error
    min_long_side: int = 360  # px: frames (video or photos) with a shorter long side are refused up front (too few pixels for SfM)
    sfm_long_side: int = 1280  # px: SIFT runs on frames at most this size (poses scaled back)
    max_features: int = 4096  # SIFT features per frame
    sequential_overlap: int = 8  # video: each frame is matched with this many next ones (and 2^k jumps)
    loop_every: int = 10  # video: every n-th frame is also matched with all other such frames (loop closure)
    final_max_reproj_error: float = 2.0  # px: after mapping, observations reprojecting farther are removed, then one global BA (0: off)
    exhaustive_below: int = 60  # photo folders up to this many images: exhaustive matching, else sequential
    min_registered: float = 0.5  # fraction of frames SfM must register
    init_min_inliers: int = 100  # verified matches the initial image pair needs (COLMAP's default)
    register_min_inliers: int = 30  # 2D–3D inliers a frame needs to register (COLMAP's default)
    camera_model: str = "SIMPLE_RADIAL"  # COLMAP camera model (one shared camera for video frames)
    threads: int = -1  # SfM threads (-1: all cores)
    key_border: float = 0.04  # fraction of the image size sampled at the border as backdrop
    key_components: int = 3  # Gaussian mixture components per colour model
    key_threshold: float = 16.0  # squared Mahalanobis distance (Lab) within which a pixel matches a colour model
    grabcut_iterations: int = 3
    grabcut_long_side: int = 640  # px: GrabCut runs at most at this size (the mask is upsampled)
    grabcut_margin: float = 0.05  # GrabCut runs in the keyed garment's bounding box grown by this fraction of the long side
    key_hole_fraction: float = 0.02  # holes enclosed by the keyed garment up to this fraction of its area are garment (a print's motifs)
    masks: str = "auto"  # masks made when no mask option is given: auto (key on a plain backdrop, else geometry) | key | geometry | none
    key_agreement: float = 0.75  # auto: the key is used when its foreground holds the SfM object points and little else this well (key_agreement())
    object_radius: float = 0.5  # geometry masks: SfM points within this × the mean camera distance of the orbit's centre are the object
    object_min_points: int = 50  # ... and at least this many are needed
    object_min_track: int = 3  # ... points seen in fewer views are left out (where SfM has them: points.npz track_length; docs/capture.md)
    object_neighbours: int = 8  # ... points whose 8th nearest neighbour is farther than
    object_stray_factor: float = 6.0  # ... this × the median such distance are strays (dropped)
    object_model_frames: int = 24  # geometry masks: frames (spread over the capture) the garment / mannequin / backdrop colours are fitted on
    object_backdrop_components: int = 7  # geometry masks: clusters of the backdrop's colour model (all outside the silhouettes: a room has many colours)
    floor_tolerance: float = 0.02  # × the camera distance: a floor among those points is a slab this thick either side (it and below are dropped)
    mannequin_shading_ratio: float = 1.8  # a cluster of the mannequin's chroma within this × its lightness either way is the mannequin lit otherwise
    mannequin_max_share: float = 0.5  # automatic masks: a mannequin holding more of the object's pixels is no mannequin (one material, or a garment of the mannequin's colour): the whole object is the garment
    object_point_radius: float = 0.012  # fraction of the long side: each object point's disc in the GrabCut seed
    carve_min_views: float = 0.9  # a voxel stays when it lies inside this fraction of the silhouettes that see it
    carve_views: int = 16  # views (spread over the orbit) whose silhouettes carve the visual hull
    carve_grid: int = 64  # voxels per side of the carving cube
    mask_threshold: float = 0.5  # soft masks are garment where ≥ this
    contact_sheet_frames: int = 24
    png_compression: int = 1  # zlib level of the PNGs written (1: about 4× faster than the default 6, files a third larger)
    write_threads: int = 2  # PNGs encoded in parallel


@dataclass
class CaptureReportConfig:
    """``report.png`` / ``report.json`` of a capture (:mod:`splatwear.capture.report`): when a finding is a warning."""

    max_orbit_gap_deg: float = 30.0  # a wider gap between neighbouring camera angles about the orbit's axis is a hole (warned, red)
    min_registered_fraction: float = 0.9  # SfM posing fewer of the chosen frames is warned
    dropped_min_run: int = 5  # this many consecutive chosen frames dropped by SfM is warned
    max_reprojection_px: float = 1.5  # px: a larger mean SfM reprojection error is warned
    blur_long_side: int = 480  # px: the detail ratio is measured on the grey frame at this long side
    blur_fraction: float = 0.7  # a frame whose detail ratio is below this × the capture's median is blurred
    blur_min_run: int = 5  # this many consecutive blurred frames are warned
    edge_band_px: int = 2  # px: a mask reaching into this border band touches the frame edge
    mask_threshold: float = 0.5  # soft masks are garment where ≥ this
    max_edge_fraction: float = 0.1  # the garment touching the edge in more of the masked frames is warned
    picture_frames: int = 6  # frames shown with their masks in report.png



@dataclass
class BatchConfig:
    """``splatwear capture batch``: a manifest of garments captured as Ray tasks (docs/batch.md)."""

    workers: int = 0  # CPUs of the local Ray started when no --address is given (0: this machine's cores)
    stage_cpus: int = 1  # CPUs each stage task asks Ray for (its torch threads)
    fit_gpus: int = 1  # GPUs fit #1 and fit #2 ask for when the cluster has any (0: never)
    max_retries: int = 3  # a stage whose worker died (killed, node lost) is run again this often
    thumbnail_size: int = 160  # px: the square thumbnail of each garment in the wardrobe
    contact_columns: int = 6  # thumbnails per row of the wardrobe's contact sheet
    poll_seconds: float = 0.5  # how often the batch looks at its running tasks (progress, Ctrl-C)

MANNEQUIN_HEIGHT_M = (0.05, 5.0)  # the range `capture build --height` (the mannequin's height span, m) may take


@dataclass
class CaptureBuildConfig:
    """``splatwear capture build``: fit #1 → avatar world → template mesh → fit #2 → garment."""

    fit_long_side: int = 640  # px: the build works on views shrunk to at most this long side (a phone clip's 720p frames: 4× fewer pixels per fit iteration); 0: as they are
    fit1_iterations: int = 2000  # fit #1 (3DGS with the scale regularisers, masks, black)
    fit1_max_gaussians: int = 30_000
    fit1_hull_fraction: float = 0.5  # fit #1's visual-hull test of the initial points (the mannequin hides garment points in some views)
    world_object_radius: float = 1.0  # alignment to the avatar: SfM points within this × the mean camera distance of the orbit's centre (the room's walls and floor left out, prepare.object_*'s other rules too)
    world_trim: float = 0.95  # alignment to the avatar: fraction of points (nearest) each ICP step uses
    world_garment_trim: float = 0.7  # the same when garment points must be used (a looseness off the mannequin)
    world_iterations: int = 25  # ICP steps per start
    world_max_tilt_deg: float = 15.0  # each ICP step may tilt the cameras' up by up to this (a handheld orbit's ring may lean: 8° in a phone clip); beyond it, a turn about up only
    world_yaw_starts: int = 8  # starting yaws tried (evenly spaced); the best residual wins
    world_min_mannequin_fraction: float = 0.3  # the mannequin's own points (outside the garment masks) align alone only when at least this share of all
    world_scale_range: float = 1.6  # without --height: scales from 1/this to this × the height-span guess are tried
    world_scale_steps: int = 9  # ... at this many steps
    world_scale_refinements: int = 2  # then rounds of as many finer steps (each spanning the last step either side) around the best
    world_body: bool = True  # estimate the mannequin's own anny body from its points after the alignment (splatwear/capture/mannequin.py)
    world_body_trim: float = 0.9  # fraction of the mannequin's points (nearest the surface) each round of the body fit uses
    world_body_prior: float = 0.02  # weak pull of each phenotype value towards 0.5 (per squared unit, against the data's RMS in cm²)
    world_body_rounds: int = 12  # Gauss-Newton ICP rounds of the body fit
    world_body_tilt: bool = True  # the body fit refines the tilt of up too (a handheld orbit's camera ring may lean: 8° in a phone clip), not only the yaw
    world_body_damping: float = 0.1  # Levenberg-Marquardt damping of each round's normal equations (× their diagonal)
    world_body_margin: float = 0.1  # the fitted body replaces the avatar's only when its trimmed RMS residual is this fraction below the avatar's
    template_clearance: float = 0.01  # m: the body crop is offset this far from the skin before the fit
    template_drape: float = 0.0  # how much of the template's torso hangs straight (0: follows the body)
    template_vertices: int = 1800  # remeshed template size (1000–2500)
    template_iterations: int = 300  # Adam steps of the template fit
    template_lr: float = 5e-3  # Adam rate on u = (I + λL) X (m per step, before the smoothing solve)
    template_smoothing: float = 20.0  # λ of the large-steps parametrisation (0: plain vertex positions)
    template_min_opacity: float = 0.1  # fit-#1 Gaussians below it are ignored by the Chamfer terms
    template_trim_distance: float = 0.012  # m: after the fit, triangles at an opening with no point this close are peeled (a cut longer than the garment)
    template_samples: int = 4000  # points and mesh samples per step for the two Chamfer directions
    weight_chamfer: float = 1.0  # mean robust distance √(d² + 1 mm²) in cm, both directions, opacity-weighted
    weight_area: float = 0.05  # mean (A / median A − 1)²
    weight_angle: float = 0.05  # mean (cos θ − 0.5)² over triangle angles
    weight_normal: float = 0.05  # mean 1 − n_a · n_b over interior edges
    weight_edge: float = 0.05  # mean (ℓ / median ℓ − 1)²
    weight_outside: float = 10.0  # mean max(0, clearance − signed distance to the body)² in cm²
    outside_clearance: float = 0.003  # m
    fit2_spacing: float = 0.006  # m: Poisson-disc spacing of fit #2's seeds (count = area / spacing²)
    fit2_iterations: int = 1000
    fit2_conditional: bool = True  # render only Gaussians whose nearest triangle is visible
    fit2_rebind_every: int = 250  # nearest triangles recomputed every this many iterations
    weight_surface: float = 1.0  # fit #2: mean (distance to the mesh / spacing)², beyond fit2_surface_margin
    fit2_surface_margin: float = 0.004  # m (fur may stand this far off the mesh for free)
    weight_opacity: float = 0.01  # fit #2: mean o·(1 − o) (opacities towards 0 or 1)
    weight_size: float = 1.0  # fit #2: mean max(0, largest scale / (2·spacing) − 1)²
    cleanup_background_tolerance: float = 0.04  # drop Gaussians whose colour is this close to the backdrop (all channels)
    cleanup_max_distance: float = 0.02  # m: floaters farther from the mesh are dropped
    cleanup_min_opacity: float = 0.03  # near-transparent Gaussians are dropped
    turntable_size: int = 240  # px per turntable view
    seed: int = 0
    simready_rounds: int = 40  # sim-ready pass: rounds of (push vertices inside the body out, relax where triangles intersect)
    simready_smooth_steps: int = 4  # Laplacian steps (half-way to the neighbours' mean) per round on the intersecting region


@dataclass
class DrapeConfig:
    """A garment made on one body worn on another (splatwear.garment.drape), its fit map
    (splatwear.garment.fitmap) and size grading (docs/fit.md)."""

    morph_seconds: float = 1.0  # s: the body grows from the garment's own body into the target (smoothstep)
    settle_seconds: float = 1.0  # s at the target body's rest pose after the morph
    damping: float = 0.1  # fraction of velocity removed per frame while draping (the walk uses the garment's own)
    clearance: float = 0.002  # m: vertices inside the target skin after settling go onto nearest point + this
    band: float = 0.04  # m: half-height of the chest / waist / hips bands of the fit map
    shoulder_band: float = 0.08  # m: torso cloth within this below the shoulder joints is "shoulders"
    contact_distance: float = 0.008  # m: cloth this close to the skin counts as in contact (pressure)
    fabric_modulus: float = 1000.0  # N/m: nominal stretch modulus of the fit map's contact pressure (a knit: ~100–1000)
    tight_strain: float = 0.02  # mean principal strain of a region above this → "tight by …"
    too_small_strain: float = 0.12  # … above this in a girth region → the garment is too small for the body
    snug_ease_cm: float = 2.0  # girth ease below this (and not tight) → "close fit"
    grade_girth_step_cm: float = 4.0  # grading: chest girth change per size step
    grade_length_step_cm: float = 1.5  # grading: body length (shoulder → hem) change per size step
    cache: bool = True  # keep draped rest shapes under $SPLATWEAR_CACHE/drape


@dataclass
class Config:
    """All stages together; ``Config()`` is the paper's setup at CPU scale."""

    body: BodyConfig = field(default_factory=BodyConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    retarget: RetargetConfig = field(default_factory=RetargetConfig)
    garment: GarmentConfig = field(default_factory=GarmentConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    layers: LayerConfig = field(default_factory=LayerConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    session: SessionConfig = field(default_factory=SessionConfig)
    importer: ImportConfig = field(default_factory=ImportConfig)
    capture: CaptureConfig = field(default_factory=CaptureConfig)
    synth: SynthCaptureConfig = field(default_factory=SynthCaptureConfig)
    fit: FitConfig = field(default_factory=FitConfig)
    webcam: WebcamConfig = field(default_factory=WebcamConfig)
    from_video: FromVideoConfig = field(default_factory=FromVideoConfig)
    prepare: PrepareConfig = field(default_factory=PrepareConfig)
    capture_build: CaptureBuildConfig = field(default_factory=CaptureBuildConfig)
    report: CaptureReportConfig = field(default_factory=CaptureReportConfig)
    batch: BatchConfig = field(default_factory=BatchConfig)
    drape: DrapeConfig = field(default_factory=DrapeConfig)
    body_fit: BodyFitConfig = field(default_factory=BodyFitConfig)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def update(self, values: dict[str, Any], source: str = "config") -> "Config":
        """Apply ``{section: {field: value}}`` in place; unknown names raise :class:`SplatwearError`."""
        for section, fields in values.items():
            stage = getattr(self, section, None) if section in _sections() else None
            if stage is None:
                raise SplatwearError(f"{source}: unknown section {section!r} (known: {', '.join(_sections())})")
            if not isinstance(fields, dict):
                raise SplatwearError(f"{source}: section {section!r} must be a table of values")
            for name, value in fields.items():
                _set_field(stage, section, name, value, source)
        return self

    def override(self, assignments: list[str]) -> "Config":
        """Apply ``section.field=value`` strings (values parsed as JSON when possible)."""
        for item in assignments:
            key, sep, raw = item.partition("=")
            section, dot, name = key.strip().partition(".")
            if not sep or not dot or not name:
                raise SplatwearError(f"--set {item!r}: expected section.field=value, e.g. sim.substeps=20")
            try:
                value = json.loads(raw)
            except json.JSONDecodeError:
                value = raw
            self.update({section: {name: value}}, source=f"--set {item}")
        return self


def _sections() -> list[str]:
    return [f.name for f in dataclasses.fields(Config)]


# Fields that were removed, with what to write instead.
_RETIRED = {("motion", "fps"): "the frame rate is now set once, as sim.dt = 1 / fps (e.g. sim.dt = 0.025 for 40 fps)"}


def _set_field(stage: Any, section: str, name: str, value: Any, source: str) -> None:
    known = {f.name: f for f in dataclasses.fields(stage)}
    if (section, name) in _RETIRED:
        raise SplatwearError(f"{source}: {section}.{name} was removed: {_RETIRED[section, name]}")
    if name not in known:
        raise SplatwearError(f"{source}: unknown field {section}.{name} (known: {', '.join(known)})")
    current = getattr(stage, name)
    try:
        if isinstance(current, bool):
            if not isinstance(value, bool):
                raise TypeError
            cast = value
        elif isinstance(current, tuple):
            cast = tuple(type(current[0])(v) for v in value) if current else tuple(value)
        elif isinstance(current, (int, float)) and not isinstance(value, (int, float)):
            raise TypeError
        else:
            cast = type(current)(value)
    except (TypeError, ValueError):
        raise SplatwearError(
            f"{source}: {section}.{name} expects {type(current).__name__}, got {value!r}"
        ) from None
    setattr(stage, name, cast)


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Defaults, then the TOML/JSON file at ``path`` (if any), then ``overrides``."""
    config = Config()
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise InputError(path, "config file does not exist")
        text = path.read_text()
        try:
            if path.suffix.lower() == ".json":
                values = json.loads(text)
            else:
                try:
                    import tomllib
                except ModuleNotFoundError:  # Python 3.10
                    import tomli as tomllib
                values = tomllib.loads(text)
        except Exception as exc:  # parse errors of either format
            raise InputError(path, f"cannot parse config: {exc}") from None
        if not isinstance(values, dict):
            raise InputError(path, "config must be a table of sections")
        config.update(values, source=str(path))
    if overrides:
        config.override(overrides)
    return config
