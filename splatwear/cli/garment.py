"""CLI: ``splatwear garment list|build-samples|make|import|show|fit|grade`` and ``splatwear export``."""

from __future__ import annotations

from splatwear.cli.body import add_body_option, apply_body_option
from splatwear.parsing import number
from splatwear.outputs import atomic_file, check_output_file, check_output_folder

__all__ = ["register"]


def register(subparsers, common) -> None:
    from splatwear.garment.kinds import KINDS, kind_names
    from splatwear.garment.textures import PATTERNS

    parser = subparsers.add_parser("garment", help="garment assets: list, build the sample wardrobe, make, import, show")
    inner = parser.add_subparsers(dest="garment_command", metavar="ACTION")

    p = inner.add_parser("list", parents=[common], help="list the sample wardrobe (and whether it is built)")
    p.add_argument("--scale", choices=["cpu", "paper"], default="cpu")
    p.set_defaults(handler=_list)

    p = inner.add_parser("build-samples", parents=[common], help="build the sample wardrobe into the cache")
    p.add_argument("--scale", choices=["cpu", "paper"], default="cpu", help="Gaussian counts: cpu (tens of thousands) or paper (Table 2, 200k–500k)")
    p.add_argument("--force", action="store_true", help="rebuild even if the cache is current")
    p.set_defaults(handler=_build)

    p = inner.add_parser("make", parents=[common], help="make one procedural garment")
    p.add_argument("--kind", required=True, choices=kind_names(procedural=True))
    p.add_argument("--pattern", default="solid", choices=PATTERNS)
    p.add_argument("--motif", default="", choices=["", "text", "birds"], help="print patterns: text or birds")
    p.add_argument("--text", default="", help="text of a text print")
    p.add_argument("--color", action="append", default=[], metavar="R,G,B", help="pattern colour in [0,1] (repeat for 2nd/3rd)")
    p.add_argument("--period", type=number(float, 0, low_open=True), default=0.06, help="pattern length scale in metres (> 0)")
    p.add_argument("--looseness", type=number(float, 0.0, 0.2), default=None, help="metres from the skin, 0–0.2 (default: per kind, docs/garments.md)")
    p.add_argument("--gaussians", type=number(int, 1), default=None, help="number of Gaussians (default: by --scale)")
    p.add_argument("--scale", choices=["cpu", "paper"], default="cpu", help="default Gaussian count: garment.gaussians_per_garment_cpu or _paper")
    p.add_argument("--vertices", type=number(int, 1), default=None, help="target simulation-mesh vertices (default: garment.target_vertices)")
    p.add_argument("--fur", action="store_true", help="spread the Gaussians off the surface (fur)")
    p.add_argument("--name", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output NAME.garment directory")
    p.add_argument("--overwrite", action="store_true", help="replace an existing garment asset")
    p.set_defaults(handler=_make)

    p = inner.add_parser("import", parents=[common], help="make a garment from your own mesh (OBJ+MTL, glTF/GLB, PLY)",
                         description="Read a garment mesh (CLO 3D / Marvelous Designer / pattern-tool export, glTF, scan), put it on the "
                         "avatar, relax it with the cloth solver, remesh it for simulation and seed textured Gaussians on it. "
                         "See docs/garment-import.md.")  # fmt: skip
    p.add_argument("mesh", help="the garment mesh: .obj (+ .mtl, texture), .glb, .gltf or .ply")
    p.add_argument("--out", required=True, help="output NAME.garment directory")
    p.add_argument("--kind", default="auto", choices=["auto", *KINDS],
                   help="garment kind: layer hint, cloth material, held at the shoulders or the waist (default: auto, from the shape)")
    p.add_argument("--texture", default=None, metavar="IMG", help="texture image for the mesh's UVs (overrides the file's own)")
    p.add_argument("--units", default="auto", choices=["auto", "m", "dm", "cm", "mm", "in"], help="units of the file (default: auto, from the size)")
    p.add_argument("--up", default="auto", choices=["auto", "y", "z"], help="up axis of the file (default: auto, from the shape)")
    p.add_argument("--object", default=None, metavar="NAME", help="import only this object of a file holding several (default: merge all)")
    p.add_argument("--fit-scale", action="store_true", help="scale the garment uniformly to the avatar's girth (else a misfit is an error)")
    p.add_argument("--color", default=None, metavar="R,G,B", help="colour in [0,1] for a mesh without texture or vertex colours")
    p.add_argument("--gaussians", type=number(int, 1), default=None, help="number of Gaussians (default: by --scale)")
    p.add_argument("--scale", choices=["cpu", "paper"], default="cpu", help="default Gaussian count: garment.gaussians_per_garment_cpu or _paper")
    p.add_argument("--vertices", type=number(int, 1), default=None, help="target simulation-mesh vertices, 1000–2500 (default: garment.target_vertices)")
    p.add_argument("--name", default=None, help="garment name (default: the file's stem)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preview", default=None, metavar="PNG", help="also write a turntable of the garment on the avatar")
    p.add_argument("--overwrite", action="store_true", help="replace an existing garment asset (and --preview file)")
    p.set_defaults(handler=_import)

    p = inner.add_parser("show", parents=[common], help="render a turntable strip of a garment on the body")
    p.add_argument("garment", nargs="+", help=".garment directories or sample names, inner to outer")
    p.add_argument("--out", required=True, help="output PNG")
    p.add_argument("--size", type=number(int, 16, 4096), default=320, help="pixels per view (16–4096)")
    p.add_argument("--views", type=number(int, 1, 64), default=6, help="turntable angles (1–64)")
    p.add_argument("--no-body", action="store_true", help="the garment(s) alone")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(handler=_show)

    p = inner.add_parser("fit", parents=[common], help="drape garments onto a body: fit map (stretch, pressure, ease per region), size advice",
                         description="Drape each garment onto the body (--body FILE.toml, or the [body] settings: --set body.weight=0.8) "
                         "and measure its fit: per-triangle stretch and contact pressure, per region (chest, waist, hips, shoulders, "
                         "sleeves) mean stretch, ease and a verdict. With several sizes of one garment, recommends the size whose ease "
                         "is closest to the intended one. See docs/fit.md.")  # fmt: skip
    p.add_argument("garment", nargs="+", help=".garment directories or sample names (several: sizes to compare)")
    add_body_option(p)
    p.add_argument("--out", default=None, metavar="PNG", help="heat-map picture (stretch and pressure, front and back; one row per garment)")
    p.add_argument("--json", default=None, metavar="PATH", help="per-region stretch, ease, pressure and verdict, rollbacks, the recommended size")
    p.add_argument("--size", type=number(int, 16, 4096), default=320, help="pixels per view of --out (16–4096)")
    p.add_argument("--overwrite", action="store_true", help="replace existing --out / --json files")
    p.set_defaults(handler=_fit)

    p = inner.add_parser("grade", parents=[common], help="graded size variants of a garment (girths and lengths by a rule, docs/fit.md)")
    p.add_argument("garment", help="the .garment (or sample name) to grade: it is the --base size")
    p.add_argument("--sizes", required=True, help="comma-separated sizes, e.g. S,M,L,XL (XXS … 3XL)")
    p.add_argument("--base", default="M", help="the size the garment is (default M)")
    p.add_argument("--out", required=True, help="output folder: one NAME-SIZE.garment per size")
    p.add_argument("--overwrite", action="store_true", help="replace existing graded garments")
    p.set_defaults(handler=_grade)

    p = subparsers.add_parser("export", parents=[common], help="export garment Gaussians as one 3DGS PLY (world space)")
    p.add_argument("garment", nargs="+", help=".garment directories or sample names")
    p.add_argument("--out", required=True, help="output .ply")
    p.add_argument("--with-body", action="store_true", help="include the avatar's Gaussians")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(handler=_export)


def _list(args, config) -> int:
    import json

    from splatwear.garment.wardrobe import WARDROBE, garment_count, wardrobe_dir

    directory = wardrobe_dir(args.scale, config.body)
    print(f"sample wardrobe ({args.scale} scale) in {directory}")
    for item in WARDROBE:
        path = directory / f"{item.name}.garment"
        info = path / "garment.json"
        if info.is_file():
            counts = json.loads(info.read_text()).get("counts", {})
            status = f"built: {counts.get('vertices')} vertices, {counts.get('triangles')} triangles, {counts.get('gaussians')} Gaussians"
        else:
            status = f"not built ({garment_count(item, args.scale, config.garment)} Gaussians)"
        print(f"  {item.name:<11} {item.kind:<10} {item.pattern.kind:<8} {status}")
    return 0


def _build(args, config) -> int:
    import json
    import time

    from splatwear.garment.wardrobe import sample_wardrobe, wardrobe_dir

    start = time.perf_counter()
    paths = sample_wardrobe(args.scale, config.garment, config.body, force=args.force)
    manifest = json.loads((wardrobe_dir(args.scale, config.body) / "wardrobe.json").read_text())
    for name, path in paths.items():
        print(f"{name:<11} {path}")
    print(f"wardrobe ready in {time.perf_counter() - start:.1f} s (last full build: {manifest.get('build_seconds')} s)")
    return 0


def _parse_colours(values: list[str]) -> tuple:
    from splatwear.errors import SplatwearError

    out = []
    for value in values:
        try:
            rgb = tuple(float(x) for x in value.split(","))
        except ValueError:
            rgb = ()
        if len(rgb) != 3:
            raise SplatwearError(f"--color {value!r}: expected R,G,B with numbers in [0, 1]")
        out.append(rgb)
    return tuple(out) or ((0.45, 0.5, 0.55),)


def _make(args, config) -> int:
    from splatwear.body import Body
    from splatwear.garment import save_garment, make_garment, Pattern

    pattern = Pattern(args.pattern, _parse_colours(args.color), period=args.period, motif=args.motif, text=args.text)
    check_output_folder(_garment_path(args.out), "garment", args.overwrite)
    body = Body(config.body)
    count = args.gaussians or (config.garment.gaussians_per_garment_paper if args.scale == "paper" else config.garment.gaussians_per_garment_cpu)
    garment = make_garment(
        body, args.kind, pattern, looseness=args.looseness, n_gaussians=count, name=args.name,
        fur=args.fur, target_vertices=args.vertices, seed=args.seed, config=config.garment,
    )  # fmt: skip
    path = save_garment(garment, args.out, overwrite=args.overwrite)
    q = garment.meta["mesh_quality"]
    print(f"wrote {path}: {q['vertices']} vertices, {q['triangles']} triangles (min angle {q['min_angle_deg']:.1f}°), {len(garment.gaussians)} Gaussians")
    return 0


def _import(args, config) -> int:
    from splatwear.body import Body
    from splatwear.garment import read_garment_mesh, save_garment, import_garment
    from splatwear.garment.importer import check_import_options

    out = check_output_folder(_garment_path(args.out), "garment", args.overwrite, [args.mesh, args.texture])
    preview = None
    if args.preview:
        preview = check_output_file(args.preview, args.overwrite, [args.mesh, args.texture, out], "--preview", (".png",))
    colour = _parse_colours([args.color])[0] if args.color else None
    count = args.gaussians or (config.garment.gaussians_per_garment_paper if args.scale == "paper" else config.garment.gaussians_per_garment_cpu)
    check_import_options(args.kind, args.units, args.up, args.vertices, count, config)
    source = read_garment_mesh(args.mesh, args.object, args.texture, config.importer, args.units)  # before the avatar: a refusal is quick
    body = Body(config.body)
    garment, report = import_garment(
        args.mesh, body, kind=args.kind, texture=args.texture, units=args.units, up=args.up, object_name=args.object,
        fit_scale=args.fit_scale, n_gaussians=count, target_vertices=args.vertices, name=args.name, colour=colour,
        seed=args.seed, config=config, device=args.device, source=source,
    )  # fmt: skip
    for line in report.lines():
        print(line)
    path = save_garment(garment, out, overwrite=args.overwrite)
    print(f"wrote {path}: {len(garment.vertices)} vertices, {len(garment.triangles)} triangles, {len(garment.gaussians)} Gaussians ({garment.kind}, {garment.layer_hint} layer)")
    if preview is not None:  # as worn on the avatar (draped from the body it was made for, when not the avatar's)
        from splatwear.garment.drape import wear_on

        _turntable([wear_on(garment, body, config, args.device or "cpu")], config, preview, size=320, views=6, with_body=True, body=body)
    return 0


def _turntable(garments, config, out, size: int, views: int, with_body: bool, body=None) -> None:
    """Write the Gaussian turntable strip of ``garments`` (inner → outer) over the avatar's Gaussians."""
    from PIL import Image

    from splatwear.garment.preview import preview_strip

    body_set = None
    if with_body:
        from splatwear.body import Body
        from splatwear.garment import body_gaussians

        body_set, _ = body_gaussians(body or Body(config.body), "cpu", config.garment, config.body)
    angles = [360.0 * i / views for i in range(views)]
    image = preview_strip([g.gaussians for g in garments], body_set, angles, size)
    with atomic_file(out) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    print(f"wrote {out} ({image.shape[1]}×{image.shape[0]})")


def _garment_path(out: str):
    from pathlib import Path

    out = Path(out)
    return out if out.suffix == ".garment" else out.with_name(out.name + ".garment")


def _garments(names, config):
    from splatwear.garment import load_garment, resolve_garment

    return [load_garment(resolve_garment(n, config=config.garment), config.garment) for n in names]


def _show(args, config) -> int:
    out = check_output_file(args.out, args.overwrite, args.garment, suffixes=(".png",))
    _turntable(_garments(args.garment, config), config, out, args.size, args.views, not args.no_body)
    return 0


def _export(args, config) -> int:
    from splatwear.splat import GaussianSet, write_ply

    out = check_output_file(args.out, args.overwrite, args.garment, suffixes=(".ply",))
    garments = _garments(args.garment, config)
    sets = [g.gaussians for g in garments]
    if args.with_body:
        from splatwear.body import Body
        from splatwear.garment import body_gaussians

        sets.insert(0, body_gaussians(Body(config.body), "cpu", config.garment, config.body)[0])
    gaussians = GaussianSet.cat(sets)
    with atomic_file(out) as tmp:
        write_ply(tmp, gaussians, comment="splatwear export: " + ", ".join(g.name for g in garments))
    print(f"wrote {out}: {len(gaussians)} Gaussians")
    return 0


def _fit(args, config) -> int:
    import json

    import numpy as np
    from PIL import Image

    from splatwear.body import Body
    from splatwear.garment.drape import body_record, drape_garment, garment_body_config
    from splatwear.garment.fitmap import fit_map, recommend_size, render_fit_map, too_small
    from splatwear.garment.grade import SIZES
    from splatwear.progress import progress

    inputs = list(args.garment) + ([args.body] if getattr(args, "body", None) else [])
    out = check_output_file(args.out, args.overwrite, inputs, "--out", (".png",)) if args.out else None
    json_out = check_output_file(args.json, args.overwrite, inputs + ([out] if out else []), "--json", (".json",)) if args.json else None
    garments = _garments(args.garment, config)  # before the body is fitted: the samples are the default body's
    apply_body_option(args, config)
    body = Body(config.body)
    results, rows, maps = {}, [], {}
    for garment in progress(garments, "draping"):
        draped, drape = drape_garment(garment, body, config, args.device or "cpu")
        fm = fit_map(garment, draped.vertices.numpy(), body, config, rollbacks=drape.rollbacks)
        problem = too_small(fm, config)
        maps[garment.name] = fm
        results[garment.name] = {**fm.to_dict(), "drape": drape.summary(), "made_on": body_record(garment_body_config(garment)), "too_small": problem}
        print(f"{garment.name}: drape {drape.seconds:.1f} s{' (cached)' if drape.cached else ''}, {drape.rollbacks} rollbacks, "
              f"mean stretch {fm.to_dict()['stretch_mean'] * 100:.1f} %")  # fmt: skip
        for name, region in fm.regions.items():
            print(f"  {name:<9} {region.verdict}")
        if problem:
            print(f"  {problem}")
        if out is not None:
            rows.append(render_fit_map(fm, draped, body, config, args.size, title=f"{garment.name} on the body ({problem or 'fits'})"))
    report = {"body": body_record(body.config), "garments": results}
    if len(garments) > 1:
        base = next((g for g in garments if (g.meta.get("grade") or {}).get("step") == 0), garments[0])
        own = Body(garment_body_config(base))
        own_draped, _ = drape_garment(base, own, config, args.device or "cpu", source=own)
        intended = fit_map(base, own_draped.vertices.numpy(), own, config)
        labels = {g.name: g.meta.get("size", g.name) for g in garments}
        best, scores = recommend_size(maps, intended)
        report["recommended"] = {"garment": best, "size": labels[best], "scores": scores, "intended_ease_cm": {n: r.ease_cm for n, r in intended.regions.items()}}
        order = sorted(scores, key=lambda n: SIZES.index(labels[n]) if labels[n] in SIZES else 0)
        print(f"recommended: {labels[best]} ({best}); ease distance " + ", ".join(f"{labels[n]} {scores[n]:.1f}" for n in order))
    if out is not None:
        width = max(r.shape[1] for r in rows)
        picture = np.concatenate([np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows], axis=0)
        with atomic_file(out) as tmp:
            Image.fromarray(picture).save(tmp, format="PNG")
        print(f"wrote {out} ({picture.shape[1]}×{picture.shape[0]})")
    if json_out is not None:
        with atomic_file(json_out) as tmp:
            tmp.write_text(json.dumps(report, indent=2, default=float))
        print(f"wrote {json_out}")
    return 0


def _grade(args, config) -> int:
    from pathlib import Path

    from splatwear.body import Body
    from splatwear.garment import save_garment
    from splatwear.garment.drape import garment_body_config
    from splatwear.garment.grade import grade_garment, size_steps

    steps = size_steps(args.sizes.split(","), args.base)
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        from splatwear.errors import SplatwearError

        raise SplatwearError(f"--out {folder}: exists and is not a folder")
    garment = _garments([args.garment], config)[0]
    paths = {size: check_output_folder(folder / f"{garment.name}-{size}.garment", "garment", args.overwrite, [args.garment]) for size in steps}
    graded = grade_garment(garment, list(steps), Body(garment_body_config(garment)), config, args.base)
    for size, variant in graded.items():
        path = save_garment(variant, paths[size], overwrite=args.overwrite)
        g = variant.meta["grade"]
        print(f"{size:<4} {path}: girths ×{g['girth_factor']:.3f} (chest {g['chest_girth_cm']:.1f} cm), lengths ×{g['length_factor']:.3f}")
    return 0
