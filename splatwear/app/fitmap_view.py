"""The viewer's fit-map view: the worn garments coloured by the stretch of their fit map on the
session's body instead of their Gaussians' own colours (docs/viewer.md, docs/fit.md).

A garment's fit map is the one ``splatwear garment fit`` draws: the garment draped from the
body it was made on onto the session's body (:func:`~splatwear.garment.drape.drape_garment`,
cached per (garment, body); a garment made on this body is settled on it), measured against its
own rest shape (:func:`~splatwear.garment.fitmap.fit_map`). The painted garment is the one the
session wears (the sample built for its body, a ``.garment`` draped onto it, a Garment object as
given) with every Gaussian the colour of its triangle's stretch, so it moves exactly as the
unpainted one does.
"""

from __future__ import annotations

import dataclasses

__all__ = ["FitMapView", "STRETCH_LEGEND"]

STRETCH_LEGEND = "stretch: blue −5 %, green 0, yellow 3 %, orange 8 %, red ≥ 15 %"


class FitMapView:
    """The painted garments of a viewer's wardrobe (``name → item`` as the session takes them),
    each computed on first use and kept."""

    def __init__(self, session, wardrobe: dict):
        self.session = session
        self.wardrobe = wardrobe
        self._fits: dict[str, tuple] = {}  # name → (painted Garment, FitMap)

    def _garments(self, item):
        """(the garment as made, the garment as the session wears it) for a wardrobe item."""
        from splatwear.garment import Garment, load_garment, resolve_garment
        from splatwear.garment.drape import wear_on

        s = self.session
        if isinstance(item, Garment):
            return item, item  # the session wears a Garment object as given
        path = resolve_garment(str(item).strip(), s.scale, s.config.garment, s.config.body)  # a sample: built for this body
        made = load_garment(path, s.config.garment)
        return made, wear_on(made, s.body, s.config, s.device)

    def painted(self, name: str):
        """The Garment ``name`` as worn, its Gaussians coloured by its stretch on the body."""
        if name not in self._fits:
            from splatwear.garment.drape import drape_garment
            from splatwear.garment.fitmap import fit_map, painted_gaussians, stretch_colours

            s = self.session
            made, worn = self._garments(self.wardrobe[name])
            draped, result = drape_garment(made, s.body, s.config, s.device)
            fm = fit_map(made, draped.vertices.numpy(), s.body, s.config, rollbacks=result.rollbacks)
            self._fits[name] = (dataclasses.replace(worn, gaussians=painted_gaussians(worn, stretch_colours(fm))), fm)
        return self._fits[name][0]

    def summary(self, outfit: list[str]) -> str:
        """Markdown: the legend and each worn garment's mean / max stretch and region verdicts
        (those computed so far)."""
        lines = [STRETCH_LEGEND, ""]
        for name in outfit:
            if name not in self._fits:
                continue
            fm = self._fits[name][1]
            fit = fm.to_dict()
            regions = " · ".join(f"{region} {r.verdict}" for region, r in fm.regions.items())
            lines.append(f"- **{name}**: stretch {fit['stretch_mean'] * 100:+.1f} % mean, {fit['stretch_max'] * 100:.0f} % max; {regions or 'no region covered'}")
        return "\n".join(lines)
