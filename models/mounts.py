"""Mount force law, tangent stiffness and stiffness-matrix assembly.

Notes
-----
Per local axis (docs/physics.md, 1)::

    f(l)  = k0·l + a·sign(l)·|l|ⁿ,   a = (fmax − k0·lmax) / lmaxⁿ
    k_t(l) = k0 + n·a·|l|ⁿ⁻¹

so that f(lmax) = fmax. The local deflection is ``l = Rᵀ(T_p q_p − T_c q_c)`` and f is the
force the mount applies to the chassis, positive when the powertrain side moves along +axis.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .batch import SystemBatch
from .kernels import congruence


def law_coefficient(k0: np.ndarray, lmax: np.ndarray, fmax: np.ndarray, n_exp: np.ndarray) -> np.ndarray:
    """Nonlinear coefficient ``a = (fmax − k0·lmax)/lmaxⁿ`` (N/mⁿ), any matching shapes."""
    return (fmax - k0 * lmax) / lmax**n_exp


def tangent_stiffness(l: np.ndarray, k0, lmax, fmax, n_exp) -> np.ndarray:
    """Tangent stiffness ``k_t(l)`` (N/m) at local deflection l (m); shapes broadcast. The
    force itself is the Newton kernel's (models/kernels.py)."""
    a = law_coefficient(k0, lmax, fmax, n_exp)
    return k0 + n_exp * a * np.abs(l) ** (n_exp - 1.0)


def powertrain_stiffness(d_p: np.ndarray, k_local: np.ndarray) -> np.ndarray:
    """Powertrain block ``K_pp = Σ D_pᵀ diag(k) D_p`` with the chassis fixed.

    d_p: (N, m, 3, 6) local maps; k_local: (N, m, 3) -> (N, 6, 6)
    """
    return stiffness_congruence(d_p, k_local)


def stiffness_congruence(maps: np.ndarray, k_local: np.ndarray) -> np.ndarray:
    """``Σ_m Dᵀ diag(k) D``: maps (N, m, 3, n), k_local (N, m, 3) real or complex -> (N, n, n)
    (:func:`models.kernels.congruence`)."""
    n_batch, n_dof = maps.shape[0], maps.shape[-1]
    flat = np.ascontiguousarray(maps, dtype=float).reshape(n_batch, -1, n_dof)
    weights = np.ascontiguousarray(k_local).reshape(n_batch, -1)
    if weights.dtype != np.complex128:
        weights = weights.astype(float, copy=False)
    return congruence(flat, weights)


def linear_carrying_stiffness(batch: SystemBatch) -> np.ndarray:
    """``K_pp`` of the linear (k0) laws, chassis fixed: (N, 6, 6). Singular = cannot carry."""
    d_p, _ = batch.mount_maps()
    return powertrain_stiffness(d_p, batch.k0)


class MountGains(NamedTuple):
    """Complex gains of every mount axis (N, W, m, 3), N/m; see :func:`mount_gains`."""

    series: np.ndarray
    powertrain_node: np.ndarray | None  # None: no bracket node mass anywhere
    body_node: np.ndarray | None

    def chassis_fixed(self) -> np.ndarray:
        """The stiffness the powertrain sees with the chassis held: ``g_s + g_p``."""
        return self.series if self.powertrain_node is None else self.series + self.powertrain_node


def mount_gains(batch: SystemBatch, tangent: np.ndarray, omega: np.ndarray) -> MountGains:
    """Series gains and bracket node-mass terms of every mount axis at circular frequencies
    omega: tangent (N, m, 3) N/m, omega (N, W) rad/s.

    Notes
    -----
    A bracket k_b in series with the rubber k_r (:func:`rubber_stiffness`), its node carrying
    m_b: eliminating the node gives the mount's energy ``g_s (u_p − u_c)² + g_p u_p² + g_c u_c²``
    with ``g_s = k_r k_b/D``, ``g_p = −ω² m_b k_r/D``, ``g_c = −ω² m_b k_b/D`` and
    ``D = k_r + k_b − ω² m_b``; u_p, u_c the local displacements of the powertrain side and
    the body side. The force between rubber and bracket is ``g_s (u_p − u_c) + g_p u_p``.
    Without a bracket ``g_s = k_r``; without a node mass g_p = g_c = 0 (None if no mount has one).
    """
    w = omega[:, :, None, None]
    rubber = rubber_stiffness(batch, tangent, omega)
    kb = batch.bracket_k[:, None]
    bracket = kb != 0
    if not bracket.any():
        return MountGains(rubber, None, None)
    d = np.where(bracket, rubber + kb - w**2 * batch.bracket_mass[:, None], 1.0)
    series = np.where(bracket, rubber * kb / d, rubber)
    if not batch.bracket_mass_axes.any():
        return MountGains(series, None, None)
    scale = -(w**2) * batch.bracket_mass[:, None] / d  # 0 where there is no node mass
    return MountGains(series, scale * rubber, scale * kb)


def dynamic_stiffness(batch: SystemBatch, tangent: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Complex dynamic stiffness of every mount axis at circular frequencies omega: the series
    gain of :func:`mount_gains`. tangent: (N, m, 3) N/m; omega: (N, W) rad/s -> (N, W, m, 3) N/m
    """
    return mount_gains(batch, tangent, omega).series


def rubber_stiffness(batch: SystemBatch, tangent: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Complex stiffness of every mount axis without its bracket, at circular frequencies
    omega: tangent (N, m, 3) N/m, omega (N, W) rad/s -> (N, W, m, 3) N/m.

    Notes
    -----
    ``k(ω) = β k_t (f/f_ref)^α (1 + iη v(f)) + k_f(ω)`` where ``v = 1`` (hysteretic) or
    ``f/f_ref`` (viscous) and the fluid path
    ``k_f = k_c (k_2 + iωc − ω²m)/(k_c + k_2 + iωc − ω²m)`` (k_c complex: bulge loss). A fitted
    mount axis uses its lab curves ``K(ω) + iωC(ω)`` in place of the rubber term. A fractional
    Zener law multiplies the rubber term by ``Z(f)/|Z(f_ref)|`` (or ``Z(f)/Z(f_ref)``) instead
    of the power law.
    :func:`mount_gains` puts a bracket in series. Without effects or fits this is ``β k_t (1 + iη)``
    (docs/physics.md, 3).
    """
    f = (omega / (2 * np.pi))[:, :, None, None]
    w = omega[:, :, None, None]
    b = lambda a: a[:, None]
    base = b(batch.beta * tangent) * (f / b(batch.stiff_ref_hz)) ** b(batch.stiff_exponent)
    viscous = b(batch.viscous_ref_hz) > 0
    loss = b(batch.eta) * np.where(viscous, f / np.where(viscous, b(batch.viscous_ref_hz), 1.0), 1.0)
    k = base * (1 + 1j * loss)
    zener = b(batch.zener_strength) > 0
    if zener.any():
        at_ref = _zener(b(batch.stiff_ref_hz), batch)
        k = k * np.where(zener, _zener(f, batch) / np.where(batch.zener_complex, at_ref, np.abs(at_ref)), 1.0)
    fitted = batch.curve_form_k > 0
    if fitted.any():
        k = np.where(
            fitted,
            fitted_curve(batch.curve_form_k, b(batch.curve_k), w)
            + 1j * w * fitted_curve(batch.curve_form_c, b(batch.curve_c), w),
            k,
        )
    fluid = b(batch.hyd_mass) > 0
    if fluid.any():
        track = b(batch.hyd_lower) + 1j * w * b(batch.hyd_damping) - w**2 * b(batch.hyd_mass)
        chamber = b(batch.hyd_chamber)
        k = k + np.where(fluid, chamber * track / np.where(fluid, chamber + track, 1.0), 0.0)
    return k


def _zener(f: np.ndarray, batch: SystemBatch) -> np.ndarray:
    """The fractional Zener modulus ``(1 + Δ (i f/f_r)^α)/(1 + (i f/f_r)^α)`` (unit at f → 0)."""
    b = lambda a: a[:, None]
    s = (1j * f / b(batch.zener_hz)) ** b(batch.zener_order)
    return (1 + b(batch.zener_strength) * s) / (1 + s)


def fitted_curve(form: np.ndarray, params: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Seed 000 curve forms, ω in rad/s: form (m, 3) codes (1 power law ``b1 ω^b2``,
    2 logarithmic ``s1 ln ω + s2``, 3 sigmoid net ``Σ d1/(1 + e^(d2 ω + d3)) + d4``);
    params (N, 1, m, 3, 23); omega (N, W, 1, 1) -> (N, W, m, 3), 0 where form is 0."""
    p = lambda i: params[..., i]
    safe_w = np.maximum(omega, 1e-12)
    power = p(0) * safe_w ** p(1)
    log = p(2) * np.log(safe_w) + p(3)
    z = np.clip(params[..., 10:16] * omega[..., None] + params[..., 16:22], -700.0, 700.0)
    net = np.sum(params[..., 4:10] / (1.0 + np.exp(z)), axis=-1) + p(22)
    return np.select([form == 1, form == 2, form == 3], [power, log, net], 0.0)
