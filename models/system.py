"""The system file, ``"format": "mountopt.system/1"``: models and validation.

A system is a powertrain on its mounts in a car: two rigid bodies (powertrain and chassis),
the mounts between them, the suspension corners from the chassis to ground, the engine
excitation data, named response points and static load cases.

Units are SI throughout (m, kg, N, N/m, N*s/m, kg*m^2, N*m); angles that are named ``*_deg``
are in degrees, speeds named ``*_rpm`` in rev/min. Axes are ISO 8855 (x forward, y left,
z up); the origin is wherever the file puts it. Inertia tensors are about the body's CG in
global axes, with tensor off-diagonal entries (J_xy = -integral of x*y dm).

Public entry points:

- :func:`parse_system` validates a decoded JSON object and returns a :class:`SystemSpec`.
- :func:`load_system_file` reads and parses a file (the only I/O here).
- :class:`SystemFileError` carries every problem found, one ``"path: reason"`` line each,
  with paths such as ``mounts[1].k0[2]``.

The check that the mounts can carry the powertrain (a non-singular stiffness) is not here:
it needs the mount stiffness model and is added elsewhere.
"""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from .text import name_problem

__all__ = [
    "FORMAT",
    "SystemFileError",
    "Powertrain",
    "Chassis",
    "LocalAxes",
    "RubberMount",
    "RodMount",
    "FittedMount",
    "Mount",
    "SuspensionCorner",
    "Engine",
    "Point",
    "LoadCase",
    "SystemSpec",
    "parse_system",
    "format_validation_errors",
    "load_system_file",
]

FORMAT = "mountopt.system/1"

# Limits against hostile input; a real car is far below them.
MAX_MOUNTS = 64
MAX_SUSPENSION = 64
MAX_POINTS = 256
MAX_LOAD_CASES = 64
MAX_NAME_LENGTH = 200
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_REPORTED_ERRORS = 100

# Characters with a meaning in design-variable paths such as ``mounts.LHM.k0[2]``.
_PATH_CHARS = ".[]*?"

_ZERO_NORM = 1e-9  # a direction vector shorter than this is "zero"
_PARALLEL_TOL = 1e-6  # |u_hat x w_hat| at or below this: u and w are parallel
_PERPENDICULAR_TOL = 1e-6  # |u_hat . w_hat| must be below this
_INERTIA_REL_TOL = 1e-9  # symmetry and triangle inequality, relative to the largest entry


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


class SystemFileError(ValueError):
    """A system file that is malformed or physically impossible.

    ``errors`` holds one line per problem, ``"path: reason"``, for example
    ``"mounts[1].k0[2]: must be > 0 (got -5.0)"``.
    """

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("invalid system file:\n" + "\n".join("  " + e for e in self.errors))


def _fail(reason: str) -> PydanticCustomError:
    # The reason goes in as context so that braces in it are not taken as a template.
    return PydanticCustomError("mountopt", "{reason}", {"reason": reason})


def _system_reference(value: Any) -> Any:
    if isinstance(value, (str, dict)):
        return value
    raise _fail(f"must be a system object or the file name of one (got {_show(value)})")


#: A study's or an evaluate request's ``system``: a system document inline, or a file name.
#: One message for a wrong type (pydantic would give one per member of the union).
SystemReference = Annotated[str | dict[str, Any], BeforeValidator(_system_reference)]


def _raise_at(title: str, problems: list[tuple[tuple[str | int, ...], str, object]]) -> None:
    """Raise all ``(loc, reason, input)`` problems at once, each at its own sub-path.

    pydantic merges a ValidationError raised inside a validator into the outer one with the
    locations prefixed, so cross-field checks can still point at the exact field.
    """
    if problems:
        raise ValidationError.from_exception_data(
            title,
            [InitErrorDetails(type=_fail(reason), loc=loc, input=value)
             for loc, reason, value in problems],
        )


def _show(value: object, limit: int = 60) -> str:
    """A short one-line rendering of user input for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _num(x: float) -> str:
    return f"{x:.6g}"


# --------------------------------------------------------------------------------------------
# Field types
# --------------------------------------------------------------------------------------------


def _finite_number(value: object) -> float:
    # JSON true/false would otherwise pass as 1/0, and strings would be coerced.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(f"must be a number (got {_show(value)})")
    try:
        x = float(value)
    except OverflowError:
        raise _fail("number too large") from None
    if not math.isfinite(x):
        raise _fail(f"must be a finite number (got {x})")
    return x


def _integer(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(f"must be an integer (got {_show(value)})")
    if isinstance(value, numbers.Integral):
        return int(value)
    if math.isfinite(value) and float(value).is_integer():
        return int(value)
    raise _fail(f"must be an integer (got {_show(value)})")


def _fixed_length(n: int, what: str):
    """Check the container and its length before the items, for a clear message."""

    def check(value: object) -> object:
        if not isinstance(value, (list, tuple)):
            raise _fail(f"must be {what} (got {_show(value)})")
        if len(value) != n:
            raise _fail(f"must be {what} (got {len(value)} entries)")
        return value

    return BeforeValidator(check)


def _bounded_list(noun: str, maximum: int, *, required: bool = False):
    """Refuse a hostile list by its length before any item is validated."""

    def check(value: object) -> object:
        if not isinstance(value, (list, tuple)):
            raise _fail(f"must be a list (got {_show(value)})")
        if len(value) > maximum:
            raise _fail(f"too many {noun}: {len(value)} (at most {maximum})")
        if required and not value:
            raise _fail(f"at least one {noun.removesuffix('s')} is required")
        return value

    return BeforeValidator(check)


def _text(value: object, *, path_safe: bool) -> str:
    if not isinstance(value, str):
        raise _fail(f"must be a string (got {_show(value)})")
    if not value.strip():
        raise _fail("must not be empty")
    if len(value) > MAX_NAME_LENGTH:
        raise _fail(f"too long: {len(value)} characters (at most {MAX_NAME_LENGTH})")
    # Control characters would break the one-line-per-error reports and the viewer.
    if (problem := name_problem(value)) is not None:
        raise _fail(problem)
    if path_safe:
        bad = sorted(set(value) & set(_PATH_CHARS))
        if bad:
            raise _fail(
                f"must not contain {' '.join(repr(c) for c in bad)} "
                f"(names are used in paths like mounts.LHM.k0[2]; got {_show(value)})"
            )
    return value


def _nonzero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(sum(x * x for x in v))
    if norm <= _ZERO_NORM:
        raise _fail(f"must be a non-zero direction (norm {_num(norm)} <= {_ZERO_NORM:g})")
    return v


def _inertia_ok(j: tuple) -> tuple:
    """Refuse an inertia tensor that no rigid body can have."""
    a = np.array(j, dtype=float)
    scale = float(np.max(np.abs(a)))
    asym = np.abs(a - a.T)
    if float(np.max(asym)) > _INERTIA_REL_TOL * scale:
        r, c = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise _fail(
            f"not symmetric: [{r}][{c}] = {_num(a[r, c])} but [{c}][{r}] = {_num(a[c, r])} "
            f"(tolerance {_INERTIA_REL_TOL:g} of the largest entry)"
        )
    eig = np.linalg.eigvalsh(0.5 * (a + a.T))
    shown = ", ".join(_num(e) for e in eig)
    # A tiny positive eigenvalue from round-off is still singular, so compare relative.
    if eig[0] <= 1e-12 * max(abs(eig[-1]), 1e-300):
        raise _fail(f"not positive definite (eigenvalues {shown} kg*m^2)")
    lo, mid, hi = eig
    if hi > (lo + mid) * (1.0 + _INERTIA_REL_TOL):
        raise _fail(
            f"principal moments {shown} kg*m^2 break the triangle inequality "
            f"({_num(hi)} > {_num(lo)} + {_num(mid)}): no rigid body has this inertia"
        )
    return j


Num = Annotated[float, BeforeValidator(_finite_number)]
#: An integer: JSON true/false and strings are refused, 20.0 reads as 20.
Integer = Annotated[int, BeforeValidator(_integer)]
Positive = Annotated[Num, Field(gt=0)]
#: The fastest engine speed of a system file, a sweep or a study, rpm.
MAX_ENGINE_RPM = 100_000
NonNegative = Annotated[Num, Field(ge=0)]
Exponent = Annotated[Num, Field(ge=1)]
LossAngle = Annotated[Num, Field(ge=0, lt=90)]
Vec3 = Annotated[tuple[Num, Num, Num], _fixed_length(3, "a list of 3 numbers")]
PositiveVec3 = Annotated[tuple[Positive, Positive, Positive], _fixed_length(3, "a list of 3 numbers")]
NonNegativeVec3 = Annotated[
    tuple[NonNegative, NonNegative, NonNegative], _fixed_length(3, "a list of 3 numbers")
]
Direction = Annotated[Vec3, AfterValidator(_nonzero)]

MAX_COORDINATE_M = 1000.0  # a vehicle is metres long; 1e155 m overflows the eigen-solvers


def _plausible_coordinate(value: float) -> float:
    if abs(value) > MAX_COORDINATE_M:
        raise ValueError(f"a coordinate in m must lie within ±{MAX_COORDINATE_M:g} (got {value:g})")
    return value


Coordinate = Annotated[Num, AfterValidator(_plausible_coordinate)]
Position = Annotated[tuple[Coordinate, Coordinate, Coordinate], _fixed_length(3, "a list of 3 numbers")]
Inertia = Annotated[
    tuple[Vec3, Vec3, Vec3], _fixed_length(3, "a 3x3 list of lists"), AfterValidator(_inertia_ok)
]
Name = Annotated[str, BeforeValidator(lambda v: _text(v, path_safe=True))]
Label = Annotated[str, BeforeValidator(lambda v: _text(v, path_safe=False))]


def _broadcast3(value: object) -> object:
    # A scalar exponent applies to all three local axes.
    if isinstance(value, (list, tuple)):
        return value
    x = _finite_number(value)
    return (x, x, x)


ExponentVec3 = Annotated[
    Annotated[tuple[Exponent, Exponent, Exponent], _fixed_length(3, "a number or a list of 3 numbers")],
    BeforeValidator(_broadcast3),
]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _unique_names(items: list, field: str) -> list:
    seen: dict[str, int] = {}
    problems = []
    for i, item in enumerate(items):
        if item.name in seen:
            problems.append(
                ((i, "name"), f"duplicate name {_show(item.name)} (also {field}[{seen[item.name]}])",
                 item.name)
            )
        else:
            seen[item.name] = i
    _raise_at(field, problems)
    return items


#: ``"softening": true`` on a mount: fmax < k0*lmax is meant (docs/design.md, "Validation of input": refused "when a
#: softening curve was not meant"); its tangent falls with deflection, and a working point
#: past the peak has no equilibrium, which the physical checks then report.
SofteningMeant = Annotated[bool, Field(strict=True, description="fmax < k0*lmax is meant: a softening law")]


def softening_reason(k0: float, lmax: float, fmax: float) -> str | None:
    # Equality is the linear law; allow round-off in k0*lmax.
    linear = k0 * lmax
    if fmax < linear * (1.0 - 1e-12):
        return (
            f"fmax < k0*lmax gives a softening law (a < 0): fmax = {_num(fmax)} N but "
            f"k0*lmax = {_num(linear)} N; raise fmax or lower k0 or lmax, or set \"softening\": true if it is meant"
        )
    return None


# --------------------------------------------------------------------------------------------
# Bodies
# --------------------------------------------------------------------------------------------


class Powertrain(_Model):
    """The powertrain rigid body.

    ``mass`` in kg; ``cg`` in m (global, ISO 8855); ``inertia`` the 3x3 tensor about the CG
    in kg*m^2; ``crank_axis`` the direction of the crank torque (any non-zero length; positive
    torque turns about it by the right-hand rule).
    """

    mass: Positive = Field(description="Powertrain mass, kg (> 0).")
    cg: Position = Field(description="Centre of gravity [x, y, z], m, global axes (ISO 8855); the body's coordinates are taken here.")
    inertia: Inertia = Field(description="Inertia tensor about the CG, 3x3 kg*m^2, tensor off-diagonals (J_xy = -∫xy dm); symmetric, positive definite.")
    crank_axis: Direction = Field(description="Direction of the crank torque (any non-zero length); a positive torque turns about it by the right-hand rule.")

    def unit_crank_axis(self) -> np.ndarray:
        """The crank axis as a unit vector, shape (3,)."""
        a = np.asarray(self.crank_axis, dtype=float)
        return a / np.linalg.norm(a)


class Chassis(_Model):
    """The chassis (body) rigid body: ``mass`` in kg, ``cg`` in m, ``inertia`` in kg*m^2."""

    mass: Positive = Field(description="Chassis mass, kg (> 0).")
    cg: Position = Field(description="Centre of gravity [x, y, z], m, global axes; the body's coordinates are taken here.")
    inertia: Inertia = Field(description="Inertia tensor about the CG, 3x3 kg*m^2, tensor off-diagonals; symmetric, positive definite.")


# --------------------------------------------------------------------------------------------
# Mounts
# --------------------------------------------------------------------------------------------


class LocalAxes(_Model):
    """Local mount axes ``u`` and ``w`` in global axes; ``v = w x u``.

    Lengths do not matter; the two must be perpendicular (|u_hat . w_hat| < 1e-6).
    """

    u: Direction = Field(description="Local u axis in global coordinates (any non-zero length).")
    w: Direction = Field(description="Local w axis in global coordinates, perpendicular to u; v = w x u.")

    @model_validator(mode="after")
    def _perpendicular(self) -> LocalAxes:
        u = np.asarray(self.u) / np.linalg.norm(self.u)
        w = np.asarray(self.w) / np.linalg.norm(self.w)
        if np.linalg.norm(np.cross(u, w)) <= _PARALLEL_TOL:
            raise _fail("u and w are parallel (they must be perpendicular)")
        cos = float(np.dot(u, w))
        if abs(cos) >= _PERPENDICULAR_TOL:
            angle = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
            raise _fail(
                f"u and w are not perpendicular: the angle between them is {angle:.6g} deg "
                f"(|u_hat . w_hat| = {abs(cos):.3g}, must be < {_PERPENDICULAR_TOL:g})"
            )
        return self


class RubberMount(_Model):
    """A rubber mount, elastic in three local axes ``u, v, w`` (``v = w x u``).

    ``position`` is the elastic centre in m, shared by both bodies. Per local axis
    (order u, v, w): ``k0`` the initial stiffness in N/m, ``lmax`` a deflection in m,
    ``fmax`` the force at ``lmax`` in N and ``n`` the exponent of the law
    ``f(l) = k0*l + a*sign(l)*|l|^n`` with ``a = (fmax - k0*lmax)/lmax^n`` (>= 0: stiffening).
    A scalar ``n`` in the file applies to all three axes; it is stored as a 3-tuple.
    ``beta`` is the dynamic-to-static stiffness ratio and ``loss_angle_deg`` the loss angle
    in degrees (hysteretic damping, ``eta = tan(loss angle)``).
    """

    name: Name = Field(description="The mount's name, unique among the mounts (used in paths such as mounts.LHM.k0[2]).")
    kind: Literal["rubber"] = Field(description="Mount kind: rubber (three local axes).")
    position: Position = Field(description="Elastic centre [x, y, z], m, shared by both bodies (unloaded system).")
    axes: LocalAxes = Field(description="The local axes u and w in global coordinates; v = w x u.")
    k0: PositiveVec3 = Field(description="Initial stiffness per local axis (u, v, w), N/m (> 0).")
    lmax: PositiveVec3 = Field(description="Deflection per local axis at which the force is fmax, m (> 0).")
    fmax: PositiveVec3 = Field(description="Force at lmax per local axis, N (>= k0*lmax unless softening).")
    n: ExponentVec3 = Field(description="Exponent of the nonlinear term (>= 1); one number applies to all three axes.")
    beta: Positive = Field(description="Dynamic-to-static stiffness ratio: the dynamic stiffness is beta*k_t (> 0).")
    loss_angle_deg: LossAngle = Field(description="Loss angle of the hysteretic damping, degrees (0 <= phi < 90); eta = tan(phi).")
    softening: SofteningMeant = False

    @model_validator(mode="after")
    def _stiffening(self) -> RubberMount:
        problems = []
        for i in range(3):
            reason = None if self.softening else softening_reason(self.k0[i], self.lmax[i], self.fmax[i])
            if reason:
                problems.append((("fmax", i), reason, self.fmax[i]))
        _raise_at("RubberMount", problems)
        return self

    @property
    def n3(self) -> tuple[float, float, float]:
        """The exponent per local axis (u, v, w); the same as ``n``."""
        return self.n

    def rotation(self) -> np.ndarray:
        """R = [u v w] as columns, shape (3, 3): local to global, with u, w normalised.

        The local deflection of the mount is ``l = R^T d`` for a global relative motion d.
        """
        u = np.asarray(self.axes.u, dtype=float)
        w = np.asarray(self.axes.w, dtype=float)
        u = u / np.linalg.norm(u)
        w = w / np.linalg.norm(w)
        return np.column_stack([u, np.cross(w, u), w])


MAX_NET_UNITS = 6


class FittedCurve(_Model):
    """A fitted frequency curve of seed 000's forms, ω in rad/s:
    ``power_law`` ``b1·ω^b2``, ``logarithmic`` ``s1·ln ω + s2``, or ``sigmoid_net``
    ``Σ d1_i/(1 + exp(d2_i ω + d3_i)) + d4`` (at most 6 units)."""

    form: Literal["power_law", "logarithmic", "sigmoid_net"] = Field(description="Curve form: power_law b1*ω^b2, logarithmic s1*ln(ω) + s2, or sigmoid_net Σ d1/(1 + exp(d2 ω + d3)) + d4 (ω in rad/s).")
    b1: Num | None = Field(None, description="power_law: coefficient b1.")
    b2: Num | None = Field(None, description="power_law: exponent b2.")
    s1: Num | None = Field(None, description="logarithmic: slope s1.")
    s2: Num | None = Field(None, description="logarithmic: offset s2.")
    d1: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(None, description="sigmoid_net: output weights (1-6 units).")
    d2: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(None, description="sigmoid_net: input weights, s/rad (as many as d1).")
    d3: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(None, description="sigmoid_net: biases (as many as d1).")
    d4: Num | None = Field(None, description="sigmoid_net: output offset.")

    @model_validator(mode="after")
    def _parameters(self) -> "FittedCurve":
        need = {"power_law": ("b1", "b2"), "logarithmic": ("s1", "s2"), "sigmoid_net": ("d1", "d2", "d3", "d4")}[self.form]
        missing = [k for k in need if getattr(self, k) is None]
        extra = [k for k in ("b1", "b2", "s1", "s2", "d1", "d2", "d3", "d4") if k not in need and getattr(self, k) is not None]
        problems = [((k,), f"field required for form {self.form!r}", None) for k in missing]
        problems += [((k,), f"not a parameter of form {self.form!r}", getattr(self, k)) for k in extra]
        if self.form == "sigmoid_net" and not missing and not len(self.d1) == len(self.d2) == len(self.d3) >= 1:
            problems.append((("d1",), "d1, d2 and d3 must have the same length (1 to 6 units)", self.d1))
        _raise_at("FittedCurve", problems)
        return self


class FittedAxis(_Model):
    """Measured dynamic stiffness ``K(ω) + iωC(ω)`` of one local axis (K in N/m, C in N·s/m)."""

    axis: Literal["u", "v", "w"] = Field(description="The local axis whose dynamic stiffness is fitted: u, v or w.")
    stiffness: FittedCurve = Field(description="Fitted dynamic stiffness K(ω), N/m.")
    damping: FittedCurve = Field(description="Fitted damping C(ω), N*s/m.")


#: A rubber mount's local axes, in the order of their index in the mount arrays.
LOCAL_AXES = ("u", "v", "w")
#: The local axes of a rubber mount an effect's ``axis`` names.
AXES_OF = {"u": ("u",), "v": ("v",), "w": ("w",), "all": LOCAL_AXES}


class FittedMount(RubberMount):
    """A rubber mount whose dynamic stiffness on the ``fits`` axes is a fitted lab curve
    ``K(ω) + iωC(ω)`` (seed 000), replacing ``β k_t (1 + i tan φ)`` there; the static law
    (k0, lmax, fmax, n) still gives the working points, and the other axes behave as rubber."""

    kind: Literal["fitted"] = Field(description="Mount kind: fitted (a rubber mount with lab-fitted axes).")  # type: ignore[assignment]
    fits: Annotated[list[FittedAxis], Field(min_length=1, max_length=3)] = Field(description="Lab-fitted curves K(ω) + iωC(ω), one per fitted local axis (1-3, each axis once).")

    @model_validator(mode="after")
    def _distinct_axes(self) -> "FittedMount":
        axes = [f.axis for f in self.fits]
        if len(set(axes)) != len(axes):
            _raise_at("FittedMount", [(("fits",), f"each axis at most once (got {axes})", axes)])
        return self


class RodMount(_Model):
    """A torque rod, stiff only along its ``axis`` (any non-zero length, in global axes).

    ``position`` in m; scalar ``k0`` (N/m), ``lmax`` (m), ``fmax`` (N), ``n`` with the same
    force law as :class:`RubberMount`; ``beta`` and ``loss_angle_deg`` likewise.
    """

    name: Name = Field(description="The mount's name, unique among the mounts.")
    kind: Literal["rod"] = Field(description="Mount kind: rod (a torque rod, stiff only along its axis).")
    position: Position = Field(description="Elastic centre [x, y, z], m, shared by both bodies (unloaded system).")
    axis: Direction = Field(description="The rod's axis in global coordinates (any non-zero length).")
    k0: Positive = Field(description="Initial axial stiffness, N/m (> 0).")
    lmax: Positive = Field(description="Axial deflection at which the force is fmax, m (> 0).")
    fmax: Positive = Field(description="Axial force at lmax, N (>= k0*lmax unless softening).")
    n: Exponent = Field(description="Exponent of the nonlinear term (>= 1).")
    beta: Positive = Field(description="Dynamic-to-static stiffness ratio (> 0).")
    loss_angle_deg: LossAngle = Field(description="Loss angle of the hysteretic damping, degrees (0 <= phi < 90).")
    softening: SofteningMeant = False

    @model_validator(mode="after")
    def _stiffening(self) -> RodMount:
        reason = None if self.softening else softening_reason(self.k0, self.lmax, self.fmax)
        _raise_at("RodMount", [(("fmax",), reason, self.fmax)] if reason else [])
        return self

    def unit_axis(self) -> np.ndarray:
        """The rod axis as a unit vector in global axes, shape (3,)."""
        a = np.asarray(self.axis, dtype=float)
        return a / np.linalg.norm(a)


Mount = Annotated[RubberMount | FittedMount | RodMount, Field(discriminator="kind")]
_MOUNT_KINDS = ("rubber", "fitted", "rod")



# --------------------------------------------------------------------------------------------
# Added physical effects (written by the model-gap workflow; see docs/model-gap.md)
# --------------------------------------------------------------------------------------------

MAX_EFFECTS = 32
AxisName = Literal["u", "v", "w", "axial", "all"]


class _MountTarget(_Model):
    """An effect on one ``mount``, or on a group of ``mounts`` that share it (one rubber
    compound from one supplier: the same law and the same parameters on every member)."""

    mount: Name | None = Field(None, description="The one mount the effect acts on (give mount or mounts).")
    mounts: Annotated[list[Name], Field(min_length=2, max_length=MAX_MOUNTS)] | None = Field(None, description="A group of 2-64 mounts that share the effect: one compound, the same parameters (give mount or mounts).")

    @model_validator(mode="after")
    def _one_target(self) -> "_MountTarget":
        if (self.mount is None) == (self.mounts is None):
            raise _fail("give either mount (one mount) or mounts (a group of them), not both"
                        if self.mount is not None else "field required: mount (one mount) or mounts (a group of them)")
        if self.mounts is not None and len(set(self.mounts)) != len(self.mounts):
            raise _fail(f"mounts: a mount is named twice ({', '.join(self.mounts)})")
        return self

    @property
    def targets(self) -> list[str]:
        """The mounts the effect acts on."""
        return [self.mount] if self.mount is not None else list(self.mounts or [])


class FrequencyStiffening(_MountTarget):
    """Rubber dynamic stiffness rising with frequency on every axis of ``mount`` (or of every
    member of ``mounts``, one compound).

    ``model: power_law``: the magnitude grows as ``k(f) = k·(f/reference_hz)^exponent``, the
    loss angle stays. ``model: fractional_zener`` (the fractional-derivative standard linear
    solid, e.g. Pritz 1996): ``k(f) = k·Z(f)/|Z(reference_hz)|`` with
    ``Z(f) = (1 + strength·(i f/relaxation_hz)^order)/(1 + (i f/relaxation_hz)^order)``, so
    the stiffness and the loss angle both rise through the relaxation; ``strength`` is the
    ratio of the high- to the low-frequency modulus and ``order = 1`` the classical standard
    linear solid. Either way the stiffness magnitude at ``reference_hz`` is ``scale`` times
    the mount's (1: the model is right there); the power law adds no loss, the relaxation
    adds its phase to the mount's loss angle. ``anchor: complex`` (fractional Zener only)
    divides by the complex ``Z(reference_hz)`` instead: the mount's stiffness *and* loss
    angle hold at ``reference_hz``, as they do at the frequency of a lab test."""

    type: Literal["frequency_stiffening"] = Field(description="Effect type: frequency_stiffening.")
    model: Literal["power_law", "fractional_zener"] = Field("power_law", description="Frequency law: power_law (magnitude only) or fractional_zener (stiffness and loss angle rise through a relaxation).")
    exponent: Annotated[Num, Field(ge=0, le=1)] = Field(0.0, description="power_law: k(f) = scale*k*(f/reference_hz)^exponent (0-1).")
    reference_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(10.0, description="Where the stiffness magnitude is scale times the mount's, Hz.")
    scale: Annotated[Num, Field(gt=0, le=100)] = Field(1.0, description="Stiffness magnitude at reference_hz over the mount's (1: the model is right there).")
    strength: Annotated[Num, Field(ge=1, le=100)] = Field(1.0, description="fractional_zener: ratio of the high- to the low-frequency modulus (1-100).")
    relaxation_hz: Annotated[Num, Field(gt=0, le=1e5)] = Field(100.0, description="fractional_zener: relaxation frequency, Hz.")
    order: Annotated[Num, Field(gt=0, le=1)] = Field(1.0, description="fractional_zener: order of the fractional derivative (0-1; 1 is the standard linear solid).")
    anchor: Literal["magnitude", "complex"] = Field("magnitude", description="fractional_zener: what holds at reference_hz: the stiffness magnitude (magnitude) or the complex stiffness, loss angle included (complex).")


class MountStiffnessScale(_MountTarget):
    """A stiffness of ``mount`` (or of each of ``mounts``) on ``axis`` differing from the
    model's by the factor ``scale``.

    ``static: false``: the in-vehicle dynamic stiffness differs from the lab's (preload,
    amplitude, temperature); the working point stays. ``static: true``: the whole
    force–deflection law scales (``k0`` and ``fmax``: a harder or softer rubber, another
    batch), so the static load shares and working points move too, and the tangent
    stiffness follows the law at the new deflection."""

    type: Literal["mount_stiffness_scale"] = Field(description="Effect type: mount_stiffness_scale.")
    axis: AxisName = Field("all", description="Local axis scaled: u, v, w, axial (rods) or all.")
    scale: Annotated[Num, Field(gt=0, le=100)] = Field(description="Factor on the stiffness on that axis (> 0, <= 100).")
    static: bool = Field(False, description="true: the whole force law (k0 and fmax) scales, so the working point moves; false: only the dynamic stiffness at the working point.")


class Damping(_MountTarget):
    """A loss-angle error of ``mount`` or of each of ``mounts`` (``loss_angle_delta_deg``
    added to the mount's), or viscous
    instead of hysteretic damping (``model: viscous``: the loss grows as f/reference_hz and
    equals the hysteretic one at reference_hz)."""

    type: Literal["damping"] = Field(description="Effect type: damping.")
    loss_angle_delta_deg: Annotated[Num, Field(gt=-90, lt=90)] = Field(0.0, description="Added to the mount's loss angle, degrees (-90 to 90).")
    model: Literal["hysteretic", "viscous"] = Field("hysteretic", description="hysteretic (a loss-angle error) or viscous (the loss grows as f/reference_hz).")
    reference_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(10.0, description="viscous: where the loss equals the hysteretic one, Hz.")


class HydraulicMount(_Model):
    """An inertia-track fluid path in parallel with the rubber of ``mount`` on ``axis``:
    ``k_f(ω) = k_c (k_2 + iωc − ω²m) / (k_c + k_2 + iωc − ω²m)`` with the effective fluid mass
    m (kg), track damping c (N·s/m), the (upper) chamber's bulge stiffness k_c (N/m, with a
    hysteretic loss angle: ``k_c (1 + i·tan φ_c)``) and the lower chamber's k_2 (N/m, 0 = a
    free bellows), as in the lumped model of the hydraulic-mount
    seed paper (its eqs. 1–3, decoupler closed). The fluid resonance is
    ``sqrt((k_c + k_2)/m)/2π``."""

    type: Literal["hydraulic_mount"] = Field(description="Effect type: hydraulic_mount.")
    mount: Name = Field(description="The mount with the fluid path.")
    axis: Literal["u", "v", "w", "axial"] = Field("w", description="Local axis of the fluid path: u, v, w or axial.")
    fluid_mass: Annotated[Num, Field(gt=0, le=1e4)] = Field(description="Effective fluid mass m of the inertia track, kg.")
    track_damping: Annotated[Num, Field(ge=0, le=1e7)] = Field(description="Inertia-track damping c, N*s/m.")
    chamber_stiffness: Annotated[Num, Field(gt=0, le=1e9)] = Field(description="Bulge stiffness k_c of the (upper) chamber, N/m.")
    lower_chamber_stiffness: Annotated[Num, Field(ge=0, le=1e9)] = Field(0.0, description="Stiffness k_2 of the lower chamber, N/m (0: a free bellows).")
    chamber_loss_angle_deg: LossAngle = Field(0.0, description="Hysteretic loss angle of the chamber stiffness, degrees.")


class BracketCompliance(_Model):
    """A body-side bracket of ``stiffness`` (N/m, per local axis or one value) in series
    with ``mount``, with a hysteretic ``loss_angle_deg`` and the ``mass`` (kg) that moves with
    the node between the rubber and the bracket. The mount's force is the one between the
    rubber and the bracket (a load cell there). ``body_side_sensors`` says where the
    accelerometers at the mount's chassis side sit: on the ``body`` at the bracket's foot (the
    mount's chassis-side point, as without a bracket) or on the ``bracket`` beside the rubber,
    where they also see the bracket's deflection."""

    type: Literal["bracket_compliance"] = Field(description="Effect type: bracket_compliance.")
    mount: Name = Field(description="The mount the bracket is in series with.")
    stiffness: Annotated[PositiveVec3, BeforeValidator(_broadcast3)] = Field(description="Bracket stiffness per local axis, N/m (one number: all three).")
    loss_angle_deg: LossAngle = Field(0.0, description="Hysteretic loss angle of the bracket, degrees.")
    mass: Annotated[Num, Field(ge=0, le=1000)] = Field(0.0, description="Mass of the node between rubber and bracket, kg.")
    body_side_sensors: Literal["body", "bracket"] = Field("body", description="Where the mount's chassis-side accelerometers sit: body (the bracket's foot) or bracket (beside the rubber).")


class BodyMode(_Model):
    """A flexible chassis mode: modal coordinate with unit modal mass, natural frequency
    ``frequency_hz`` and viscous ``damping_ratio``, and mode-shape ``participation``
    (m per unit modal coordinate, global x, y, z) at named chassis points, at the
    chassis side of named mounts and at the chassis end of named suspension corners (others
    0). At a corner the mode moves the spring and damper to ground, so they act on the mode
    and couple it to the rigid chassis."""

    type: Literal["body_mode"] = Field(description="Effect type: body_mode.")
    frequency_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(description="Natural frequency of the chassis mode, Hz.")
    damping_ratio: Annotated[Num, Field(gt=0, le=1)] = Field(description="Viscous damping ratio of the mode (0-1].")
    participation: Annotated[dict[Name, Vec3], Field(max_length=MAX_POINTS + MAX_MOUNTS)] = Field(description="Mode shape per unit modal coordinate [x, y, z], m, at named chassis points, mounts (chassis side) and suspension corners; others 0.")


class PowertrainInertia(_Model):
    """Errors in the powertrain's mass (``mass_scale``), inertia tensor and CG (``cg_offset``
    m; the coordinates stay at the nominal CG).

    The tensor is corrected as a whole (``inertia_scale``) and per principal axis
    (``second_moment_scales``, along the nominal principal axes, in ascending order of the
    principal moments). The per-axis factors scale the principal second moments of the mass,
    ``S_i = ∫ x_i² dm = (λ_j + λ_k − λ_i)/2``, from which ``λ_i = S_j + S_k``: any positive
    factors keep a physical rigid body (positive definite, triangle inequality).
    ``principal_axes_rotation_deg`` turns the corrected tensor's principal axes by a rotation
    vector (degrees, global axes): ``J ← R J Rᵀ`` keeps the principal moments, so the body
    stays physical, and changes the products of inertia."""

    type: Literal["powertrain_inertia"] = Field(description="Effect type: powertrain_inertia.")
    mass_scale: Annotated[Num, Field(gt=0, le=10)] = Field(1.0, description="Factor on the powertrain mass.")
    inertia_scale: Annotated[Num, Field(gt=0, le=10)] = Field(1.0, description="Factor on the whole inertia tensor.")
    second_moment_scales: Annotated[tuple[Annotated[Num, Field(gt=0, le=10)], Annotated[Num, Field(gt=0, le=10)],
                                          Annotated[Num, Field(gt=0, le=10)]],
                                    _fixed_length(3, "a list of 3 numbers")] = Field(
        (1.0, 1.0, 1.0), description="Factors on the principal second moments of the mass, along the nominal principal axes "
                                     "in ascending order of the principal moments.")
    principal_axes_rotation_deg: Vec3 = Field((0.0, 0.0, 0.0), description="Rotation vector turning the corrected tensor's principal axes [x, y, z], degrees, global axes.")
    cg_offset: Vec3 = Field((0.0, 0.0, 0.0), description="Offset of the true CG from the nominal one [x, y, z], m (the coordinates stay at the nominal CG).")


class Excitation(_Model):
    """A gas-torque amplitude (``gas_torque_scale``) or phase error, or a missing order-2
    force component: ``extra_force_ratio`` times the vertical shaking force amplitude
    along global x, y, z at the engine centre."""

    type: Literal["excitation"] = Field(description="Effect type: excitation.")
    gas_torque_scale: Annotated[Num, Field(ge=0, le=100)] = Field(1.0, description="Factor on the order-2 gas torque amplitude.")
    gas_phase_delta_deg: Annotated[Num, Field(ge=-360, le=360)] = Field(0.0, description="Added to the gas torque's phase, degrees.")
    extra_force_ratio: Vec3 = Field((0.0, 0.0, 0.0), description="Extra order-2 force at the engine centre along global x, y, z, as a fraction of the vertical shaking force amplitude.")


class ExtraPath(_Model):
    """A driveshaft or exhaust path: a linear spring between powertrain and chassis at
    ``position`` with stiffness ``k`` (N/m, global x, y, z) and a hysteretic loss angle. It
    acts in the dynamics only: it is connected to the powertrain after the powertrain has
    settled on its mounts, so it carries no static load."""

    type: Literal["extra_path"] = Field(description="Effect type: extra_path.")
    name: Name = Field(description="The path's name (not a mount's).")
    position: Position = Field(description="Where the spring connects both bodies [x, y, z], m.")
    k: NonNegativeVec3 = Field(description="Stiffness along global x, y, z, N/m (>= 0).")
    loss_angle_deg: LossAngle = Field(0.0, description="Hysteretic loss angle, degrees.")


Effect = Annotated[
    FrequencyStiffening | MountStiffnessScale | Damping | HydraulicMount | BracketCompliance
    | BodyMode | PowertrainInertia | Excitation | ExtraPath,
    Field(discriminator="type"),
]
EFFECT_TYPES = ("frequency_stiffening", "mount_stiffness_scale", "damping", "hydraulic_mount",
                "bracket_compliance", "body_mode", "powertrain_inertia", "excitation", "extra_path")

# --------------------------------------------------------------------------------------------
# The rest of the system
# --------------------------------------------------------------------------------------------


class SuspensionCorner(_Model):
    """A corner from the chassis to ground at ``position`` (m), with diagonal stiffness
    ``k`` (N/m) and damping ``c`` (N*s/m) in global x, y, z."""

    name: Name = Field(description="The corner's name, unique among the corners.")
    position: Position = Field(description="Where the corner acts on the chassis [x, y, z], m.")
    k: NonNegativeVec3 = Field(description="Stiffness to ground along global x, y, z, N/m (>= 0).")
    c: NonNegativeVec3 = Field(description="Viscous damping to ground along global x, y, z, N*s/m (>= 0).")


class Engine(_Model):
    """Excitation data of an in-line four (order 2 only).

    ``reciprocating_mass`` per cylinder in kg, ``crank_radius`` r in m, ``rod_ratio``
    lambda = r/l, ``centre`` (m) where the free force acts along ``cylinder_axis``,
    ``gas_torque_order2`` amplitude in N*m with phase ``gas_torque_phase_deg`` (degrees),
    ``idle_rpm`` in rev/min and ``idle_mean_torque`` in N*m about the crank axis.
    """

    cylinders: Integer = Field(4, description="Number of cylinders: 4 (in-line four, order 2).")
    reciprocating_mass: NonNegative = Field(description="Reciprocating mass per cylinder, kg.")
    crank_radius: NonNegative = Field(description="Crank radius r, m.")
    rod_ratio: Annotated[Num, Field(gt=0, lt=1)] = Field(description="lambda = r/l, crank radius over connecting-rod length (0-1).")
    centre: Position = Field(description="Where the free shaking force acts [x, y, z], m.")
    cylinder_axis: Direction = Field(description="Direction of the shaking force (any non-zero length).")
    gas_torque_order2: Num = Field(description="Amplitude of the order-2 gas torque about the crank axis, N*m.")
    gas_torque_phase_deg: Num = Field(0.0, description="Phase of the gas torque against the shaking force, degrees.")
    idle_rpm: Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)] = Field(description="Idle speed, rev/min: where point_accel_db is taken.")
    idle_mean_torque: Num = Field(description="Mean crank torque at idle, N*m: it sets the idle working point of all dynamics.")

    @field_validator("cylinders")
    @classmethod
    def _inline_four(cls, v: int) -> int:
        if v != 4:
            raise _fail(
                f"must be 4 (got {v}): only in-line four order-2 excitation is modelled"
            )
        return v


class Point(_Model):
    """A named response point on a body, ``position`` in m (global axes)."""

    name: Name = Field(description="The point's name, unique among the points.")
    body: Literal["powertrain", "chassis"] = Field(description="The body the point moves with: powertrain or chassis.")
    position: Position = Field(description="The point's position [x, y, z], m.")


class LoadCase(_Model):
    """A static load case: ``torque`` about the crank axis in N*m (right-hand rule) and
    ``accel_g``, the vehicle acceleration in g (x, y, z) on top of gravity."""

    name: Name = Field(description="The load case's name, unique among the load cases.")
    torque: Num = Field(description="Torque about the crank axis, N*m (right-hand rule).")
    accel_g: Vec3 = Field(description="Vehicle acceleration along x, y, z in g, on top of gravity.")


class SystemSpec(_Model):
    """A whole ``mountopt.system/1`` file. SI units, ISO 8855 axes (see the module doc)."""

    format: Literal["mountopt.system/1"] = Field(description="The format and its version: mountopt.system/1.")
    name: Label = Field(description="The system's name.")
    notes: str | None = Field(None, description="Free text.")
    powertrain: Powertrain = Field(description="The powertrain rigid body.")
    chassis: Chassis = Field(description="The chassis rigid body.")
    mounts: Annotated[list[Mount], _bounded_list("mounts", MAX_MOUNTS, required=True)] = Field(description="The mounts between powertrain and chassis (1-64).")
    suspension: Annotated[list[SuspensionCorner], _bounded_list("suspension corners", MAX_SUSPENSION)] = Field(description="Corners from the chassis to ground (at most 64).")
    engine: Engine = Field(description="Excitation data of the engine.")
    points: Annotated[list[Point], _bounded_list("points", MAX_POINTS)] = Field(description="Named response points (at most 256).")
    load_cases: Annotated[list[LoadCase], _bounded_list("load cases", MAX_LOAD_CASES)] = Field(description="Static load cases (at most 64).")
    effects: Annotated[list[Effect], _bounded_list("effects", MAX_EFFECTS)] = Field(default_factory=list, description="Added physical effects (at most 32), written by the model-gap workflow.")

    @model_validator(mode="after")
    def _effect_references(self) -> "SystemSpec":
        mounts = {m.name: m for m in self.mounts}
        on_powertrain = {p.name for p in self.points if p.body == "powertrain"}
        known = set(mounts) | {p.name for p in self.points} | {c.name for c in self.suspension}
        problems = []
        for i, effect in enumerate(self.effects):
            group = isinstance(effect, _MountTarget) and effect.mounts is not None
            targets = effect.targets if isinstance(effect, _MountTarget) else [getattr(effect, "mount", None)]
            for k, target in enumerate(targets):
                at = ("effects", i, "mounts", k) if group else ("effects", i, "mount")
                if target is not None and target not in mounts:
                    problems.append((at, f"no mount {_show(target)} (mounts: {', '.join(mounts)})", target))
                elif target is not None and isinstance(mounts[target], RodMount) and getattr(effect, "axis", "axial") not in ("axial", "all"):
                    problems.append((("effects", i, "axis"), f"mount {target} is a rod: use axis 'axial'", effect.axis))
                elif target is not None and isinstance(mounts[target], RubberMount) and getattr(effect, "axis", "all") == "axial":
                    problems.append((("effects", i, "axis"), f"mount {target} is a rubber mount: use u, v, w or all", effect.axis))
                if target in mounts and isinstance(mounts[target], FittedMount) and isinstance(
                        effect, (MountStiffnessScale, Damping, FrequencyStiffening)):
                    axes = set(AXES_OF[getattr(effect, "axis", "all")])
                    fitted = {f.axis for f in mounts[target].fits}
                    if axes <= fitted:  # a lab curve is the whole dynamic stiffness of its axis
                        problems.append((at, f"mount {target} is fitted on axis {', '.join(sorted(axes))}: "
                                         f"its lab curve K(ω) + iωC(ω) replaces the rubber law there, so {effect.type} "
                                         "would do nothing", target))
            if isinstance(effect, BodyMode):
                for name in effect.participation:
                    if name not in known:
                        problems.append((("effects", i, "participation", name), "no mount, point or suspension corner of that name", name))
                    elif name in on_powertrain:  # the response would add the chassis mode to it
                        problems.append((("effects", i, "participation", name),
                                         "is a powertrain point: a chassis mode moves chassis points only", name))
            if isinstance(effect, ExtraPath) and effect.name in mounts:
                problems.append((("effects", i, "name"), f"{effect.name!r} is already a mount name", effect.name))
        _raise_at("SystemSpec", problems)
        return self

    @field_validator("mounts", "suspension", "points", "load_cases")
    @classmethod
    def _names_unique(cls, items: list, info) -> list:
        return _unique_names(items, info.field_name)

    def mount_by_name(self, name: str) -> RubberMount | RodMount:
        """The mount called ``name``; KeyError if there is none."""
        for m in self.mounts:
            if m.name == name:
                return m
        raise KeyError(f"no mount named {name!r}")


# --------------------------------------------------------------------------------------------
# Parsing and error reports
# --------------------------------------------------------------------------------------------


def _path(loc: tuple) -> str:
    """``('mounts', 1, 'k0', 2)`` -> ``mounts[1].k0[2]``; the union tag is dropped."""
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        # pydantic puts the discriminator tag after the list index; it is not in the file.
        if i >= 2 and isinstance(loc[i - 1], int) and (
            (loc[i - 2] == "mounts" and part in _MOUNT_KINDS) or (loc[i - 2] == "effects" and part in EFFECT_TYPES)
        ):
            continue
        text = str(part)
        if not text.isprintable() or len(text) > 80:
            text = _show(text, 80)
        out += f".{text}" if out else text
    return out or "(top level)"


def error_reason(err: dict) -> str:
    """The reason of one pydantic error (an item of ``ValidationError.errors()``), worded as
    the system file's messages: ``must be > 0 (got -5.0)``, ``field required``."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "missing":
        return "field required"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, key = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
                   "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}[kind]
        return f"must be {op} {ctx[key]} (got {_show(value)})"
    if kind == "literal_error":
        return f"must be {ctx.get('expected')} (got {_show(value)})"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be an object (got {_show(value)})"
    if kind in ("too_long", "too_short"):
        bound = ctx["max_length"] if kind == "too_long" else ctx["min_length"]
        return (f"must have at {'most' if kind == 'too_long' else 'least'} {bound} "
                f"{'entry' if bound == 1 else 'entries'} (got {ctx['actual_length']})")
    if kind in ("string_too_long", "string_too_short"):
        bound = ctx["max_length"] if kind == "string_too_long" else ctx["min_length"]
        length = len(value) if isinstance(value, str) else "?"
        return (f"must have at {'most' if kind == 'string_too_long' else 'least'} {bound} "
                f"character{'' if bound == 1 else 's'} (got {length})")
    if kind == "string_type":
        return f"must be a string (got {_show(value)})"
    if kind == "union_tag_not_found":
        if ctx.get("discriminator") == "'type'":
            return f"field required (one of {', '.join(EFFECT_TYPES)})"
        return "field required (one of 'rubber', 'fitted', 'rod')"
    if kind == "union_tag_invalid":
        if ctx.get("discriminator") == "'type'":
            return f"unknown effect type {_show(ctx.get('tag'))} (one of {', '.join(EFFECT_TYPES)})"
        return f"must be 'rubber', 'fitted' or 'rod' (got {_show(ctx.get('tag'))})"
    msg = err["msg"].removeprefix("Value error, ").replace("Input should be", "must be")
    return msg[:1].lower() + msg[1:]


def format_validation_errors(exc: ValidationError) -> list[str]:
    """One ``"path: reason"`` line for every error in a pydantic ValidationError."""
    lines = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        if err["type"] in ("union_tag_not_found", "union_tag_invalid"):
            # the problem is the tag field, not the whole mount or effect
            loc += ("type",) if (err.get("ctx") or {}).get("discriminator") == "'type'" else ("kind",)
        lines.append(f"{_path(loc)}: {error_reason(err)}")
    return lines


#: What reads each mountopt document format.
FORMAT_READERS = {
    "mountopt.system/1": "`mountopt evaluate` and POST /api/evaluate",
    "mountopt.study/1": "`mountopt study run` and POST /api/studies",
    "mountopt.measurement/1": "`mountopt gap` and POST /api/gap",
    "mountopt.ride/1": "`mountopt ride` and POST /api/ride",
}


def other_format_error(data: object, expected: str) -> str | None:
    """One line when ``data`` is another mountopt format than ``expected`` (instead of a
    wall of "field required" lines), else None."""
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != expected and isinstance(fmt, str) and fmt in FORMAT_READERS:
        return f"format: this is a {fmt} document, not a {expected} one: {FORMAT_READERS[fmt]} read it"
    return None


def parse_system(data: object) -> SystemSpec:
    """Validate a decoded JSON object as a system file.

    Raises SystemFileError listing every problem found (up to MAX_REPORTED_ERRORS lines).
    """
    if not isinstance(data, dict):
        raise SystemFileError([f"(top level): must be a JSON object (got {type(data).__name__})"])
    if (wrong := other_format_error(data, "mountopt.system/1")) is not None:
        raise SystemFileError([wrong])
    try:
        return SystemSpec.model_validate(data)
    except ValidationError as exc:
        lines = format_validation_errors(exc)
        if len(lines) > MAX_REPORTED_ERRORS:
            more = len(lines) - MAX_REPORTED_ERRORS
            lines = lines[:MAX_REPORTED_ERRORS] + [f"(top level): {more} more errors not shown"]
        raise SystemFileError(lines) from None


def read_json_file(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> Any:
    """The decoded JSON document in ``path`` (UTF-8, a BOM allowed, at most ``max_bytes``);
    ValueError with a one-line reason naming the file or the line otherwise."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"{path}: could not read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise ValueError(f"{path}: could not read (larger than {max_bytes} bytes)")
    try:
        return json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: could not read (not UTF-8: {exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"line {exc.lineno} column {exc.colno}: invalid JSON: {exc.msg}") from None
    except ValueError as exc:  # e.g. an integer with too many digits
        raise ValueError(f"{path}: invalid JSON: {exc}") from None
    except RecursionError:
        raise ValueError(f"{path}: invalid JSON: nested too deeply") from None


def error_in_file(error: str, prefix: str, file_name: str) -> str:
    """An error of a system file that another document names: ``"format: must be ..."`` ->
    ``"system.format: must be ... (in FILE)"``, so the field path stays first."""
    path, sep, reason = error.partition(": ")
    if not sep or path.startswith("(") or " " in path:
        return f"{prefix}: {error} (in {file_name})"
    return f"{prefix}.{path}: {reason} (in {file_name})"


def load_system_file(path: str | Path) -> SystemSpec:
    """Read a JSON system file and parse it; SystemFileError on any failure."""
    try:
        data = read_json_file(path)
    except ValueError as exc:
        raise SystemFileError([str(exc)]) from None
    return parse_system(data)
