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

from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, ValidationError, field_validator, model_validator

from .effect_specs import (
    MAX_EFFECTS,
    BodyMode,
    Damping,
    Effect,
    ExtraPath,
    FrequencyStiffening,
    MountStiffnessScale,
    MountTarget,
)
from .mount_specs import AXES_OF, FittedMount, Mount, RodMount, RubberMount
from .spec_errors import format_validation_errors, other_format_error, read_json_file
from .spec_fields import (
    MAX_ENGINE_RPM,
    MAX_LOAD_CASES,
    MAX_MOUNTS,
    MAX_POINTS,
    MAX_REPORTED_ERRORS,
    MAX_SUSPENSION,
    Direction,
    Inertia,
    Integer,
    Label,
    Name,
    NonNegative,
    NonNegativeVec3,
    Num,
    Position,
    Positive,
    SpecModel,
    Vec3,
    bounded_list,
    fail,
    raise_at,
    show,
    unique_names,
)

FORMAT = "mountopt.system/1"


class SystemFileError(ValueError):
    """A system file that is malformed or physically impossible.

    ``errors`` holds one line per problem, ``"path: reason"``, for example
    ``"mounts[1].k0[2]: must be > 0 (got -5.0)"``.
    """

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("invalid system file:\n" + "\n".join("  " + e for e in self.errors))


def _system_reference(value: Any) -> Any:
    if isinstance(value, (str, dict)):
        return value
    raise fail(f"must be a system object or the file name of one (got {show(value)})")


#: A study's or an evaluate request's ``system``: a system document inline, or a file name.
#: One message for a wrong type (pydantic would give one per member of the union).
SystemReference = Annotated[str | dict[str, Any], BeforeValidator(_system_reference)]


class Powertrain(SpecModel):
    """The powertrain rigid body.

    ``mass`` in kg; ``cg`` in m (global, ISO 8855); ``inertia`` the 3x3 tensor about the CG
    in kg*m^2; ``crank_axis`` the direction of the crank torque (any non-zero length; positive
    torque turns about it by the right-hand rule).
    """

    mass: Positive = Field(description="Powertrain mass, kg (> 0).")
    cg: Position = Field(
        description="Centre of gravity [x, y, z], m, global axes (ISO 8855); the body's coordinates are taken here."
    )
    inertia: Inertia = Field(
        description="Inertia tensor about the CG, 3x3 kg*m^2, tensor off-diagonals (J_xy = -∫xy dm); symmetric, positive definite."
    )
    crank_axis: Direction = Field(
        description="Direction of the crank torque (any non-zero length); a positive torque turns about it by the right-hand rule."
    )

    def unit_crank_axis(self) -> np.ndarray:
        """The crank axis as a unit vector, shape (3,)."""
        a = np.asarray(self.crank_axis, dtype=float)
        return a / np.linalg.norm(a)


class Chassis(SpecModel):
    """The chassis (body) rigid body: ``mass`` in kg, ``cg`` in m, ``inertia`` in kg*m^2."""

    mass: Positive = Field(description="Chassis mass, kg (> 0).")
    cg: Position = Field(
        description="Centre of gravity [x, y, z], m, global axes; the body's coordinates are taken here."
    )
    inertia: Inertia = Field(
        description="Inertia tensor about the CG, 3x3 kg*m^2, tensor off-diagonals; symmetric, positive definite."
    )


class SuspensionCorner(SpecModel):
    """A corner from the chassis to ground at ``position`` (m), with diagonal stiffness
    ``k`` (N/m) and damping ``c`` (N*s/m) in global x, y, z."""

    name: Name = Field(description="The corner's name, unique among the corners.")
    position: Position = Field(description="Where the corner acts on the chassis [x, y, z], m.")
    k: NonNegativeVec3 = Field(description="Stiffness to ground along global x, y, z, N/m (>= 0).")
    c: NonNegativeVec3 = Field(description="Viscous damping to ground along global x, y, z, N*s/m (>= 0).")


class Engine(SpecModel):
    """Excitation data of an in-line four (order 2 only).

    ``reciprocating_mass`` per cylinder in kg, ``crank_radius`` r in m, ``rod_ratio``
    lambda = r/l, ``centre`` (m) where the free force acts along ``cylinder_axis``,
    ``gas_torque_order2`` amplitude in N*m with phase ``gas_torque_phase_deg`` (degrees),
    ``idle_rpm`` in rev/min and ``idle_mean_torque`` in N*m about the crank axis.
    """

    cylinders: Integer = Field(
        4, description="Number of cylinders: 4 (in-line four, order 2).", json_schema_extra={"enum": [4]}
    )
    reciprocating_mass: NonNegative = Field(description="Reciprocating mass per cylinder, kg.")
    crank_radius: NonNegative = Field(description="Crank radius r, m.")
    rod_ratio: Annotated[Num, Field(gt=0, lt=1)] = Field(
        description="lambda = r/l, crank radius over connecting-rod length (0-1)."
    )
    centre: Position = Field(description="Where the free shaking force acts [x, y, z], m.")
    cylinder_axis: Direction = Field(description="Direction of the shaking force (any non-zero length).")
    gas_torque_order2: Num = Field(description="Amplitude of the order-2 gas torque about the crank axis, N*m.")
    gas_torque_phase_deg: Num = Field(0.0, description="Phase of the gas torque against the shaking force, degrees.")
    idle_rpm: Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)] = Field(
        description="Idle speed, rev/min: where point_accel_db is taken."
    )
    idle_mean_torque: Num = Field(
        description="Mean crank torque at idle, N*m: it sets the idle working point of all dynamics."
    )

    @field_validator("cylinders")
    @classmethod
    def _inline_four(cls, v: int) -> int:
        if v != 4:
            raise fail(f"must be 4 (got {v}): only in-line four order-2 excitation is modelled")
        return v


class Point(SpecModel):
    """A named response point on a body, ``position`` in m (global axes)."""

    name: Name = Field(description="The point's name, unique among the points.")
    body: Literal["powertrain", "chassis"] = Field(description="The body the point moves with: powertrain or chassis.")
    position: Position = Field(description="The point's position [x, y, z], m.")


class LoadCase(SpecModel):
    """A static load case: ``torque`` about the crank axis in N*m (right-hand rule) and
    ``accel_g``, the vehicle acceleration in g (x, y, z) on top of gravity."""

    name: Name = Field(description="The load case's name, unique among the load cases.")
    torque: Num = Field(description="Torque about the crank axis, N*m (right-hand rule).")
    accel_g: Vec3 = Field(description="Vehicle acceleration along x, y, z in g, on top of gravity.")


class SystemSpec(SpecModel):
    """A whole ``mountopt.system/1`` file. SI units, ISO 8855 axes (see the module doc)."""

    format: Literal["mountopt.system/1"] = Field(description="The format and its version: mountopt.system/1.")
    name: Label = Field(description="The system's name.")
    notes: str | None = Field(None, description="Free text.")
    powertrain: Powertrain = Field(description="The powertrain rigid body.")
    chassis: Chassis = Field(description="The chassis rigid body.")
    mounts: Annotated[list[Mount], bounded_list("mounts", MAX_MOUNTS, required=True)] = Field(
        description="The mounts between powertrain and chassis (1-64)."
    )
    suspension: Annotated[list[SuspensionCorner], bounded_list("suspension corners", MAX_SUSPENSION)] = Field(
        description="Corners from the chassis to ground (at most 64)."
    )
    engine: Engine = Field(description="Excitation data of the engine.")
    points: Annotated[list[Point], bounded_list("points", MAX_POINTS)] = Field(
        description="Named response points (at most 256)."
    )
    load_cases: Annotated[list[LoadCase], bounded_list("load cases", MAX_LOAD_CASES)] = Field(
        description="Static load cases (at most 64)."
    )
    effects: Annotated[list[Effect], bounded_list("effects", MAX_EFFECTS)] = Field(
        default_factory=list, description="Added physical effects (at most 32), written by the model-gap workflow."
    )

    @model_validator(mode="after")
    def _effect_references(self) -> "SystemSpec":
        mounts = {m.name: m for m in self.mounts}
        on_powertrain = {p.name for p in self.points if p.body == "powertrain"}
        known = set(mounts) | {p.name for p in self.points} | {c.name for c in self.suspension}
        problems = []
        for i, effect in enumerate(self.effects):
            group = isinstance(effect, MountTarget) and effect.mounts is not None
            targets = effect.targets if isinstance(effect, MountTarget) else [getattr(effect, "mount", None)]
            axis = getattr(effect, "axis", None)  # the mount effects that act per local axis have one
            for k, target in enumerate(targets):
                at: tuple[str | int, ...] = ("effects", i, "mounts", k) if group else ("effects", i, "mount")
                if target is not None and target not in mounts:
                    problems.append((at, f"no mount {show(target)} (mounts: {', '.join(mounts)})", target))
                elif (
                    target is not None
                    and isinstance(mounts[target], RodMount)
                    and getattr(effect, "axis", "axial") not in ("axial", "all")
                ):
                    problems.append((("effects", i, "axis"), f"mount {target} is a rod: use axis 'axial'", axis))
                elif (
                    target is not None
                    and isinstance(mounts[target], RubberMount)
                    and getattr(effect, "axis", "all") == "axial"
                ):
                    problems.append(
                        (("effects", i, "axis"), f"mount {target} is a rubber mount: use u, v, w or all", axis)
                    )
                fitted_mount = mounts.get(target) if target is not None else None
                if isinstance(fitted_mount, FittedMount) and isinstance(
                    effect, (MountStiffnessScale, Damping, FrequencyStiffening)
                ):
                    axes = set(AXES_OF[getattr(effect, "axis", "all")])
                    fitted = {f.axis for f in fitted_mount.fits}
                    if axes <= fitted:  # a lab curve is the whole dynamic stiffness of its axis
                        problems.append(
                            (
                                at,
                                f"mount {target} is fitted on axis {', '.join(sorted(axes))}: "
                                f"its lab curve K(ω) + iωC(ω) replaces the rubber law there, so {effect.type} "
                                "would do nothing",
                                target,
                            )
                        )
            if isinstance(effect, BodyMode):
                for name in effect.participation:
                    if name not in known:
                        problems.append(
                            (
                                ("effects", i, "participation", name),
                                "no mount, point or suspension corner of that name",
                                name,
                            )
                        )
                    elif name in on_powertrain:  # the response would add the chassis mode to it
                        problems.append(
                            (
                                ("effects", i, "participation", name),
                                "is a powertrain point: a chassis mode moves chassis points only",
                                name,
                            )
                        )
            if isinstance(effect, ExtraPath) and effect.name in mounts:
                problems.append((("effects", i, "name"), f"{effect.name!r} is already a mount name", effect.name))
        raise_at("SystemSpec", problems)
        return self

    @field_validator("mounts", "suspension", "points", "load_cases")
    @classmethod
    def _names_unique(cls, items: list, info) -> list:
        return unique_names(items, info.field_name)

    def mount_by_name(self, name: str) -> RubberMount | RodMount:
        """The mount called ``name``; KeyError if there is none."""
        for m in self.mounts:
            if m.name == name:
                return m
        raise KeyError(f"no mount named {name!r}")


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


def load_system_file(path: str | Path) -> SystemSpec:
    """Read a JSON system file and parse it; SystemFileError on any failure."""
    try:
        data = read_json_file(path)
    except ValueError as exc:
        raise SystemFileError([str(exc)]) from None
    return parse_system(data)
