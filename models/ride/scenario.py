"""Ride scenarios, ``"format": "mountopt.ride/1"``: the dispatcher between the ride models.

A scenario's ``model`` field picks its kind, each validated by its own pydantic models:

* ``"full_vehicle"`` (the default, also when ``model`` is absent): the 10-DOF model of seeds
  001/002, :mod:`models.ride.full_vehicle_scenario` (run by :mod:`models.ride.full_vehicle`);
* ``"quarter_car"``: seed 000, :mod:`models.ride.quarter_car_scenario` (run by
  :mod:`models.ride.quarter_car`).

:data:`RideScenario` is their union, discriminated on ``model``: :func:`prepare` checks a
document's shape against it first (unknown fields, at the top level, nested, in
``mount_sets`` and in a case's ``set`` paths; sections that are not objects), then the kind
checks the values (the full vehicle case by case). :func:`json_schema` publishes it.
Errors are raised as :class:`ScenarioError`, whose ``errors`` are ``"path: reason"`` lines.

The shared field definitions are in :mod:`models.ride.fields`; this module imports the
models, which never import it.  Its names of the full vehicle (:func:`validate`,
:func:`expand_cases`, ...) are those of :mod:`models.ride.full_vehicle_scenario`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import Discriminator, Tag, TypeAdapter, ValidationError

from . import quarter_car_scenario
from .fields import FORMAT, MAX_MAGNITUDE, STRUCTURAL, ScenarioError, error_lines, inline_refs
from .full_vehicle_scenario import (
    DEFAULTS,
    MAX_CASES,
    MAX_DURATION_S,
    MAX_FS,
    MAX_MOUNTS,
    MAX_ROAD_SAMPLES,
    MAX_RPM,
    MAX_SPEED_KMH,
    MAX_STEPS_PER_CASE,
    MAX_WARMUP_S,
    MOUNT_KINDS,
    FullVehicleScenario,
    expand_cases,
    validate,
)
from .quarter_car_scenario import QuarterCarScenario

#: The kinds of ride scenario, the values of ``model``.
KINDS = ("full_vehicle", "quarter_car")


def scenario_kind(doc: Any) -> str | None:
    """The ``model`` of a scenario document (``"full_vehicle"`` when absent); None if not an object."""
    return doc.get("model", "full_vehicle") if isinstance(doc, dict) else None


#: A ride scenario of either kind.
RideScenario = Annotated[
    Annotated[FullVehicleScenario, Tag("full_vehicle")] | Annotated[QuarterCarScenario, Tag("quarter_car")],
    Discriminator(scenario_kind),
]
_RIDE_SCENARIO: TypeAdapter[Any] = TypeAdapter(RideScenario)


def _refuse_other_formats(scenario: Any) -> None:
    from models.spec_errors import other_format_error

    if (wrong := other_format_error(scenario, FORMAT)) is not None:
        raise ScenarioError([wrong])


def check_shape(scenario: dict) -> None:
    """Refuse a scenario of a known kind whose shape is wrong: unknown fields (at the top
    level, nested, in ``mount_sets``, in a case's ``set`` paths) and sections that are not
    objects.  Its values are the kinds' to check: a full vehicle's case by case, where a bad
    value of the base scenario is reported once per case that runs it."""
    try:
        _RIDE_SCENARIO.validate_python(scenario)
    except ValidationError as exc:
        if errors := error_lines(exc, tags=(*KINDS, *MOUNT_KINDS), only=STRUCTURAL):
            raise ScenarioError(errors) from None


@dataclass(frozen=True)
class PreparedScenario:
    """A validated ride scenario: its cost and the run it stands for.

    ``steps`` is the number of integration time steps summed over its cases, the cost
    measure the API's ``max_ride_steps`` limits (full vehicle: (warmup + duration) * fs per
    case; quarter car: :func:`models.ride.quarter_car.time_steps`)."""

    steps: int
    _run: Callable[[Callable[[str], None] | None], dict]

    def run(self, progress: Callable[[str], None] | None = None) -> dict:
        """The results of :func:`run_scenario`; ``progress(message)`` as there."""
        return self._run(progress)


def prepare(scenario: Any) -> PreparedScenario:
    """Validate any ride scenario once, dispatching on its ``model`` field: ``"full_vehicle"``
    (the default, also when ``model`` is absent: the 10-DOF model of seeds 001/002,
    :mod:`models.ride.full_vehicle`) or ``"quarter_car"`` (seed 000,
    :mod:`models.ride.quarter_car`).  Raises :class:`ScenarioError` listing every problem."""
    _refuse_other_formats(scenario)
    if not isinstance(scenario, dict):
        raise ScenarioError(["(root): must be an object"])
    kind = scenario_kind(scenario)
    if kind not in KINDS:
        raise ScenarioError([f"model: must be 'full_vehicle' or 'quarter_car' (got {kind!r})"])
    check_shape(scenario)
    if kind == "quarter_car":
        from . import quarter_car

        sc = quarter_car_scenario.validate(scenario)
        return PreparedScenario(quarter_car.time_steps(sc), lambda progress: quarter_car.run_validated(sc, progress))
    from .full_vehicle import run_cases

    cases = expand_cases(scenario)
    steps = int(
        sum(round((c["simulation"]["warmup"] + c["simulation"]["duration"]) * c["simulation"]["fs"]) for c in cases)
    )
    return PreparedScenario(steps, lambda progress: run_cases(cases, scenario.get("name", ""), progress))


def time_steps(scenario: Any) -> int:
    """Validate a scenario (:class:`ScenarioError` if invalid) and count its integration time
    steps (:attr:`PreparedScenario.steps`)."""
    return prepare(scenario).steps


def run_scenario(scenario: Any, progress: Callable[[str], None] | None = None) -> dict:
    """Validate and run any ride scenario (:func:`prepare`): the full vehicle's results
    (:func:`models.ride.full_vehicle.run_scenario`) or the quarter car's
    (:func:`models.ride.quarter_car.run_scenario`).  ``progress(message)``, if given, hears
    of each case or integration before it runs.  Raises :class:`ScenarioError`."""
    return prepare(scenario).run(progress)


def json_schema() -> dict[str, Any]:
    """The published request schema of a ride: a scenario of either kind (every field with
    its description, unit and bounds; nothing else), or ``{"example": name}``."""
    kinds = inline_refs(_RIDE_SCENARIO.json_schema())["oneOf"]
    example = {
        "type": "object",
        "properties": {"example": {"type": "string", "pattern": r"^ride-[A-Za-z0-9._-]+\.json$"}},
        "required": ["example"],
        "additionalProperties": False,
    }
    return {
        "description": 'a mountopt.ride/1 scenario (full vehicle or quarter car), or {"example": "ride-....json"}',
        "anyOf": [*kinds, example],
    }


__all__ = [
    "FORMAT",
    "DEFAULTS",
    "KINDS",
    "MAX_CASES",
    "MAX_DURATION_S",
    "MAX_FS",
    "MAX_MAGNITUDE",
    "MAX_MOUNTS",
    "MAX_ROAD_SAMPLES",
    "MAX_RPM",
    "MAX_SPEED_KMH",
    "MAX_STEPS_PER_CASE",
    "MAX_WARMUP_S",
    "PreparedScenario",
    "RideScenario",
    "ScenarioError",
    "check_shape",
    "expand_cases",
    "json_schema",
    "prepare",
    "run_scenario",
    "scenario_kind",
    "time_steps",
    "validate",
]
