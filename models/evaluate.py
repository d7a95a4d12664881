"""One full evaluation of a batch: load cases, idle point, modes, TRA, sweep and indices.

This is the single entry point the solver and the CLI use; everything is batched over N.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .batch import SystemBatch
from .modal import Modes, generalized_modes
from .mounts import mount_gains, powertrain_stiffness
from .response import dynamic_matrices, forced_response, point_accelerations, to_db
from .statics import WorkingPoints, load_cases_and_idle
from .tra import decoupling_index, tra_angle_deg, tra_motion
from .spec_fields import Integer, MAX_ENGINE_RPM, Num


class EvaluateSettings(BaseModel):
    """The bounds of the evaluation settings a caller may ask for (``POST /api/evaluate``'s
    ``settings`` and ``mountopt evaluate``'s flags): f_TRA in Hz, the sweep in rpm."""

    model_config = ConfigDict(extra="forbid")

    tra_frequency_hz: Annotated[Num, Field(gt=0, le=1000)] = 10.5
    sweep_rpm: tuple[
        Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)],
        Annotated[Num, Field(gt=0, le=MAX_ENGINE_RPM)],
        Annotated[Integer, Field(ge=2, le=2000)],
    ] = (600.0, 1200.0, 61)

    @field_validator("sweep_rpm")
    @classmethod
    def _first_below_last(cls, sweep: tuple[float, float, int]) -> tuple[float, float, int]:
        if not sweep[0] < sweep[1]:
            raise ValueError(f"the first speed must be below the last (got {sweep[0]:g} and {sweep[1]:g})")
        return sweep


@dataclass(frozen=True)
class EvaluationSettings:
    """tra_frequency_hz: f_TRA of the decoupling index; sweep_rpm: (first, last, count)."""

    tra_frequency_hz: float = 10.5
    sweep_rpm: tuple[float, float, int] = (600.0, 1200.0, 61)

    def sweep(self) -> np.ndarray:
        first, last, count = self.sweep_rpm
        return np.linspace(first, last, int(count))


# Plausibility limits of a static working point. They give warnings, not constraints: a study
# constrains max_mount_deflection itself, and these only say that a number lies outside the model.
#
# The statics use the linearised rigid-body map u + θ × r (docs/design.md "Conventions", point map: small
# rotations). The exact map of a rotation by θ about one axis is R(θ)r − r: the linear map
# replaces sin θ by θ and drops the (1 − cos θ)|r| term. At 10° sin θ ≈ θ is off by 0.5 %
# (θ/sin θ − 1 = 0.51 %) and the dropped term is θ/2 ≈ 9 % of the first-order displacement
# (4.6 mm at a mount 0.3 m from the CG), so beyond 10° the mount deflections and forces are
# not those of the modelled system. The shipped example stays below 2°.
ROTATION_LIMIT_DEG = 10.0
# lmax is the knee of the force law (where it reaches fmax), the range a mount is characterised
# over. At 3·lmax the law f = k0·l + a·|l|ⁿ (n = 3) is extrapolated to
# 27·fmax − 24·k0·lmax, at least 3·fmax and for the shipped mounts 11–23·fmax: no rubber mount
# or rod carries that without bottoming out. The shipped example reaches 1.1·lmax (bump, w).
DEFLECTION_LIMIT_LMAX = 3.0

IDLE_POINT_LABEL = "idle working point"


def rotation_warning(case: str, rotation_rad) -> str | None:
    """The warning for a powertrain rotation [rx, ry, rz] in rad of load case ``case``, or None.

    The angle is the norm of the rotation vector (the angle about its resultant axis), in deg.
    """
    rot = np.degrees(np.asarray(rotation_rad, dtype=float))
    angle = float(np.sqrt(np.sum(rot**2)))
    if not angle > ROTATION_LIMIT_DEG:  # NaN (a failed solve) gives no warning here
        return None
    k = int(np.argmax(np.abs(rot)))
    return (
        f"{case}: powertrain rotation {angle:.1f}° ({('rx', 'ry', 'rz')[k]} {rot[k]:+.1f}°) exceeds "
        f"the {ROTATION_LIMIT_DEG:g}° limit of the small-rotation kinematics; "
        "this working point is outside the model"
    )


def deflection_warning(case: str, mount: str, axis: str, deflection_m: float, lmax_m: float, others: int = 0) -> str:
    """The warning for a mount deflection beyond DEFLECTION_LIMIT_LMAX·lmax (SI in, mm out)."""
    more = (
        f"; {others} more mount {'axis' if others == 1 else 'axes'} beyond {DEFLECTION_LIMIT_LMAX:g}·lmax"
        if others
        else ""
    )
    return (
        f"{case}: {mount} {axis} deflection {1e3 * deflection_m:+.1f} mm is "
        f"{abs(deflection_m) / lmax_m:.3g}× its lmax {1e3 * lmax_m:.1f} mm (plausible up to "
        f"{DEFLECTION_LIMIT_LMAX:g}·lmax: the force law is extrapolated far beyond its knee){more}"
    )


def mount_kinds(batch: SystemBatch) -> dict[str, str]:
    """'rod', 'rubber' or 'path' (an added path, no mount) per name of ``batch.names.mounts``."""
    return {
        name: ("path" if not batch.is_mount[j] else "rod" if batch.is_rod[j] else "rubber")
        for j, name in enumerate(batch.names.mounts)
    }


def deflection_axes(kind: str) -> list[str | None]:
    """What the three components of a ``mount_deflection_m`` entry are; None: not a deflection
    of the mount (a rod's two transverse components, along arbitrary completion axes)."""
    axes: dict[str, list[str | None]] = {"rod": ["axial", None, None], "path": ["x", "y", "z"]}
    return axes.get(kind, ["u", "v", "w"])


@dataclass(frozen=True)
class StaticEvaluation:
    """Results for N systems short of the forced response: the working points, the modes and
    the TRA (shapes with the batch axis first).

    load_cases : WorkingPoints, L = number of load cases
    idle : WorkingPoints at the idle point (L = 1)
    modes : Modes
    tra_direction : (N, 3); tra_angle_deg, tra_index : (N,)
    max_mount_deflection : (N,) m; max_rotation_deg : (N,)
    """

    load_cases: WorkingPoints
    idle: WorkingPoints
    modes: Modes
    tra_direction: np.ndarray
    tra_angle_deg: np.ndarray
    tra_index: np.ndarray
    max_mount_deflection: np.ndarray
    max_rotation_deg: np.ndarray

    @property
    def statics_converged(self) -> np.ndarray:
        """(N,) True where every load case and the idle point converged."""
        return self.load_cases.converged.all(axis=1) & self.idle.converged[:, 0]


@dataclass(frozen=True)
class Evaluation(StaticEvaluation):
    """Results for N systems: :class:`StaticEvaluation`'s and the forced response.

    sweep_rpm : (W,); sweep_x : (N, W, n) phasors, m and rad (n = 12 + body modes);
    chassis_ke : (N, W), J
    chassis_ke_rms : (N,), J
    idle_x : (N, n) phasors at idle_rpm; point_accel : (N, p, 3) complex m/s² at idle
    point_accel_db : (N, p, 3) dB re 1 m/s²
    """

    sweep_rpm: np.ndarray
    sweep_x: np.ndarray
    chassis_ke: np.ndarray
    chassis_ke_rms: np.ndarray
    idle_x: np.ndarray
    point_accel: np.ndarray
    point_accel_db: np.ndarray


def counted_axes(batch: SystemBatch) -> np.ndarray:
    """(m, 3) 1 on the local axes whose deflection counts: a rod's axial one only (its others
    lie along arbitrary completion axes), none of an added path (no mount)."""
    axes = np.where(batch.is_rod[:, None], np.array([1.0, 0.0, 0.0]), 1.0)
    return axes * batch.is_mount[:, None]


def plausibility_warnings(batch: SystemBatch, ev: Evaluation, item: int = 0) -> list[str]:
    """Warnings of batch item ``item`` whose static working points lie outside the model: a
    rotation beyond ROTATION_LIMIT_DEG, a counted deflection beyond DEFLECTION_LIMIT_LMAX·lmax.
    One line per broken limit and working point (the load cases, then the idle point), naming
    the largest deflection; empty when all is plausible."""
    labels = tuple(batch.names.load_cases) + (IDLE_POINT_LABEL,)
    q = np.concatenate([ev.load_cases.q[item], ev.idle.q[item]])  # (L + 1, 6)
    defl = np.concatenate([ev.load_cases.deflection[item], ev.idle.deflection[item]])  # (L + 1, m, 3)
    counts, lmax = counted_axes(batch), batch.lmax[item]
    with np.errstate(invalid="ignore"):
        ratio = np.nan_to_num(np.abs(defl) / lmax * counts, nan=0.0)
    out: list[str] = []
    for c, case in enumerate(labels):
        if line := rotation_warning(case, q[c, 3:]):
            out.append(line)
        over = ratio[c] > DEFLECTION_LIMIT_LMAX
        if over.any():
            j, k = np.unravel_index(int(np.argmax(ratio[c])), over.shape)
            axis = "axial" if batch.is_rod[j] else "uvw"[k]
            out.append(
                deflection_warning(
                    case, batch.names.mounts[j], axis, float(defl[c, j, k]), float(lmax[j, k]), int(over.sum()) - 1
                )
            )
    return out


def evaluate_statics(
    batch: SystemBatch,
    settings: EvaluationSettings = EvaluationSettings(),
    body_maps: tuple[np.ndarray, np.ndarray] | None = None,
) -> StaticEvaluation:
    """The load cases, idle point, modes and TRA of every system of the batch, without the
    forced response (docs/physics.md, 1–5): half the cost of :func:`evaluate`, whose
    other results it equals bit for bit. body_maps: the batch's ``mount_maps()`` if the
    caller has them."""
    d_p = (batch.mount_maps() if body_maps is None else body_maps)[0]
    cases, idle = load_cases_and_idle(batch, d_p)
    k_t = idle.tangent[:, 0]  # (N, m, 3)
    # Modes and TRA use the real dynamic stiffness with the chassis held (a bracket node mass
    # included); frequency-dependent effects at f_TRA.
    omega_tra = np.full((batch.size, 1), 2 * np.pi * settings.tra_frequency_hz)
    k_real = batch.beta * k_t
    if batch.freq_axes.any():
        k_real = np.where(batch.freq_axes, mount_gains(batch, k_t, omega_tra).chassis_fixed()[:, 0].real, k_real)
    k_pp = powertrain_stiffness(d_p, k_real)
    motion = tra_motion(batch.mp, batch.crank_axis)
    direction = motion[:, 3:]
    return StaticEvaluation(
        load_cases=cases,
        idle=idle,
        modes=generalized_modes(k_pp, batch.mp),
        tra_direction=direction,
        tra_angle_deg=tra_angle_deg(direction, batch.crank_axis),
        tra_index=decoupling_index(k_pp, batch.mp, motion, settings.tra_frequency_hz),
        max_mount_deflection=np.max(np.abs(cases.deflection) * counted_axes(batch), axis=(1, 2, 3), initial=0.0),
        max_rotation_deg=np.degrees(np.max(np.abs(cases.q[..., 3:]), axis=(1, 2), initial=0.0)),
    )


def response_speeds(batch: SystemBatch, sweep: np.ndarray) -> np.ndarray:
    """The engine speeds (N, W + 1), rpm, of the forced response: the sweep (W,), rpm, then
    each system's idle speed, so that both are solved in one call."""
    return np.concatenate([np.broadcast_to(sweep, (batch.size, sweep.size)), batch.idle_rpm[:, None]], axis=1)


def evaluate(batch: SystemBatch, settings: EvaluationSettings = EvaluationSettings()) -> Evaluation:
    """Evaluate every system of the batch (docs/physics.md, 1–7)."""
    body_maps = batch.mount_maps()  # built once: statics, modes and sweep all use them
    static = evaluate_statics(batch, settings, body_maps)
    k_t = static.idle.tangent[:, 0]
    sweep = settings.sweep()
    rpm = response_speeds(batch, sweep)
    matrices = dynamic_matrices(batch, k_t, body_maps)
    x, energy = forced_response(batch, matrices, k_t, rpm)
    ke = energy[:, :-1]
    accel = point_accelerations(batch, x[:, -1:], rpm[:, -1:])[:, 0]
    return Evaluation(
        **{f.name: getattr(static, f.name) for f in fields(StaticEvaluation)},
        sweep_rpm=sweep,
        sweep_x=x[:, :-1],
        chassis_ke=ke,
        chassis_ke_rms=np.sqrt(np.mean(ke**2, axis=1)),
        idle_x=x[:, -1],
        point_accel=accel,
        point_accel_db=to_db(accel),
    )
