"""Frequency-dependent mount stiffness and damping fits of seed 000.

Forms (omega in rad/s; K in N/m, C in N s/m):

* power law (elastomer stiffness, seed 000 eq. 2):  K = b1 * omega**b2
* logarithmic (elastomer damping, eq. 3):           C = s1 * ln(omega) + s2
* sigmoid network (hydraulic mounts, eqs. 4-8):     f = sum_i d1_i / (1 + exp(d2_i omega + d3_i)) + d4
  (one hidden layer of logistic units, equivalent to tanh units: 1/(1+e^x) = (1 - tanh(x/2))/2)

Each fit returns its parameters and the coefficient of determination R^2.  Inputs are 1-D
arrays of equal length.  A fitted mount's dynamic stiffness is ``K(omega) + i omega C(omega)``
(:func:`dynamic_stiffness`).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def r_squared(y, y_fit) -> float:
    """1 - SS_res/SS_tot."""
    y = np.asarray(y, float)
    return float(1 - np.sum((y - y_fit) ** 2) / np.sum((y - y.mean()) ** 2))


def fit_power_law(omega, k) -> dict:
    """Least squares of ln K = ln b1 + b2 ln omega; returns {"b1", "b2", "r2"} (r2 on K)."""
    w, k = np.asarray(omega, float), np.asarray(k, float)
    b2, lnb1 = np.polyfit(np.log(w), np.log(k), 1)
    b1 = float(np.exp(lnb1))
    return {"b1": b1, "b2": float(b2), "r2": r_squared(k, b1 * w**b2)}


def fit_logarithmic(omega, c) -> dict:
    """Linear least squares of C = s1 ln omega + s2; returns {"s1", "s2", "r2"}."""
    w, c = np.asarray(omega, float), np.asarray(c, float)
    s1, s2 = np.polyfit(np.log(w), c, 1)
    return {"s1": float(s1), "s2": float(s2), "r2": r_squared(c, s1 * np.log(w) + s2)}


def sigmoid_net(omega, params) -> np.ndarray:
    """Evaluate sum_i d1_i/(1+exp(d2_i w + d3_i)) + d4; ``params`` = (d1[n], d2[n], d3[n], d4)."""
    d1, d2, d3, d4 = params
    w = np.asarray(omega, float)[:, None]
    z = np.clip(np.asarray(d2)[None] * w + np.asarray(d3)[None], -700, 700)
    return np.sum(np.asarray(d1)[None] / (1 + np.exp(z)), axis=1) + d4


def fit_sigmoid_net(omega, y, n_units: int = 5, seed: int = 0, restarts: int = 3) -> dict:
    """Fit the seed 000 network shape by nonlinear least squares (scaled variables,
    deterministic multi-start from ``seed``).  Returns {"d1", "d2", "d3", "d4", "r2"}."""
    # imported here: the scenario format evaluates fitted curves, and loads without scipy
    from scipy.optimize import least_squares

    w, y = np.asarray(omega, float), np.asarray(y, float)
    ws, ys = w.max(), max(np.ptp(y), 1e-12)
    x, yy = w / ws, (y - y.mean()) / ys
    rng = np.random.default_rng(seed)
    best = None
    for r in range(restarts):
        centres = np.sort(rng.uniform(0.05, 0.95, n_units)) if r else np.linspace(0.1, 0.9, n_units)
        slopes = rng.uniform(5, 30, n_units) * rng.choice([-1, 1], n_units)
        p0 = np.concatenate([rng.normal(0, 1, n_units), slopes, -slopes * centres, [0.0]])

        def res(p):
            return sigmoid_net(x, (p[:n_units], p[n_units : 2 * n_units], p[2 * n_units : 3 * n_units], p[-1])) - yy

        def jac(p):
            d1 = p[:n_units]
            z = np.clip(p[n_units : 2 * n_units][None] * x[:, None] + p[2 * n_units : 3 * n_units][None], -700, 700)
            s = 1 / (1 + np.exp(z))
            ds = -d1[None] * s * (1 - s)
            return np.hstack([s, ds * x[:, None], ds, np.ones((x.size, 1))])

        sol = least_squares(res, p0, jac=jac, method="lm", max_nfev=300 * p0.size)
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None  # at least one start ran
    p = best.x
    d1 = p[:n_units] * ys
    d2 = p[n_units : 2 * n_units] / ws
    d3 = p[2 * n_units : 3 * n_units]
    d4 = p[-1] * ys + y.mean()
    fit = sigmoid_net(w, (d1, d2, d3, d4))
    return {"d1": d1.tolist(), "d2": d2.tolist(), "d3": d3.tolist(), "d4": float(d4), "r2": r_squared(y, fit)}


def canonical_net(params) -> tuple[list, list, list, float]:
    """The same network with every unit's slope ``d2 >= 0`` and units sorted by their step
    position ``-d3/d2``: ``d1/(1+e^z) = d1 - d1/(1+e^-z)`` makes (d1, d2, d3, d4) and
    (-d1, -d2, -d3, d4 + d1) the same curve, so fitted parameters are compared in this form."""
    d1, d2, d3, d4 = (
        np.array(params[0], float),
        np.array(params[1], float),
        np.array(params[2], float),
        float(params[3]),
    )
    neg = d2 < 0
    d4 += float(np.sum(d1[neg]))
    d1[neg], d2[neg], d3[neg] = -d1[neg], -d2[neg], -d3[neg]
    order = np.argsort(-d3 / d2)
    return d1[order].tolist(), d2[order].tolist(), d3[order].tolist(), d4


def dynamic_stiffness(omega, k_of_w, c_of_w) -> np.ndarray:
    """K(omega) + i omega C(omega) for callables ``k_of_w``, ``c_of_w`` (N/m)."""
    w = np.asarray(omega, float)
    return k_of_w(w) + 1j * w * c_of_w(w)


# ---------------------------------------------------------------------------------------
# Tabulated lab data (CSV) and fitted mounts
# ---------------------------------------------------------------------------------------

CSV_COLUMNS = ("frequency_hz", "amplitude_m", "K_n_per_m", "C_ns_per_m")


class MountDataError(ValueError):
    """A mount-data CSV was refused; ``errors`` lists ``"line N, column X: reason"`` strings."""

    def __init__(self, errors):
        self.errors = list(errors)
        super().__init__("invalid mount data:\n  " + "\n  ".join(self.errors))


def parse_mount_csv(text: str, source: str = "<csv>") -> dict:
    """Parse tabulated mount characterisation data.

    Format: comma-separated, optional ``#`` comment lines and blank lines, one header line
    naming the four columns ``frequency_hz, amplitude_m, K_n_per_m, C_ns_per_m`` (any
    order, extra columns ignored), then one row per measurement: excitation frequency (Hz,
    > 0), excitation amplitude (m, > 0; the seed's +-0.01, 0.2 and 2 mm), dynamic stiffness
    K (N/m, > 0) and equivalent viscous damping C (N s/m, >= 0).

    Returns ``{"frequency_hz", "amplitude_m", "K", "C"}`` as float arrays.  Raises
    :class:`MountDataError` listing every problem as ``"line N, column X: reason"``
    (line numbers are 1-based lines of the file).
    """
    errors: list[str] = []
    header = None
    rows: list[tuple[float, ...]] = []
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = cells
            missing = [c for c in CSV_COLUMNS if c not in header]
            for c in missing:
                errors.append(
                    f"line {ln}, column {c}: missing from the header (expected columns {', '.join(CSV_COLUMNS)})"
                )
            if missing:
                break
            continue
        if len(cells) != len(header):
            errors.append(f"line {ln}, column -: expected {len(header)} values (got {len(cells)})")
            continue
        vals: list[float | None] = []
        for name in CSV_COLUMNS:
            s = cells[header.index(name)]
            v: float | None
            try:
                v = float(s)
            except ValueError:
                errors.append(f"line {ln}, column {name}: not a number: {s!r}")
                vals.append(None)
                continue
            if not np.isfinite(v):
                errors.append(f"line {ln}, column {name}: must be a finite number (got {s!r})")
                v = None
            elif name == "C_ns_per_m" and v is not None and v < 0:
                errors.append(f"line {ln}, column {name}: must be >= 0 (got {v:g})")
            elif name != "C_ns_per_m" and v is not None and v <= 0:
                errors.append(f"line {ln}, column {name}: must be > 0 (got {v:g})")
            vals.append(v)
        if None not in vals:
            rows.append(tuple(v for v in vals if v is not None))
    if header is None:
        errors.append("line 1, column -: no header line (file is empty or all comments)")
    elif not errors and len(rows) < 3:
        errors.append(f"line {ln}, column -: need at least 3 data rows to fit (got {len(rows)})")
    if errors:
        raise MountDataError([f"{source}: {e}" if source else e for e in errors])
    a = np.array(rows, float)
    return {"frequency_hz": a[:, 0], "amplitude_m": a[:, 1], "K": a[:, 2], "C": a[:, 3]}


def load_mount_csv(path) -> dict:
    """:func:`parse_mount_csv` of a file; errors are prefixed with the path."""
    from pathlib import Path

    p = Path(path)
    return parse_mount_csv(p.read_text(encoding="utf-8"), source=str(p))


def _select_amplitude(data: dict, amplitude_m):
    amps = np.unique(data["amplitude_m"])
    if amplitude_m is None:
        if amps.size > 1:
            raise ValueError(f"data hold {amps.size} amplitudes {amps.tolist()} m; choose one (amplitude_m=)")
        amplitude_m = amps[0]
    m = np.isclose(data["amplitude_m"], amplitude_m, rtol=1e-6, atol=0)
    if m.sum() < 3:
        raise ValueError(f"fewer than 3 rows at amplitude {amplitude_m} m (have {amps.tolist()})")
    return float(amplitude_m), m


def fit_mount(data: dict, kind: str = "elastomer", amplitude_m=None, n_units: int = 5, seed: int = 0) -> dict:
    """Fit K(omega) and C(omega) of one amplitude of tabulated data (see :func:`parse_mount_csv`).

    ``kind="elastomer"``: K by the power law (seed 000 eq. 2), C by the logarithmic form
    (eq. 3).  ``kind="hydraulic"``: both by the sigmoid/tanh network of eqs. 4-8 with
    ``n_units`` units.  Returns ``{"kind", "amplitude_m", "omega_range", "K": {...params,
    "form", "r2"}, "C": {...}}``, a JSON-friendly description usable by
    :func:`fitted_dynamic_stiffness`.
    """
    amp, m = _select_amplitude(data, amplitude_m)
    w = 2 * np.pi * data["frequency_hz"][m]
    k, c = data["K"][m], data["C"][m]
    if kind == "elastomer":
        fk = {"form": "power_law", **fit_power_law(w, k)}
        fc = {"form": "logarithmic", **fit_logarithmic(w, c)}
    elif kind == "hydraulic":
        fk = {"form": "sigmoid_net", **fit_sigmoid_net(w, k, n_units=n_units, seed=seed)}
        fc = {"form": "sigmoid_net", **fit_sigmoid_net(w, c, n_units=n_units, seed=seed + 1)}
    else:
        raise ValueError(f"kind must be 'elastomer' or 'hydraulic' (got {kind!r})")
    return {"kind": kind, "amplitude_m": amp, "omega_range": [float(w.min()), float(w.max())], "K": fk, "C": fc}


def evaluate_form(part: dict, omega) -> np.ndarray:
    """Evaluate one fitted curve (``fit["K"]`` or ``fit["C"]``) at ``omega`` (rad/s)."""
    w = np.asarray(omega, float)
    form = part["form"]
    if form == "power_law":
        return part["b1"] * w ** part["b2"]
    if form == "logarithmic":
        return part["s1"] * np.log(w) + part["s2"]
    if form == "sigmoid_net":
        return sigmoid_net(w, (part["d1"], part["d2"], part["d3"], part["d4"]))
    raise ValueError(f"unknown fitted form {form!r}")


def fitted_dynamic_stiffness(fit: dict, f_hz) -> np.ndarray:
    """Complex dynamic stiffness ``K(w) + i w C(w)`` (N/m) of a fitted mount at ``f_hz`` (Hz).

    ``fit`` is the result of :func:`fit_mount` (or a dict with ``"K"`` and ``"C"`` parts of
    the same shape).  Outside the fitted ``omega_range`` the curves are evaluated as they
    are (the power law and the network extrapolate smoothly; the logarithm is clamped at
    omega >= the lower end of the range so it stays finite at 0 Hz).  Intended as a
    frequency-dependent mount for frequency-domain use (e.g. the 12-DOF model).
    """
    w = 2 * np.pi * np.atleast_1d(np.asarray(f_hz, float))
    lo = fit.get("omega_range", [1e-9, None])[0]
    wk = np.maximum(w, lo)
    return evaluate_form(fit["K"], wk) + 1j * w * evaluate_form(fit["C"], wk)


# ---------------------------------------------------------------------------------------
# Seed 000's own fitted curves (eqs. 2, 3, 5-8)
# ---------------------------------------------------------------------------------------
#
# The seed's text lost most minus signs of eqs. 3 and 5-8.  Reading used here (documented
# in docs/seeds.md): inside each exponent the pair (d2 w, d3) has opposite signs, so every
# logistic step lies inside the tested band (the printed '+' survives; a missing sign
# between is '-'); between terms a missing sign is '-' (eqs. 5-7).  Eq. 8 (case 3
# stiffness, misprinted as 'K case2') is negative everywhere under that rule, so its four
# unsigned terms are read as '+', the only reading that gives a positive stiffness.
# Eq. 3: C = -3899.2 ln(w) + 128820 (the seed describes a "logarithmic decrement").

SEED000_CURVES: dict[str, dict[str, Any]] = {
    "case1": {
        "K": {"form": "power_law", "b1": 2648.5, "b2": 0.807},
        "C": {"form": "logarithmic", "s1": -3899.2, "s2": 128820.0},
    },
    "case2": {
        "K": {
            "form": "sigmoid_net",
            "d1": [627544.0, -4656.6, 6176.2, 34128.0, -139422.0],
            "d2": [0.096, -0.037, 0.1179, 0.1137, 0.19854],
            "d3": [-9.253, 6.572, -16.193, -4.6879, -12.87],
            "d4": 203533.0,
        },
        "C": {
            "form": "sigmoid_net",
            "d1": [6159.5, -76497.0, -22645.0, -306233.0, 198922.0],
            "d2": [0.0345, -0.1704, -0.2855, 0.099, 0.0957],
            "d3": [-3.779, 12.405, 18.624, -6.886, -7.2034],
            "d4": 103299.0,
        },
    },
    "case3": {
        "K": {
            "form": "sigmoid_net",
            "d1": [78.804, 111811.0, 31434.0, 7670.6, 2553.7],
            "d2": [3.4588, 0.1135, -0.10577, -0.03409, -0.11511],
            "d3": [-791.37, -8.1273, 5.0149, 6.4162, 15.396],
            "d4": 2424.0,
        },
        "C": {
            "form": "sigmoid_net",
            "d1": [11851.0, 201199.0, -132577.0, 53025.0, 1112.5],
            "d2": [0.0358, -0.081635, -0.0808, 0.12459, 0.05769],
            "d3": [-4.1636, 5.971, 6.4803, -9.2458, -12.387],
            "d4": -63925.0,
        },
    },
}
for _c in SEED000_CURVES.values():
    _c["omega_range"] = [2 * np.pi * 1.0, 2 * np.pi * 40.0]  # seed 000: tests from 1 to 40 Hz
