"""The body a garment was made for, estimated from the garment itself (issue 28; docs/garment-import.md).

A garment placed on the avatar whose tightest girth is under ``importer.fit_min_ratio`` × the
avatar's was made for a smaller body. Its wearer is estimated from its girths: at each torso
height the importer measured (convex girths, garment / avatar ratio ``r``), the region (hips,
waist, chest: :func:`torso_region`) keeps its tightest ratio ``r_region``; the wearer's girth
there is the avatar's tape girth × min(1, ``r_region`` / ``fit_scale_ease``) — the body on which
the garment has ``fit_scale_ease`` at its tightest place, as big as the avatar where the garment
is looser. Regions the garment does not cover take the mean factor of those it does. The height
and the gender are the avatar's (a garment's length says little about its wearer's height).
anny's phenotype is fitted to those measurements (:func:`splatwear.body.fit.fit_body_cached`,
requests clipped to what anny reaches); the importer then places and relaxes the garment on that
body, records it in ``meta["body"]``, and drapes it onto the avatar
(:func:`splatwear.garment.drape.wear_on`), which refuses it only when a girth region would be
stretched beyond ``drape.too_small_strain`` (it would tear).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatwear.config import Config

__all__ = ["MadeFor", "torso_region", "wearer_measurements", "estimate_wearer"]

REGIONS = ("chest", "waist", "hips")
_TAPE = {"chest": "chest_cm", "waist": "waist_cm", "hips": "hips_cm"}


def torso_region(surface, y: float) -> str:
    """The torso region at height ``y`` (m) of a :class:`~splatwear.garment.procedural.BodySurface`:
    hips, waist or chest (by the crotch → shoulder fraction)."""
    fraction = (y - surface.crotch_y) / (surface.shoulder_y - surface.crotch_y)
    return "hips" if fraction < 0.3 else ("waist" if fraction < 0.5 else "chest")


@dataclass
class MadeFor:
    """The estimated wearer: ``factors`` {region: wearer / avatar girth}, ``requested`` and
    ``fitted`` tape measurements (cm) of the fitted body, its ``config`` (a BodyConfig) and the
    fit's ``seconds`` (a cached fit: those of the original fit)."""

    factors: dict
    requested: dict
    fitted: dict
    config: object
    seconds: float
    clipped: list = field(default_factory=list)  # measurements clipped to what anny reaches

    def line(self) -> str:
        cm = ", ".join(f"{r} {self.fitted[_TAPE[r]]:.0f} cm" for r in REGIONS)
        text = f"made for a smaller body: estimated from its girths ({cm}; height {self.fitted['height_cm']:.0f} cm, the avatar's)"
        if self.clipped:
            text += f"; {', '.join(self.clipped)} below what anny reaches, clipped"
        return text

    def to_dict(self) -> dict:
        return {"factors": {k: round(v, 4) for k, v in self.factors.items()}, "requested": self.requested,
                "fitted": {k: round(v, 2) for k, v in self.fitted.items()}, "seconds": round(self.seconds, 2), "clipped": self.clipped}  # fmt: skip


def wearer_measurements(girth_ratio: dict, surface, avatar: dict, ease: float) -> tuple[dict, dict]:
    """``(factors {region: factor}, measurements {height_cm, chest_cm, waist_cm, hips_cm})`` of the
    wearer (module docstring) from the importer's ``girth_ratio`` {height m: garment / avatar},
    the avatar's tape measurements ``avatar`` (cm) and the wearer's ``ease``."""
    tight: dict[str, float] = {}
    for y, ratio in girth_ratio.items():
        region = torso_region(surface, float(y))
        tight[region] = min(tight.get(region, np.inf), float(ratio))
    if not tight:
        raise ValueError("no girth was measured")
    factors = {region: min(1.0, ratio / ease) for region, ratio in tight.items()}
    mean = float(np.mean(list(factors.values())))
    factors = {region: factors.get(region, mean) for region in REGIONS}
    measurements = {"height_cm": float(avatar["height_cm"])} | {_TAPE[r]: float(avatar[_TAPE[r]]) * factors[r] for r in REGIONS}
    return factors, measurements


def estimate_wearer(girth_ratio: dict, surface, body, config: Config | None = None, progress=None) -> MadeFor:
    """The body a garment with ``girth_ratio`` on ``body`` (its ``surface``) was made for
    (module docstring); ``progress``: optional callable(evaluations) of the fit."""
    from splatwear.body.fit import REACH, fit_body_cached
    from splatwear.body.measure import measure_body

    config = config or Config()
    avatar = measure_body(body)
    factors, requested = wearer_measurements(girth_ratio, surface, avatar, config.importer.fit_scale_ease)
    clipped = []
    for name, value in requested.items():
        low, high = REACH[name]
        if not low <= value <= high:
            clipped.append(f"{name.removesuffix('_cm')} {value:.0f} cm")
            requested[name] = float(np.clip(value, low, high))
    requested = {k: round(v, 1) for k, v in requested.items()}
    fit = fit_body_cached({**requested, "gender": float(body.config.gender)}, body.config, config.body_fit, progress)
    return MadeFor(factors, requested, dict(fit.fitted), fit.config, fit.seconds, clipped)
