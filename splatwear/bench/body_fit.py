"""``splatwear bench body-fit``: bodies fitted to measurement sets, fitted vs requested.

Each ``*.toml`` measurements file in ``--bodies`` (default: the five sets of
``tests/data/bodies``) is fitted without the cache (:func:`splatwear.body.fit.fit_body_file`),
then the fitted ``BodyConfig`` is built as a :class:`~splatwear.body.Body` and measured again
(:func:`splatwear.body.measure_body`, anny's skinning path rather than the optimiser's
forward pass). Targets (issue 29): every requested girth within 1.5 cm, the height within 0.5 cm.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path

from splatwear.bench.registry import fill_options, machine_summary

__all__ = ["DESCRIPTION", "add_arguments", "run", "to_markdown", "BodyFitBenchOptions", "options_from_args"]

DESCRIPTION = "bodies fitted to measurement sets: fitted vs requested girths and height, fit seconds"


@dataclass
class BodyFitBenchOptions:
    """What ``splatwear bench body-fit`` fits (the command-line options; see ``--help``)."""

    device: str = "cpu"
    bodies: str = "tests/data/bodies"  # folder of measurements TOML files


def add_arguments(parser) -> None:
    parser.add_argument("--bodies", default=BodyFitBenchOptions.bodies, metavar="DIR",
                        help="folder of measurements *.toml files (default: tests/data/bodies)")  # fmt: skip


def options_from_args(args) -> BodyFitBenchOptions:
    """The parsed command line as :class:`BodyFitBenchOptions`."""
    return fill_options(BodyFitBenchOptions, args)


def run(options: BodyFitBenchOptions, config) -> dict:
    from splatwear.body import Body, fit_body_file, load_anny_model, measure_body
    from splatwear.errors import SplatwearError

    files = sorted(Path(options.bodies).glob("*.toml"))
    if not files:
        raise SplatwearError(f"--bodies {options.bodies}: no *.toml measurement files in it")
    load_anny_model()
    settings = dataclasses.replace(config.body_fit, cache=False)
    load_before = os.getloadavg()[0]
    rows = []
    for path in files:
        start = time.perf_counter()
        fit = fit_body_file(path, config.body, settings)
        seconds = time.perf_counter() - start
        measured = measure_body(Body(fit.config))
        errors = {name: measured[name] - value for name, value in fit.requested.items()}
        met = abs(errors["height_cm"]) <= settings.height_tolerance_cm and all(
            abs(errors[n]) <= settings.girth_tolerance_cm for n in ("chest_cm", "waist_cm", "hips_cm")
        )
        rows.append(dict(name=path.stem, requested=fit.requested, gender=fit.gender, measured=measured, errors=errors,
                         phenotype=fit.phenotype, fit_seconds=fit.seconds, seconds=seconds, met=met))  # fmt: skip
    return {
        "machine": machine_summary("cpu"),
        "load_average": [load_before, os.getloadavg()[0]],
        "girth_tolerance_cm": settings.girth_tolerance_cm,
        "height_tolerance_cm": settings.height_tolerance_cm,
        "bodies": rows,
        "all_met": all(r["met"] for r in rows),
    }


def _cell(row: dict, name: str) -> str:
    value = row["measured"][name]
    if name not in row["requested"]:
        return f"({value:.1f})"
    return f"{row['requested'][name]:.1f} → {value:.1f} ({row['errors'][name]:+.1f})"


def to_markdown(result: dict) -> str:
    names = ("height_cm", "chest_cm", "waist_cm", "hips_cm", "inseam_cm", "arm_cm", "weight_kg")
    lines = [
        "# Bodies fitted to measurements (`splatwear bench body-fit`)",
        "",
        f"{result['machine']} · 1-min load average {result['load_average'][0]:.1f} before, "
        f"{result['load_average'][1]:.1f} after (other jobs share the cores)",
        "",
        "Each cell: requested → fitted (error), cm (weight kg), measured on the `Body` built from the fitted "
        "config (docs/body.md, \"Measurements\"); a value in brackets was not requested. Targets: girths within "
        f"{result['girth_tolerance_cm']:g} cm, height within {result['height_tolerance_cm']:g} cm.",
        "",
        "| body | gender | " + " | ".join(n.rsplit("_", 1)[0] for n in names) + " | fit s | met |",
        "|---|---|" + "---:|" * len(names) + "---:|---|",
    ]
    for row in result["bodies"]:
        gender = "—" if row["gender"] is None else ("male" if row["gender"] == 0.0 else "female" if row["gender"] == 1.0 else f"{row['gender']:g}")
        cells = " | ".join(_cell(row, n) for n in names)
        lines.append(f"| {row['name']} | {gender} | {cells} | {row['fit_seconds']:.1f} | {'yes' if row['met'] else '**no**'} |")
    lines += ["", "Fitted shape (anny phenotype 0…1, local changes −1…1):", "",
              "| body | " + " | ".join(result["bodies"][0]["phenotype"]) + " |",
              "|---|" + "---:|" * len(result["bodies"][0]["phenotype"])]  # fmt: skip
    for row in result["bodies"]:
        lines.append(f"| {row['name']} | " + " | ".join(f"{v:.2f}" for v in row["phenotype"].values()) + " |")
    lines.append("")
    return "\n".join(lines)
