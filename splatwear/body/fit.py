"""A body from a person's measurements: anny's phenotype fitted by least squares (docs/body.md).

The six phenotype values of :class:`~splatwear.config.BodyConfig` (gender, age, muscle, weight,
height, proportions; age limited to adults by ``BodyFitConfig.age_range``) are found by
bounded least squares (scipy's trust-region reflective method) on the residuals
``(measured − requested) / scale`` of every requested measurement, with a weak pull of each
value towards 0.5. The measurements are :mod:`splatwear.body.measure`'s tape definitions on the
rest pose, evaluated on anny's forward pass for a batch of phenotypes (the Jacobian is a
forward difference of ``BodyFitConfig.step``). An unknown gender is fitted a few iterations from
a female and from a male start, and the lower cost goes on. The fitted body is then built as a
:class:`~splatwear.body.Body` and measured again, independently of the optimiser.

A measurements file is TOML::

    [measurements]
    height_cm = 178
    chest_cm = 98       # bust for women: the fullest level
    waist_cm = 84
    hips_cm = 98
    inseam_cm = 81      # optional: crotch to floor
    arm_cm = 60         # optional: shoulder point to wrist, over the elbow
    weight_kg = 75      # optional
    gender = "male"     # optional: "female", "male" or anny's 0 (male) … 1 (female)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.config import BodyConfig, BodyFitConfig
from splatwear.errors import InputError, SplatwearError

__all__ = [
    "BodyFit",
    "fit_body",
    "fit_body_cached",
    "fit_body_file",
    "load_body_file",
    "read_measurements",
    "check_measurements",
    "resolve_body_config",
    "REACH",
    "REQUIRED",
    "OPTIONAL",
]

PHENOTYPE = ("gender", "age", "muscle", "weight", "height", "proportions")
LOCAL = ("bust_change", "waist_change", "hips_change")  # anny local changes, [-1, 1]
SHAPE = PHENOTYPE + LOCAL  # the fitted BodyConfig fields, in this order
REQUIRED = ("height_cm", "chest_cm", "waist_cm", "hips_cm")
OPTIONAL = ("inseam_cm", "arm_cm", "weight_kg")
GENDERS = {"male": 0.0, "man": 0.0, "m": 0.0, "female": 1.0, "woman": 1.0, "f": 1.0}  # anny: 0 male … 1 female
FIT_VERSION = 2  # bump when the measurement definitions or the fit change (cache key)

# What anny's adult bodies reach: per measurement the min and max over the 2⁶ corners of the
# phenotype box (age in BodyFitConfig.age_range, local changes 0), rounded inwards
# (tests/body/test_body_fit.py::test_reach_lies_inside_anny_corners checks it). A request
# outside is refused; inside, a combination may still be out of reach (the fit reports misses).
REACH: dict[str, tuple[float, float]] = {
    "height_cm": (105.0, 244.0),
    "chest_cm": (57.0, 156.0),
    "waist_cm": (39.0, 157.0),
    "hips_cm": (50.0, 163.0),
    "inseam_cm": (36.0, 129.0),
    "arm_cm": (35.0, 80.0),
    "weight_kg": (12.0, 239.0),
}


@dataclass
class BodyFit:
    """A fitted body: ``config`` (the phenotype in a BodyConfig), the ``requested`` and
    ``fitted`` measurements (cm, kg; fitted ones measured on the built Body, all seven),
    ``seconds`` the fit took and ``cost`` (the optimiser's final ½‖r‖²)."""

    config: BodyConfig
    requested: dict[str, float]
    fitted: dict[str, float]
    seconds: float
    cost: float = 0.0
    gender: float | None = field(default=None)  # the requested gender, when one was given

    @property
    def phenotype(self) -> dict[str, float]:
        """The fitted shape: the six phenotype values and the three local changes."""
        return {name: float(getattr(self.config, name)) for name in SHAPE}

    def errors(self) -> dict[str, float]:
        """fitted − requested per requested measurement (cm, kg)."""
        return {name: self.fitted[name] - value for name, value in self.requested.items()}

    def misses(self, settings: BodyFitConfig | None = None) -> list[str]:
        """Requested girths / height outside the tolerances, as 'chest_cm +2.1 cm' strings."""
        settings = settings or BodyFitConfig()
        out = []
        for name, error in self.errors().items():
            limit = settings.height_tolerance_cm if name == "height_cm" else settings.girth_tolerance_cm
            if name in REQUIRED and abs(error) > limit:
                out.append(f"{name} {error:+.1f} cm")
        return out

    def to_json(self) -> dict:
        """``{requested, fitted, phenotype, seconds, cost}`` (what ``splatwear body fit --json`` writes)."""
        fitted = {name: round(value, 2) for name, value in self.fitted.items()}
        requested = dict(self.requested)
        if self.gender is not None:
            requested["gender"] = self.gender
        return dict(requested=requested, fitted=fitted, phenotype=self.phenotype, seconds=round(self.seconds, 2), cost=self.cost)

    @classmethod
    def from_json(cls, data: dict, base: BodyConfig) -> "BodyFit":
        requested = {k: float(v) for k, v in data["requested"].items() if k != "gender"}
        config = dataclasses.replace(base, measurements="", **{k: float(v) for k, v in data["phenotype"].items()})
        return cls(config, requested, dict(data["fitted"]), float(data["seconds"]), float(data.get("cost", 0.0)),
                   data["requested"].get("gender"))


# -- reading and checking ---------------------------------------------------------------------


def check_measurements(values: dict, source: str = "measurements") -> tuple[dict[str, float], float | None]:
    """Validated ``(measurements, gender)`` from a ``{name: value}`` table: the four required
    ones present, every value a number inside :data:`REACH`, gender 'female'/'male'/0…1.

    Raises:
        SplatwearError: naming the field and the range anny reaches.
    """
    known = set(REQUIRED) | set(OPTIONAL) | {"gender"}
    unknown = sorted(set(values) - known)
    if unknown:
        raise SplatwearError(f"{source}: unknown measurement(s) {', '.join(unknown)} (known: {', '.join(REQUIRED + OPTIONAL)}, gender)")
    missing = [name for name in REQUIRED if name not in values]
    if missing:
        raise SplatwearError(f"{source}: missing {', '.join(missing)} (required: {', '.join(REQUIRED)})")
    out = {}
    for name in REQUIRED + OPTIONAL:
        if name not in values:
            continue
        value = values[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise SplatwearError(f"{source}: {name} must be a number, got {value!r}")
        low, high = REACH[name]
        if not low <= value <= high:
            unit = "kg" if name.endswith("_kg") else "cm"
            raise SplatwearError(f"{source}: {name} = {value:g} is outside what anny's adult bodies reach ({low:g}–{high:g} {unit})")
        out[name] = float(value)
    gender = values.get("gender")
    if gender is not None:
        if isinstance(gender, str) and gender.strip().lower() in GENDERS:
            gender = GENDERS[gender.strip().lower()]
        elif isinstance(gender, bool) or not isinstance(gender, (int, float)) or not 0.0 <= gender <= 1.0:
            raise SplatwearError(f"{source}: gender must be 'female', 'male' or a number in [0, 1] (anny: 0 male … 1 female), got {gender!r}")
        gender = float(gender)
    return out, gender


def read_measurements(path: str | Path) -> tuple[dict[str, float], float | None]:
    """``(measurements, gender)`` from a TOML file's ``[measurements]`` table (InputError naming the file)."""
    import tomllib

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "measurements file does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"cannot parse TOML: {exc}") from None
    table = data.get("measurements")
    if not isinstance(table, dict):
        raise InputError(path, "no [measurements] table (height_cm, chest_cm, waist_cm, hips_cm, …)")
    try:
        return check_measurements(table, source="[measurements]")
    except SplatwearError as exc:
        raise InputError(path, str(exc)) from None


# -- the fit ----------------------------------------------------------------------------------


class _Shaper:
    """Rest-pose vertices and joints (our world) of a batch of phenotypes, and their measurements."""

    def __init__(self):
        import torch

        from splatwear.body.anny_model import load_anny_model
        from splatwear.body.body import ANNY_TO_WORLD, Body
        from splatwear.body.measure import BodyGeometry

        self.model = load_anny_model()
        self.geometry = BodyGeometry.of(Body())
        self.C = ANNY_TO_WORLD
        self.torch = torch

    def measure(self, x: np.ndarray) -> list[dict[str, float]]:
        """x (N,9) shapes in SHAPE order (phenotype, local changes) → N measurement dicts."""
        from splatwear.body.anny_model import LOCAL_CHANGES

        torch = self.torch
        x = np.atleast_2d(x)
        dtype = self.model.dtype
        column = {name: torch.tensor(x[:, i], dtype=dtype) for i, name in enumerate(SHAPE)}
        phenotype = {name: column[name] for name in PHENOTYPE}
        local = {LOCAL_CHANGES[name]: column[name] for name in LOCAL}
        bones = len(self.model.bone_labels)
        with torch.no_grad():
            out = self.model(
                pose_parameters=torch.eye(4, dtype=dtype).expand(len(x), bones, 4, 4),
                phenotype_kwargs=phenotype,
                local_changes_kwargs=local,
            )
        vertices = out["vertices"].numpy() @ self.C.T
        joints = out["bone_poses"][..., :3, 3].numpy() @ self.C.T
        floor = -vertices[:, :, 1].min(axis=1)
        vertices[:, :, 1] += floor[:, None]
        joints[:, :, 1] += floor[:, None]
        return [self.geometry.measure(v, j) for v, j in zip(vertices, joints)]


_SHAPER: _Shaper | None = None


class _Converged(Exception):
    """Raised inside the optimiser when every request is inside its stop band."""

    def __init__(self, z: np.ndarray, cost: float):
        super().__init__("converged")
        self.z, self.cost = z.copy(), cost


def _shaper() -> _Shaper:
    global _SHAPER
    if _SHAPER is None:
        _SHAPER = _Shaper()
    return _SHAPER


def _scales(settings: BodyFitConfig) -> dict[str, float]:
    return dict(
        height_cm=settings.height_scale_cm,
        chest_cm=settings.girth_scale_cm,
        waist_cm=settings.girth_scale_cm,
        hips_cm=settings.girth_scale_cm,
        inseam_cm=settings.length_scale_cm,
        arm_cm=settings.length_scale_cm,
        weight_kg=settings.weight_scale_kg,
    )


def fit_body(
    measurements: dict,
    base: BodyConfig | None = None,
    settings: BodyFitConfig | None = None,
    progress=None,
) -> BodyFit:
    """Fit anny's phenotype to ``measurements`` (``{name: cm}``, names in REQUIRED + OPTIONAL,
    plus an optional ``gender``: 'female', 'male' or 0…1).

    Args:
        base: the BodyConfig whose phenotype is replaced (always_visible etc. kept).
        settings: BodyFitConfig (tolerances, scales, iterations).
        progress: optional callable(evaluations) called after each batch of evaluations.
    Returns:
        BodyFit with the fitted measurements measured on the built :class:`Body`.
    Raises:
        SplatwearError: missing or implausible measurements.
    """
    from scipy.optimize import least_squares

    from splatwear.body.body import Body
    from splatwear.body.measure import measure_body

    settings = settings or BodyFitConfig()
    base = base or BodyConfig()
    requested, gender = check_measurements(dict(measurements))
    start_time = time.perf_counter()
    shaper = _shaper()
    names = list(requested)
    target = np.array([requested[n] for n in names])
    scale = np.array([_scales(settings)[n] for n in names])
    fixed = {"gender"} if gender is not None else set()
    if not settings.local_changes:
        fixed |= set(LOCAL)
    free = [i for i, name in enumerate(SHAPE) if name not in fixed]
    low = np.array([settings.age_range[0] if SHAPE[i] == "age" else -1.0 if SHAPE[i] in LOCAL else 0.0 for i in free])
    high = np.array([settings.age_range[1] if SHAPE[i] == "age" else 1.0 for i in free])
    neutral = np.array([0.0 if SHAPE[i] in LOCAL else 0.5 for i in free])
    prior = np.sqrt([settings.local_prior_weight if SHAPE[i] in LOCAL else settings.prior_weight for i in free])

    def full(z: np.ndarray, g: float) -> np.ndarray:
        x = np.zeros(len(SHAPE))  # local changes not fitted stay 0
        x[SHAPE.index("gender")] = g
        x[free] = z
        return x

    def residuals_of(rows: list[dict], zs: np.ndarray) -> np.ndarray:
        measured = np.array([[row[n] for n in names] for row in rows])
        return np.concatenate([(measured - target) / scale, prior * (zs - neutral)], axis=1)

    # Stop as soon as every request is well inside its tolerance (the optimiser would go on
    # polishing the weak prior terms); with optional requests (inseam, arm, weight) that may
    # not all be reachable, run to convergence instead.
    limits = np.array([settings.height_tolerance_cm if n == "height_cm" else settings.girth_tolerance_cm for n in names])
    early = all(n in REQUIRED for n in names)

    def run(z0: np.ndarray, g: float, budget: int) -> tuple[np.ndarray, float]:
        cache = {}

        def evaluate(zs: np.ndarray) -> np.ndarray:
            rows = shaper.measure(np.stack([full(z, g) for z in zs]))
            if progress is not None:
                progress(len(zs))
            return residuals_of(rows, zs)

        def fun(z):
            key = z.tobytes()
            if key not in cache:
                cache[key] = evaluate(z[None])[0]
            return cache[key]

        def jac(z):  # called once per accepted iterate: the place to stop early
            r0 = fun(z)
            if early and np.all(np.abs(r0[: len(names)] * scale) <= settings.stop_fraction * limits):
                raise _Converged(z, 0.5 * float(r0 @ r0))
            steps = np.where(z + settings.step <= high, settings.step, -settings.step)
            r = evaluate(z[None] + np.diag(steps))
            return ((r - r0[None]) / steps[:, None]).T

        try:
            result = least_squares(fun, z0, jac=jac, bounds=(low, high), max_nfev=budget, x_scale=1.0,
                                   ftol=settings.ftol, xtol=settings.ftol)
        except _Converged as done:
            return done.z, done.cost
        return result.x, float(result.cost)

    z0 = np.clip(neutral.copy(), low, high)
    if gender is None:
        # the gender is free: a few iterations from a female and from a male start, then the better on
        starts = []
        for g0 in (0.15, 0.85):
            z = z0.copy()
            z[free.index(0)] = g0
            starts.append(run(z, 0.0, settings.start_iterations))
        z, cost = min(starts, key=lambda item: item[1])
        z, cost = run(z, 0.0, settings.max_iterations)
        x = full(z, 0.0)
    else:
        z, cost = run(z0, gender, settings.max_iterations)
        x = full(z, gender)
    config = dataclasses.replace(base, measurements="", **{name: float(v) for name, v in zip(SHAPE, x)})
    fitted = measure_body(Body(config))
    return BodyFit(config, requested, fitted, time.perf_counter() - start_time, cost, gender)


# -- files, the cache and the CLI's --body ----------------------------------------------------


def _cache_path(requested: dict[str, float], gender: float | None, settings: BodyFitConfig) -> Path:
    from splatwear.paths import cache_dir

    blob = json.dumps(
        {"m": requested, "g": gender, "s": dataclasses.asdict(settings), "v": FIT_VERSION}, sort_keys=True, default=str
    )
    folder = cache_dir() / "bodies"
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"fit-{hashlib.sha256(blob.encode()).hexdigest()[:16]}.json"


def fit_body_cached(values: dict, base: BodyConfig | None = None, settings: BodyFitConfig | None = None,
                    progress=None) -> BodyFit:
    """:func:`fit_body` cached under ``$SPLATWEAR_CACHE/bodies``, keyed by the measurements and
    the fit settings (a cached fit returns at once, its ``seconds`` those of the original fit)."""
    from splatwear.outputs import atomic_file

    settings = settings or BodyFitConfig()
    base = base or BodyConfig()
    requested, gender = check_measurements(dict(values))
    cached = _cache_path(requested, gender, settings)
    if settings.cache and cached.is_file():
        try:
            return BodyFit.from_json(json.loads(cached.read_text()), base)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            pass  # a damaged cache entry is refitted and replaced
    fit = fit_body(values, base, settings, progress)
    if settings.cache:
        with atomic_file(cached) as tmp:
            Path(tmp).write_text(json.dumps(fit.to_json(), indent=1))
    return fit


def fit_body_file(path: str | Path, base: BodyConfig | None = None, settings: BodyFitConfig | None = None,
                  progress=None) -> BodyFit:
    """:func:`fit_body_cached` on a measurements TOML."""
    requested, gender = read_measurements(path)
    values = dict(requested)
    if gender is not None:
        values["gender"] = gender
    return fit_body_cached(values, base, settings, progress)


def load_body_file(path: str | Path, base: BodyConfig | None = None, settings: BodyFitConfig | None = None) -> BodyConfig:
    """The fitted BodyConfig of a measurements TOML (cached; see :func:`fit_body_file`)."""
    return fit_body_file(path, base, settings).config


def resolve_body_config(config, body_file: str | None = None) -> BodyConfig:
    """``config.body`` with ``--body FILE`` (or ``[body] measurements``) fitted in: the phenotype
    replaced by the fit, ``measurements`` cleared; unchanged when neither is given.

    Args: config: a :class:`~splatwear.config.Config`; body_file: the CLI's ``--body`` (wins).
    """
    path = body_file or config.body.measurements
    if not path:
        return config.body
    from splatwear.progress import progress_bar

    with progress_bar(None, "fitting the body to the measurements (evaluations)") as bar:
        fit = fit_body_file(path, config.body, config.body_fit, progress=bar.update)
    misses = fit.misses(config.body_fit)
    if misses:
        import warnings

        warnings.warn(f"{path}: anny's body does not reach {', '.join(misses)} (fitted as closely as it goes; splatwear body fit shows all)")
    return fit.config
