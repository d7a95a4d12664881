"""Field types and validation primitives shared by the mountopt file formats.

Numbers refuse JSON booleans and strings and must be finite; names refuse control
characters and the characters of design-variable paths; lists are refused by their length
before any item is validated. Every check raises a pydantic error whose message is the
reason shown to the user after the field's path (models/spec_errors.py).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import Annotated, Any

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    ValidationError,
)
from pydantic_core import CoreSchema, InitErrorDetails, PydanticCustomError, core_schema

from .text import JsonSchema, blank_pattern, name_pattern, name_problem

# Limits against hostile input; a real car is far below them.
MAX_MOUNTS = 64
MAX_SUSPENSION = 64
MAX_POINTS = 256
MAX_LOAD_CASES = 64
MAX_NAME_LENGTH = 200
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_REPORTED_ERRORS = 100

#: Characters with a meaning in design-variable paths such as ``mounts.LHM.k0[2]``.
PATH_CHARS = ".[]*?"

_ZERO_NORM = 1e-9  # a direction vector shorter than this is "zero"
PARALLEL_TOL = 1e-6  # |u_hat x w_hat| at or below this: u and w are parallel
PERPENDICULAR_TOL = 1e-6  # |u_hat . w_hat| must be below this
_INERTIA_REL_TOL = 1e-9  # symmetry and triangle inequality, relative to the largest entry


def fail(reason: str) -> PydanticCustomError:
    # The reason goes in as context so that braces in it are not taken as a template.
    return PydanticCustomError("mountopt", "{reason}", {"reason": reason})


def raise_at(title: str, problems: Sequence[tuple[tuple[str | int, ...], str, object]]) -> None:
    """Raise all ``(loc, reason, input)`` problems at once, each at its own sub-path.

    pydantic merges a ValidationError raised inside a validator into the outer one with the
    locations prefixed, so cross-field checks can still point at the exact field.
    """
    if problems:
        raise ValidationError.from_exception_data(
            title,
            [InitErrorDetails(type=fail(reason), loc=loc, input=value) for loc, reason, value in problems],
        )


def show(value: object, limit: int = 60) -> str:
    """A short one-line rendering of user input for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def fmt_number(x: float) -> str:
    return f"{x:.6g}"


def finite_number(value: object) -> float:
    # JSON true/false would otherwise pass as 1/0, and strings would be coerced.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail(f"must be a number (got {show(value)})")
    try:
        x = float(value)
    except OverflowError:
        raise fail("number too large") from None
    if not math.isfinite(x):
        raise fail(f"must be a finite number (got {x})")
    return x


def _integer(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail(f"must be an integer (got {show(value)})")
    if isinstance(value, numbers.Integral):
        return value.__int__()
    if math.isfinite(value) and float(value).is_integer():
        return int(float(value))
    raise fail(f"must be an integer (got {show(value)})")


def fixed_length(n: int, what: str):
    """Check the container and its length before the items, for a clear message."""

    def check(value: object) -> object:
        if not isinstance(value, (list, tuple)):
            raise fail(f"must be {what} (got {show(value)})")
        if len(value) != n:
            raise fail(f"must be {what} (got {len(value)} entries)")
        return value

    return BeforeValidator(check)


class CheckedList:
    """Annotation metadata: ``check`` runs before the list's items are validated, and the
    JSON schema gets ``keywords`` (the length ``check`` enforces)."""

    def __init__(self, check: Callable[[object], object], **keywords: Any):
        self.check, self.keywords = check, keywords

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.no_info_before_validator_function(self.check, handler(source))

    def __get_pydantic_json_schema__(self, schema: CoreSchema, handler: GetJsonSchemaHandler) -> dict[str, Any]:
        return {**handler(schema), **self.keywords}


def bounded_list(noun: str, maximum: int, *, required: bool = False) -> CheckedList:
    """Refuse a hostile list by its length before any item is validated (the schema says
    ``maxItems``, and ``minItems: 1`` when ``required``)."""

    def check(value: object) -> object:
        if not isinstance(value, (list, tuple)):
            raise fail(f"must be a list (got {show(value)})")
        if len(value) > maximum:
            raise fail(f"too many {noun}: {len(value)} (at most {maximum})")
        if required and not value:
            raise fail(f"at least one {noun.removesuffix('s')} is required")
        return value

    return CheckedList(check, maxItems=maximum, **({"minItems": 1} if required else {}))


def _text(value: object, *, path_safe: bool) -> str:
    if not isinstance(value, str):
        raise fail(f"must be a string (got {show(value)})")
    if not value.strip():
        raise fail("must not be empty")
    if len(value) > MAX_NAME_LENGTH:
        raise fail(f"too long: {len(value)} characters (at most {MAX_NAME_LENGTH})")
    # Control characters would break the one-line-per-error reports and the viewer.
    if (problem := name_problem(value)) is not None:
        raise fail(problem)
    if path_safe:
        bad = sorted(set(value) & set(PATH_CHARS))
        if bad:
            raise fail(
                f"must not contain {' '.join(repr(c) for c in bad)} "
                f"(names are used in paths like mounts.LHM.k0[2]; got {show(value)})"
            )
    return value


def _nonzero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(sum(x * x for x in v))
    if norm <= _ZERO_NORM:
        raise fail(f"must be a non-zero direction (norm {fmt_number(norm)} <= {_ZERO_NORM:g})")
    return v


def _inertia_ok(j: tuple) -> tuple:
    """Refuse an inertia tensor that no rigid body can have."""
    a = np.array(j, dtype=float)
    scale = float(np.max(np.abs(a)))
    asym = np.abs(a - a.T)
    if float(np.max(asym)) > _INERTIA_REL_TOL * scale:
        r, c = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise fail(
            f"not symmetric: [{r}][{c}] = {fmt_number(a[r, c])} but [{c}][{r}] = {fmt_number(a[c, r])} "
            f"(tolerance {_INERTIA_REL_TOL:g} of the largest entry)"
        )
    eig = np.linalg.eigvalsh(0.5 * (a + a.T))
    shown = ", ".join(fmt_number(e) for e in eig)
    # A tiny positive eigenvalue from round-off is still singular, so compare relative.
    if eig[0] <= 1e-12 * max(abs(eig[-1]), 1e-300):
        raise fail(f"not positive definite (eigenvalues {shown} kg*m^2)")
    lo, mid, hi = eig
    if hi > (lo + mid) * (1.0 + _INERTIA_REL_TOL):
        raise fail(
            f"principal moments {shown} kg*m^2 break the triangle inequality "
            f"({fmt_number(hi)} > {fmt_number(lo)} + {fmt_number(mid)}): no rigid body has this inertia"
        )
    return j


Num = Annotated[float, BeforeValidator(finite_number)]
#: An integer: JSON true/false and strings are refused, 20.0 reads as 20.
Integer = Annotated[int, BeforeValidator(_integer)]
Positive = Annotated[Num, Field(gt=0)]
#: The fastest engine speed of a system file, a sweep or a study, rpm.
MAX_ENGINE_RPM = 100_000
NonNegative = Annotated[Num, Field(ge=0)]
Exponent = Annotated[Num, Field(ge=1)]
LossAngle = Annotated[Num, Field(ge=0, lt=90)]
Vec3 = Annotated[tuple[Num, Num, Num], fixed_length(3, "a list of 3 numbers")]
PositiveVec3 = Annotated[tuple[Positive, Positive, Positive], fixed_length(3, "a list of 3 numbers")]
NonNegativeVec3 = Annotated[tuple[NonNegative, NonNegative, NonNegative], fixed_length(3, "a list of 3 numbers")]
Direction = Annotated[Vec3, AfterValidator(_nonzero)]

MAX_COORDINATE_M = 1000.0  # a vehicle is metres long; 1e155 m overflows the eigen-solvers


def _plausible_coordinate(value: float) -> float:
    if abs(value) > MAX_COORDINATE_M:
        raise ValueError(f"a coordinate in m must lie within ±{MAX_COORDINATE_M:g} (got {value:g})")
    return value


Coordinate = Annotated[
    Num, AfterValidator(_plausible_coordinate), JsonSchema(minimum=-MAX_COORDINATE_M, maximum=MAX_COORDINATE_M)
]
Position = Annotated[tuple[Coordinate, Coordinate, Coordinate], fixed_length(3, "a list of 3 numbers")]
Inertia = Annotated[tuple[Vec3, Vec3, Vec3], fixed_length(3, "a 3x3 list of lists"), AfterValidator(_inertia_ok)]
#: A name of the system file: not blank, at most MAX_NAME_LENGTH characters, no control
#: characters, none of the characters of design-variable paths.
Name = Annotated[
    str,
    BeforeValidator(lambda v: _text(v, path_safe=True)),
    JsonSchema(
        minLength=1,
        maxLength=MAX_NAME_LENGTH,
        pattern=name_pattern(also=PATH_CHARS),
        **{"not": {"pattern": blank_pattern()}},
    ),
]
#: A label (the system's name): a Name that may hold the characters of paths.
Label = Annotated[
    str,
    BeforeValidator(lambda v: _text(v, path_safe=False)),
    JsonSchema(minLength=1, maxLength=MAX_NAME_LENGTH, pattern=name_pattern(), **{"not": {"pattern": blank_pattern()}}),
]


def broadcast3(value: object) -> object:
    # A scalar exponent applies to all three local axes.
    if isinstance(value, (list, tuple)):
        return value
    x = finite_number(value)
    return (x, x, x)


class OneOrThree:
    """Publishes a 3-vector that :func:`broadcast3` also fills from one number as what it
    accepts: one number, or the list of 3 (the JSON schema of the tuple alone refuses the
    number)."""

    def __get_pydantic_json_schema__(self, core_schema: Any, handler: Any) -> dict[str, Any]:
        array = handler(core_schema)
        return {"anyOf": [array["prefixItems"][0], array]}


ExponentVec3 = Annotated[
    Annotated[tuple[Exponent, Exponent, Exponent], fixed_length(3, "a number or a list of 3 numbers")],
    BeforeValidator(broadcast3),
    OneOrThree(),
]


#: pydantic writes a bound it could not apply to a number's core schema (ours are checked by
#: a validator before it, see finite_number) under its own name; JSON Schema's names are these.
JSON_SCHEMA_BOUNDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}


def standard_bounds(node: Any) -> Any:
    """``node`` (a JSON schema, in place) with pydantic's ``gt``/``ge``/``lt``/``le`` keys of
    number and integer schemas renamed to JSON Schema's, so that a validator applies them."""
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer"):
            for ours, theirs in JSON_SCHEMA_BOUNDS.items():
                if ours in node:
                    node[theirs] = node.pop(ours)
        for value in node.values():
            standard_bounds(value)
    elif isinstance(node, list):
        for value in node:
            standard_bounds(value)
    return node


def _non_null(prop: dict[str, Any]) -> dict[str, Any]:
    """The schema of a given (not null) value of the property ``prop``; a model as any object
    (its own schema is where the property's is)."""
    alternatives = [a for a in prop.get("anyOf", [prop]) if a != {"type": "null"}]
    if len(alternatives) != 1:
        return {"anyOf": alternatives}
    kept = {k: v for k, v in alternatives[0].items() if k not in ("$ref", "description", "title", "default")}
    return {"type": "object", **kept} if "$ref" in alternatives[0] else kept


def case(
    schema: dict[str, Any],
    *,
    given: Sequence[str] = (),
    absent: Sequence[str] = (),
    where: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One alternative of a rule across fields, as a JSON schema of the model whose schema is
    ``schema``: the fields ``given`` are there and not null, the fields ``absent`` are left
    out or null, and each property of ``where`` matches its schema."""
    props = schema["properties"]
    properties = {**(where or {}), **{f: _non_null(props[f]) for f in given}, **{f: {"type": "null"} for f in absent}}
    return {"properties": properties, **({"required": list(given)} if given else {})}


def names_as_keys(schema: dict[str, Any]) -> None:
    """A ``json_schema_extra`` of a map keyed by :data:`Name`: pydantic publishes the key's
    pattern as ``patternProperties``, which lets every other key through with any value;
    publish the whole rule of a name as ``propertyNames`` and the value's schema for every key."""
    from pydantic import TypeAdapter

    ((_, value),) = schema.pop("patternProperties").items()
    schema["propertyNames"] = TypeAdapter(Name).json_schema()
    schema["additionalProperties"] = value


def schema_rules(*rules: Callable[[dict[str, Any]], dict[str, Any]]) -> Callable[[dict[str, Any]], None]:
    """A model's ``json_schema_extra``: each of ``rules`` turns the model's JSON schema into a
    rule its validators enforce across fields (built with :func:`case`), added under
    ``allOf``, so that the published schema carries it."""

    def publish(schema: dict[str, Any]) -> None:
        schema.setdefault("allOf", []).extend(rule(schema) for rule in rules)

    return publish


class SpecModel(BaseModel):
    model_config = ConfigDict(extra="forbid")


def unique_names(items: list, field: str) -> list:
    seen: dict[str, int] = {}
    problems = []
    for i, item in enumerate(items):
        if item.name in seen:
            problems.append(
                ((i, "name"), f"duplicate name {show(item.name)} (also {field}[{seen[item.name]}])", item.name)
            )
        else:
            seen[item.name] = i
    raise_at(field, problems)
    return items
