"""What a garment kind is: the one table every stage asks (issue 31).

A :class:`GarmentKind` says, per kind: its body ``region`` ("upper" above the waist, "lower"
below it), the procedural ``cut`` (:class:`TopCut` or :class:`BottomCut`; None for kinds the
generator does not make, dress and coat, which only come from import), the ``cloth``
material the solver uses (:meth:`GarmentKind.material`), the default ``layer_hint``, the
rest ``looseness`` off the skin, how the garment is ``held_by`` the body ("shoulders": it
hangs from them; "waist": its waistband, the topmost boundary loop of its mesh, is attached
to the body) and, for bottoms, how ``garment import`` tells it from its shape
(:class:`BottomSignature`).

The procedural generator (:mod:`splatwear.garment.procedural`), the importer
(:mod:`splatwear.garment.importer`), the capture template and build, the asset
(:attr:`splatwear.garment.Garment.held_by`) and the solver read this table; a new kind is a
new entry here (and a test).

Heights of a :class:`TopCut` are fractions of the way from the crotch (0) to the shoulder
joints (1); arm coordinates run 0 at the shoulder joint, 1 at the elbow, 2 at the wrist; leg
coordinates 0 at the hip joint, 1 at the knee, 2 at the ankle. Lengths in metres.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from splatwear.errors import SplatwearError

__all__ = ["Material", "TopCut", "BottomCut", "BottomSignature", "GarmentKind", "KINDS", "garment_kind", "kind_names", "held_by"]

REGIONS = ("upper", "lower")
HOLDS = ("shoulders", "waist")


@dataclass(frozen=True)
class Material:
    """Cloth solver hints of a kind (the ``material`` of a garment asset)."""

    stretch_compliance: float = 1e-8  # m/N
    bend_compliance: float = 1e-5  # softer cloth: larger
    mass_per_area: float = 0.15  # kg/m²
    friction: float = 0.3


@dataclass(frozen=True)
class TopCut:
    """The cut of a top on the body's rest surface (:mod:`splatwear.garment.procedural`)."""

    hem: float  # hem height, crotch → shoulder fraction
    sleeve: float | None  # sleeve end, arm coordinate; None: sleeveless (armholes)
    neck_back: float  # neckline height at the back, relative to the neck joint (m, negative = lower)
    neck_front_drop: float  # extra drop of the neckline at the front (m)
    armhole_radius: float = 0.0  # sleeveless kinds: half-height of the armhole ellipsoid (m)
    drape: float = 1.0  # how much of the torso hangs straight from the chest (0–1)


@dataclass(frozen=True)
class BottomCut:
    """The cut of a bottom: from the waistband down to the hem.

    ``legs`` True: the body's hips and legs cropped, two leg tubes joined at the crotch, each
    hem where the leg coordinate is ``hem``; False: one open tube hanging from the hips round
    both legs (a skirt), its hem at the height of leg coordinate ``hem`` and its radius growing
    ``flare`` m per m below the hips (A-line)."""

    waist: float  # waistband height, crotch → shoulder fraction
    hem: float  # leg coordinate of the hem (0 hip joint, 1 knee, 2 ankle)
    legs: bool = True
    flare: float = 0.0


@dataclass(frozen=True)
class BottomSignature:
    """How import recognises a bottom: the number of tubes below the waist (2 leg tubes, or 1
    round both legs) and the range [low, high) of the hem's leg coordinate."""

    tubes: int
    hem: tuple[float, float]


@dataclass(frozen=True)
class GarmentKind:
    """One garment kind; see the module docstring."""

    name: str
    region: str  # "upper" | "lower"
    layer_hint: str  # inner | middle | outer
    looseness: float  # m off the skin at rest; increasing in the usual layer order
    cloth: Material
    cut: TopCut | BottomCut | None = None  # None: not made procedurally (import only)
    signature: BottomSignature | None = None  # bottoms: how import detects them (tops: the importer's top rules)

    def __post_init__(self):
        if self.region not in REGIONS:
            raise SplatwearError(f"kind {self.name!r}: region must be one of {REGIONS}")
        wanted = BottomCut if self.region == "lower" else TopCut
        if self.cut is not None and not isinstance(self.cut, wanted):
            raise SplatwearError(f"kind {self.name!r}: a {self.region} kind's cut must be a {wanted.__name__}")

    @property
    def held_by(self) -> str:
        """"waist" for a bottom (its waistband is attached), "shoulders" for a top."""
        return "waist" if self.region == "lower" else "shoulders"

    @property
    def procedural(self) -> bool:
        return self.cut is not None

    def material(self) -> dict:
        """The solver material as the asset stores it (``stretch_compliance``, ``bend_compliance``,
        ``mass_per_area``, ``friction``)."""
        return asdict(self.cloth)


KINDS: dict[str, GarmentKind] = {k.name: k for k in (
    GarmentKind("singlet", "upper", "inner", 0.004, Material(mass_per_area=0.10, bend_compliance=2e-5),
                TopCut(hem=0.17, sleeve=None, neck_back=-0.025, neck_front_drop=0.07, armhole_radius=0.13, drape=0.4)),
    GarmentKind("tee", "upper", "middle", 0.012, Material(),
                TopCut(hem=0.15, sleeve=0.55, neck_back=-0.010, neck_front_drop=0.045, drape=0.9)),
    GarmentKind("longsleeve", "upper", "middle", 0.020, Material(mass_per_area=0.20),
                TopCut(hem=0.13, sleeve=1.90, neck_back=-0.005, neck_front_drop=0.035, drape=0.9)),
    GarmentKind("vest", "upper", "outer", 0.030, Material(mass_per_area=0.45, bend_compliance=3e-6, friction=0.5),
                TopCut(hem=0.22, sleeve=None, neck_back=-0.015, neck_front_drop=0.06, armhole_radius=0.14, drape=1.0)),
    GarmentKind("hoodie", "upper", "outer", 0.032, Material(mass_per_area=0.30, bend_compliance=5e-6, friction=0.4),
                TopCut(hem=0.10, sleeve=1.93, neck_back=0.000, neck_front_drop=0.030, drape=1.0)),
    # import only (the generator makes no long garments): as a tee and as a hoodie
    GarmentKind("dress", "upper", "middle", 0.012, Material(bend_compliance=2e-5, mass_per_area=0.18)),
    GarmentKind("coat", "upper", "outer", 0.032, Material(bend_compliance=3e-6, mass_per_area=0.40, friction=0.45)),
    # bottoms: held at the waist
    GarmentKind("trousers", "lower", "middle", 0.010, Material(mass_per_area=0.35, bend_compliance=4e-6, friction=0.45),
                BottomCut(waist=0.33, hem=1.88), BottomSignature(tubes=2, hem=(1.3, float("inf")))),
    GarmentKind("shorts", "lower", "middle", 0.012, Material(mass_per_area=0.25, bend_compliance=6e-6, friction=0.4),
                BottomCut(waist=0.33, hem=0.5), BottomSignature(tubes=2, hem=(float("-inf"), 1.3))),
    GarmentKind("skirt", "lower", "middle", 0.012, Material(mass_per_area=0.20, bend_compliance=1e-5),
                BottomCut(waist=0.33, hem=1.0, legs=False, flare=0.35), BottomSignature(tubes=1, hem=(float("-inf"), float("inf")))),
)}  # fmt: skip


def garment_kind(name: str) -> GarmentKind:
    """The :class:`GarmentKind` called ``name``; :class:`SplatwearError` naming the known ones."""
    kind = KINDS.get(name)
    if kind is None:
        raise SplatwearError(f"unknown garment kind {name!r} (known: {', '.join(KINDS)})")
    return kind


def kind_names(region: str | None = None, procedural: bool | None = None) -> tuple[str, ...]:
    """The kinds' names in table order, optionally only of one ``region`` or only those the
    generator makes (``procedural`` True) or not."""
    return tuple(k.name for k in KINDS.values() if (region is None or k.region == region) and (procedural is None or k.procedural == procedural))


def held_by(name: str) -> str:
    """How a garment of kind ``name`` is held ("shoulders" for an unknown or legacy kind)."""
    kind = KINDS.get(name)
    return kind.held_by if kind is not None else "shoulders"
