"""ISO 2631-1:1997 frequency weightings (Annex A definition) and weighted RMS.

The weightings are the products of four analogue transfer functions in the Laplace
variable ``s = 2*pi*i*f`` (ISO 2631-1:1997, Annex A, equations A.1-A.4):

* band-limiting high-pass  ``Hh = s^2 / (s^2 + w1 s/Q1 + w1^2)``
* band-limiting low-pass   ``Hl = w2^2 / (s^2 + w2 s/Q2 + w2^2)``
* acceleration-velocity transition
  ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)``
* upward step  ``Hs = (s^2 + w5 s/Q5 + w5^2) / (s^2 + w6 s/Q6 + w6^2)``, whose gain rises
  from ``(f5/f6)^2`` at low frequency to 1 at high frequency (for Wk, 0.5 -> 1, which
  is the step from 0.48 to 1.05 in the tabulated factors)

with ``wi = 2*pi*fi``.  ``Q1 = Q2 = 1/sqrt(2)`` (second-order Butterworth band limits).
An infinite ``fi`` removes the corresponding factor (``s/w3 -> 0`` and so on).  The
parameter values are those of the standard's parameter table (Table A.1 in the 1997
edition; the weighting factors it yields are tabulated in Tables 3 and 4).

Units: input accelerations in m/s^2 (or rad/s^2 for We), frequencies in Hz, sample rates
in Hz.  Signals are 1-D arrays or arrays whose *last* axis is time.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

INF = math.inf
SQRT1_2 = 1.0 / math.sqrt(2.0)

#: ISO 2631-1:1997 Table A.1 parameters: f in Hz, Q dimensionless.
#: Keys: f1, f2 (band limits), f3, f4, Q4 (a-v transition), f5, Q5, f6, Q6 (upward step).
PARAMETERS: dict[str, dict[str, float]] = {
    # Wk: vertical (z) on the seat, comfort and health
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91),
    # Wd: horizontal (x, y) on the seat
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, Q4=0.63, f5=INF, Q5=1.0, f6=INF, Q6=1.0),
    # We: rotational (roll, pitch, yaw) on the seat
    "We": dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, Q4=0.63, f5=INF, Q5=1.0, f6=INF, Q6=1.0),
    # Wf: motion sickness, vertical
    "Wf": dict(f1=0.08, f2=0.63, f3=INF, f4=0.25, Q4=0.86, f5=0.0625, Q5=0.80, f6=0.1, Q6=0.80),
}


def _check(name: str) -> dict[str, float]:
    try:
        return PARAMETERS[name]
    except KeyError:
        raise ValueError(f"unknown weighting {name!r}; expected one of {sorted(PARAMETERS)}") from None


def analog_tf(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Analogue transfer function of weighting ``name`` as polynomial coefficients in s.

    Returns ``(b, a)``, highest power first (scipy.signal convention); s in rad/s.
    """
    p = _check(name)
    w = {k: 2 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    factors = []  # list of (num, den)
    # high-pass, Q1 = 1/sqrt(2)
    factors.append(([1.0, 0.0, 0.0], [1.0, w["f1"] / SQRT1_2, w["f1"] ** 2]))
    # low-pass, Q2 = 1/sqrt(2)
    factors.append(([w["f2"] ** 2], [1.0, w["f2"] / SQRT1_2, w["f2"] ** 2]))
    # acceleration-velocity transition
    num_t = [1.0] if math.isinf(p["f3"]) else [1.0 / w["f3"], 1.0]
    den_t = [1.0] if math.isinf(p["f4"]) else [1.0 / w["f4"] ** 2, 1.0 / (p["Q4"] * w["f4"]), 1.0]
    factors.append((num_t, den_t))
    # upward step
    if not math.isinf(p["f5"]):
        factors.append(([1.0, w["f5"] / p["Q5"], w["f5"] ** 2], [1.0, w["f6"] / p["Q6"], w["f6"] ** 2]))
    b = np.array([1.0])
    a = np.array([1.0])
    for nb, na in factors:
        b = np.polymul(b, nb)
        a = np.polymul(a, na)
    return b, a


def weighting_magnitude(name: str, f_hz) -> np.ndarray:
    """|W(i 2 pi f)| of ISO 2631-1 weighting ``name`` ("Wk", "Wd", "We", "Wf").

    ``f_hz``: scalar or array of frequencies in Hz (> 0).  Returns an array of the same
    shape, dimensionless (the standard's weighting factor, not x1000).
    """
    f = np.asarray(f_hz, dtype=float)
    b, a = analog_tf(name)
    s = 2j * math.pi * f
    return np.abs(np.polyval(b, s) / np.polyval(a, s))


def digital_sos(name: str, fs: float) -> np.ndarray:
    """Digital realisation of weighting ``name`` at sample rate ``fs`` (Hz) as second-order
    sections (scipy ``sos`` array, shape (n_sections, 6)).

    Each analogue factor is mapped by the bilinear transform, prewarped at its own
    characteristic frequency so that the corner (or for the band-limiting high-pass, the
    corner f1) is exact.  The low-pass f2 = 100 Hz is clipped to 0.45 fs when fs is so low
    that it would sit above Nyquist; this only matters for fs < 222 Hz.
    """
    p = _check(name)
    if fs <= 0:
        raise ValueError("fs must be positive")
    sections = []

    def add(num, den, f_warp):
        bz, az = _bilinear_warp(num, den, fs, min(f_warp, 0.45 * fs))
        bz = np.pad(bz, (3 - len(bz), 0)) if len(bz) < 3 else bz
        az = np.pad(az, (3 - len(az), 0)) if len(az) < 3 else az
        sections.append(np.concatenate([bz, az]) / az[0])

    w1, w2 = 2 * math.pi * p["f1"], 2 * math.pi * min(p["f2"], 0.45 * fs)
    add([1.0, 0.0, 0.0], [1.0, w1 / SQRT1_2, w1**2], p["f1"])
    add([w2**2], [1.0, w2 / SQRT1_2, w2**2], min(p["f2"], 0.45 * fs))
    if not math.isinf(p["f4"]):
        w3, w4 = 2 * math.pi * p["f3"], 2 * math.pi * p["f4"]
        num_t = [1.0] if math.isinf(p["f3"]) else [1.0 / w3, 1.0]
        add(num_t, [1.0 / w4**2, 1.0 / (p["Q4"] * w4), 1.0], p["f4"])
    if not math.isinf(p["f5"]):
        w5, w6 = 2 * math.pi * p["f5"], 2 * math.pi * p["f6"]
        add([1.0, w5 / p["Q5"], w5**2], [1.0, w6 / p["Q6"], w6**2], math.sqrt(p["f5"] * p["f6"]))
    return np.array(sections)


def _bilinear_warp(num, den, fs, f_warp):
    """Bilinear transform with prewarping at f_warp (Hz): s -> (w/tan(w/2fs)) (1-z^-1)/(1+z^-1).

    Implemented by scaling the analogue frequency axis so that scipy's plain bilinear
    transform maps f_warp exactly: s' = s * k with k = (2 fs / w) tan(w / 2 fs).
    """
    w = 2 * math.pi * f_warp
    k = (2 * fs / w) * math.tan(w / (2 * fs))
    # H(s) evaluated at s/k  -> coefficient of s^j scaled by k^-j
    num = np.atleast_1d(np.asarray(num, float))
    den = np.atleast_1d(np.asarray(den, float))
    n = max(len(num), len(den))
    num = np.concatenate([np.zeros(n - len(num)), num])
    den = np.concatenate([np.zeros(n - len(den)), den])
    powers = np.arange(n - 1, -1, -1)
    num = num / k**powers
    den = den / k**powers
    return signal.bilinear(num, den, fs=fs)


def weight_signal(name: str, x, fs: float) -> np.ndarray:
    """Apply weighting ``name`` to signal ``x`` sampled at ``fs`` Hz (causal IIR, SOS form).

    ``x``: array, time along the last axis, any units.  Returns the weighted signal, same
    shape and units.  The filter starts from rest, so discard the first few seconds
    (about 3/f1) before taking statistics of a signal that does not start at zero.
    """
    sos = digital_sos(name, fs)
    return signal.sosfilt(sos, np.asarray(x, dtype=float), axis=-1)


def rms(x, axis: int = -1) -> np.ndarray:
    """Root mean square along ``axis`` (ISO 2631-1 eq. 1 with T the record length)."""
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=axis))


def weighted_rms(name: str, x, fs: float, discard_s: float = 0.0) -> np.ndarray:
    """Frequency-weighted RMS ``a_w`` of ``x`` (time on the last axis, sampled at ``fs``).

    ``discard_s`` seconds at the start of the weighted signal are left out of the mean.
    Units are those of ``x`` (m/s^2 for translations, rad/s^2 for rotations).
    """
    y = weight_signal(name, x, fs)
    i0 = int(round(discard_s * fs))
    return rms(y[..., i0:])


def psd_welch(x, fs: float, nperseg: int | None = None, **kw) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of ``x`` (time on the last axis).

    Returns ``(f, Pxx)`` with ``f`` in Hz and ``Pxx`` in units(x)^2/Hz, Hann window, 50 %
    overlap, linear detrend off (mean removed).  Default segment: 8 s or the record.
    """
    x = np.asarray(x, dtype=float)
    if nperseg is None:
        nperseg = min(x.shape[-1], int(round(8 * fs)))
    kw.setdefault("window", "hann")
    kw.setdefault("detrend", "constant")
    return signal.welch(x, fs=fs, nperseg=nperseg, axis=-1, **kw)
