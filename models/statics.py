"""Static working points of the powertrain on its nonlinear mounts, chassis fixed.

Notes
-----
docs/physics.md, 2. The load on the powertrain for a load case is
``F = M_p[:, :3] · (−g (accel_g + e_z))`` plus the crank torque ``τ e_crank`` on the
rotations; M_p is the (perturbed) mass matrix, so added point masses load the mounts too.
Newton's method runs to 1e-12 m on the largest change of a deflection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import SystemBatch
from .kernels import newton_statics
from .mounts import law_coefficient, tangent_stiffness
from .rigid import GRAVITY

NEWTON_TOL_M = 1e-12
NEWTON_MAX_ITER = 100


@dataclass(frozen=True)
class WorkingPoints:
    """Static solutions for L load cases.

    q : (N, L, 6) powertrain displacement [ux, uy, uz, rx, ry, rz], m and rad
    deflection : (N, L, m, 3) local mount deflections, m (rods: axial first)
    tangent : (N, L, m, 3) tangent stiffness k_t, N/m
    iterations : (N, L) Newton iterations; -1 where it did not converge
    """

    q: np.ndarray
    deflection: np.ndarray
    tangent: np.ndarray
    iterations: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        return self.iterations >= 0

    def cases(self, index: slice) -> "WorkingPoints":
        """The working points of some load cases (a slice of the L axis)."""
        return WorkingPoints(
            self.q[:, index], self.deflection[:, index], self.tangent[:, index], self.iterations[:, index]
        )


def static_loads(batch: SystemBatch, accel_g: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Generalised loads on the powertrain: accel_g (N, L, 3) in g, torque (N, L) N·m -> (N, L, 6)."""
    gravity_and_inertia = -GRAVITY * (accel_g + np.array([0.0, 0.0, 1.0]))
    load = np.einsum("nij,nlj->nli", batch.mp[:, :, :3], gravity_and_inertia)
    load[..., 3:] += torque[..., None] * batch.crank_axis[:, None, :]
    return load


def solve_working_points(
    batch: SystemBatch,
    accel_g: np.ndarray,
    torque: np.ndarray,
    d_p: np.ndarray | None = None,
    start_case: int = -1,
) -> WorkingPoints:
    """Batched Newton solve of every load case. accel_g (N, L, 3), torque (N, L); d_p the
    batch's powertrain maps (N, m, 3, 6) if the caller has them; start_case a case whose
    working point starts the others (-1: each starts from q = 0), which changes the
    iterations, not the working points beyond round-off (:func:`models.kernels.newton_statics`)."""
    d_p = batch.mount_maps()[0] if d_p is None else d_p
    # Added paths carry no static load (they are installed on the settled powertrain); their
    # tangent below is still their stiffness.
    k0_static = batch.k0 * batch.is_mount[:, None]
    a = law_coefficient(batch.k0, batch.lmax, batch.fmax, batch.n_exp) * batch.is_mount[:, None]
    load = static_loads(batch, accel_g, torque)
    q, iterations = newton_statics(
        np.ascontiguousarray(d_p),
        np.ascontiguousarray(k0_static),
        np.ascontiguousarray(a),
        np.ascontiguousarray(batch.n_exp),
        np.ascontiguousarray(load),
        NEWTON_TOL_M,
        NEWTON_MAX_ITER,
        start_case,
    )
    deflection = np.einsum("nmak,nlk->nlma", d_p, q)
    tangent = tangent_stiffness(
        deflection, batch.k0[:, None], batch.lmax[:, None], batch.fmax[:, None], batch.n_exp[:, None]
    )
    return WorkingPoints(q=q, deflection=deflection, tangent=tangent, iterations=iterations)


def load_case_points(batch: SystemBatch) -> WorkingPoints:
    """Working points of the system's own load cases."""
    return solve_working_points(batch, batch.lc_accel_g, batch.lc_torque)


def load_cases_and_idle(batch: SystemBatch, d_p: np.ndarray | None = None) -> tuple[WorkingPoints, WorkingPoints]:
    """:func:`load_case_points` and :func:`idle_point` from one Newton solve of L + 1 cases,
    the load cases started at the idle point (weight and idle torque, part of every case)."""
    accel = np.concatenate([batch.lc_accel_g, np.zeros((batch.size, 1, 3))], axis=1)
    torque = np.concatenate([batch.lc_torque, batch.idle_torque[:, None]], axis=1)
    both = solve_working_points(batch, accel, torque, d_p, start_case=accel.shape[1] - 1)
    return both.cases(slice(None, -1)), both.cases(slice(-1, None))


def idle_point(batch: SystemBatch) -> WorkingPoints:
    """The idle working point: weight plus ``engine.idle_mean_torque``, no acceleration (L = 1)."""
    return solve_working_points(batch, np.zeros((batch.size, 1, 3)), batch.idle_torque[:, None])
