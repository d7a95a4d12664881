"""The study file, ``"format": "mountopt.study/1"``: what to vary, what scatters, what to minimise.

:func:`load_study` validates a decoded study (with its system inline or named by file) and
returns a :class:`Study` that knows the parameter columns of every design variable and
uncertain parameter. Every problem is reported as one ``"path: reason"`` line.
"""

from __future__ import annotations

import copy
import itertools
import re
from types import SimpleNamespace
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    model_validator,
)

from models.checks import physical_errors
from models.layout import ParameterLayout
from models.spec_errors import format_validation_errors, other_format_error, read_json_file
from models.spec_fields import Integer, MAX_COORDINATE_M, MAX_ENGINE_RPM, Num, case, schema_rules
from models.system import SystemFileError, SystemReference, SystemSpec, parse_system
from models.text import Name, Text, document_text_errors

from .system_document import set_path
from .system_reference import resolve_system_name

FORMAT = "mountopt.study/1"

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
# The default search of a study that names none: NSGA-II with this many surrogate generations
# (docs/benchmarks.md, "Front quality"); a stored study that names none ran plain NSGA-II
DEFAULT_SURROGATE_GENERATIONS = 40
# The inner search's population, in populations, where algorithm.surrogate_population is left
# out (a stored study without it ran solver.surrogate.INNER_POPULATION_FACTOR, 2)
DEFAULT_SURROGATE_POPULATION = 3
MAX_SURROGATE_POPULATION_FACTOR = 4
# The surfaces' ridge, λ/n of their least-squares fits, where algorithm.surrogate_ridge is left
# out (docs/benchmarks.md, "The surfaces' ridge"); a stored study without it ran
# solver.surrogate.RIDGE, 1e-4. Above about 1 the surfaces flatten out (measured there).
DEFAULT_SURROGATE_RIDGE = 0.03
MAX_SURROGATE_RIDGE = 10

METRICS = ("tra_index", "chassis_ke_rms", "point_accel_db", "bounce_hz", "max_mount_deflection", "max_rotation_deg")
#: The metrics that cannot be negative (a norm, an energy, a frequency, a largest magnitude);
#: point_accel_db, in dB, can.
NON_NEGATIVE_METRICS = frozenset(METRICS) - {"point_accel_db"}
Stat = Literal["mean", "std"]
STAT_LABELS = {"mean": "MEAN", "std": "STDV"}  # the paper's names


class StudyFileError(ValueError):
    """A study that cannot run; ``errors`` has one ``"path: reason"`` line per problem."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("invalid study file:\n" + "\n".join("  " + e for e in self.errors))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class DesignVariable(_Model):
    """A system parameter the optimiser varies between two bounds (docs/study-file.md)."""

    path: str = Field(
        min_length=1,
        max_length=300,
        description="A scalar parameter of the system, e.g. 'mounts.LHM.k0[2]' (list items by name, "
        "vector components by index). Its unit is the system field's.",
    )
    lower: Num = Field(
        description="Lower bound, in the unit of the parameter; below upper and at most the system's own value."
    )
    upper: Num = Field(
        description="Upper bound, in the unit of the parameter; above lower and at least the system's own value."
    )


def _one_spread(schema: dict) -> dict:
    """The schema's rule of UncertainParameter._one_spread."""
    return {
        "oneOf": [
            case(schema, given=["std"], absent=["relative_std"]),
            case(schema, given=["relative_std"], absent=["std"]),
        ]
    }


class UncertainParameter(_Model):
    """Normal scatter of every system parameter a glob matches; exactly one of std, relative_std."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_one_spread))

    match: str = Field(
        min_length=1,
        max_length=300,
        description="Glob over parameter paths: '*' one path segment, '**' any run of them, '?' one "
        "character; a trailing [i] may be left out (e.g. 'mounts.*.k0' matches every "
        "component of every mount's k0). A later entry overrides an earlier one.",
    )
    std: Annotated[Num, Field(ge=0)] | None = Field(
        None, description="Absolute standard deviation, in the unit of the matched parameters (m for positions)."
    )
    relative_std: Annotated[Num, Field(ge=0, le=1)] | None = Field(
        None,
        description="Standard deviation as a fraction of each matched parameter's value in the design (0.05 = 5 %).",
    )

    @model_validator(mode="after")
    def _one_spread(self) -> "UncertainParameter":
        if (self.std is None) == (self.relative_std is None):
            raise ValueError("give exactly one of std (absolute) or relative_std")
        return self


class PointMass(_Model):
    """An extra point mass on a body: δm ~ N(0, (relative_mass_std·m)²) uniform in a cube at the CG."""

    body: Literal["powertrain", "chassis"] = Field(description="The body that carries the extra point mass.")
    cube_side: Annotated[Num, Field(ge=0, le=100)] = Field(
        description="Side of the cube (m), centred on the body's nominal CG, in which the point mass is placed "
        "uniformly."
    )
    relative_mass_std: Annotated[Num, Field(ge=0, le=10)] = Field(
        description="Standard deviation of the point mass as a fraction of the body's mass m (the mass may be "
        "negative)."
    )


class Uncertainty(_Model):
    """The manufacturing scatter each design is evaluated under."""

    samples: Annotated[Integer, Field(ge=2, le=MAX_SAMPLES)] = Field(
        20, description="Perturbed copies of each design per generation (Monte Carlo samples)."
    )
    sampling: Literal["mc", "lhs", "sobol"] = Field(
        "lhs",
        description="How the standardised sample set is drawn: 'mc' plain pseudo-random, 'lhs' Latin "
        "hypercube, 'sobol' scrambled Sobol points.",
    )
    parameters: Annotated[list[UncertainParameter], Field(max_length=1000)] = Field(
        [], description="Normal scatter of system parameters, by glob."
    )
    point_masses: Annotated[list[PointMass], Field(max_length=2)] = Field(
        [], description="Extra point masses, at most one per body."
    )


def _point_only_for_point_accel(schema: dict) -> dict:
    """The schema's rule of Metric._point_metric."""
    others = [m for m in METRICS if m != "point_accel_db"]
    return {
        "anyOf": [
            case(schema, given=["point", "direction"], where={"metric": {"const": "point_accel_db"}}),
            case(schema, absent=["point", "direction"], where={"metric": {"enum": others}}),
        ]
    }


def _min_or_max(schema: dict) -> dict:
    """The schema's rule of Constraint._bounds (min < max aside: a rule across values)."""
    return {"anyOf": [case(schema, given=["min"]), case(schema, given=["max"])]}


def _max_in_range(schema: dict) -> dict:
    """The schema's rule of _unmeetable_constraints: a max of at least 0, unless the statistic
    can be negative (the MEAN of a metric outside NON_NEGATIVE_METRICS; stat left out is the
    mean)."""
    signed = [m for m in METRICS if m not in NON_NEGATIVE_METRICS]
    return {
        "anyOf": [
            {"properties": {"max": {"minimum": 0}}},
            {"properties": {"metric": {"enum": signed}, "stat": {"const": "mean"}}},
        ]
    }


class Metric(_Model):
    """A performance index of a design (docs/physics.md, 7)."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_point_only_for_point_accel))

    metric: Literal[METRICS] = Field(  # type: ignore[valid-type]
        description="tra_index (-), chassis_ke_rms (J), point_accel_db (dB re 1 m/s²), bounce_hz (Hz), "
        "max_mount_deflection (m), max_rotation_deg (°)."
    )
    point: str | None = Field(
        None, description="For point_accel_db only: the name of a response point of the system's points[]."
    )
    direction: Literal["x", "y", "z"] | None = Field(
        None, description="For point_accel_db only: the global axis of the acceleration."
    )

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
    """A metric whose statistics over the samples are minimised."""

    stats: Annotated[list[Stat], Field(min_length=1, max_length=2)] = Field(
        ["mean", "std"],
        description="Which statistics become objectives: 'mean' (MEAN, the sample mean) and/or "
        "'std' (STDV, the sample standard deviation, ddof = 1).",
    )


class Constraint(Metric):
    """A bound on one statistic of a metric; give min, max or both."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_point_only_for_point_accel, _min_or_max, _max_in_range))

    stat: Stat = Field("mean", description="The statistic bounded: 'mean' or 'std'.")
    min: Num | None = Field(None, description="Lower bound of the statistic, in the metric's unit.")
    max: Num | None = Field(None, description="Upper bound of the statistic, in the metric's unit.")

    @model_validator(mode="after")
    def _bounds(self) -> "Constraint":
        if self.min is None and self.max is None:
            raise ValueError("give min, max or both")
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"min ({self.min:g}) must be < max ({self.max:g})")
        return self


class Settings(_Model):
    """Evaluation settings shared by every design of the study."""

    tra_frequency_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(
        10.5, description="f_TRA (Hz): the frequency at which the TRA decoupling index is taken."
    )
    sweep_rpm: tuple[
        Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)],
        Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)],
        Annotated[Integer, Field(ge=2, le=MAX_SWEEP_POINTS)],
    ] = Field(
        (600.0, 1200.0, 61), description="[first rpm, last rpm, points]: the engine-speed sweep of chassis_ke_rms."
    )
    order: Literal[2] = Field(2, description="Engine order of the excitation; only 2 (an in-line four).")
    reevaluation_samples: Annotated[Integer, Field(ge=2, le=MAX_SAMPLES)] = Field(
        200, description="Fresh samples on which the final Pareto designs are re-evaluated."
    )


def _search_rules(schema: dict) -> dict:
    """The schema's rules of Algorithm._surrogates_with_nsga2: prescreen and the surrogate's
    fields with name nsga2 only, prescreen not with any of them, and an inner population or a
    ridge not with 0 inner generations."""

    def both(a: str, a_rule: dict, b: str, b_rule: dict) -> dict:
        return {"not": {"required": [a, b], "properties": {a: a_rule, b: b_rule}}}

    given = {"type": "integer"}
    number = {"type": "number"}
    return {
        "allOf": [
            {
                "anyOf": [
                    {"not": {"required": ["name"]}},
                    {"properties": {"name": {"const": "nsga2"}}},
                    {
                        "properties": {
                            "prescreen": {"const": 1},
                            "surrogate_generations": {"enum": [0, None]},
                            "surrogate_population": {"const": None},
                            "surrogate_ridge": {"const": None},
                        }
                    },
                ]
            },
            both("prescreen", {"minimum": 2}, "surrogate_generations", {"minimum": 1}),
            both("prescreen", {"minimum": 2}, "surrogate_population", given),
            both("surrogate_generations", {"const": 0}, "surrogate_population", given),
            both("prescreen", {"minimum": 2}, "surrogate_ridge", number),
            both("surrogate_generations", {"const": 0}, "surrogate_ridge", number),
        ]
    }


class Algorithm(_Model):
    """The optimiser and its budget."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_search_rules))

    name: Literal["nsga2", "nsga3", "agemoea", "smsemoa"] = Field("nsga2", description="The pymoo algorithm.")
    population: Annotated[Integer, Field(ge=4, le=MAX_POPULATION)] = Field(100, description="Designs per generation.")
    generations: Annotated[Integer, Field(ge=1, le=MAX_GENERATIONS)] = Field(
        10, description="Generations, the initial one included."
    )
    seed: Annotated[Integer, Field(ge=0, le=2**32 - 1)] = Field(
        1, description="Seed of the run: the same seed gives the same front, also after a resume."
    )
    # > 1: mate this many times the offspring and evaluate the best by a surrogate (solver/prescreen.py)
    prescreen: Annotated[Integer, Field(ge=1, le=50)] = Field(
        1,
        description="NSGA-II only: mate this many times the offspring and evaluate those a k-NN surrogate "
        "prefers; 1 = off.",
    )
    # > 0: offspring from this many generations of NSGA-II on quadratic surrogates (solver/surrogate.py);
    # None until StudySpec resolves the default search
    surrogate_generations: Annotated[Integer, Field(ge=0, le=200)] | None = Field(
        None,
        description="NSGA-II only, not with prescreen: take the offspring from this many generations of "
        "NSGA-II on quadratic response surfaces; 0 = off, the plain algorithm (the paper's search). Left out: "
        f"the default search, fixed when the study is accepted and stored with it: {DEFAULT_SURROGATE_GENERATIONS} "
        "for nsga2 without prescreen within the surrogate's limits, else 0.",
    )
    surrogate_population: Annotated[Integer, Field(ge=1, le=MAX_SURROGATE_POPULATION_FACTOR)] | None = Field(
        None,
        description="With surrogate_generations > 0: the inner NSGA-II's population, in populations; its "
        "final designs are ranked on the predictions for the population's offspring. Left out: "
        f"{DEFAULT_SURROGATE_POPULATION}, fixed when the study is accepted and stored with it.",
    )
    # λ/n of the quadratic surfaces' ridge-regularised least-squares fits (solver/surrogate.py);
    # None until StudySpec resolves it
    surrogate_ridge: Annotated[Num, Field(gt=0, le=MAX_SURROGATE_RIDGE)] | None = Field(
        None,
        description="With surrogate_generations > 0: the ridge of the quadratic surfaces' least-squares fits, "
        "λ/n on standardised outputs (λ = surrogate_ridge × designs fitted); larger smooths the noisy "
        f"estimates more. Left out: {DEFAULT_SURROGATE_RIDGE:g}, fixed when the study is accepted and stored "
        "with it.",
    )
    # designs screened at the nominal parameters (solver/nominal_screen.py): the start, and the
    # surrogate search's offspring; None until StudySpec resolves it
    nominal_screen: StrictBool | None = Field(
        None,
        description="Screen designs at the nominal parameters (one system each): start from the designs "
        "that violate the MEAN constraints least of a Latin hypercube pool of 10 populations, and, with "
        "surrogate_generations > 0, rank the offspring for evaluation on their MEAN constraints there instead "
        "of predicted. Left out: true with surrogate_generations > 0, else false, fixed when the study is "
        "accepted and stored with it.",
    )

    @property
    def label(self) -> str:
        """The algorithm in words, as the viewer shows it."""
        if self.surrogate_generations:
            plural = "s" if self.surrogate_generations > 1 else ""
            inner = f"{self.surrogate_generations} inner generation{plural}"
            if self.surrogate_population not in (None, DEFAULT_SURROGATE_POPULATION):
                inner += f" of {self.surrogate_population}× the population"
            if self.surrogate_ridge not in (None, DEFAULT_SURROGATE_RIDGE):
                inner += f", ridge {self.surrogate_ridge:g}"
            search = f"{self.name} with quadratic surrogates ({inner})"
            usual = True
        elif self.prescreen > 1:
            search, usual = f"{self.name} with {self.prescreen}-fold k-NN pre-screening", False
        else:
            search, usual = self.name, False
        if self.nominal_screen is not None and self.nominal_screen != usual:
            search += ", screened at the nominal parameters" if self.nominal_screen else ", unscreened"
        return search

    @model_validator(mode="after")
    def _surrogates_with_nsga2(self) -> "Algorithm":
        if self.prescreen > 1 and self.name != "nsga2":
            raise ValueError(f"prescreen {self.prescreen} needs name 'nsga2' (got {self.name!r})")
        if self.surrogate_generations and self.name != "nsga2":
            raise ValueError(
                f"surrogate_generations {self.surrogate_generations} needs name 'nsga2' (got {self.name!r})"
            )
        if self.surrogate_generations and self.prescreen > 1:
            raise ValueError("give either prescreen or surrogate_generations, not both")
        for setting in ("surrogate_population", "surrogate_ridge"):  # settings of the surrogate search only
            if getattr(self, setting) is None:
                continue
            if self.surrogate_generations == 0:
                raise ValueError(f"{setting} needs the surrogate search (surrogate_generations > 0)")
            if self.name != "nsga2":
                raise ValueError(f"{setting} needs name 'nsga2' (got {self.name!r})")
            if self.prescreen > 1:
                raise ValueError(f"give either prescreen or {setting}, not both")
        return self


class StudySpec(_Model):
    """A study file, ``"format": "mountopt.study/1"`` (docs/study-file.md)."""

    format: Literal["mountopt.study/1"] = Field(description="The file format and its version.")
    name: Annotated[Name, Field(min_length=1, max_length=200)] = Field(description="The study's name, as listed.")
    notes: Text | None = Field(None, description="Free text, kept with the study.")
    system: SystemReference = Field(
        description="The system: a mountopt.system/1 document inline, or the file name of one (beside the study "
        "file, or a shipped example)."
    )
    design_variables: Annotated[list[DesignVariable], Field(min_length=1, max_length=1000)] = Field(
        description="The parameters the optimiser varies, each once."
    )
    uncertainty: Uncertainty = Field(Uncertainty(), description="The scatter each design is evaluated under.")
    objectives: Annotated[list[Objective], Field(min_length=1, max_length=32)] = Field(
        description="The metrics whose statistics are minimised."
    )
    constraints: Annotated[list[Constraint], Field(max_length=64)] = Field(
        [], description="Bounds on statistics of metrics."
    )
    settings: Settings = Field(Settings(), description="Evaluation settings.")
    algorithm: Algorithm = Field(Algorithm(), description="The optimiser and its budget.")

    @model_validator(mode="after")
    def _resolve_search(self, info: ValidationInfo) -> "StudySpec":
        """Fix the default search of a study that names none (``surrogate_generations`` left
        out), the surrogate's inner population, its surfaces' ridge and the nominal screen, so
        that its stored spec names the search it runs. A stored spec without them was accepted
        when the default was plain NSGA-II, the inner population twice the population, the
        ridge 1e-4 and no nominal screen, and stays so."""
        a = self.algorithm
        stored = bool(info.context and info.context.get("stored"))
        inner = a.surrogate_generations
        if inner is None:
            fits = (
                a.name == "nsga2"
                and a.prescreen == 1
                and len(self.design_variables) <= MAX_SURROGATE_VARIABLES
                and a.population <= MAX_SURROGATE_POPULATION
            )
            # an inner population or a ridge given asks for the surrogate search (the size checks then speak)
            asked = a.surrogate_population is not None or a.surrogate_ridge is not None
            inner = DEFAULT_SURROGATE_GENERATIONS if (fits or asked) and not stored else 0
        factor, ridge = a.surrogate_population, a.surrogate_ridge
        if inner and stored:
            from .surrogate import INNER_POPULATION_FACTOR, RIDGE  # what the search had before the fields

            factor = INNER_POPULATION_FACTOR if factor is None else factor
            ridge = RIDGE if ridge is None else ridge
        elif inner:
            factor = DEFAULT_SURROGATE_POPULATION if factor is None else factor
            ridge = DEFAULT_SURROGATE_RIDGE if ridge is None else ridge
        screen = a.nominal_screen
        if screen is None:
            screen = bool(inner) and not stored
        resolved = {
            "surrogate_generations": inner,
            "surrogate_population": factor,
            "surrogate_ridge": ridge,
            "nominal_screen": screen,
        }
        if resolved != {key: getattr(a, key) for key in resolved}:
            self.algorithm = a.model_copy(update=resolved)
        return self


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


def _errors_beside(data: dict, failing: set[str], base_dir: Path | None, allow_paths: bool) -> list[str]:
    """The system's and the paths' problems when other sections of the study did not
    validate, so that one answer names every problem (a misspelt path next to a bad
    population). Sections that did not validate themselves are left out."""
    if "system" in failing or not isinstance(data.get("system"), (str, dict)):
        return []
    sections: dict[str, Any] = {}
    for name in ("design_variables", "uncertainty"):
        if name in failing or name not in data:
            continue
        annotation = StudySpec.model_fields[name].annotation
        if annotation is None:
            continue
        try:
            sections[name] = TypeAdapter(annotation).validate_python(data[name])
        except ValidationError:
            continue
    try:
        system = _resolve_system(SimpleNamespace(system=data["system"]), base_dir, allow_paths)  # type: ignore[arg-type]
    except StudyFileError as exc:
        return exc.errors
    errors = [f"system.{e}" for e in physical_errors(system)]
    layout = ParameterLayout.from_spec(system)
    if "design_variables" in sections:
        _columns_and_bounds(SimpleNamespace(design_variables=sections["design_variables"]), layout, errors)  # type: ignore[arg-type]
    if "uncertainty" in sections:
        _uncertain(SimpleNamespace(uncertainty=sections["uncertainty"]), layout, errors)  # type: ignore[arg-type]
    return errors


def _resolve_system(spec: StudySpec, base_dir: Path | None, allow_paths: bool = True) -> SystemSpec:
    """The study's system: inline, or a file (solver/system_reference.py; the API passes
    ``allow_paths=False``)."""
    if isinstance(spec.system, dict):
        try:
            return parse_system(spec.system)
        except SystemFileError as exc:
            raise StudyFileError([f"system.{e}" for e in exc.errors]) from None
    try:
        return resolve_system_name(spec.system, base_dir=base_dir, allow_paths=allow_paths)[0]
    except SystemFileError as exc:
        raise StudyFileError(exc.errors) from None


def _columns_and_bounds(spec: StudySpec, layout: ParameterLayout, errors: list[str]):
    """The layout columns and bounds of the design variables, and each one's number in
    ``design_variables`` (an unknown or repeated path is left out, with its error)."""
    cols, lower, upper, numbers = [], [], [], []
    seen: dict[int, int] = {}
    for i, var in enumerate(spec.design_variables):
        where = f"design_variables[{i}].path"
        if var.path not in layout._index:
            errors.append(
                f"{where}: unknown path {var.path!r}; valid paths near it: {', '.join(layout.near(var.path))}"
            )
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
            errors.append(
                f"design_variables[{i}]: the system's value {nominal:g} of {var.path} is outside "
                f"[{var.lower:g}, {var.upper:g}]"
            )
        cols.append(col)
        lower.append(var.lower)
        upper.append(var.upper)
        numbers.append(i)
    return np.array(cols, dtype=int), np.array(lower), np.array(upper), numbers


# Parameters with a physical domain that a design or its scatter must not leave: outside it
# the generation's batched eigen-solvers and mass-matrix draws fail as a whole (the study
# would fail), so such bounds are refused at submission (docs/operations.md).
_COORDINATE = re.compile(r"\.(cg|position|centre)\[\d\]$")
_BODY_MASS = re.compile(r"^(powertrain|chassis)\.mass$")
_INERTIA = re.compile(r"^(powertrain|chassis)\.inertia\[(\d)\]\[(\d)\]$")
MAX_COORDINATE_STD_M = 1.0  # scatter, not a different car
MAX_MASS_RELATIVE_STD = 1 / 3  # a mass 3 σ below nominal is still positive


def _domain_errors(
    layout: ParameterLayout, cols: np.ndarray, lower: np.ndarray, upper: np.ndarray, numbers: list[int]
) -> list[str]:
    """Design-variable bounds that let a design leave the physical domain: a body mass not
    above 0, a coordinate beyond ±MAX_COORDINATE_M, an inertia that is not positive definite
    somewhere in the box (checked at its vertices: positive-definite matrices form a convex
    set, so a box whose vertices are all positive definite is so throughout)."""
    errors = []
    for i, col, lo, hi in zip(numbers, cols, lower, upper):
        path = layout.paths[col]
        if _BODY_MASS.match(path) and lo <= 0:
            errors.append(f"design_variables[{i}].lower: {path} must stay > 0 over the bounds (got {lo:g})")
        if _COORDINATE.search(path) and max(abs(lo), abs(hi)) > MAX_COORDINATE_M:
            errors.append(
                f"design_variables[{i}]: {path} must stay within ±{MAX_COORDINATE_M:g} m (got [{lo:g}, {hi:g}])"
            )
    for body in ("powertrain", "chassis"):
        # (the variable's number, its bounds, the entry's row and column)
        matched = [
            (i, lo, hi, _INERTIA.match(layout.paths[col])) for i, col, lo, hi in zip(numbers, cols, lower, upper)
        ]
        entries = [(i, lo, hi, int(m[2]), int(m[3])) for i, lo, hi, m in matched if m and m[1] == body]
        if not entries:
            continue
        inertia = np.zeros((3, 3))
        for r, c in itertools.product(range(3), repeat=2):
            inertia[r, c] = layout.nominal[layout.index(f"{body}.inertia[{min(r, c)}][{max(r, c)}]")]
        for corner in itertools.product(*[(lo, hi) for _, lo, hi, *_ in entries]):
            for (_, _, _, r, c), value in zip(entries, corner):
                inertia[r, c] = inertia[c, r] = value
            if np.linalg.eigvalsh(inertia)[0] <= 0:
                which = ", ".join(f"design_variables[{i}]" for i, *_ in entries)
                errors.append(
                    f"design_variables[{entries[0][0]}]: {body}.inertia is not positive definite at a "
                    f"corner of the bounds of {which} ({np.round(inertia, 6).tolist()} kg·m²)"
                )
                break
    return errors


def _field_rule_errors(
    system: SystemSpec,
    layout: ParameterLayout,
    cols: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    numbers: list[int],
) -> list[str]:
    """Bounds at which a design would be no valid system file: each variable at each of its
    bounds, the others nominal, read as a system file (k0 > 0, 0 <= loss angle < 90°,
    idle_rpm > 0 ...). Those rules each bound one field from one side, so the two bounds
    decide them over the whole box. Softening laws are allowed, as a study may search them
    (solver.details.design_system marks them). Masses, coordinates and inertias are left to
    :func:`_domain_errors`."""
    base = system.model_dump(mode="json", exclude_none=True)
    for mount in base["mounts"]:
        if "k0" in mount:
            mount["softening"] = True
    errors = []
    for i, col, lo, hi in zip(numbers, cols, lower, upper):
        path = layout.paths[col]
        if _BODY_MASS.match(path) or _COORDINATE.search(path) or _INERTIA.match(path):
            continue
        for side, value in (("lower", lo), ("upper", hi)):
            document = copy.deepcopy(base)
            set_path(document, path, float(value))
            try:
                parse_system(document)
            except SystemFileError as exc:
                # an axis component moves its axis off the others (u ⟂ w is a file rule)
                hint = "; a mount's axes cannot be varied one component at a time" if ".axes." in path else ""
                errors.append(
                    f"design_variables[{i}].{side}: a design with {path} = {value:g} would not be a "
                    f"valid system ({exc.errors[0]}){hint}"
                )
                break
    return errors


def _scatter_error(where: str, layout: ParameterLayout, col: int, std: float, relative_std: float) -> str | None:
    """A scatter that would move a coordinate by metres or make a body mass or a principal
    inertia negative in a sizeable share of the samples."""
    path, nominal = layout.paths[col], float(layout.nominal[col])
    sigma = std + relative_std * abs(nominal)
    if _COORDINATE.search(path) and sigma > MAX_COORDINATE_STD_M:
        return f"{where}: a scatter of {sigma:g} m on {path} is more than {MAX_COORDINATE_STD_M:g} m"
    inertia = _INERTIA.match(path)
    if (_BODY_MASS.match(path) or (inertia and inertia[2] == inertia[3])) and sigma > MAX_MASS_RELATIVE_STD * abs(
        nominal
    ):
        return (
            f"{where}: a scatter of {sigma:g} on {path} is more than a third of its value {nominal:g} "
            "(the samples would have negative masses)"
        )
    return None


def _uncertain(spec: StudySpec, layout: ParameterLayout, errors: list[str]):
    std: dict[int, tuple[float, float]] = {}
    for i, par in enumerate(spec.uncertainty.parameters):
        matched = layout.match(par.match)
        if not matched:
            errors.append(
                f"uncertainty.parameters[{i}].match: {par.match!r} matches no parameter; "
                f"valid paths near it: {', '.join(layout.near(par.match))}"
            )
        field_name = "std" if par.std else "relative_std"
        for col in matched:  # a later entry overrides an earlier one for the same column
            std[col] = (par.std or 0.0, par.relative_std or 0.0)
            problem = _scatter_error(f"uncertainty.parameters[{i}].{field_name}", layout, col, *std[col])
            if problem and problem not in errors:
                errors.append(problem)
    cols = np.array(sorted(std), dtype=int)
    return cols, np.array([std[c][0] for c in cols]), np.array([std[c][1] for c in cols])


def _metric_errors(spec: StudySpec, system: SystemSpec) -> list[str]:
    points = {p.name for p in system.points}
    errors = []
    for kind, items in (("objectives", spec.objectives), ("constraints", spec.constraints)):
        for i, item in enumerate(items):
            if item.point is not None and item.point not in points:
                errors.append(
                    f"{kind}[{i}].point: no point {item.point!r} in the system (points: {', '.join(sorted(points)) or 'none'})"
                )
    labels = [f"{o.label}.{s}" for o in spec.objectives for s in o.stats]
    if len(set(labels)) != len(labels):
        errors.append("objectives: the same metric statistic is listed twice")
    return errors


def _unmeetable_constraints(spec: StudySpec) -> list[str]:
    """Constraints no design can meet: a negative max of a metric or STDV that is never negative."""
    return [
        f"constraints[{i}].max: {c.label} {STAT_LABELS[c.stat]} is never negative, so a max of {c.max:g} "
        "leaves no design feasible"
        for i, c in enumerate(spec.constraints)
        if c.max is not None and c.max < 0 and (c.stat == "std" or c.metric in NON_NEGATIVE_METRICS)
    ]


def evaluation_count(spec: StudySpec) -> dict[str, int]:
    """Every evaluation a run makes: ``"physics"``, population × samples × generations
    system evaluations of the robust estimates; ``"screen"``, at most the single systems of
    ``algorithm.nominal_screen`` (the start's pool of ``START_POOL`` populations, and with the
    surrogate search the new designs of each later generation's inner search, at most its
    population); and ``"surrogate"``, the designs its surrogate predicts (the inner search of
    ``algorithm.surrogate_generations``: generations × inner generations × its population of
    ``algorithm.surrogate_population`` × population; ``algorithm.prescreen``: generations ×
    population × prescreen candidates). An inner search of hundreds of generations on a large
    population costs hours that the physics count alone hides."""
    from .nominal_screen import START_POOL
    from .surrogate import INNER_POPULATION_FACTOR

    a = spec.algorithm
    physics = a.population * spec.uncertainty.samples * a.generations
    factor = a.surrogate_population or INNER_POPULATION_FACTOR
    screen = 0
    if a.nominal_screen:
        screen = START_POOL * a.population
        if a.surrogate_generations:
            screen += (a.generations - 1) * factor * a.population
    surrogate = a.generations * (a.surrogate_generations or 0) * factor * a.population
    if a.prescreen > 1:
        surrogate += a.generations * a.population * a.prescreen
    return {"physics": physics, "screen": screen, "surrogate": surrogate}


def _size_errors(spec: StudySpec) -> list[str]:
    pop, samples = spec.algorithm.population, spec.uncertainty.samples
    freqs = spec.settings.sweep_rpm[2] + 1
    # the Pareto front's re-estimate runs population × reevaluation_samples systems at once
    if spec.settings.reevaluation_samples > samples:
        field, factor, samples = (
            "settings.reevaluation_samples",
            "reevaluation_samples",
            spec.settings.reevaluation_samples,
        )
    else:
        field, factor = "algorithm.population", "samples"
    systems = pop * samples
    need = systems * freqs * 12 * 16
    errors = []
    if systems > MAX_SYSTEMS_PER_GENERATION:
        errors.append(
            f"{field}: population × {factor} = {pop:,} × {samples:,} = {systems:,} systems "
            f"per generation exceeds the limit of {MAX_SYSTEMS_PER_GENERATION:,}"
        )
    elif need > MAX_GENERATION_BYTES:
        errors.append(
            f"settings.sweep_rpm: population × {factor} × sweep needs {need / 1024**3:.1f} GiB of "
            f"response phasors per generation; the limit is {MAX_GENERATION_BYTES / 1024**3:.0f} GiB"
        )
    candidates = pop * spec.algorithm.prescreen
    if spec.algorithm.prescreen > 1 and candidates > MAX_PRESCREEN_CANDIDATES:
        errors.append(
            f"algorithm.prescreen: population × prescreen = {candidates:,} candidate offspring per "
            f"generation exceeds the limit of {MAX_PRESCREEN_CANDIDATES:,}"
        )
    if spec.algorithm.surrogate_generations:
        n_var = len(spec.design_variables)
        if n_var > MAX_SURROGATE_VARIABLES:
            errors.append(
                f"algorithm.surrogate_generations: {n_var} design variables exceed the quadratic "
                f"surrogate's limit of {MAX_SURROGATE_VARIABLES}"
            )
        if pop > MAX_SURROGATE_POPULATION:
            errors.append(
                f"algorithm.surrogate_generations: population {pop:,} exceeds the surrogate-assisted "
                f"search's limit of {MAX_SURROGATE_POPULATION:,}"
            )
    lo, hi, _ = spec.settings.sweep_rpm
    if not lo < hi:
        errors.append(f"settings.sweep_rpm: first speed ({lo:g}) must be below the last ({hi:g})")
    return errors


def load_study(data: Any, *, base_dir: Path | None = None, allow_paths: bool = True, stored: bool = False) -> Study:
    """Validate a decoded study file; raises StudyFileError with every problem found.
    ``base_dir``, ``allow_paths``: where a system named by file is found (see
    :func:`_resolve_system`; the API passes ``allow_paths=False``). ``stored``: the spec of
    a study the store accepted earlier (``Study.to_json()``): the submission rules that only
    keep a new study from searching designs no file may hold (:func:`_field_rule_errors`,
    :func:`_unmeetable_constraints`) are not applied, so that a study accepted before they
    existed still loads, runs and shows its results."""
    if not isinstance(data, dict):
        raise StudyFileError([f"(top level): must be a JSON object (got {type(data).__name__})"])
    if (wrong := other_format_error(data, "mountopt.study/1")) is not None:
        raise StudyFileError([wrong])
    if not stored and (bad_text := document_text_errors(data)):
        raise StudyFileError(bad_text)  # the inline system's strings too
    try:
        spec = StudySpec.model_validate(data, context={"stored": stored})
    except ValidationError as exc:
        failing = {str(e["loc"][0]) for e in exc.errors() if e["loc"]}
        raise StudyFileError(_pydantic_errors(exc) + _errors_beside(data, failing, base_dir, allow_paths)) from None
    system = _resolve_system(spec, base_dir, allow_paths)
    errors = [f"system.{e}" for e in physical_errors(system)]
    layout = ParameterLayout.from_spec(system)
    cols, lower, upper, numbers = _columns_and_bounds(spec, layout, errors)
    errors += _domain_errors(layout, cols, lower, upper, numbers)
    if not stored:
        errors += _field_rule_errors(system, layout, cols, lower, upper, numbers) + _unmeetable_constraints(spec)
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
        data = read_json_file(path)  # size-capped, strict about nesting
    except ValueError as exc:  # the caller names the file
        raise StudyFileError([str(exc).removeprefix(f"{path}: ")]) from None
    return load_study(data, base_dir=path.parent)
