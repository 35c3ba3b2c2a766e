"""Report of ``splatwear bench layers``: the markdown page committed as ``benchmarks/layers.md``."""

from __future__ import annotations

from pathlib import Path

from splatwear.bench.layers.scoring import LEVELSETS

def _targets(result: dict) -> list[str]:
    """Issue 18's targets for ``ours`` on the held-out set, checked against the measured numbers."""
    m = result["methods"]
    ours, naive, single = m["ours"], m["naive"], m["single_view_processed"]

    def ratio(a, b):
        return float("inf") if a == 0 else b / a

    def mark(ok):
        return "met" if ok else "missed"

    lines = [
        f"- ours leak {ours['leak']} % (target ≤ 0.3 %: {mark(ours['leak'] <= 0.3)}), hole {ours['hole']} % (target ≤ 0.5 %: {mark(ours['hole'] <= 0.5)});",
        f"- ours leak {ratio(ours['leak'], single['leak']):.1f}× lower than single_view_processed (target ≥ 3×: {mark(ratio(ours['leak'], single['leak']) >= 3.0)}), "
        f"{ratio(ours['leak'], naive['leak']):.1f}× lower than naive (target ≥ 20×: {mark(ratio(ours['leak'], naive['leak']) >= 20.0)});",
        f"- ours flicker {ours['flicker']} pp above the correct images' (walk and arm raise, three layers; target ≤ 0.2: {mark(ours['flicker'] <= 0.2)});"
        if "flicker" in ours else "- flicker: not measured (no sequence in this scene set);",
    ]
    for ls in LEVELSETS:
        worse = m[ls]["leak"] + m[ls]["hole"] > ours["leak"] + ours["hole"]
        lines.append(f"- {ls} leak + hole {m[ls]['leak'] + m[ls]['hole']:.3f} % vs ours {ours['leak'] + ours['hole']:.3f} % (target: worse than ours: {mark(worse)});")
    if "extension_cost" in result:
        e = result["extension_cost"]
        lines.append(f"- layer stage {e['ours']} ms (ours) vs {e['ours_paper']} ms (ours_paper, today's method) at {e['resolution']}², interleaved: "
                     f"×{e['ratio']} (target ≤ ×1.10: {mark(e['ratio'] <= 1.10)}).")
    return lines


def _method_rows(methods: dict, flicker: bool = True) -> list[str]:
    if flicker:
        rows = ["| method | leak % | hole % | flicker pp | spill % |", "|---|---|---|---|---|"]
        return rows + [f"| {m} | {v['leak']} | {v['hole']} | {v.get('flicker', '–')} | {v.get('spill', '–')} |" for m, v in methods.items()]
    rows = ["| method | leak % | hole % | spill % |", "|---|---|---|---|"]
    return rows + [f"| {m} | {v['leak']} | {v['hole']} | {v.get('spill', '–')} |" for m, v in methods.items()]


def _layout_rows(layouts: dict, views: dict) -> list[str]:
    rows = ["| layout | views | leak % | hole % |", "|---|---|---|---|"]
    return rows + [f"| {n} | {views[n]} | {v['leak']} | {v['hole']} |" for n, v in layouts.items()]


def _scene_table(scenes: list[dict], names) -> list[str]:
    """Methods × scenes: leak / hole (/ flicker) per cell."""
    rows = ["| method | " + " | ".join(f"{s['name']} ({s['frames']} frames)" for s in scenes) + " |", "|---|" + "---|" * len(scenes)]
    for n in names:
        cells = []
        for s in scenes:
            v = s["methods"][n]
            cells.append(f"{v['leak']} / {v['hole']} / {v['spill']}" + (f" / {v['flicker']}" if "flicker" in v else ""))
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    return rows


def to_markdown(result: dict) -> str:
    """The page of a result of :func:`splatwear.bench.layers.run`."""
    lines = ["# Layer resolution benchmark", "", f"Machine: {result['machine']}. The whole command took {result.get('bench_seconds', '?')} s.", ""]
    if "methods" in result:
        lines += _quality_lines(result)
        if result.get("layouts"):
            lines += _layout_lines(result)
        if result.get("pngs"):
            lines += _picture_lines(result)
    elif result.get("sequence"):
        lines += _sequence_lines(result["sequence"])
    elif result.get("lower_body"):
        lines += _lower_body_lines(result["lower_body"])
    if "cost" in result:
        lines += _cost_lines(result)
    return "\n".join(lines)


def _lower_body_lines(low: dict) -> list[str]:
    """``--part lower``: the outfits with a bottom, per method and per scene."""
    m = low["methods"]
    ours = m["ours"]
    mark = lambda ok: "met" if ok else "missed"  # noqa: E731
    lines = [
        "## Outfits with a bottom (issue 31): tucked and untucked",
        "",
        f"Bump scenes on the anny body at rest: the second-outermost garment pushed out through the outermost "
        + ("where it lies within 5 cm of it (`--lower-bumps near`, as the upper held-out bump scenes: above a rim and below a hem too, into the open, "
            "where the unbumped truth is not the right picture), " if low.get("bumps_where", "covered") == "near"
           else "only where the outermost covers it (its ray from the skin meets it within 5 cm; `--lower-bumps covered`, the default: every bump a penetration), ")
        + f"seeds {low['seeds']} × {low['cameras']} cameras each; the rest meshes nested in the list order (a top before the jeans is tucked in, "
        f"after them it hangs over the waistband) and the legs under a bottom left to the layer rig. Layer rig {low['resolution']}², "
        f"Gaussian renders {low['eval_resolution']}²; level-set offsets as configured {low['levelset_offsets']}; ours = {low['ours_is'] or 'the configured extensions'}. "
        "Means over the scenes (each weighs the same); percentages.",
        "",
        *_method_rows(m, flicker=False),
        "",
        f"- ours leak {ours['leak']} % (target ≤ 0.3 %: {mark(ours['leak'] <= 0.3)}), hole {ours['hole']} % (target ≤ 0.5 %: {mark(ours['hole'] <= 0.5)}).",
        "",
        "Per scene, leak / hole / spill %:",
        "",
        *_scene_table(low["scenes"], list(m)),
        "",
        "Body triangles always visible per scene (the rest of the legs under a bottom go through the rig): "
        + ", ".join(f"{s['name'].split(':')[-1].strip()} {s['always_visible']}" for s in low["scenes"]) + ".",
        "",
    ]
    if low.get("mesh_scoring"):
        lines += ["Triangle-label renders (the visibility decision alone):", "", *_method_rows(low["mesh_scoring"], flicker=False), ""]
    if low.get("pngs"):
        lines += ["Pictures (leak red, holes blue; one frame of each scene): " + ", ".join(f"`{Path(p).name}`" for p in low["pngs"]), ""]
    return lines


def _sequence_lines(seq: dict) -> list[str]:
    """``--part sequence``: one outfit's simulated sequence per method."""
    outfit = " < ".join(Path(g).name if g.endswith(".garment") or "/" in g else g for g in seq["garments"])
    r = seq["resolution"]
    return [
        f"## Simulated sequence: {outfit}",
        "",
        f"Garments inner → outer ({seq['triangles'][0]} body triangles, then {', '.join(map(str, seq['triangles'][1:]))} per garment) simulated "
        f"on clip '{seq['clip']}' with the cloth–cloth layer springs on (the correct state) and off; the outermost garment of the "
        f"springs-on run combined with the inner garments of the springs-off run. {seq['frames']} frames after {seq['warmup']} of warm-up, "
        f"fixed camera at azimuth {seq['azimuth']}°, layer resolution {seq['layer_resolution']}², {r[0]}×{r[1]} Gaussian renders, history on. "
        "Leak is scored only where the correct image shows the outermost garment; flicker: label changes between consecutive frames "
        "minus the correct sequence's, percentage points; spill: pixels drawn where the correct image is empty. Percentages.",
        "",
        *_method_rows(seq["methods"]),
        "",
        *[f"{Path(p).stem.removeprefix('strip_')} (middle frame; leak red, holes blue):\n\n![{Path(p).stem}]({Path(p).parent.name}/{Path(p).name})\n" for p in seq["pngs"]],
    ]


def _quality_lines(result: dict) -> list[str]:
    """Methods, held-out and tuning sets."""
    q, t = result["quality_scene"], result["tuning"]
    return [
        "Methods: the paper's ablation (naive, single_view_visible, single_view_processed), `ours_paper` (Algorithm 1 as "
        "docs/design.md reads it), `ours` (ours_paper with `LayerConfig`'s extensions as configured: "
        f"{', '.join(f'{k} = {v}' for k, v in t['ours_extensions'].items())}), and the paper's Fig. 8 level-set baselines "
        "(`levelset_inside` = A: garment vertices inside their level set of the body's signed distance projected onto it; "
        "`levelset_exact` = B: all projected onto it; render only, every Gaussian drawn).",
        "",
        f"Layer resolution {result['resolution']}², {result['views']} views ({result.get('views_ours', result['views'])} for ours), k = {result['layers']}; Gaussian renders at "
        f"{q['eval_resolution']}², a pixel's label is the layer of its dominant Gaussian where alpha ≥ 0.5 (docs/design.md's leak / hole). "
        + (f"{q['description']}; tuning seeds 0–{q['seeds'] - 1}, held-out seeds {q['held_out_seeds']}, {q['cameras']} cameras around "
           "the avatar per seed (held-out ones turned by half a step), each frame on its own; spill (not a docs/design.md metric) = pixels "
           "drawn where the correct image is empty, % of the correct covered pixels. Per-set figures are means over the set's scenes."
           if q["scene"] == "synthetic" else
        "Bump scenes: the body at rest (posed bumps: simulated walk frames, arms down), the second-outermost garment pushed "
        "1–4 cm out through the outermost by smooth bumps and narrow spikes, each frame on its own "
        f"({q['cameras']} cameras around the avatar per seed at rest, half as many posed). Sequences: the outfit "
        "simulated with the layer springs on (correct) and off, the outermost garment of the first with the inner ones of the "
        f"second, a static camera, {q['sequence_frames']} frames after {q['sequence_warmup']} of warm-up (arm raise: "
        f"{q['arm_raise']['frames']} after {q['arm_raise']['warmup']}), history on; leak only where the correct image shows the "
        "outermost garment (leak and hole); flicker = label changes between consecutive frames minus the correct sequence's, percentage points; "
        "spill (not a docs/design.md metric) = pixels drawn where the correct image is empty, % of the correct covered pixels. "
        "Per-set figures are means over the set's scenes (each scene weighs the same); flicker over the three-layer walk and arm raise."),
        "",
        "## Held-out set (reported; nothing was tuned on it)",
        "",
        *_method_rows(result["methods"]),
        "",
        "Targets (issue 18):",
        "",
        *_targets(result),
        "",
        *_rig_lines(result),
        "Candidate extension sets (`ours` is chosen among them on the tuning set), held-out:",
        "",
        *_method_rows(result["candidates"]),
        "",
        "### Per scene (leak % / hole % / spill % / flicker pp)",
        "",
        *_scene_table(result["scenes"], list(result["methods"]) + list(result["candidates"]) + list(result.get("rig_variants", {}))),
        "",
        "## Tuning set",
        "",
        *_scene_table(t["scenes"], list(t["methods"])),
        "",
        "Means over the tuning scenes:",
        "",
        *_method_rows(t["methods"]),
        "",
        f"Chosen on the tuning set (least leak + hole + spill + positive flicker): **{t['chosen']}**; `ours` as configured is "
        f"{t['ours_is'] or 'none of the candidates'}" + (" — the same." if t["ours_is"] == t["chosen"] else " — NOT the tuning set's choice.") + "",
        "",
        "Level-set offsets (m, innermost garment first, then the same spacing outwards), grid on the tuning set; chosen: "
        + ", ".join(f"{m} {v}" for m, v in t["levelset_offsets"].items()) + ".",
        "",
        "| offsets m | " + " | ".join(f"{m} leak / hole / spill" for m in LEVELSETS) + " |",
        "|---|" + "---|" * len(LEVELSETS),
        *[f"| {g['offsets']} | " + " | ".join(f"{g['methods'][m]['leak']} / {g['methods'][m]['hole']} / {g['methods'][m]['spill']}" for m in LEVELSETS) + " |"
          for g in t["levelset_grid"]],
        "",
    ]


def _rig_lines(result: dict) -> list[str]:
    """ours with the rig savings as configured vs its rig variants (issue 17), held-out."""
    if not result.get("rig_variants"):
        return []
    settings = ", ".join(f"{k} = {v}" for k, v in result["rig_settings"].items())
    lines = [f"Rig savings (issue 17): `ours` as configured ({settings}) vs its variants, held-out, same scenes and run:", "",
             *_method_rows({"ours": result["methods"]["ours"], **result["rig_variants"]}), ""]
    if "rig_cost" in result:
        c = result["rig_cost"]
        lines += ["Cost, frames interleaved (cost scene, " + f"{result['extension_cost']['resolution']}²): "
                  + ", ".join(f"{m} {v['ms']} ms wall / {v['cpu_ms']} ms CPU" for m, v in c.items()) + ".", ""]
    return lines


def _layout_lines(result: dict) -> list[str]:
    """Rig layouts and triangle scoring on the held-out bump scenes."""
    views = {n: v["views"] for n, v in result["layouts"].items()}
    return [
        "## Rig layouts and triangle scoring (held-out bump scenes)",
        "",
        "Method ours with each rig layout (Fig. 13):",
        "",
        *_layout_rows(result["layouts"], views),
        "",
        f"**Triangle scoring** (the visibility decision alone): each pixel shows the layer of the front-most drawn triangle, "
        f"rendered exactly at the layer resolution {result['resolution']}².",
        "",
        *_method_rows(result["mesh_scoring"]["methods"], flicker=False),
        "",
        *_layout_rows(result["mesh_scoring"]["layouts"], views),
        "",
    ]


def _picture_lines(result: dict) -> list[str]:
    """The strips of held-out frames per method."""
    lines = ["## Pictures", "", "The same held-out frames (the middle frame of each held-out scene) per method; leaking pixels red, holes blue:", ""]
    return lines + [f"{Path(p).stem.removeprefix('strip_')}:\n\n![{Path(p).stem}]({Path(p).parent.name}/{Path(p).name})\n" for p in result["pngs"]]


def _cost_lines(result: dict) -> list[str]:
    """Cost per strategy and resolution; ours vs ours_paper."""
    lines = [
        "## Cost",
        "",
        f"Scene {result['cost_scene']['scene']} (penetrated state of seed 0), {result['cost_scene']['triangles']} triangles "
        f"{result['cost_scene']['per_layer']}; {result['cost_views']} views ({result['cost_views'] - 1} virtual + user), "
        f"k = {result['layers']}, rasterizer threads {result['threads']}; medians over {result['frames']} frames. Wall-clock ms "
        "per frame (other load on a shared machine inflates these) and the calling thread's CPU ms; method ours.",
        "",
        "| strategy | resolution | rasterize ms | resolve ms | total ms | CPU ms | bad triangles |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in result["cost"]:
        ms = row["ms"]
        lines.append(f"| {row['strategy']} | {row['resolution']}² | {ms['rasterize']} | {ms['resolve']} | {ms['total']} | {row['cpu_ms']} | {row['bad_triangles']} |")
    e = result["extension_cost"]
    return lines + ["", f"ours vs ours_paper at {e['resolution']}², frames interleaved: {e['ours']} vs {e['ours_paper']} ms (×{e['ratio']}).", ""]
