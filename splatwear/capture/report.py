"""The capture report (``report.json`` + ``report.png``): is this capture good enough, and if not,
what to do differently when filming (``docs/capture.md``, "The capture report").

:func:`capture_findings` measures a posed dataset and its ``prepare.json``: the orbit's angular
coverage about its axis, SfM registration, runs of blurred frames, masks touching the frame edge,
and plain-language warnings with the fix. :func:`write_report` writes them with a picture, and
adds a build's numbers and renders when given.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import torch

from splatwear.capture.dataset import PosedImages, View
from splatwear.config import CaptureReportConfig

__all__ = ["capture_findings", "write_report", "orbit_angles", "detail_ratio"]


# ---------------------------------------------------------------------- findings
def orbit_angles(views: list[View]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Camera centres about the orbit: (angles (N,) degrees in [0, 360), planar positions (N, 2) in
    metres relative to the point the cameras look at, the in-plane axes (2, 3), that point (3,)).
    The axis is the normal of the centres' best-fit plane, pointing along the cameras' mean up (−y),
    or that mean up itself when the centres do not fix a plane (nearly on a line)."""
    from splatwear.capture.trainer import _axes_meeting_point

    centres = np.array([v.camera.centre.double().numpy() for v in views])
    up_seen = -np.array([v.camera.viewmat[1, :3].double().numpy() for v in views]).mean(0)
    target = _axes_meeting_point(views).double().numpy()
    _, s, vt = np.linalg.svd(centres - centres.mean(0))
    planar = len(views) >= 3 and s[2] < 0.5 * s[1]
    up = vt[2] * np.sign(vt[2] @ up_seen or 1.0) if planar else up_seen / np.linalg.norm(up_seen)
    e1 = vt[0] - (vt[0] @ up) * up
    e1 /= np.linalg.norm(e1)
    axes = np.stack([e1, np.cross(up, e1)])
    xy = (centres - target) @ axes.T
    return np.degrees(np.arctan2(xy[:, 1], xy[:, 0])) % 360.0, xy, axes, target


def detail_ratio(image: torch.Tensor, long_side: int) -> float:
    """How much of an image's (H, W, 3) detail is at the finest scale: the variance of the
    4-neighbour Laplacian of the grey image at ``long_side`` px over that of the image at half
    that size. Unlike the Laplacian variance alone it does not fall on plain, low-contrast views,
    only when the finest detail is lost (motion blur, defocus): ~0.55 of its sharp value after a
    3 px smear, ~0.4 after a σ 0.7 px Gaussian."""
    grey = (image.float() @ torch.tensor([0.299, 0.587, 0.114]))[None, None]
    scale = min(1.0, long_side / max(grey.shape[-2:]))
    size = [max(4, round(n * scale)) for n in grey.shape[-2:]]
    fine = torch.nn.functional.interpolate(grey, size=size, mode="area")[0, 0]
    coarse = torch.nn.functional.avg_pool2d(fine[None, None], 2)[0, 0]

    def laplacian_var(g: torch.Tensor) -> float:
        return float((g[1:-1, :-2] + g[1:-1, 2:] + g[:-2, 1:-1] + g[2:, 1:-1] - 4 * g[1:-1, 1:-1]).var())

    return laplacian_var(fine) / max(laplacian_var(coarse), 1e-12)


def _runs(flags, names: list[str], min_length: int) -> list[dict]:
    """Runs of at least ``min_length`` consecutive True ``flags``: [{first, last, frames}] (names)."""
    runs, start = [], None
    for i, flag in enumerate([*flags, False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start >= min_length:
                runs.append({"first": names[start], "last": names[i - 1], "frames": i - start})
            start = None
    return runs


def _span(run: dict) -> str:
    return run["first"] if run["frames"] == 1 else f"{run['first']}–{run['last']}"


def _orbit(views: list[View], config: CaptureReportConfig) -> dict | None:
    if len(views) < 3:
        return None
    angles, xy, _, _ = orbit_angles(views)
    order = np.argsort(angles)
    sorted_angles = angles[order]
    steps = np.diff(np.append(sorted_angles, sorted_angles[0] + 360.0))

    def between(k: int) -> list[str]:  # the cameras either side of gap k, in capture order
        i, j = sorted((int(order[k]), int(order[(k + 1) % len(order)])))
        return [views[i].name, views[j].name]

    gaps = [{"between": between(k), "from_deg": round(float(sorted_angles[k]), 2), "deg": round(float(steps[k]), 2)}
            for k in np.argsort(-steps) if steps[k] > config.max_orbit_gap_deg]  # fmt: skip
    k = int(np.argmax(steps))
    return {"angle_deg": np.round(angles, 2).tolist(), "radius_m": np.round(np.linalg.norm(xy, axis=1), 4).tolist(),
            "covered_deg": round(360.0 - float(steps[k]), 2), "largest_gap_deg": round(float(steps[k]), 2),
            "largest_gap_between": between(k), "gaps": gaps}  # fmt: skip


def _registration(views: list[View], prepare: dict, config: CaptureReportConfig) -> dict:
    sfm = prepare.get("sfm", {})
    chosen = prepare.get("frames", {}).get("names") or []
    if not {v.name for v in views} <= set(chosen):  # not named as prepare chose them: the posed views are the sequence
        chosen = [v.name for v in views]
    dropped = set(sfm.get("dropped", []))
    total = sfm.get("total", len(views))
    return {"posed": len(views), "total": total, "fraction": round(len(views) / total, 4) if total else None,
            "reprojection_error_px": sfm.get("reprojection_error_px"), "chosen": chosen, "dropped": sorted(dropped),
            "dropped_runs": _runs([n in dropped for n in chosen], chosen, config.dropped_min_run)}  # fmt: skip


def _blur(views: list[View], config: CaptureReportConfig) -> dict:
    detail = np.array([detail_ratio(v.image, config.blur_long_side) for v in views])
    median = float(np.median(detail))
    blurred = detail < config.blur_fraction * median
    return {"measure": "detail ratio", "detail": np.round(detail, 4).tolist(), "median": round(median, 4),
            "threshold": round(config.blur_fraction * median, 4), "blurred": [v.name for v, b in zip(views, blurred) if b],
            "runs": _runs(blurred, [v.name for v in views], config.blur_min_run)}  # fmt: skip


def touches_edge(mask: torch.Tensor, config: CaptureReportConfig) -> bool:
    """The garment of ``mask`` (H, W) reaches into the ``edge_band_px`` border band."""
    b = config.edge_band_px
    garment = mask >= config.mask_threshold
    return bool(garment[:b].any() or garment[-b:].any() or garment[:, :b].any() or garment[:, -b:].any())


def _cut_off(views: list[View], config: CaptureReportConfig) -> dict | None:
    masked = [v for v in views if v.mask is not None]
    if not masked:
        return None
    frames = [v.name for v in masked if touches_edge(v.mask, config)]
    return {"band_px": config.edge_band_px, "masked_frames": len(masked), "fraction": round(len(frames) / len(masked), 4),
            "frames": frames}  # fmt: skip


def _masks(views: list[View], masks: dict) -> dict:
    """The masks' method and, for colour masks (``key``, ``geometry``), whether a mannequin was
    told apart from the garment (``mannequin_clusters`` > 0) and its share of the object's pixels."""
    out = {"method": masks.get("method", "dataset" if views and views[0].mask is not None else "none")}
    if "mannequin_clusters" in masks:
        out |= {"mannequin_found": masks["mannequin_clusters"] > 0, "mannequin_share": masks.get("mannequin_share")}
    return out


def _warnings(findings: dict, config: CaptureReportConfig) -> list[str]:
    out = []
    orbit, reg, blur, cut = (findings[k] for k in ("orbit", "registration", "blur", "cut_off"))
    if orbit is not None and orbit["largest_gap_deg"] > config.max_orbit_gap_deg:
        a, b = orbit["largest_gap_between"]
        more = f"; {len(orbit['gaps']) - 1} more gaps over {config.max_orbit_gap_deg:.0f}°" if len(orbit["gaps"]) > 1 else ""
        out.append(f"only {orbit['covered_deg']:.0f}° of the orbit is covered (largest gap {orbit['largest_gap_deg']:.0f}° between "
                   f"frames {a} and {b}{more}): walk all the way round the garment")  # fmt: skip
    if reg["fraction"] is not None and reg["fraction"] < config.min_registered_fraction:
        out.append(f"SfM posed only {reg['posed']} of {reg['total']} frames ({100 * reg['fraction']:.0f} %): film slower with more "
                   "overlap between frames and keep textured surroundings in view")  # fmt: skip
    if reg["dropped_runs"]:
        spans = ", ".join(f"{r['frames']} frames in a row ({_span(r)})" for r in reg["dropped_runs"])
        out.append(f"SfM lost {spans}: go slower there and keep the surroundings in view")
    error = reg["reprojection_error_px"]
    if error is not None and error > config.max_reprojection_px:
        out.append(f"reprojection error {error:.2f} px (over {config.max_reprojection_px} px): the camera poses are unsure; film sharp "
                   "frames in steady light, nothing moving in view")  # fmt: skip
    if blur["runs"]:
        spans = ", ".join(_span(r) for r in blur["runs"])
        out.append(f"frames {spans} are blurred: move slower or film in more light")
    if cut is not None and cut["fraction"] > config.max_edge_fraction:
        examples = ", ".join(cut["frames"][:3]) + (", …" if len(cut["frames"]) > 3 else "")
        out.append(f"the garment touches the frame edge in {100 * cut['fraction']:.0f} % of frames ({examples}): step back so all of it "
                   "stays in view")  # fmt: skip
    if findings["masks"].get("mannequin_found") is False:
        out.append("the masks found no mannequin of another colour than the garment, so they hold the whole object: if a mannequin "
                   "is in view, give --key mannequin=#RRGGBB (its colour) or --masks DIR")  # fmt: skip
    return out


def capture_findings(data: PosedImages, prepare: dict | None, config: CaptureReportConfig) -> dict:
    """JSON-able findings of the posed capture ``data`` and its ``prepare.json`` dict (None for a
    dataset made elsewhere): ``frames`` (view names), ``orbit`` (per-view angle about the orbit's
    axis, degrees, and planar radius, m; covered degrees = 360 − the largest gap; gaps over
    ``max_orbit_gap_deg``), ``registration`` (posed / total, reprojection error px, runs of
    dropped frames), ``blur`` (per-view detail ratio, runs below ``blur_fraction`` × its median),
    ``cut_off`` (masked frames whose garment touches the frame edge), ``masks`` (:func:`_masks`) and
    ``warnings`` (plain-language lines with the fix; empty for a good capture)."""
    prepare = prepare or {}
    views = data.views
    findings = {"frames": [v.name for v in views], "orbit": _orbit(views, config), "registration": _registration(views, prepare, config),
                "blur": _blur(views, config), "cut_off": _cut_off(views, config),
                "masks": _masks(views, prepare.get("masks", {}))}
    findings["warnings"] = _warnings(findings, config)
    return findings


def _build_numbers(build: dict) -> dict:
    """The numbers of a build's ``capture.json`` the report shows."""
    stages = build.get("stages", {})
    return {"psnr_heldout_fit1": stages.get("fit1", {}).get("psnr_heldout"), "psnr_heldout_fit2": build.get("psnr_heldout"),
            "world_trimmed_rms_m": stages.get("world", {}).get("trimmed_rms_m"), "gaussians": build.get("gaussians"),
            "mesh_min_angle_deg": build.get("mesh", {}).get("min_angle_deg"), "minutes": build.get("minutes")}  # fmt: skip


def write_report(folder, data: PosedImages, prepare: dict | None, config: CaptureReportConfig, build: dict | None = None,
                 work: Path | None = None) -> dict:  # fmt: skip
    """Write ``folder/report.json`` (:func:`capture_findings`, plus ``build``: the numbers of a
    build's ``capture.json`` dict when given) and ``folder/report.png`` (warnings, the top-down
    camera ring with its gaps in red, registration / blur / edge numbers along the capture, frames
    with their masks; with ``build`` and its ``work`` folder also fit #1's held-out renders and
    the template mesh over the SfM points). Returns the report dict."""
    folder = Path(folder)
    report = capture_findings(data, prepare, config)
    if build is not None:
        report["build"] = _build_numbers(build)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "report.json").write_text(json.dumps(report, indent=1))
    _picture(report, data, config, Path(work) if build is not None and work is not None else None).save(folder / "report.png")
    return report


# ---------------------------------------------------------------------- picture
_RED, _GREEN, _GREY, _INK = (205, 30, 30), (20, 140, 60), (150, 150, 150), (20, 20, 20)
_WIDTH = 1500
_PLAIN = str.maketrans({"–": "-", "•": "-", "×": "x"})  # glyphs Pillow's default font lacks


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one small bitmap font
        return ImageFont.load_default()


def _text_block(lines: list[tuple[str, tuple]], size: int, width: int):
    """A white (width × needed) PIL image of ``lines`` (text, colour), wrapped to the width."""
    from PIL import Image, ImageDraw

    font = _font(size)
    lines = [(text.translate(_PLAIN), colour) for text, colour in lines]
    chars = max(20, int(width / (0.55 * size)))
    wrapped = [(part, colour) for text, colour in lines for part in textwrap.wrap(text, chars, subsequent_indent="   ") or [""]]
    step = round(size * 1.3)
    image = Image.new("RGB", (width, step * len(wrapped) + 8), "white")
    draw = ImageDraw.Draw(image)
    for i, (text, colour) in enumerate(wrapped):
        draw.text((8, 4 + i * step), text, fill=colour, font=font)
    return image


def _ring(report: dict, size: int):
    """Top-down camera ring: cameras blue → red in capture order, gaps in red, covered degrees."""
    from PIL import Image, ImageDraw

    header = 70
    image = Image.new("RGB", (size, size + header), "white")
    draw = ImageDraw.Draw(image)
    orbit = report["orbit"]
    if orbit is None:
        draw.text((10, 10), "fewer than 3 cameras: no orbit", fill=_INK, font=_font(20))
        return image
    angles, radii = np.radians(orbit["angle_deg"]), np.array(orbit["radius_m"])
    xy = np.stack([radii * np.cos(angles), radii * np.sin(angles)], 1)
    radius = float(np.median(radii)) or 1.0
    span = max(float(np.abs(xy).max()), radius) * 1.25
    c, s = size / 2, size / 2 / span

    def px(p):
        return c + p[0] * s, header + c - p[1] * s

    (x0, y0), (x1, y1) = px((-radius, radius)), px((radius, -radius))
    ring = (x0, y0, x1, y1)
    draw.ellipse(ring, outline=(215, 215, 215), width=2)
    for gap in orbit["gaps"]:  # PIL's angles run clockwise on screen from +x; ours counter-clockwise
        draw.arc(ring, -(gap["from_deg"] + gap["deg"]), -gap["from_deg"], fill=_RED, width=10)
        mid = math.radians(gap["from_deg"] + gap["deg"] / 2)
        x, y = px((1.13 * radius * math.cos(mid), 1.13 * radius * math.sin(mid)))
        draw.text((x, y), f"{gap['deg']:.0f}° gap", fill=_RED, font=_font(20), anchor="mm")
    cx, cy = px((0.0, 0.0))
    draw.line((cx - 8, cy, cx + 8, cy), fill=_GREY, width=2)
    draw.line((cx, cy - 8, cx, cy + 8), fill=_GREY, width=2)
    for i, p in enumerate(xy):
        t = i / max(1, len(xy) - 1)
        x, y = px(p)
        draw.ellipse((x - 4, y - 4, x + 4, y + 4), fill=(int(255 * t), 60, int(255 * (1 - t))))
    colour = _RED if orbit["gaps"] else _GREEN
    draw.text((10, 8), f"orbit: {orbit['covered_deg']:.0f}° of 360° covered", fill=colour, font=_font(24))
    draw.text((10, 38), f"{len(xy)} cameras, top-down (first blue, last red)", fill=_INK, font=_font(16))
    return image


def _timeline(report: dict, width: int, height: int = 200):
    """The frames given to SfM in order: the detail ratio of the posed ones with its blur
    threshold (blurred runs shaded red), frames SfM dropped (red ticks), frames whose garment
    touches the edge (purple ticks)."""
    from PIL import Image, ImageDraw

    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    blur, names = report["blur"], report["registration"]["chosen"]
    index = {n: i for i, n in enumerate(names)}
    detail = np.array(blur["detail"])
    left, right, top, bottom = 60, width - 20, 34, height - 56
    top_value = max(float(detail.max()), blur["threshold"]) * 1.1 or 1.0

    def x_of(name):
        return left + (right - left) * (index[name] / max(1, len(names) - 1))

    def y_of(v):
        return bottom - (bottom - top) * v / top_value

    for run in blur["runs"]:
        draw.rectangle((x_of(run["first"]) - 2, top, x_of(run["last"]) + 2, bottom), fill=(255, 205, 205))
    draw.line((left, y_of(blur["threshold"]), right, y_of(blur["threshold"])), fill=_RED, width=1)
    curve = [(x_of(n), y_of(v)) for n, v in zip(report["frames"], detail)]
    draw.line(curve if len(curve) > 1 else curve * 2, fill=(30, 60, 200), width=2)
    ticks = [(n, bottom + 4, _RED) for n in report["registration"]["dropped"]]
    ticks += [(n, bottom + 18, (150, 40, 170)) for n in (report["cut_off"] or {}).get("frames", [])]
    for name, y, colour in ticks:
        if name in index:
            draw.line((x_of(name), y, x_of(name), y + 12), fill=colour, width=2)
    draw.rectangle((left, top, right, bottom), outline=_GREY)
    font = _font(16)
    draw.text((left, 8), f"detail ratio per frame (blue; blurred below the red line = {blur['threshold']:.2f}); ticks: dropped by "
              "SfM (red), garment at the frame edge (purple)", fill=_INK, font=font)  # fmt: skip
    draw.text((left, bottom + 34), names[0], fill=_INK, font=font)
    draw.text((right, bottom + 34), names[-1], fill=_INK, font=font, anchor="ra")
    return image


_BUILD_LABELS = {"psnr_heldout_fit1": "fit #1 held-out PSNR {:.1f} dB", "psnr_heldout_fit2": "fit #2 held-out PSNR {:.1f} dB",
                 "world_trimmed_rms_m": "placement on the avatar: {:.4f} m RMS (trimmed)", "gaussians": "{} Gaussians",
                 "mesh_min_angle_deg": "mesh: smallest angle {:.1f}°", "minutes": "built in {:.1f} min"}  # fmt: skip


def _numbers(report: dict, width: int):
    reg, cut, blur = report["registration"], report["cut_off"], report["blur"]
    error = reg["reprojection_error_px"]
    lines = [("registration", _INK),
             (f"posed {reg['posed']} of {reg['total']} frames" + (f" ({100 * reg['fraction']:.0f} %)" if reg["fraction"] else ""), _INK),
             (f"reprojection error {error:.2f} px" if error is not None else "reprojection error: not known", _INK),
             (f"dropped by SfM: {len(reg['dropped'])}" + (f", runs {', '.join(_span(r) for r in reg['dropped_runs'])}"
                                                          if reg["dropped_runs"] else ""), _INK),
             ("", _INK), ("blur", _INK),
             (f"{len(blur['blurred'])} frames below the threshold; runs: {', '.join(_span(r) for r in blur['runs']) or 'none'}", _INK),
             ("", _INK), ("masks: " + report["masks"]["method"], _INK),
             (f"garment at the frame edge in {len(cut['frames'])} of {cut['masked_frames']} frames" if cut else "no masks", _INK)]  # fmt: skip
    if "build" in report:
        lines += [("", _INK), ("build", _INK)] + [(label.format(report["build"][key]), _INK) for key, label in _BUILD_LABELS.items()
                                                   if report["build"][key] is not None]  # fmt: skip
    return _text_block(lines, 20, width)


def _frame_cells(report: dict, views: list[View], config: CaptureReportConfig, width: int) -> np.ndarray:
    """A few frames spread over the capture (the first blurred and the first cut-off one among
    them) with the garment mask tinted green; frames touching the edge framed red."""
    from splatwear.tryon import contact_sheet

    count = min(config.picture_frames, len(views))
    picks = np.linspace(0, len(views) - 1, count).round().astype(int).tolist()
    index = {v.name: i for i, v in enumerate(views)}
    flagged = [index[f[0]] for f in (report["blur"]["blurred"], (report["cut_off"] or {}).get("frames", [])) if f]
    for j, i in enumerate(i for i in flagged if i not in picks):
        picks[-1 - j] = i
    edge = set((report["cut_off"] or {}).get("frames", []))
    blurred = set(report["blur"]["blurred"])
    picks = sorted(set(picks))
    aspect = max(views[i].camera.width / views[i].camera.height for i in picks)  # cells are padded to the widest
    height = min(420, int((width - 4 * len(picks)) / (aspect * len(picks))))
    cells, captions = [], []
    for i in picks:
        v = views[i]
        w = max(1, round(v.camera.width * height / v.camera.height))
        small = torch.nn.functional.interpolate(v.image.permute(2, 0, 1)[None].float(), size=(height, w), mode="area")[0].permute(1, 2, 0)
        if v.mask is not None:
            m = torch.nn.functional.interpolate(v.mask[None, None].float(), size=(height, w), mode="area")[0, 0, ..., None]
            small = small * (1 - 0.4 * m) + 0.4 * m * torch.tensor([0.1, 0.9, 0.2])
        cell = (small.clamp(0, 1).numpy() * 255 + 0.5).astype(np.uint8)
        if v.name in edge:
            cell[:4], cell[-4:], cell[:, :4], cell[:, -4:] = _RED, _RED, _RED, _RED
        cells.append(cell)
        captions.append(" ".join([v.name] + (["edge"] if v.name in edge else []) + (["blurred"] if v.name in blurred else [])))
    width = max(c.shape[1] for c in cells)  # photos may differ in aspect: pad to one size
    cells = [np.pad(c, ((0, 0), (0, width - c.shape[1]), (0, 0)), constant_values=255) for c in cells]
    return contact_sheet(cells, columns=len(cells), captions=captions)


def _template_over_points(data: PosedImages, work: Path, size: int):
    """Front view (avatar world, x right, y up) of the template mesh's edges (blue) over the SfM
    points moved into the avatar's world (grey), or None without ``template.npz``."""
    from PIL import Image, ImageDraw

    if not (work / "template.npz").is_file():
        return None
    with np.load(work / "template.npz") as m:
        vertices, triangles = m["vertices"], m["triangles"]
    points = np.zeros((0, 3))
    if data.points is not None and (work / "world.json").is_file():
        matrix = np.array(json.loads((work / "world.json").read_text())["matrix"])
        points = data.points.double().numpy() @ matrix[:3, :3].T + matrix[:3, 3]
    lo, hi = vertices.min(0), vertices.max(0)
    centre, half = (lo + hi) / 2, float((hi - lo)[:2].max()) * 0.65
    s = size / 2 / half

    def px(p):
        return np.stack([size / 2 + (p[:, 0] - centre[0]) * s, size / 2 - (p[:, 1] - centre[1]) * s], 1)

    image = Image.new("RGB", (size, size), "white")
    draw = ImageDraw.Draw(image)
    for x, y in px(points):
        draw.ellipse((x - 1.5, y - 1.5, x + 1.5, y + 1.5), fill=(60, 60, 60))
    meshed = image.copy()
    draw_mesh = ImageDraw.Draw(meshed)
    edges = np.unique(np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), 1), axis=0)
    uv = px(vertices)
    for a, b in edges:
        draw_mesh.line((*uv[a], *uv[b]), fill=(40, 80, 210), width=1)
    image = Image.blend(image, meshed, 0.6)  # the points show through the mesh
    draw = ImageDraw.Draw(image)
    draw.text((8, 8), f"template (blue), {len(points)} SfM points, front", fill=_INK, font=_font(18))
    return image


def _build_row(report: dict, data: PosedImages, work: Path, height: int = 420):
    from PIL import Image, ImageDraw

    row = Image.new("RGB", (_WIDTH, height + 40), "white")
    draw = ImageDraw.Draw(row)
    b = report["build"]
    psnr = [f"fit #{n} held-out PSNR {v:.1f} dB" for n, v in ((1, b["psnr_heldout_fit1"]), (2, b["psnr_heldout_fit2"])) if v is not None]
    draw.text((8, 8), " · ".join(psnr) or "no held-out PSNR", fill=_INK, font=_font(24))
    x = 0
    template = _template_over_points(data, work, height)
    if template is not None:
        row.paste(template, (_WIDTH - height, 40))
    if (work / "fit1" / "heldout.png").is_file():
        heldout = Image.open(work / "fit1" / "heldout.png").convert("RGB")
        room = _WIDTH - (height + 10 if template is not None else 0)
        scale = min(room / heldout.width, height / heldout.height)
        heldout = heldout.resize((max(1, round(heldout.width * scale)), max(1, round(heldout.height * scale))))
        row.paste(heldout, (x, 40))
        draw.text((8, 40 + heldout.height - 24), "fit #1 held-out: photos above, renders below", fill=(255, 255, 255), font=_font(18))
    return row


def _picture(report: dict, data: PosedImages, config: CaptureReportConfig, work: Path | None):
    """report.png as a PIL image: warnings, ring + numbers, timeline, frames, build row."""
    from PIL import Image

    warnings = report["warnings"]
    head = _text_block([(f"capture report · {len(data.views)} posed frames", _INK)], 30, _WIDTH)
    lines = [("- " + w, _RED) for w in warnings] if warnings else [("no warnings: this capture looks good", _GREEN)]
    parts = [head, _text_block(lines, 26, _WIDTH)]
    ring = _ring(report, 480)
    numbers = _numbers(report, _WIDTH - 500)
    middle = Image.new("RGB", (_WIDTH, max(ring.height, numbers.height)), "white")
    middle.paste(ring, (0, 0))
    middle.paste(numbers, (500, 10))
    parts += [middle, _timeline(report, _WIDTH)]
    parts.append(Image.fromarray(_frame_cells(report, data.views, config, _WIDTH)))
    if work is not None and "build" in report:
        parts.append(_build_row(report, data, work))
    picture = Image.new("RGB", (_WIDTH, sum(p.height for p in parts) + 10 * len(parts)), "white")
    y = 0
    for p in parts:
        picture.paste(p, (0, y))
        y += p.height + 10
    return picture
