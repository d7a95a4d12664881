"""The added physical effects of a system file (``effects[]``), written by the model-gap
workflow (docs/model-gap.md) and applied by models/effects.py."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, ConfigDict, Field, model_validator

from .spec_fields import (
    MAX_MOUNTS,
    MAX_POINTS,
    LossAngle,
    Name,
    NonNegativeVec3,
    Num,
    Position,
    PositiveVec3,
    SpecModel,
    Vec3,
    OneOrThree,
    broadcast3,
    case,
    fail,
    fixed_length,
    names_as_keys,
    schema_rules,
)

MAX_EFFECTS = 32
AxisName = Literal["u", "v", "w", "axial", "all"]


def _one_target(schema: dict) -> dict:
    """The schema's rule of MountTarget._one_target (the names distinct: ``uniqueItems``)."""
    return {
        "oneOf": [case(schema, given=["mount"], absent=["mounts"]), case(schema, given=["mounts"], absent=["mount"])]
    }


class MountTarget(SpecModel):
    """An effect on one ``mount``, or on a group of ``mounts`` that share it (one rubber
    compound from one supplier: the same law and the same parameters on every member)."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_one_target))

    mount: Name | None = Field(None, description="The one mount the effect acts on (give mount or mounts).")
    mounts: Annotated[list[Name], Field(min_length=2, max_length=MAX_MOUNTS)] | None = Field(
        None,
        description="A group of 2-64 mounts that share the effect: one compound, the same parameters (give mount or mounts).",
        json_schema_extra={"uniqueItems": True},
    )

    @model_validator(mode="after")
    def _one_target(self) -> "MountTarget":
        if (self.mount is None) == (self.mounts is None):
            raise fail(
                "give either mount (one mount) or mounts (a group of them), not both"
                if self.mount is not None
                else "field required: mount (one mount) or mounts (a group of them)"
            )
        if self.mounts is not None and len(set(self.mounts)) != len(self.mounts):
            raise fail(f"mounts: a mount is named twice ({', '.join(self.mounts)})")
        return self

    @property
    def targets(self) -> list[str]:
        """The mounts the effect acts on."""
        return [self.mount] if self.mount is not None else list(self.mounts or [])


class FrequencyStiffening(MountTarget):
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
    model: Literal["power_law", "fractional_zener"] = Field(
        "power_law",
        description="Frequency law: power_law (magnitude only) or fractional_zener (stiffness and loss angle rise through a relaxation).",
    )
    exponent: Annotated[Num, Field(ge=0, le=1)] = Field(
        0.0, description="power_law: k(f) = scale*k*(f/reference_hz)^exponent (0-1)."
    )
    reference_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(
        10.0, description="Where the stiffness magnitude is scale times the mount's, Hz."
    )
    scale: Annotated[Num, Field(gt=0, le=100)] = Field(
        1.0, description="Stiffness magnitude at reference_hz over the mount's (1: the model is right there)."
    )
    strength: Annotated[Num, Field(ge=1, le=100)] = Field(
        1.0, description="fractional_zener: ratio of the high- to the low-frequency modulus (1-100)."
    )
    relaxation_hz: Annotated[Num, Field(gt=0, le=1e5)] = Field(
        100.0, description="fractional_zener: relaxation frequency, Hz."
    )
    order: Annotated[Num, Field(gt=0, le=1)] = Field(
        1.0, description="fractional_zener: order of the fractional derivative (0-1; 1 is the standard linear solid)."
    )
    anchor: Literal["magnitude", "complex"] = Field(
        "magnitude",
        description="fractional_zener: what holds at reference_hz: the stiffness magnitude (magnitude) or the complex stiffness, loss angle included (complex).",
    )


class MountStiffnessScale(MountTarget):
    """A stiffness of ``mount`` (or of each of ``mounts``) on ``axis`` differing from the
    model's by the factor ``scale``.

    ``static: false``: the in-vehicle dynamic stiffness differs from the lab's (preload,
    amplitude, temperature); the working point stays. ``static: true``: the whole
    force–deflection law scales (``k0`` and ``fmax``: a harder or softer rubber, another
    batch), so the static load shares and working points move too, and the tangent
    stiffness follows the law at the new deflection."""

    type: Literal["mount_stiffness_scale"] = Field(description="Effect type: mount_stiffness_scale.")
    axis: AxisName = Field("all", description="Local axis scaled: u, v, w, axial (rods) or all.")
    scale: Annotated[Num, Field(gt=0, le=100)] = Field(
        description="Factor on the stiffness on that axis (> 0, <= 100)."
    )
    static: bool = Field(
        False,
        description="true: the whole force law (k0 and fmax) scales, so the working point moves; false: only the dynamic stiffness at the working point.",
    )


class Damping(MountTarget):
    """A loss-angle error of ``mount`` or of each of ``mounts`` (``loss_angle_delta_deg``
    added to the mount's), or viscous
    instead of hysteretic damping (``model: viscous``: the loss grows as f/reference_hz and
    equals the hysteretic one at reference_hz)."""

    type: Literal["damping"] = Field(description="Effect type: damping.")
    loss_angle_delta_deg: Annotated[Num, Field(gt=-90, lt=90)] = Field(
        0.0, description="Added to the mount's loss angle, degrees (-90 to 90)."
    )
    model: Literal["hysteretic", "viscous"] = Field(
        "hysteretic", description="hysteretic (a loss-angle error) or viscous (the loss grows as f/reference_hz)."
    )
    reference_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(
        10.0, description="viscous: where the loss equals the hysteretic one, Hz."
    )


class HydraulicMount(SpecModel):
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
    fluid_mass: Annotated[Num, Field(gt=0, le=1e4)] = Field(
        description="Effective fluid mass m of the inertia track, kg."
    )
    track_damping: Annotated[Num, Field(ge=0, le=1e7)] = Field(description="Inertia-track damping c, N*s/m.")
    chamber_stiffness: Annotated[Num, Field(gt=0, le=1e9)] = Field(
        description="Bulge stiffness k_c of the (upper) chamber, N/m."
    )
    lower_chamber_stiffness: Annotated[Num, Field(ge=0, le=1e9)] = Field(
        0.0, description="Stiffness k_2 of the lower chamber, N/m (0: a free bellows)."
    )
    chamber_loss_angle_deg: LossAngle = Field(
        0.0, description="Hysteretic loss angle of the chamber stiffness, degrees."
    )


class BracketCompliance(SpecModel):
    """A body-side bracket of ``stiffness`` (N/m, per local axis or one value) in series
    with ``mount``, with a hysteretic ``loss_angle_deg`` and the ``mass`` (kg) that moves with
    the node between the rubber and the bracket. The mount's force is the one between the
    rubber and the bracket (a load cell there). ``body_side_sensors`` says where the
    accelerometers at the mount's chassis side sit: on the ``body`` at the bracket's foot (the
    mount's chassis-side point, as without a bracket) or on the ``bracket`` beside the rubber,
    where they also see the bracket's deflection."""

    type: Literal["bracket_compliance"] = Field(description="Effect type: bracket_compliance.")
    mount: Name = Field(description="The mount the bracket is in series with.")
    stiffness: Annotated[PositiveVec3, BeforeValidator(broadcast3), OneOrThree()] = Field(
        description="Bracket stiffness per local axis, N/m (one number: all three)."
    )
    loss_angle_deg: LossAngle = Field(0.0, description="Hysteretic loss angle of the bracket, degrees.")
    mass: Annotated[Num, Field(ge=0, le=1000)] = Field(
        0.0, description="Mass of the node between rubber and bracket, kg."
    )
    body_side_sensors: Literal["body", "bracket"] = Field(
        "body",
        description="Where the mount's chassis-side accelerometers sit: body (the bracket's foot) or bracket (beside the rubber).",
    )


class BodyMode(SpecModel):
    """A flexible chassis mode: modal coordinate with unit modal mass, natural frequency
    ``frequency_hz`` and viscous ``damping_ratio``, and mode-shape ``participation``
    (m per unit modal coordinate, global x, y, z) at named chassis points, at the
    chassis side of named mounts and at the chassis end of named suspension corners (others
    0). At a corner the mode moves the spring and damper to ground, so they act on the mode
    and couple it to the rigid chassis."""

    type: Literal["body_mode"] = Field(description="Effect type: body_mode.")
    frequency_hz: Annotated[Num, Field(gt=0, le=1000)] = Field(description="Natural frequency of the chassis mode, Hz.")
    damping_ratio: Annotated[Num, Field(gt=0, le=1)] = Field(description="Viscous damping ratio of the mode (0-1].")
    participation: Annotated[dict[Name, Vec3], Field(max_length=MAX_POINTS + MAX_MOUNTS)] = Field(
        description="Mode shape per unit modal coordinate [x, y, z], m, at named chassis points, mounts (chassis side) and suspension corners; others 0.",
        json_schema_extra=names_as_keys,
    )


class PowertrainInertia(SpecModel):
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
    second_moment_scales: Annotated[
        tuple[
            Annotated[Num, Field(gt=0, le=10)], Annotated[Num, Field(gt=0, le=10)], Annotated[Num, Field(gt=0, le=10)]
        ],
        fixed_length(3, "a list of 3 numbers"),
    ] = Field(
        (1.0, 1.0, 1.0),
        description="Factors on the principal second moments of the mass, along the nominal principal axes "
        "in ascending order of the principal moments.",
    )
    principal_axes_rotation_deg: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Rotation vector turning the corrected tensor's principal axes [x, y, z], degrees, global axes.",
    )
    cg_offset: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Offset of the true CG from the nominal one [x, y, z], m (the coordinates stay at the nominal CG).",
    )


class Excitation(SpecModel):
    """A gas-torque amplitude (``gas_torque_scale``) or phase error, or a missing order-2
    force component: ``extra_force_ratio`` times the vertical shaking force amplitude
    along global x, y, z at the engine centre."""

    type: Literal["excitation"] = Field(description="Effect type: excitation.")
    gas_torque_scale: Annotated[Num, Field(ge=0, le=100)] = Field(
        1.0, description="Factor on the order-2 gas torque amplitude."
    )
    gas_phase_delta_deg: Annotated[Num, Field(ge=-360, le=360)] = Field(
        0.0, description="Added to the gas torque's phase, degrees."
    )
    extra_force_ratio: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Extra order-2 force at the engine centre along global x, y, z, as a fraction of the vertical shaking force amplitude.",
    )


class ExtraPath(SpecModel):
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
    FrequencyStiffening
    | MountStiffnessScale
    | Damping
    | HydraulicMount
    | BracketCompliance
    | BodyMode
    | PowertrainInertia
    | Excitation
    | ExtraPath,
    Field(discriminator="type"),
]
EFFECT_TYPES = (
    "frequency_stiffening",
    "mount_stiffness_scale",
    "damping",
    "hydraulic_mount",
    "bracket_compliance",
    "body_mode",
    "powertrain_inertia",
    "excitation",
    "extra_path",
)
