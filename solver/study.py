"""The study file, ``"format": "mountopt.study/1"``: what to vary, what scatters, what to minimise.

:func:`load_study` validates a decoded study (with its system inline or named by file) and
returns a :class:`Study` that knows the parameter columns of every design variable and
uncertain parameter. Every problem is reported as one ``"path: reason"`` line.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from models.checks import physical_errors
from models.layout import ParameterLayout
from models.system import SystemFileError, SystemSpec, format_validation_errors, parse_system

FORMAT = "mountopt.study/1"
EXAMPLES_DIR = Path(__file__).resolve().parent.parent / "examples"

# Hostile sizes: one generation of population × samples systems, each with W+1 frequencies
# of 12 complex coordinates, is what the physics holds in memory if evaluated in one go.
MAX_POPULATION = 100_000
MAX_GENERATIONS = 100_000
MAX_SAMPLES = 100_000
MAX_SWEEP_POINTS = 2_000
MAX_SYSTEMS_PER_GENERATION = 5_000_000
MAX_GENERATION_BYTES = 8 * 1024**3
MAX_PRESCREEN_CANDIDATES = 200_000  # offspring mated and ranked per generation with algorithm.prescreen
# algorithm.surrogate_generations: quadratic features grow as n_var², the inner NSGA-II's sort as population²
MAX_SURROGATE_VARIABLES = 60
MAX_SURROGATE_POPULATION = 5_000

METRICS = ("tra_index", "chassis_ke_rms", "point_accel_db", "bounce_hz", "max_mount_deflection", "max_rotation_deg")
Stat = Literal["mean", "std"]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class StudyFileError(ValueError):
    """A study that cannot run; ``errors`` has one ``"path: reason"`` line per problem."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("invalid study file:\n" + "\n".join("  " + e for e in self.errors))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class DesignVariable(_Model):
    path: str = Field(min_length=1, max_length=300)
    lower: Finite
    upper: Finite


class UncertainParameter(_Model):
    match: str = Field(min_length=1, max_length=300)
    std: Annotated[Finite, Field(ge=0)] | None = None
    relative_std: Annotated[Finite, Field(ge=0, le=1)] | None = None

    @model_validator(mode="after")
    def _one_spread(self) -> "UncertainParameter":
        if (self.std is None) == (self.relative_std is None):
            raise ValueError("give exactly one of std (absolute) or relative_std")
        return self


class PointMass(_Model):
    body: Literal["powertrain", "chassis"]
    cube_side: Annotated[Finite, Field(ge=0, le=100)]
    relative_mass_std: Annotated[Finite, Field(ge=0, le=10)]


class Uncertainty(_Model):
    samples: Annotated[int, Field(ge=2, le=MAX_SAMPLES)] = 20
    sampling: Literal["mc", "lhs", "sobol"] = "lhs"
    parameters: Annotated[list[UncertainParameter], Field(max_length=1000)] = []
    point_masses: Annotated[list[PointMass], Field(max_length=2)] = []


class Metric(_Model):
    metric: Literal[METRICS]  # type: ignore[valid-type]
    point: str | None = None
    direction: Literal["x", "y", "z"] | None = None

    @model_validator(mode="after")
    def _point_metric(self) -> "Metric":
        needs = self.metric == "point_accel_db"
        if needs and (self.point is None or self.direction is None):
            raise ValueError("point_accel_db needs 'point' and 'direction'")
        if not needs and (self.point is not None or self.direction is not None):
            raise ValueError(f"{self.metric} takes no 'point' or 'direction'")
        return self

    @property
    def label(self) -> str:
        return f"{self.metric}[{self.point}.{self.direction}]" if self.point else self.metric


class Objective(Metric):
    stats: Annotated[list[Stat], Field(min_length=1, max_length=2)] = ["mean", "std"]


class Constraint(Metric):
    stat: Stat = "mean"
    min: Finite | None = None
    max: Finite | None = None

    @model_validator(mode="after")
    def _bounds(self) -> "Constraint":
        if self.min is None and self.max is None:
            raise ValueError("give min, max or both")
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"min ({self.min:g}) must be < max ({self.max:g})")
        return self


class Settings(_Model):
    tra_frequency_hz: Annotated[Finite, Field(gt=0, le=1000)] = 10.5
    sweep_rpm: tuple[Annotated[Finite, Field(gt=0, le=100_000)], Annotated[Finite, Field(gt=0, le=100_000)],
                     Annotated[int, Field(ge=2, le=MAX_SWEEP_POINTS)]] = (600.0, 1200.0, 61)
    order: Literal[2] = 2
    reevaluation_samples: Annotated[int, Field(ge=2, le=MAX_SAMPLES)] = 200


class Algorithm(_Model):
    name: Literal["nsga2", "nsga3", "agemoea", "smsemoa"] = "nsga2"
    population: Annotated[int, Field(ge=4, le=MAX_POPULATION)] = 100
    generations: Annotated[int, Field(ge=1, le=MAX_GENERATIONS)] = 10
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 1
    # > 1: mate this many times the offspring and evaluate the best by a surrogate (solver/prescreen.py)
    prescreen: Annotated[int, Field(ge=1, le=50)] = 1
    # > 0: offspring from this many generations of NSGA-II on quadratic surrogates (solver/surrogate.py)
    surrogate_generations: Annotated[int, Field(ge=0, le=200)] = 0

    @property
    def label(self) -> str:
        """The algorithm in words, as the viewer shows it."""
        if self.surrogate_generations:
            plural = "s" if self.surrogate_generations > 1 else ""
            return f"{self.name} with quadratic surrogates ({self.surrogate_generations} inner generation{plural})"
        if self.prescreen > 1:
            return f"{self.name} with {self.prescreen}-fold k-NN pre-screening"
        return self.name

    @model_validator(mode="after")
    def _surrogates_with_nsga2(self) -> "Algorithm":
        if self.prescreen > 1 and self.name != "nsga2":
            raise ValueError(f"prescreen {self.prescreen} needs name 'nsga2' (got {self.name!r})")
        if self.surrogate_generations and self.name != "nsga2":
            raise ValueError(f"surrogate_generations {self.surrogate_generations} needs name 'nsga2' (got {self.name!r})")
        if self.surrogate_generations and self.prescreen > 1:
            raise ValueError("give either prescreen or surrogate_generations, not both")
        return self


class StudySpec(_Model):
    format: Literal["mountopt.study/1"]
    name: Annotated[str, Field(min_length=1, max_length=200)]
    notes: str | None = None
    system: str | dict[str, Any]
    design_variables: Annotated[list[DesignVariable], Field(min_length=1, max_length=1000)]
    uncertainty: Uncertainty = Uncertainty()
    objectives: Annotated[list[Objective], Field(min_length=1, max_length=32)]
    constraints: Annotated[list[Constraint], Field(max_length=64)] = []
    settings: Settings = Settings()
    algorithm: Algorithm = Algorithm()


@dataclass
class Study:
    """A validated study with its system and parameter layout.

    variable_columns : (n_var,) parameter columns of the design variables
    lower, upper : (n_var,) bounds
    uncertain_columns : (n_unc,) columns with scatter; uncertain_std and uncertain_relative
        (n_unc,) give the absolute std, or 0 and a relative std
    """

    spec: StudySpec
    system: SystemSpec
    layout: ParameterLayout
    variable_columns: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    uncertain_columns: np.ndarray
    uncertain_std: np.ndarray
    uncertain_relative: np.ndarray
    objective_names: list[str] = field(default_factory=list)
    constraint_names: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def population(self) -> int:
        return self.spec.algorithm.population

    @property
    def generations(self) -> int:
        return self.spec.algorithm.generations

    @property
    def samples(self) -> int:
        return self.spec.uncertainty.samples

    @property
    def variable_paths(self) -> list[str]:
        return [v.path for v in self.spec.design_variables]

    @property
    def nominal_x(self) -> np.ndarray:
        return self.layout.nominal[self.variable_columns]

    def to_json(self) -> dict[str, Any]:
        """The study with its system inlined: a self-contained, re-loadable document."""
        data = self.spec.model_dump(mode="json", exclude_none=True)
        data["system"] = self.system.model_dump(mode="json", exclude_none=True)
        return data


def _pydantic_errors(exc: ValidationError, prefix: str = "") -> list[str]:
    return [prefix + line for line in format_validation_errors(exc)]


def _resolve_system(spec: StudySpec, base_dir: Path | None) -> SystemSpec:
    if isinstance(spec.system, dict):
        try:
            return parse_system(spec.system)
        except SystemFileError as exc:
            raise StudyFileError([f"system.{e}" for e in exc.errors]) from None
    name = spec.system
    if "/" in name.replace("\\", "/").lstrip("./") and base_dir is None:
        raise StudyFileError([f"system: {name!r} must be a shipped example name or an inline system"])
    candidates = [base_dir / name] if base_dir is not None else []
    candidates.append(EXAMPLES_DIR / Path(name).name)
    for path in candidates:
        if path.is_file():
            try:
                return parse_system(json.loads(path.read_text(encoding="utf-8")))
            except SystemFileError as exc:
                raise StudyFileError([f"system ({path.name}): {e}" for e in exc.errors]) from None
            except (OSError, ValueError) as exc:
                raise StudyFileError([f"system: could not read {path.name}: {exc}"]) from None
    shipped = sorted(p.name for p in EXAMPLES_DIR.glob("*.json"))
    raise StudyFileError([f"system: no system file {name!r} (shipped examples: {', '.join(shipped)})"])


def _columns_and_bounds(spec: StudySpec, layout: ParameterLayout, errors: list[str]):
    cols, lower, upper = [], [], []
    seen: dict[int, int] = {}
    for i, var in enumerate(spec.design_variables):
        where = f"design_variables[{i}].path"
        if var.path not in layout._index:
            errors.append(f"{where}: unknown path {var.path!r}; valid paths near it: {', '.join(layout.near(var.path))}")
            continue
        col = layout.index(var.path)
        if col in seen:
            errors.append(f"{where}: {var.path!r} is already design_variables[{seen[col]}]")
            continue
        seen[col] = i
        nominal = layout.nominal[col]
        if not var.lower < var.upper:
            errors.append(f"design_variables[{i}]: lower ({var.lower:g}) must be < upper ({var.upper:g})")
        elif not var.lower <= nominal <= var.upper:
            errors.append(f"design_variables[{i}]: the system's value {nominal:g} of {var.path} is outside "
                          f"[{var.lower:g}, {var.upper:g}]")
        cols.append(col)
        lower.append(var.lower)
        upper.append(var.upper)
    return np.array(cols, dtype=int), np.array(lower), np.array(upper)


def _uncertain(spec: StudySpec, layout: ParameterLayout, errors: list[str]):
    std: dict[int, tuple[float, float]] = {}
    for i, par in enumerate(spec.uncertainty.parameters):
        matched = layout.match(par.match)
        if not matched:
            errors.append(f"uncertainty.parameters[{i}].match: {par.match!r} matches no parameter; "
                          f"valid paths near it: {', '.join(layout.near(par.match))}")
        for col in matched:  # a later entry overrides an earlier one for the same column
            std[col] = (par.std or 0.0, par.relative_std or 0.0)
    cols = np.array(sorted(std), dtype=int)
    return cols, np.array([std[c][0] for c in cols]), np.array([std[c][1] for c in cols])


def _metric_errors(spec: StudySpec, system: SystemSpec) -> list[str]:
    points = {p.name for p in system.points}
    errors = []
    for kind, items in (("objectives", spec.objectives), ("constraints", spec.constraints)):
        for i, item in enumerate(items):
            if item.point is not None and item.point not in points:
                errors.append(f"{kind}[{i}].point: no point {item.point!r} in the system (points: {', '.join(sorted(points)) or 'none'})")
    labels = [f"{o.label}.{s}" for o in spec.objectives for s in o.stats]
    if len(set(labels)) != len(labels):
        errors.append("objectives: the same metric statistic is listed twice")
    return errors


def _size_errors(spec: StudySpec) -> list[str]:
    pop, samples = spec.algorithm.population, spec.uncertainty.samples
    freqs = spec.settings.sweep_rpm[2] + 1
    systems = pop * max(samples, spec.settings.reevaluation_samples)
    need = systems * freqs * 12 * 16
    errors = []
    if systems > MAX_SYSTEMS_PER_GENERATION:
        errors.append(f"algorithm.population: population × samples = {systems:,} systems per generation "
                      f"exceeds the limit of {MAX_SYSTEMS_PER_GENERATION:,}")
    elif need > MAX_GENERATION_BYTES:
        errors.append(f"settings.sweep_rpm: population × samples × sweep needs {need / 1024**3:.1f} GiB of "
                      f"response phasors per generation; the limit is {MAX_GENERATION_BYTES / 1024**3:.0f} GiB")
    candidates = pop * spec.algorithm.prescreen
    if spec.algorithm.prescreen > 1 and candidates > MAX_PRESCREEN_CANDIDATES:
        errors.append(f"algorithm.prescreen: population × prescreen = {candidates:,} candidate offspring per "
                      f"generation exceeds the limit of {MAX_PRESCREEN_CANDIDATES:,}")
    if spec.algorithm.surrogate_generations:
        n_var = len(spec.design_variables)
        if n_var > MAX_SURROGATE_VARIABLES:
            errors.append(f"algorithm.surrogate_generations: {n_var} design variables exceed the quadratic "
                          f"surrogate's limit of {MAX_SURROGATE_VARIABLES}")
        if pop > MAX_SURROGATE_POPULATION:
            errors.append(f"algorithm.surrogate_generations: population {pop:,} exceeds the surrogate-assisted "
                          f"search's limit of {MAX_SURROGATE_POPULATION:,}")
    lo, hi, _ = spec.settings.sweep_rpm
    if not lo < hi:
        errors.append(f"settings.sweep_rpm: first speed ({lo:g}) must be below the last ({hi:g})")
    return errors


def load_study(data: Any, *, base_dir: Path | None = None) -> Study:
    """Validate a decoded study file; raises StudyFileError with every problem found."""
    if not isinstance(data, dict):
        raise StudyFileError([f"(top level): must be a JSON object (got {type(data).__name__})"])
    try:
        spec = StudySpec.model_validate(data)
    except ValidationError as exc:
        raise StudyFileError(_pydantic_errors(exc)) from None
    system = _resolve_system(spec, base_dir)
    errors = [f"system.{e}" for e in physical_errors(system)]
    layout = ParameterLayout.from_spec(system)
    cols, lower, upper = _columns_and_bounds(spec, layout, errors)
    u_cols, u_std, u_rel = _uncertain(spec, layout, errors)
    errors += _metric_errors(spec, system) + _size_errors(spec)
    if errors:
        raise StudyFileError(errors)
    objective_names = [f"{o.label}.{s}" for o in spec.objectives for s in o.stats]
    constraint_names = []
    for c in spec.constraints:
        if c.min is not None:
            constraint_names.append(f"{c.label}.{c.stat}>={c.min:g}")
        if c.max is not None:
            constraint_names.append(f"{c.label}.{c.stat}<={c.max:g}")
    return Study(spec, system, layout, cols, lower, upper, u_cols, u_std, u_rel, objective_names, constraint_names)


def load_study_file(path: str | Path) -> Study:
    """Read and validate a study file; a relative system name is resolved beside it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyFileError([f"could not read ({exc.strerror or exc})"]) from None
    except json.JSONDecodeError as exc:
        raise StudyFileError([f"line {exc.lineno} column {exc.colno}: invalid JSON: {exc.msg}"]) from None
    return load_study(data, base_dir=path.parent)
