"""The mounts of a system file: rubber, fitted (lab curves) and torque rods."""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from .spec_fields import (
    PARALLEL_TOL,
    PERPENDICULAR_TOL,
    Direction,
    Exponent,
    ExponentVec3,
    LossAngle,
    Name,
    Num,
    Position,
    Positive,
    PositiveVec3,
    SpecModel,
    case,
    fail,
    fmt_number,
    raise_at,
    schema_rules,
)


#: ``"softening": true`` on a mount: fmax < k0*lmax is meant (docs/design.md, "Validation of input": refused "when a
#: softening curve was not meant"); its tangent falls with deflection, and a working point
#: past the peak has no equilibrium, which the physical checks then report.
SofteningMeant = Annotated[bool, Field(strict=True, description="fmax < k0*lmax is meant: a softening law")]


def softening_reason(k0: float, lmax: float, fmax: float) -> str | None:
    # Equality is the linear law; allow round-off in k0*lmax.
    linear = k0 * lmax
    if fmax < linear * (1.0 - 1e-12):
        return (
            f"fmax < k0*lmax gives a softening law (a < 0): fmax = {fmt_number(fmax)} N but "
            f'k0*lmax = {fmt_number(linear)} N; raise fmax or lower k0 or lmax, or set "softening": true if it is meant'
        )
    return None


class LocalAxes(SpecModel):
    """Local mount axes ``u`` and ``w`` in global axes; ``v = w x u``.

    Lengths do not matter; the two must be perpendicular (|u_hat . w_hat| < 1e-6).
    """

    u: Direction = Field(description="Local u axis in global coordinates (any non-zero length).")
    w: Direction = Field(description="Local w axis in global coordinates, perpendicular to u; v = w x u.")

    @model_validator(mode="after")
    def _perpendicular(self) -> LocalAxes:
        u = np.asarray(self.u) / np.linalg.norm(self.u)
        w = np.asarray(self.w) / np.linalg.norm(self.w)
        if np.linalg.norm(np.cross(u, w)) <= PARALLEL_TOL:
            raise fail("u and w are parallel (they must be perpendicular)")
        cos = float(np.dot(u, w))
        if abs(cos) >= PERPENDICULAR_TOL:
            angle = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
            raise fail(
                f"u and w are not perpendicular: the angle between them is {angle:.6g} deg "
                f"(|u_hat . w_hat| = {abs(cos):.3g}, must be < {PERPENDICULAR_TOL:g})"
            )
        return self


class RubberMount(SpecModel):
    """A rubber mount, elastic in three local axes ``u, v, w`` (``v = w x u``).

    ``position`` is the elastic centre in m, shared by both bodies. Per local axis
    (order u, v, w): ``k0`` the initial stiffness in N/m, ``lmax`` a deflection in m,
    ``fmax`` the force at ``lmax`` in N and ``n`` the exponent of the law
    ``f(l) = k0*l + a*sign(l)*|l|^n`` with ``a = (fmax - k0*lmax)/lmax^n`` (>= 0: stiffening).
    A scalar ``n`` in the file applies to all three axes; it is stored as a 3-tuple.
    ``beta`` is the dynamic-to-static stiffness ratio and ``loss_angle_deg`` the loss angle
    in degrees (hysteretic damping, ``eta = tan(loss angle)``).
    """

    name: Name = Field(
        description="The mount's name, unique among the mounts (used in paths such as mounts.LHM.k0[2])."
    )
    kind: Literal["rubber"] = Field(description="Mount kind: rubber (three local axes).")
    position: Position = Field(description="Elastic centre [x, y, z], m, shared by both bodies (unloaded system).")
    axes: LocalAxes = Field(description="The local axes u and w in global coordinates; v = w x u.")
    k0: PositiveVec3 = Field(description="Initial stiffness per local axis (u, v, w), N/m (> 0).")
    lmax: PositiveVec3 = Field(description="Deflection per local axis at which the force is fmax, m (> 0).")
    fmax: PositiveVec3 = Field(description="Force at lmax per local axis, N (>= k0*lmax unless softening).")
    n: ExponentVec3 = Field(description="Exponent of the nonlinear term (>= 1); one number applies to all three axes.")
    beta: Positive = Field(description="Dynamic-to-static stiffness ratio: the dynamic stiffness is beta*k_t (> 0).")
    loss_angle_deg: LossAngle = Field(
        description="Loss angle of the hysteretic damping, degrees (0 <= phi < 90); eta = tan(phi)."
    )
    softening: SofteningMeant = False

    @model_validator(mode="after")
    def _stiffening(self) -> RubberMount:
        problems = []
        for i in range(3):
            reason = None if self.softening else softening_reason(self.k0[i], self.lmax[i], self.fmax[i])
            if reason:
                problems.append((("fmax", i), reason, self.fmax[i]))
        raise_at("RubberMount", problems)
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
#: The parameters of each curve form, the others being left out.
FORM_PARAMETERS = {"power_law": ("b1", "b2"), "logarithmic": ("s1", "s2"), "sigmoid_net": ("d1", "d2", "d3", "d4")}
_CURVE_PARAMETERS = ("b1", "b2", "s1", "s2", "d1", "d2", "d3", "d4")


def _one_form(schema: dict) -> dict:
    """The schema's rule of FittedCurve._parameters: a form's parameters given, the others
    not; a sigmoid net's d1, d2, d3 of one length, 1 to MAX_NET_UNITS."""
    alternatives = []
    for form, need in FORM_PARAMETERS.items():
        absent = [k for k in _CURVE_PARAMETERS if k not in need]
        alternative = case(schema, given=need, absent=absent, where={"form": {"const": form}})
        if form != "sigmoid_net":
            alternatives.append(alternative)
            continue
        for units in range(1, MAX_NET_UNITS + 1):
            sized = {k: {**v, "minItems": units, "maxItems": units} for k, v in alternative["properties"].items()}
            alternatives.append(
                {
                    **alternative,
                    "properties": {**alternative["properties"], **{k: sized[k] for k in ("d1", "d2", "d3")}},
                }
            )
    return {"oneOf": alternatives}


class FittedCurve(SpecModel):
    """A fitted frequency curve of seed 000's forms, ω in rad/s:
    ``power_law`` ``b1·ω^b2``, ``logarithmic`` ``s1·ln ω + s2``, or ``sigmoid_net``
    ``Σ d1_i/(1 + exp(d2_i ω + d3_i)) + d4`` (at most 6 units)."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_one_form))

    form: Literal["power_law", "logarithmic", "sigmoid_net"] = Field(
        description="Curve form: power_law b1*ω^b2, logarithmic s1*ln(ω) + s2, or sigmoid_net Σ d1/(1 + exp(d2 ω + d3)) + d4 (ω in rad/s)."
    )
    b1: Num | None = Field(None, description="power_law: coefficient b1.")
    b2: Num | None = Field(None, description="power_law: exponent b2.")
    s1: Num | None = Field(None, description="logarithmic: slope s1.")
    s2: Num | None = Field(None, description="logarithmic: offset s2.")
    d1: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(
        None, description="sigmoid_net: output weights (1-6 units)."
    )
    d2: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(
        None, description="sigmoid_net: input weights, s/rad (as many as d1)."
    )
    d3: Annotated[list[Num], Field(max_length=MAX_NET_UNITS)] | None = Field(
        None, description="sigmoid_net: biases (as many as d1)."
    )
    d4: Num | None = Field(None, description="sigmoid_net: output offset.")

    @model_validator(mode="after")
    def _parameters(self) -> "FittedCurve":
        need = FORM_PARAMETERS[self.form]
        missing = [k for k in need if getattr(self, k) is None]
        extra = [k for k in _CURVE_PARAMETERS if k not in need and getattr(self, k) is not None]
        problems: list[tuple[tuple[str | int, ...], str, object]]
        problems = [((k,), f"field required for form {self.form!r}", None) for k in missing]
        problems += [((k,), f"not a parameter of form {self.form!r}", getattr(self, k)) for k in extra]
        if (
            self.form == "sigmoid_net"
            and not missing
            and not len(self.d1 or []) == len(self.d2 or []) == len(self.d3 or []) >= 1
        ):
            problems.append((("d1",), "d1, d2 and d3 must have the same length (1 to 6 units)", self.d1))
        raise_at("FittedCurve", problems)
        return self


class FittedAxis(SpecModel):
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
    fits: Annotated[list[FittedAxis], Field(min_length=1, max_length=3)] = Field(
        description="Lab-fitted curves K(ω) + iωC(ω), one per fitted local axis (1-3, each axis once)."
    )

    @model_validator(mode="after")
    def _distinct_axes(self) -> "FittedMount":
        axes = [f.axis for f in self.fits]
        if len(set(axes)) != len(axes):
            raise_at("FittedMount", [(("fits",), f"each axis at most once (got {axes})", axes)])
        return self


class RodMount(SpecModel):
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
        raise_at("RodMount", [(("fmax",), reason, self.fmax)] if reason else [])
        return self

    def unit_axis(self) -> np.ndarray:
        """The rod axis as a unit vector in global axes, shape (3,)."""
        a = np.asarray(self.axis, dtype=float)
        return a / np.linalg.norm(a)


Mount = Annotated[RubberMount | FittedMount | RodMount, Field(discriminator="kind")]
MOUNT_KINDS = ("rubber", "fitted", "rod")
