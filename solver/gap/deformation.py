"""Does a fitted body mode deform the chassis, or could it be a resonator on the rigid body?

An elastic mode of a free body is mass-orthogonal to its rigid motions: it deforms the body,
and the points it moves do not move as one rigid body. A resonator attached to the rigid
chassis (a tuned absorber, say; outside the library) changes the chassis's rigid motion
only, and a body mode fitted to its data takes a shape that is a rigid motion of the
measured points, up to noise.

So a body mode is named only when the *non-rigid part* of its fitted shape at the measured
chassis locations (the mounts' chassis sides and the chassis points; P locations, 3P
participations) is significantly non-zero. With ``B`` (3P × 6) the rigid motions
``u + θ × (r − r̄)`` of those locations, ``N`` an orthonormal basis of the complement of B's
span (3P − 6 columns), ``φ`` the fitted participations, ``Σ`` their covariance (from the
fit's Jacobian), ``ψ = φ/|φ|`` the shape's direction and ``P = (I − ψψᵀ)/|φ|`` its
Jacobian, the Wald statistic

    T = (Nᵀψ)ᵀ (Nᵀ P Σ Pᵀ N)⁺ (Nᵀψ)

is χ²-distributed with rank(Nᵀ P Σ Pᵀ N) degrees of freedom when the true shape is rigid.
The direction is tested rather than φ because the rigid shapes form a cone (the hypothesis
is scale-free) while the scale of a mode above the band trades against its frequency. A p-value
above ``DEFORMATION_ALPHA`` means the data do not show a deformation: the fit could as well be
a resonator on the rigid chassis, and the workflow's verdict is ``unexplained``.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2 as chi2_dist

from models.rigid import point_map
from models.system import SystemSpec

# p-value above which a fitted body mode's deformation is not significant.
DEFORMATION_ALPHA = 1e-3


#: A participation variance at least this large (internal units²) marks a component that no
#: channel measures (solver/gap/naming.py gives such parameters BLIND_VARIANCE).
UNSEEN_VARIANCE = 1e5


def rigid_motion_basis(positions: np.ndarray) -> np.ndarray:
    """Rigid-motion basis ``[I | −skew(r − r̄)]`` stacked over P points: (3P, 6)."""
    r = np.asarray(positions, dtype=float)
    return np.concatenate(list(point_map(r - r.mean(axis=0))))


def rigid_fraction(positions: np.ndarray, shape: np.ndarray) -> float:
    """Share (0…1) of a displacement field (P, 3) that a rigid motion of the points explains
    by least squares; NaN with fewer than 3 points or a zero field."""
    u = np.asarray(shape, dtype=float).ravel()
    if len(positions) < 3 or not np.any(u):
        return float("nan")
    basis = rigid_motion_basis(positions)
    coef, *_ = np.linalg.lstsq(basis, u, rcond=None)
    return float(1.0 - np.sum((u - basis @ coef) ** 2) / np.sum(u**2))


def measured_chassis_locations(spec: SystemSpec) -> dict[str, tuple[float, float, float]]:
    """Name → position of the mounts' chassis sides and the chassis points."""
    return {m.name: m.position for m in spec.mounts} | {p.name: p.position for p in spec.points if p.body == "chassis"}


def deformation_test(spec: SystemSpec, names: list[str], values: np.ndarray, cov: np.ndarray | None) -> dict:
    """Wald test of a fitted body mode's non-rigid part (module doc).

    names : the fitted parameters' names (``participation.LHM[2]`` …); values : their values;
    cov : their covariance (p × p) or None. Returns ``rigid_share``, ``statistic``, ``dof`` and
    ``p_value`` (NaN where the test cannot be made: fewer than 3 locations or no covariance).
    """
    where = measured_chassis_locations(spec)
    loc = [n for n in where if any(f"participation.{n}[{a}]" in names for a in range(3))]
    shape = np.zeros((len(loc), 3))
    rows = np.full((len(loc), 3), -1)
    for i, n in enumerate(loc):
        for a in range(3):
            key = f"participation.{n}[{a}]"
            if key in names:
                rows[i, a] = names.index(key)
                shape[i, a] = values[rows[i, a]]
    positions = np.array([where[n] for n in loc], dtype=float).reshape(-1, 3)
    out = {
        "rigid_share": rigid_fraction(positions, shape),
        "statistic": float("nan"),
        "dof": 0,
        "p_value": float("nan"),
    }
    if len(loc) < 3 or cov is None:
        return out
    # fixed (unfitted) components are exactly known: zero variance
    sigma = np.zeros((3 * len(loc), 3 * len(loc)))
    fitted = rows.ravel() >= 0
    idx = rows.ravel()[fitted]
    sigma[np.ix_(fitted, fitted)] = cov[np.ix_(idx, idx)]
    # components no channel sees (unbounded variance from the fit) may be anything: the test
    # is of the non-rigid part of the components the data fix
    free = np.diag(sigma) >= UNSEEN_VARIANCE
    sigma[free, :] = 0.0
    sigma[:, free] = 0.0
    allowed = np.concatenate([rigid_motion_basis(positions), np.eye(3 * len(loc))[:, free]], axis=1)
    q, _ = np.linalg.qr(allowed, mode="complete")
    complement = q[:, np.linalg.matrix_rank(allowed) :]
    # The test is of the shape's direction psi = phi/|phi| (the rigid shapes are a cone, so
    # the hypothesis is the same): a mode above the band acts as a compliance phi phi^T/omega^2,
    # whose scale trades against the frequency, and that poorly determined scale would
    # otherwise swamp a clearly non-rigid shape. To first order it changes nothing when the
    # shape is rigid (the projection removes only the direction of phi itself).
    phi = np.where(free, 0.0, shape.ravel())
    norm = float(np.linalg.norm(phi))
    if norm == 0.0:
        return out
    psi = phi / norm
    project = (np.eye(len(psi)) - np.outer(psi, psi)) / norm
    part = complement.T @ psi
    s = complement.T @ project @ sigma @ project.T @ complement
    dof = int(np.linalg.matrix_rank(s, tol=1e-12 * max(np.abs(s).max(), 1e-300)))
    if dof == 0:
        return out
    statistic = float(part @ np.linalg.pinv(s, rcond=1e-12) @ part)
    out.update(statistic=statistic, dof=dof, p_value=float(chi2_dist.sf(statistic, dof)))
    return out
