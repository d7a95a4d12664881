"""The quarter car's scenario (``"format": "mountopt.ride/1"``, ``"model": "quarter_car"``,
seed 000): its pydantic models and validation, and what a scenario's fields stand for (the
excitation grid, a mount case's K(w) and C(w)).

Format (every field is described in its model below and in docs/ride-scenario.md)::

    {"format": "mountopt.ride/1", "model": "quarter_car", "name": str, "notes": [...],
     "vehicle": {"m_s", "m_u", "b_sl", "b_snl", "b_sy", "k_sl", "k_snl", "k_t"}  (Table 1),
     "mounts": [{"name": str, "seed000": "case1"|"case2"|"case3"}
                | {"name", "fit": <characterisation.fit_mount result>}
                | {"name", "k": N/m, "c": N s/m}, ...]   (the first is the reference),
     "excitation": {"amplitudes_m": [m, ...], "omega_rad_s": {"start", "stop", "step"}},
     "simulation": {"settle_s": 3, "rtol": 1e-4, "method": "RK45", "points_per_period": 40}}

:func:`validate` returns the scenario as the dict it was (its numbers as written, the
defaults of ``excitation`` and ``simulation`` filled in), which the runner of
:mod:`models.ride.quarter_car` reads.
"""

from __future__ import annotations

import copy
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from models.spec_fields import case, schema_rules

from . import characterisation as ch
from .fields import (
    FINITE,
    MAX_MAGNITUDE,
    MODERATE,
    Finite,
    NonNegative,
    Positive,
    RideModel,
    ScenarioError,
    a_list,
    defaults_of,
    entries,
    error_lines,
    none_is_default,
    one_of,
    raise_at,
)

#: Seed 000 Table 1 / Figure 8: engine displacement amplitudes (m).
AMPLITUDES_M = (1e-4, 2e-4, 2e-3)

# Hostile sizes are refused before any array is allocated.
#: An output step's cost against RK45's (the seed 000 car, 100 frequencies, rtol 1e-4,
#: measured: RK45 2.1 s, DOP853 14.7 s an integration).
METHOD_COST = {"RK45": 1.0, "DOP853": 7.0}
MAX_CASES = 16  #: mounts × amplitudes (each one integration of every frequency at once)
MIN_RTOL = 1e-10
MAX_STATE_SAMPLES = 20_000_000  #: states × output times of one integration (160 MB)
MAX_STEPS = 2000  #: of the excitation grid
_NO_FINITE_COUNT = 1e18  # output times of a grid whose periods overflow, above every limit


# ----------------------------------------------------------------------------- what the fields mean


def mount_coefficients(mount: dict, omega) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """``(k_m, b_m)`` (N/m, N s/m) of a mount-case description at ``omega`` (rad/s)."""
    w = np.asarray(omega, float)
    if "seed000" in mount:
        curves = ch.SEED000_CURVES[mount["seed000"]]
    elif "fit" in mount:
        curves = mount["fit"]
    else:
        return np.full_like(w, float(mount["k"])), np.full_like(w, float(mount["c"]))
    lo = curves.get("omega_range", [0.0])[0]
    wk = np.maximum(w, lo)  # keep ln(w) finite; the seed's curves were fitted from 1 Hz
    return ch.evaluate_form(curves["K"], wk), ch.evaluate_form(curves["C"], wk)


def omega_grid(exc: dict) -> np.ndarray:
    """The excitation frequencies (rad/s) of a checked ``excitation``."""
    om = exc["omega_rad_s"]
    n = int(math.floor((om["stop"] - om["start"]) / om["step"] + 1e-9)) + 1
    return om["start"] + om["step"] * np.arange(n)


def integration_time(sc: dict) -> float:
    """An integration's length: ``settle_s`` plus the longest period (s)."""
    return sc["simulation"]["settle_s"] + 2 * math.pi / sc["excitation"]["omega_rad_s"]["start"]


def output_times(sc: dict) -> int:
    """Output times of one integration: ``settle_s`` plus the longest period, sampled at
    ``points_per_period`` per shortest period (as
    :func:`models.ride.quarter_car.max_chassis_displacement`)."""
    om, sim = sc["excitation"]["omega_rad_s"], sc["simulation"]
    times = integration_time(sc) / (2 * math.pi / om["stop"] / sim["points_per_period"])
    # a grid from 5e-324 rad/s has no finite period (inf / inf): count it past every limit
    return int(times if times < _NO_FINITE_COUNT else _NO_FINITE_COUNT) + 1


# ----------------------------------------------------------------------------- models


class QuarterCarVehicle(RideModel):
    """Seed 000 Table 1: chassis and wheel, the suspension force
    ``F_s = b_sl dv - b_sy |dv| + b_snl sqrt|dv| sgn(dv) + k_sl d + k_snl d^3`` and the tyre."""

    m_s: Positive = Field(description="Sprung (chassis) mass, kg (> 0).")
    m_u: Positive = Field(description="Unsprung (wheel) mass, kg (> 0).")
    b_sl: NonNegative = Field(description="Linear suspension damping, N s/m (>= 0).")
    b_snl: NonNegative = Field(description="Nonlinear damping b_snl sqrt|dv| sgn(dv), N s/m (>= 0).")
    b_sy: NonNegative = Field(description="Asymmetric damping -b_sy |dv|, N s/m (>= 0).")
    k_sl: NonNegative = Field(description="Linear suspension stiffness, N/m (>= 0).")
    k_snl: NonNegative = Field(description="Cubic suspension stiffness, N/m^3 (>= 0).")
    k_t: Positive = Field(description="Tyre stiffness, N/m (> 0).")


#: The parameters each curve form needs.
FORM_PARAMETERS = {"power_law": ("b1", "b2"), "logarithmic": ("s1", "s2"), "sigmoid_net": ("d1", "d2", "d3", "d4")}


def _form_parameters(schema: dict) -> dict:
    """The schema's rule of Curve._parameters: the parameters of the curve's form given."""
    return {
        "oneOf": [case(schema, given=need, where={"form": {"const": form}}) for form, need in FORM_PARAMETERS.items()]
    }


def _one_description(schema: dict) -> dict:
    """The schema's rule of QuarterCarMount._one_description."""
    return {"anyOf": [case(schema, given=["seed000"]), case(schema, given=["fit"]), case(schema, given=["k", "c"])]}


class Curve(RideModel):
    """A fitted curve of omega (rad/s), as :func:`models.ride.characterisation.fit_mount`
    returns it: ``power_law`` b1 omega^b2, ``logarithmic`` s1 ln(omega) + s2, or
    ``sigmoid_net`` sum_i d1_i/(1 + exp(d2_i omega + d3_i)) + d4."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_form_parameters))

    form: Literal["power_law", "logarithmic", "sigmoid_net"] = Field(
        description="The curve's form: power_law, logarithmic or sigmoid_net (seed 000 eqs. 2-8)."
    )
    b1: Finite | None = Field(None, description="power_law: coefficient b1 (N/m or N s/m at omega = 1 rad/s).")
    b2: Finite | None = Field(None, description="power_law: exponent b2, dimensionless.")
    s1: Finite | None = Field(None, description="logarithmic: slope s1 per unit of ln(omega).")
    s2: Finite | None = Field(None, description="logarithmic: offset s2.")
    d1: list[Finite] | None = Field(None, description="sigmoid_net: output weight of each unit.")
    d2: list[Finite] | None = Field(None, description="sigmoid_net: input weight of each unit, s/rad.")
    d3: list[Finite] | None = Field(None, description="sigmoid_net: bias of each unit, dimensionless.")
    d4: Finite | None = Field(None, description="sigmoid_net: output offset.")
    r2: Finite | None = Field(None, description="Coefficient of determination of the fit (not used).")

    @model_validator(mode="after")
    def _parameters(self) -> Curve:
        need = FORM_PARAMETERS[self.form]
        raise_at([((k,), f"field required for form {self.form!r}") for k in need if getattr(self, k) is None])
        try:
            with np.errstate(all="ignore"):
                ok = bool(np.all(np.isfinite(ch.evaluate_form(self.model_dump(exclude_none=True), np.array([10.0])))))
        except (TypeError, ValueError):  # d1, d2, d3 of lengths that do not broadcast
            ok = False
        if not ok:
            raise_at([((), f"parameters missing or invalid for form {self.form!r}")])
        return self


class Fit(RideModel):
    """A mount fitted to lab data: a result of :func:`models.ride.characterisation.fit_mount`."""

    kind: Literal["elastomer", "hydraulic"] | None = Field(
        None, description="The fit's kind: elastomer (power law and logarithm) or hydraulic (sigmoid network)."
    )
    amplitude_m: Positive | None = Field(None, description="Excitation amplitude of the fitted data, m (> 0).")
    omega_range: Annotated[list[Finite], Field(min_length=2, max_length=2), entries(2)] | None = Field(
        None,
        description="Range of the fitted data [omega_lo, omega_hi], rad/s; below omega_lo the curves are evaluated "
        "at omega_lo.",
    )
    K: Curve = Field(description="Fitted dynamic stiffness K(omega), N/m.")
    C: Curve = Field(description="Fitted damping C(omega), N s/m.")


class QuarterCarMount(RideModel):
    """A mount case: one of seed 000's curves, a fit, or constant k and c (in that order of
    precedence)."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_one_description))

    name: str = Field(description="The mount case's name.")
    seed000: (
        Annotated[
            Literal["case1", "case2", "case3"],
            one_of(tuple(ch.SEED000_CURVES), f"must be one of {sorted(ch.SEED000_CURVES)}"),
        ]
        | None
    ) = Field(
        None,
        description="Seed 000's curves: case1 elastomer (eqs. 2-3), case2 hydraulic with standard decoupler (eqs. 5-6), "
        "case3 hydraulic with modified decoupler (eqs. 7-8).",
    )
    fit: Fit | None = Field(None, description="K(omega) and C(omega) fitted to lab data (characterisation.fit_mount).")
    k: Positive | None = Field(None, description="Constant stiffness, N/m (> 0); with c, when neither seed000 nor fit.")
    c: NonNegative | None = Field(None, description="Constant damping, N s/m (>= 0); with k.")

    @model_validator(mode="after")
    def _one_description(self) -> QuarterCarMount:
        if self.seed000 is None and self.fit is None:
            raise_at([((key,), "field required") for key in ("k", "c") if getattr(self, key) is None])
        return self


class OmegaGrid(RideModel):
    """The excitation frequencies start, start + step, ... up to stop."""

    start: Positive = Field(description="Lowest excitation frequency, rad/s (> 0).")
    stop: Positive = Field(description="Highest excitation frequency, rad/s (>= start).")
    step: Positive = Field(description="Step of the frequencies, rad/s (> 0; at most 2000 steps).")

    @model_validator(mode="after")
    def _grid(self) -> OmegaGrid:
        if self.stop < self.start or (self.stop - self.start) / self.step > MAX_STEPS:
            raise_at([((), f"needs start <= stop and at most {MAX_STEPS} steps")])
        return self


class Excitation(RideModel):
    """The engine's prescribed displacement x_e = alpha sin(omega t)."""

    amplitudes_m: Annotated[list[Positive], a_list("must be a non-empty list", nonempty=True)] = Field(
        default_factory=lambda: list(AMPLITUDES_M),
        description="Engine displacement amplitudes alpha, m (each > 0; seed 000: 1e-4, 2e-4, 2e-3).",
    )
    omega_rad_s: OmegaGrid = Field(
        default_factory=lambda: OmegaGrid(start=2.5, stop=250.0, step=2.5),
        description="The excitation frequencies, rad/s (default 2.5 to 250 in steps of 2.5).",
    )


#: The implicit methods (Radau, BDF, LSODA) difference a dense Jacobian of all 4 x n states
#: side by side: 100 frequencies took 66-92 s an integration against RK45's 2 s.
_EXPLICIT = one_of(tuple(METHOD_COST), "must be RK45 or DOP853, the explicit methods")


class QuarterCarSimulation(RideModel):
    """The integration (``scipy.integrate.solve_ivp``) of every frequency at once."""

    settle_s: NonNegative = Field(3.0, description="Integrated before the recorded last period, s (>= 0).")
    rtol: Annotated[float, Field(ge=MIN_RTOL), FINITE, MODERATE] = Field(
        1e-4, description="Relative tolerance of solve_ivp, dimensionless (>= 1e-10)."
    )
    method: Annotated[Literal["RK45", "DOP853"], _EXPLICIT] = Field(
        "RK45", description="The explicit integrator of solve_ivp: RK45 or DOP853."
    )
    points_per_period: Annotated[float, Field(ge=4), FINITE, MODERATE] = Field(
        40, description="Output samples per period of the highest frequency (>= 4)."
    )


class QuarterCarScenario(RideModel):
    """A ride scenario of seed 000's quarter car with the engine on a frequency-dependent mount."""

    format: Literal["mountopt.ride/1"] = Field(description="The format and its version: mountopt.ride/1.")
    model: Literal["quarter_car"] = Field(description="Which ride model: quarter_car.")
    name: str = Field("", description="The scenario's name.")
    notes: list[str] | None = Field(None, description="Free text: every parameter choice and its source.")
    vehicle: QuarterCarVehicle = Field(description="Seed 000 Table 1: the chassis, the wheel, suspension and tyre.")
    mounts: Annotated[list[QuarterCarMount], a_list("must be a non-empty list of mount cases", nonempty=True)] = Field(
        description="Mount cases (mounts × amplitudes <= 16); the first is the reference of the reductions."
    )
    excitation: Annotated[Excitation, BeforeValidator(none_is_default)] = Field(
        default_factory=Excitation, description="Engine displacement amplitudes and frequencies (all have defaults)."
    )
    simulation: Annotated[QuarterCarSimulation, BeforeValidator(none_is_default)] = Field(
        default_factory=QuarterCarSimulation, description="The integration (all have defaults)."
    )

    @model_validator(mode="after")
    def _affordable(self) -> QuarterCarScenario:
        """Refuse integrations that would be hostile in size, and mounts whose K(w) or C(w)
        leave the physical range on the grid."""
        sc = self.model_dump(exclude_none=True)
        problems: list[tuple[tuple[str | int, ...], str]] = []
        n_mounts, n_amplitudes = len(sc["mounts"]), len(sc["excitation"]["amplitudes_m"])
        if n_mounts * n_amplitudes > MAX_CASES:
            problems.append(
                (
                    ("mounts",),
                    f"{n_mounts} mounts × {n_amplitudes} amplitudes = {n_mounts * n_amplitudes} integrations, "
                    f"more than {MAX_CASES}",
                )
            )
        w = omega_grid(sc["excitation"])
        samples = 4 * w.size * output_times(sc)
        if samples > MAX_STATE_SAMPLES:
            problems.append(
                (
                    ("excitation", "omega_rad_s"),
                    f"{samples:.3g} state samples per integration (4 states × frequencies × output times of "
                    "settle_s + the longest period at points_per_period of the shortest), more than "
                    f"{MAX_STATE_SAMPLES:.3g}: narrow the range, coarsen the step or lower points_per_period",
                )
            )
        for i, mount in enumerate(sc["mounts"]):
            with np.errstate(all="ignore"):
                km, bm = mount_coefficients(mount, w)
            if not (np.all((km > 0) & (km <= MAX_MAGNITUDE)) and np.all((bm >= 0) & (bm <= MAX_MAGNITUDE))):
                problems.append(
                    (
                        ("mounts", i),
                        f"K(w) must be in (0, {MAX_MAGNITUDE:g}] N/m and C(w) in [0, {MAX_MAGNITUDE:g}] N s/m "
                        "at every frequency of excitation.omega_rad_s",
                    )
                )
        raise_at(problems)
        return self


#: The defaults :func:`validate` fills in (the declared defaults of the models).
DEFAULTS: dict[str, dict[str, Any]] = {
    "excitation": defaults_of(Excitation),
    "simulation": defaults_of(QuarterCarSimulation),
}


def validate(sc: Any) -> dict:
    """Check a quarter-car scenario (``"model": "quarter_car"``); return it with defaults.

    Raises :class:`~models.ride.fields.ScenarioError` listing every ``"path: reason"``.
    """
    if not isinstance(sc, dict):
        raise ScenarioError(["(root): must be an object"])
    try:
        QuarterCarScenario.model_validate(sc)
    except ValidationError as exc:
        raise ScenarioError(error_lines(exc)) from None
    sc = copy.deepcopy(sc)
    for section in ("excitation", "simulation"):
        sc[section] = {**copy.deepcopy(DEFAULTS[section]), **(sc.get(section) or {})}
    return sc
