"""Shared field definitions of the ride scenario format ``"mountopt.ride/1"``.

The pydantic models of the two scenario kinds, :mod:`models.ride.full_vehicle_scenario` and
:mod:`models.ride.quarter_car_scenario`, are built from what is here, and
:mod:`models.ride.scenario` dispatches between them; this module imports neither.

* :class:`RideModel`, the base of every section: an unknown field is refused
  (``extra="forbid"``), at the top level and nested.
* Numbers: :data:`Real`, :data:`Positive` and :data:`NonNegative` are finite JSON numbers
  (not ``true``, not a string) of at most :data:`MAX_MAGNITUDE` in magnitude; a bounded field
  writes its bounds first, ``Annotated[float, Field(gt=0, le=...), FINITE]``, so the one
  reason a field gets is its first broken rule: the sign, then the bound, then the magnitude.
* :func:`error_lines` words a pydantic ``ValidationError`` as ``"path: reason"`` lines
  (``vehicle.tyre.k[2]: must be > 0 (got 0)``), the messages of :class:`ScenarioError`.
* :func:`defaults_of`, :func:`path_problem` and :func:`inline_refs`: the declared defaults of
  a section, whether a dotted path names a field, and a JSON schema without ``$ref``.
"""

from __future__ import annotations

import copy
import math
import numbers
import types
from collections.abc import Collection, Iterable, Sequence
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, BeforeValidator, Field, GetCoreSchemaHandler, GetJsonSchemaHandler, ValidationError
from pydantic_core import CoreSchema, InitErrorDetails, PydanticCustomError, core_schema

from models.spec_errors import error_reason
from models.spec_fields import CheckedList, SpecModel, show

FORMAT = "mountopt.ride/1"

#: Of any number (SI units). A mount of 1e20 N/m beside tyres of 2e5 N/m leaves the state
#: matrix's exponential at round-off, and the weighted r.m.s. comes out wrong with no error.
MAX_MAGNITUDE = 1e12

#: The pydantic error type of the reasons worded here (their message is the reason as is).
RIDE_ERROR = "ride"
#: A case's ``set`` path that names no field.
UNKNOWN_PATH = "ride_unknown_path"
#: Errors of a document's shape rather than of its values: an unknown field, a section that
#: is not an object, a ``set`` path that leads nowhere.
STRUCTURAL = frozenset({"extra_forbidden", "model_type", "model_attributes_type", "dict_type", UNKNOWN_PATH})


class ScenarioError(ValueError):
    """A scenario was refused; ``errors`` lists ``"path: reason"`` strings."""

    def __init__(self, errors: Iterable[str]):
        self.errors = list(errors)
        super().__init__("invalid ride scenario:\n  " + "\n  ".join(self.errors))


class RideModel(SpecModel):
    """A section of a ride scenario: unknown fields are refused (``extra="forbid"``, as in
    every file format's models)."""


def fail(reason: str, kind: str = RIDE_ERROR) -> PydanticCustomError:
    """An error whose message is ``reason`` (passed as context: braces in it stay as they are)."""
    return PydanticCustomError(kind, "{reason}", {"reason": reason})


def raise_at(problems: Sequence[tuple[tuple[str | int, ...], str]], kind: str = RIDE_ERROR) -> None:
    """Raise every ``(loc, reason)`` at once, each at its own path below the validated object
    (pydantic prefixes the locations of a ValidationError raised inside a validator)."""
    if problems:
        raise ValidationError.from_exception_data(
            "ride scenario",
            [InitErrorDetails(type=fail(reason, kind), loc=loc, input=None) for loc, reason in problems],
        )


# ----------------------------------------------------------------------------- field types


def _finite(value: object) -> object:
    # JSON true/false would otherwise pass as 1/0, and strings would be coerced
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail("must be a finite number")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer beyond the range of a float
        finite = False
    if not finite:
        raise fail("must be a finite number")
    return value


def _moderate(value: float) -> float:
    if abs(value) > MAX_MAGNITUDE:
        raise fail(f"must be at most {MAX_MAGNITUDE:g} in magnitude, in SI units (got {value:g})")
    return value


class _Moderate:
    """Annotation metadata: at most :data:`MAX_MAGNITUDE` in magnitude, checked after the
    other rules and published as the bounds the field has not got already."""

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.no_info_after_validator_function(_moderate, handler(source))

    def __get_pydantic_json_schema__(self, schema: CoreSchema, handler: GetJsonSchemaHandler) -> dict[str, Any]:
        out = dict(handler(schema))
        if not {"maximum", "exclusiveMaximum", "le", "lt"} & out.keys():
            out["maximum"] = MAX_MAGNITUDE
        if not {"minimum", "exclusiveMinimum", "ge", "gt"} & out.keys():
            out["minimum"] = -MAX_MAGNITUDE
        return out


#: A finite number: the type check of every number field, written after its bounds.
FINITE = BeforeValidator(_finite)
#: At most :data:`MAX_MAGNITUDE` in magnitude: written last, after the bounds.
MODERATE = _Moderate()

#: A finite number (curve parameters: no magnitude limit; their K and C are checked instead).
Finite = Annotated[float, FINITE]
#: A finite number of at most MAX_MAGNITUDE in magnitude.
Real = Annotated[float, FINITE, MODERATE]
Positive = Annotated[float, Field(gt=0), FINITE, MODERATE]
NonNegative = Annotated[float, Field(ge=0), FINITE, MODERATE]


def entries(n: int) -> BeforeValidator:
    """A list of exactly ``n`` items, checked before the items."""

    def check(value: object) -> object:
        if not isinstance(value, list):
            raise fail("must be a list")
        if len(value) != n:
            raise fail(f"must have {n} entries (got {len(value)})")
        return value

    return BeforeValidator(check)


def a_list(reason: str = "must be a list", *, nonempty: bool = False) -> CheckedList:
    """A JSON list (not an object or a string), optionally not empty (``minItems: 1`` in the
    schema); ``reason`` otherwise."""

    def check(value: object) -> object:
        if not isinstance(value, list) or (nonempty and not value):
            raise fail(reason)
        return value

    return CheckedList(check, **({"minItems": 1} if nonempty else {}))


Vector2 = Annotated[list[Real], Field(min_length=2, max_length=2), entries(2)]
Corners = Annotated[list[Positive], Field(min_length=4, max_length=4), entries(4)]
CornersNonNegative = Annotated[list[NonNegative], Field(min_length=4, max_length=4), entries(4)]


def _flag(value: object) -> object:
    if not isinstance(value, bool):
        raise fail("must be true or false")
    return value


#: JSON true or false (not 0 or 1).
Flag = Annotated[bool, BeforeValidator(_flag)]


def whole(reason: str) -> BeforeValidator:
    """A JSON integer (not ``true``, not ``2.0``); ``reason`` otherwise."""

    def check(value: object) -> object:
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail(f"{reason} (got {show(value)})")
        return value

    return BeforeValidator(check)


def one_of(choices: Collection[str], reason: str) -> BeforeValidator:
    """One of ``choices`` (a Literal's values), refused with ``reason (got ...)``."""

    def check(value: object) -> object:
        if not isinstance(value, str) or value not in choices:
            raise fail(f"{reason} (got {show(value)})")
        return value

    return BeforeValidator(check)


def none_is_default(value: object) -> object:
    """``null`` for a section with defaults: all of them (a BeforeValidator)."""
    return {} if value is None else value


# ----------------------------------------------------------------------------- error lines


def _bound(x: object) -> str:
    """A bound as written in the docs: ``0``, ``3600``, ``0.5``, ``1e-10``."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return str(x)


_COMPARISONS = {
    "greater_than": (">", "gt"),
    "greater_than_equal": (">=", "ge"),
    "less_than": ("<", "lt"),
    "less_than_equal": ("<=", "le"),
}


def _reason(err: Any) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind in (RIDE_ERROR, UNKNOWN_PATH):
        return str(ctx["reason"])
    if kind in _COMPARISONS:
        op, key = _COMPARISONS[kind]
        return f"must be {op} {_bound(ctx[key])} (got {show(value)})"
    if kind == "union_tag_not_found":
        return "field required"
    if kind == "union_tag_invalid":
        expected = " or ".join(str(ctx["expected_tags"]).rsplit(", ", 1))
        tag = (
            value.get(str(ctx.get("discriminator", "")).strip("'"), ctx["tag"])
            if isinstance(value, dict)
            else ctx["tag"]
        )
        return f"must be {expected} (got {show(tag)})"
    return error_reason(err)


def _path(loc: tuple[str | int, ...], tags: Collection[str]) -> str:
    """``("mounts", 1, "hydraulic", "k_r")`` -> ``mounts[1].k_r``: a discriminated union's tag
    (after a list index, or first: the scenario kind) is not in the file."""
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif not (part in tags and (i == 0 or isinstance(loc[i - 1], int))):
            out += f".{part}" if out else str(part)
    return out or "(root)"


def error_lines(exc: ValidationError, *, tags: Collection[str] = (), only: Collection[str] | None = None) -> list[str]:
    """One ``"path: reason"`` line per error of ``exc``, in the models' field order; ``tags``:
    the tags of the discriminated unions validated, left out of the paths; ``only``: keep
    only errors of these types (e.g. :data:`STRUCTURAL`)."""
    lines = []
    for err in exc.errors(include_url=False):
        if only is not None and err["type"] not in only:
            continue
        loc = tuple(err["loc"])
        if err["type"] in ("union_tag_not_found", "union_tag_invalid"):
            # the problem is the tag field ("kind"), not the whole mount
            loc += (str((err.get("ctx") or {}).get("discriminator", "")).strip("'"),)
        lines.append(f"{_path(loc, tags)}: {_reason(err)}")
    return lines


# ----------------------------------------------------------------------------- models as data


def defaults_of(model: type[BaseModel]) -> dict[str, Any]:
    """The declared defaults of a section's fields (by their names in the file), leaving out
    the fields whose default is "not given" (``None``)."""
    out: dict[str, Any] = {}
    for name, info in model.model_fields.items():
        if info.is_required():
            continue
        value = info.get_default(call_default_factory=True)
        if value is not None:
            out[info.alias or name] = value.model_dump() if isinstance(value, BaseModel) else copy.deepcopy(value)
    return out


def _members(annotation: Any) -> list[Any]:
    """The types an annotation stands for: Annotated unwrapped, a union split, None dropped."""
    if get_origin(annotation) is Annotated:
        return _members(get_args(annotation)[0])
    if get_origin(annotation) in (Union, types.UnionType):
        return [m for arg in get_args(annotation) for m in _members(arg)]
    return [] if annotation is type(None) else [annotation]


def path_problem(root: type[BaseModel], dotted: str) -> str | None:
    """Why the dotted path ``dotted`` (``"operating.rpm"``, ``"mounts.0.c_added"``) names no
    field of ``root``, or None when it names one (in any member of a union)."""
    current: list[Any] = [root]
    for key in dotted.split("."):
        found: list[Any] = []
        through_list = False
        for member in (m for a in current for m in _members(a)):
            origin = get_origin(member)
            if isinstance(member, type) and issubclass(member, BaseModel):
                found += [f.annotation for n, f in member.model_fields.items() if (f.alias or n) == key]
            elif origin in (list, tuple):
                through_list = True
                if key.isdigit():
                    found += list(get_args(member)[:1])
            elif origin is dict:
                found.append(get_args(member)[1])
        if not found:
            hint = " (a list item's number is expected)" if through_list and not key.isdigit() else ""
            return f"unknown field {key!r} in the path{hint}"
        current = found
    return None


def inline_refs(schema: dict[str, Any]) -> dict[str, Any]:
    """``schema`` with every ``{"$ref": "#/$defs/X"}`` replaced by the definition (the
    published schema sits inside the OpenAPI document, where ``$defs`` do not resolve); a
    discriminator keeps its property name, not its mapping of ``$defs``."""
    defs = schema.get("$defs", {})

    def walk(node: Any) -> Any:
        if isinstance(node, list):
            return [walk(x) for x in node]
        if not isinstance(node, dict):
            return node
        out = {k: walk(v) for k, v in node.items() if k not in ("$ref", "$defs")}
        if isinstance(out.get("discriminator"), dict):
            out["discriminator"] = {"propertyName": out["discriminator"]["propertyName"]}
        if "$ref" in node:
            out = {**walk(defs[node["$ref"].rsplit("/", 1)[-1]]), **out}
        return out

    return walk(schema)
