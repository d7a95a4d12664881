"""One full evaluation of a batch: load cases, idle point, modes, TRA, sweep and indices.

This is the single entry point the solver and the CLI use; everything is batched over N.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .batch import SystemBatch
from .modal import Modes, generalized_modes
from .mounts import mount_gains, powertrain_stiffness
from .response import dynamic_matrices, forced_response, point_accelerations, to_db
from .statics import WorkingPoints, load_cases_and_idle
from .tra import decoupling_index, tra_angle_deg, tra_motion


class EvaluateSettings(BaseModel):
    """The bounds of the evaluation settings a caller may ask for (``POST /api/evaluate``'s
    ``settings`` and ``mountopt evaluate``'s flags): f_TRA in Hz, the sweep in rpm."""

    model_config = ConfigDict(extra="forbid")

    tra_frequency_hz: Annotated[float, Field(gt=0, le=1000, allow_inf_nan=False)] = 10.5
    sweep_rpm: tuple[Annotated[float, Field(gt=0, le=100_000, allow_inf_nan=False)],
                     Annotated[float, Field(gt=0, le=100_000, allow_inf_nan=False)],
                     Annotated[int, Field(ge=2, le=2000)]] = (600.0, 1200.0, 61)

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


@dataclass(frozen=True)
class Evaluation:
    """Results for N systems (shapes with the batch axis first).

    load_cases : WorkingPoints, L = number of load cases
    idle : WorkingPoints at the idle point (L = 1)
    modes : Modes
    tra_direction : (N, 3); tra_angle_deg, tra_index : (N,)
    sweep_rpm : (W,); sweep_x : (N, W, n) phasors, m and rad (n = 12 + body modes);
    chassis_ke : (N, W), J
    chassis_ke_rms : (N,), J
    idle_x : (N, n) phasors at idle_rpm; point_accel : (N, p, 3) complex m/s² at idle
    point_accel_db : (N, p, 3) dB re 1 m/s²
    max_mount_deflection : (N,) m; max_rotation_deg : (N,)
    """

    load_cases: WorkingPoints
    idle: WorkingPoints
    modes: Modes
    tra_direction: np.ndarray
    tra_angle_deg: np.ndarray
    tra_index: np.ndarray
    sweep_rpm: np.ndarray
    sweep_x: np.ndarray
    chassis_ke: np.ndarray
    chassis_ke_rms: np.ndarray
    idle_x: np.ndarray
    point_accel: np.ndarray
    point_accel_db: np.ndarray
    max_mount_deflection: np.ndarray
    max_rotation_deg: np.ndarray

    @property
    def statics_converged(self) -> np.ndarray:
        """(N,) True where every load case and the idle point converged."""
        return self.load_cases.converged.all(axis=1) & self.idle.converged[:, 0]


def evaluate(batch: SystemBatch, settings: EvaluationSettings = EvaluationSettings()) -> Evaluation:
    """Evaluate every system of the batch (DESIGN.md physics 1–7)."""
    body_maps = batch.mount_maps()  # built once: statics, modes and sweep all use them
    d_p = body_maps[0]
    cases, idle = load_cases_and_idle(batch, d_p)
    k_t = idle.tangent[:, 0]  # (N, m, 3)
    # Modes and TRA use the real dynamic stiffness with the chassis held (a bracket node mass
    # included); frequency-dependent effects at f_TRA.
    omega_tra = np.full((batch.size, 1), 2 * np.pi * settings.tra_frequency_hz)
    k_real = batch.beta * k_t
    if batch.freq_axes.any():
        k_real = np.where(batch.freq_axes, mount_gains(batch, k_t, omega_tra).chassis_fixed()[:, 0].real, k_real)
    k_pp = powertrain_stiffness(d_p, k_real)
    modes = generalized_modes(k_pp, batch.mp)
    motion = tra_motion(batch.mp, batch.crank_axis)
    direction = motion[:, 3:]
    index = decoupling_index(k_pp, batch.mp, motion, settings.tra_frequency_hz)

    # The sweep and the idle speed are solved in one call: W + 1 frequencies.
    sweep = settings.sweep()
    rpm = np.concatenate([np.broadcast_to(sweep, (batch.size, sweep.size)), batch.idle_rpm[:, None]], axis=1)
    matrices = dynamic_matrices(batch, k_t, body_maps)
    x, energy = forced_response(batch, matrices, k_t, rpm)
    ke = energy[:, :-1]
    accel = point_accelerations(batch, x[:, -1:], rpm[:, -1:])[:, 0]

    axial_only = np.where(batch.is_rod[:, None], np.array([1.0, 0.0, 0.0]), 1.0)  # (m, 3)
    axial_only = axial_only * batch.is_mount[:, None]  # added paths are no mounts
    max_defl = np.max(np.abs(cases.deflection) * axial_only, axis=(1, 2, 3), initial=0.0)
    max_rot = np.degrees(np.max(np.abs(cases.q[..., 3:]), axis=(1, 2), initial=0.0))
    return Evaluation(
        load_cases=cases, idle=idle, modes=modes,
        tra_direction=direction, tra_angle_deg=tra_angle_deg(direction, batch.crank_axis), tra_index=index,
        sweep_rpm=sweep, sweep_x=x[:, :-1], chassis_ke=ke, chassis_ke_rms=np.sqrt(np.mean(ke**2, axis=1)),
        idle_x=x[:, -1], point_accel=accel, point_accel_db=to_db(accel),
        max_mount_deflection=max_defl, max_rotation_deg=max_rot,
    )
