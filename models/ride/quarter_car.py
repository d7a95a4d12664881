"""Seed 000 quarter car with an engine on a frequency-dependent mount (its Section 4, Table 1).

Degrees of freedom: chassis (sprung mass) ``x_s`` and wheel/axle ``x_u``; the engine is a
prescribed displacement source ``x_e = alpha sin(w t)`` (seed 000 writes ``x_e`` and its
derivative explicitly and gives no engine mass in Table 1), connected to the chassis by
the mount ``k_m = K(w)``, ``b_m = C(w)`` evaluated at the excitation frequency ``w``::

    m_s x_s'' = -F_s + k_m (x_e - x_s) + b_m (x_e' - x_s')
    m_u x_u'' =  F_s - k_t x_u                             (smooth road, x_r = 0)
    F_s = b_sl dv - b_sy |dv| + b_snl sqrt|dv| sgn(dv) + k_sl d + k_snl d^3,
          d = x_s - x_u, dv = x_s' - x_u'

The seed prints the nonlinear damper term as ``b_snl |dv| sgn(dv)``, which equals
``b_snl dv`` and would be linear; it cites the quarter-car model of its refs. 28-30
(Tusset et al.), in which that term is ``b_snl sqrt|dv| sgn(dv)``; that form is used here.
Signs follow the seed's force balance (the asymmetric term ``-b_sy |dv|``).

For each amplitude and mount case the model is integrated (``scipy.integrate.solve_ivp``,
all excitation frequencies at once as one vectorised system) from the harmonic steady
state of its linear part, for ``settle_s`` plus one period of the lowest frequency; the
maximum chassis displacement ``max |x_s|`` over the last period of each frequency is
recorded.  Deterministic (no random input).

Mount cases (seed 000): ``case1`` elastomer (eqs. 2-3), ``case2`` hydraulic with standard
decoupler (eqs. 5-6), ``case3`` hydraulic with modified decoupler (eqs. 7-8), see
:data:`models.ride.characterisation.SEED000_CURVES` for the reading of the garbled signs;
or any fit of :func:`models.ride.characterisation.fit_mount`, or constant ``k``, ``c``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from .quarter_car_scenario import METHOD_COST, integration_time, mount_coefficients, omega_grid, output_times, validate

#: Seed 000 Table 1.
TABLE1 = {
    "m_s": 375.0,
    "m_u": 59.0,
    "b_sl": 700.0,
    "b_snl": 200.0,
    "b_sy": 400.0,
    "k_sl": 235e2,
    "k_snl": 235e4,
    "k_t": 190e3,
}
#: Seed 000 Section 4 text: first-mode reductions (%) of the maximum chassis displacement
#: against the elastomeric mount, per Figure 8 amplitude, for case 2 and case 3.
PAPER_FIRST_MODE_REDUCTION_PCT = {1e-4: (48.94, 48.58), 2e-4: (48.74, 48.60), 2e-3: (65.91, 66.47)}

# ----------------------------------------------------------------------------- model


def linear_response(p: dict, omega, k_m, b_m) -> np.ndarray:
    """Complex chassis and wheel displacement per unit engine displacement of the linear
    part (``b_sy = b_snl = k_snl = 0``); shape (2, n)."""
    w = np.asarray(omega, float)
    zm = k_m + 1j * w * b_m
    zs = p["k_sl"] + 1j * w * p["b_sl"]
    a11 = zm + zs - w * w * p["m_s"]
    a22 = zs + p["k_t"] - w * w * p["m_u"]
    det = a11 * a22 - zs * zs
    return np.vstack([zm * a22 / det, zm * zs / det])


def max_chassis_displacement(
    p: dict,
    omega,
    k_m,
    b_m,
    alpha: float,
    settle_s: float = 3.0,
    rtol: float = 1e-4,
    method: str = "RK45",
    points_per_period: int = 40,
) -> dict:
    """Integrate the nonlinear quarter car at every ``omega`` (rad/s, > 0) at once.

    Returns ``{"x_s_max": array (m), "x_s_max_linear": array (m), "nfev": int}``."""
    w = np.asarray(omega, float)
    km, bm = np.asarray(k_m, float), np.asarray(b_m, float)
    n = w.size
    h = linear_response(p, w, km, bm) * alpha  # x = Im(h e^{iwt}) for x_e = alpha sin
    y0 = np.concatenate([h[0].imag, (1j * w * h[0]).imag, h[1].imag, (1j * w * h[1]).imag])
    period = 2 * math.pi / w
    t_end = settle_s + period.max()
    dt = period.min() / points_per_period
    t_eval = np.arange(0.0, t_end + dt / 2, dt)
    t_eval = t_eval[t_eval <= t_end]
    ms, mu = p["m_s"], p["m_u"]

    def rhs(t, y):
        xs, vs, xu, vu = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n :]
        d, dv = xs - xu, vs - vu
        fs = (
            p["b_sl"] * dv
            - p["b_sy"] * np.abs(dv)
            + p["b_snl"] * np.sqrt(np.abs(dv)) * np.sign(dv)
            + p["k_sl"] * d
            + p["k_snl"] * d**3
        )
        xe, ve = alpha * np.sin(w * t), alpha * w * np.cos(w * t)
        fm = km * (xe - xs) + bm * (ve - vs)
        return np.concatenate([vs, (fm - fs) / ms, vu, (fs - p["k_t"] * xu) / mu])

    sol = solve_ivp(rhs, (0.0, t_end), y0, method=method, t_eval=t_eval, rtol=rtol, atol=1e-9 * alpha)
    if not sol.success:
        raise RuntimeError(f"quarter-car integration failed: {sol.message}")
    xs = sol.y[:n]
    last = sol.t[None, :] >= (t_end - period)[:, None]
    return {
        "x_s_max": np.max(np.where(last, np.abs(xs), 0.0), axis=1),
        "x_s_max_linear": np.abs(h[0]),
        "nfev": int(sol.nfev),
    }


def mode_peaks(omega, x) -> list[dict]:
    """Interior local maxima of ``x(omega)`` (resonance peaks), in increasing frequency."""
    x = np.asarray(x, float)
    idx = [i for i in range(1, x.size - 1) if x[i] > x[i - 1] and x[i] >= x[i + 1]]
    return [{"omega_rad_s": float(omega[i]), "x_s_max_m": float(x[i])} for i in idx]


# ----------------------------------------------------------------------------- scenario
#
# The scenario's models and :func:`validate` are in models/ride/quarter_car_scenario.py, with
# the excitation grid and the mount coefficients they check (imported above).


#: Steps per unit of t·|λ|max once the fastest eigenvalue sets RK45's step (measured 1.8-2.1
#: with k_t from 1e7 to 1e9 N/m on the seed 000 car).
STEPS_PER_RATE = 2.0


def fastest_rate(sc: dict) -> float:
    """|λ|max (1/s) of the linear part's state matrix over the excitation grid, with the mount
    at each frequency's K(w), C(w) and the asymmetric damper's slope b_sy added to b_sl (the
    b_snl sqrt term is left out: its slope is unbounded only at dv = 0).

    Notes
    -----
    ``A = [[0, I], [-M⁻¹K, -M⁻¹B]]`` with ``M = diag(m_s, m_u)``,
    ``K = [[k_sl + k_m, -k_sl], [-k_sl, k_sl + k_t]]`` and B alike from b_sl + b_sy and b_m.
    An explicit integrator's step is about 1/|λ|max once that exceeds the excitation's rate.
    """
    p = sc["vehicle"]
    w = omega_grid(sc["excitation"])
    b = p["b_sl"] + p["b_sy"]
    fastest = 0.0
    for mount in sc["mounts"]:
        km, bm = mount_coefficients(mount, w)
        a = np.zeros((w.size, 4, 4))
        a[:, 0, 2] = a[:, 1, 3] = 1.0
        a[:, 2, 0], a[:, 2, 1] = -(p["k_sl"] + km) / p["m_s"], p["k_sl"] / p["m_s"]
        a[:, 3, 0], a[:, 3, 1] = p["k_sl"] / p["m_u"], -(p["k_sl"] + p["k_t"]) / p["m_u"]
        a[:, 2, 2], a[:, 2, 3] = -(b + bm) / p["m_s"], b / p["m_s"]
        a[:, 3, 2], a[:, 3, 3] = b / p["m_u"], -b / p["m_u"]
        fastest = max(fastest, float(np.abs(np.linalg.eigvals(a)).max()))
    return fastest


def time_steps(sc: dict) -> int:
    """Time steps of a validated quarter-car scenario, in RK45 steps, summed over its
    integrations: per integration the frequencies (each its own quarter car, integrated side
    by side) × the larger of the output times and the steps the fastest eigenvalue forces
    (:func:`fastest_rate`: a tyre of 1e12 N/m would take hours, not seconds); the cost
    measure of :func:`models.ride.scenario.time_steps`."""
    steps = max(output_times(sc), int(STEPS_PER_RATE * integration_time(sc) * fastest_rate(sc)))
    per_integration = METHOD_COST[sc["simulation"]["method"]] * steps * omega_grid(sc["excitation"]).size
    return int(len(sc["mounts"]) * len(sc["excitation"]["amplitudes_m"]) * per_integration)


def run_scenario(scenario: dict, progress=None) -> dict:  # noqa: ANN001 - progress: (str) -> None
    """Run a quarter-car scenario: max chassis displacement against excitation frequency for
    every mount case and amplitude, the mode peaks, and the first-mode reduction of every
    case against the first (reference) case.

    Returns ``{"format": "mountopt.ride-quarter-car-result/1", "name", "model": "quarter_car",
    "omega_rad_s": [...], "amplitudes_m": [...], "cases": [{"name", "by_amplitude": [{
    "amplitude_m", "x_s_max_m": [...], "x_s_max_linear_m": [...], "peaks": [...],
    "first_mode": {...}, "first_mode_reduction_pct": float}]}], "elapsed_s"}``;
    ``progress(message)``, if given, hears of each integration before it runs.  Raises
    :class:`models.ride.fields.ScenarioError` listing every ``"path: reason"``.
    """
    return run_validated(validate(scenario), progress)


def run_validated(sc: dict, progress=None) -> dict:  # noqa: ANN001 - progress: (str) -> None
    """:func:`run_scenario` of a scenario :func:`validate` has returned."""
    t0 = time.perf_counter()
    p = {k: float(sc["vehicle"][k]) for k in TABLE1}
    w = omega_grid(sc["excitation"])
    sim = sc["simulation"]
    cases = []
    total = len(sc["mounts"]) * len(sc["excitation"]["amplitudes_m"])
    started = 0
    for m in sc["mounts"]:
        km, bm = mount_coefficients(m, w)
        rows = []
        for a in sc["excitation"]["amplitudes_m"]:
            started += 1
            if progress is not None:
                progress(f"integration {started}/{total}: {m['name']}, amplitude {float(a):g} m")
            r = max_chassis_displacement(
                p,
                w,
                km,
                bm,
                float(a),
                settle_s=sim["settle_s"],
                rtol=sim["rtol"],
                method=sim["method"],
                points_per_period=int(sim["points_per_period"]),
            )
            peaks = mode_peaks(w, r["x_s_max"])
            rows.append(
                {
                    "amplitude_m": float(a),
                    "x_s_max_m": r["x_s_max"].tolist(),
                    "x_s_max_linear_m": r["x_s_max_linear"].tolist(),
                    "peaks": peaks,
                    "first_mode": peaks[0] if peaks else None,
                }
            )
        cases.append(
            {
                "name": m["name"],
                "mount": {k: v for k, v in m.items() if k != "fit"},
                "k_m_n_per_m": km.tolist(),
                "b_m_ns_per_m": bm.tolist(),
                "by_amplitude": rows,
            }
        )
    for c in cases:
        for r, ref in zip(c["by_amplitude"], cases[0]["by_amplitude"]):
            x, x0 = r["first_mode"], ref["first_mode"]
            r["first_mode_reduction_pct"] = (
                100.0 * (x0["x_s_max_m"] - x["x_s_max_m"]) / x0["x_s_max_m"] if x and x0 else None
            )
    return {
        "format": "mountopt.ride-quarter-car-result/1",
        "name": sc.get("name", ""),
        "model": "quarter_car",
        "omega_rad_s": w.tolist(),
        "amplitudes_m": [float(a) for a in sc["excitation"]["amplitudes_m"]],
        "cases": cases,
        "elapsed_s": time.perf_counter() - t0,
    }
