"""ISO 8608 road profiles: classes A-H, two tracks, wheel inputs delayed by the wheelbase.

ISO 8608 displacement PSD (one-sided, in the spatial frequency n, cycles/m)::

    Gd(n) = Gd(n0) * (n / n0) ** -w,   n0 = 0.1 cycles/m,  w = 2 (waviness)

``Gd(n0)`` in m^3 is the geometric mean of each class (A = 16e-6 ... H = 262144e-6).
Two generators are provided, both returning a profile sampled on a uniform distance grid:

* ``harmonic``: the harmonic superposition  z(x) = sum_k sqrt(2 Gd(n_k) dn) cos(2 pi n_k x + phi_k),
  with n_k = k/L on the band [n_lo, n_hi], dn = 1/L and phi_k uniform on [0, 2 pi).  The sum
  is evaluated exactly on the grid by one inverse real FFT (the profile is L-periodic).
* ``white_noise``: first-order filtered white noise in distance,
  dz/dx = -2 pi n_c z + 2 pi n0 sqrt(Gd(n0)) w(x), with w of unit one-sided PSD; its PSD is
  Gd(n0) n0^2 / (n^2 + n_c^2), i.e. ISO 8608 with w = 2 above n_c.  It is sampled exactly as
  the AR(1) process that the continuous one is at the grid points (started stationary).
  (Seed 001 writes the same filter in time: dq/dt + 2 pi f0 q = 2 pi n0 sqrt(Gq(n0) v) w(t).)

Everything random comes from a ``numpy.random.Generator`` passed in, so a seed reproduces a
road exactly.  Units: m, cycles/m, m/s, s.
"""

from __future__ import annotations

import math

import numpy as np

N0 = 0.1  #: reference spatial frequency, cycles/m (ISO 8608)
ISO_BAND = (0.011, 2.83)  #: spatial band of ISO 8608 classification, cycles/m
#: Gd(n0) in m^3 (geometric mean of each ISO 8608 class)
CLASSES = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}


def class_gd0(road_class: str) -> float:
    """Gd(n0) (m^3) of ISO 8608 class ``road_class`` ("A".."H")."""
    try:
        return CLASSES[road_class.upper()]
    except (KeyError, AttributeError):
        raise ValueError(f"unknown ISO 8608 class {road_class!r}; expected one of A..H") from None


def gd(n, gd0: float, waviness: float = 2.0) -> np.ndarray:
    """ISO 8608 displacement PSD Gd(n) in m^3 at spatial frequencies ``n`` (cycles/m)."""
    return gd0 * (np.asarray(n, float) / N0) ** (-waviness)


def _grid(length: float, dx: float) -> int:
    if length <= 0 or dx <= 0:
        raise ValueError("length and dx must be positive")
    return int(math.ceil(length / dx / 2.0)) * 2


def harmonic_profile(
    length: float,
    dx: float,
    gd0: float,
    rng: np.random.Generator,
    band=ISO_BAND,
    waviness: float = 2.0,
    n_tracks: int = 1,
    coherence: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Road tracks by harmonic superposition.

    Parameters: ``length`` (m, rounded up to an even number of samples), ``dx`` (m),
    ``gd0`` (m^3), ``rng``, ``band`` (n_lo, n_hi) in cycles/m, ``waviness``, ``n_tracks``
    (1 or 2: left, right), ``coherence`` gamma^2 in [0, 1] between the two tracks at every
    n (0: independent, 1: identical).
    Returns ``(x, z)``: x shape (N,), z shape (n_tracks, N), in m.
    """
    n_pts = _grid(length, dx)
    big_l = n_pts * dx
    k = np.arange(n_pts // 2 + 1)
    n = k / big_l
    sel = (n >= band[0]) & (n <= band[1]) & (k > 0)
    amp = np.zeros(k.shape)
    amp[sel] = np.sqrt(2.0 * gd(n[sel], gd0, waviness) / big_l)
    phases = rng.uniform(0, 2 * math.pi, size=(2, k.size))
    tracks = []
    rho = math.sqrt(_check_coh(coherence))
    for j in range(n_tracks):
        if j == 0:
            spec = amp * np.exp(1j * phases[0])
        else:
            spec = amp * (rho * np.exp(1j * phases[0]) + math.sqrt(1 - rho * rho) * np.exp(1j * phases[1]))
        tracks.append(np.fft.irfft(spec * (n_pts / 2.0), n=n_pts))
    return np.arange(n_pts) * dx, np.array(tracks)


def white_noise_profile(
    length: float,
    dx: float,
    gd0: float,
    rng: np.random.Generator,
    n_cut: float = 0.0011,
    n_tracks: int = 1,
    coherence: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Road tracks by filtered white noise (see module docstring).

    ``n_cut`` (cycles/m) is the filter corner n_c; the default sits a decade below the ISO
    band so that Gd is within 1 % of ISO 8608 from 0.011 cycles/m up.  Other parameters and
    the return value as in :func:`harmonic_profile`.  Samples spaced ``dx`` alias the
    spectrum: keep 1/(2 dx) well above the band (dx = 0.02 m adds < 1.5 % at 2.83 cycles/m).
    """
    n_pts = _grid(length, dx)
    phi = math.exp(-2 * math.pi * n_cut * dx)
    var = gd0 * N0**2 * math.pi / (2.0 * n_cut)  # integral of Gd0 n0^2/(n^2+nc^2) over n > 0
    e = rng.standard_normal((2, n_pts))
    e[:, 1:] *= math.sqrt(var * (1 - phi * phi))
    e[:, 0] *= math.sqrt(var)
    from scipy.signal import lfilter

    base = lfilter([1.0], [1.0, -phi], e, axis=-1)  # exact AR(1) of the OU process
    rho = math.sqrt(_check_coh(coherence))
    tracks = [base[0]]
    if n_tracks == 2:
        tracks.append(rho * base[0] + math.sqrt(1 - rho * rho) * base[1])
    return np.arange(n_pts) * dx, np.array(tracks[:n_tracks])


def _check_coh(c: float) -> float:
    if not 0.0 <= c <= 1.0:
        raise ValueError("coherence must be in [0, 1]")
    return float(c)


def generate(
    method: str, length: float, dx: float, gd0: float, rng: np.random.Generator, **kw
) -> tuple[np.ndarray, np.ndarray]:
    """Dispatch to :func:`harmonic_profile` (``"harmonic"``) or
    :func:`white_noise_profile` (``"white_noise"``)."""
    if method == "harmonic":
        return harmonic_profile(length, dx, gd0, rng, **kw)
    if method == "white_noise":
        return white_noise_profile(length, dx, gd0, rng, **kw)
    raise ValueError(f"unknown road method {method!r}; expected 'harmonic' or 'white_noise'")


def wheel_inputs(
    x: np.ndarray,
    z: np.ndarray,
    t: np.ndarray,
    speed: float,
    wheel_x: np.ndarray,
    wheel_track: np.ndarray,
    s0: float = 0.0,
):
    """Road displacement and velocity under each wheel.

    ``x`` (N,) profile grid (m), ``z`` (n_tracks, N) profile (m), ``t`` (nt,) times (s),
    ``speed`` (m/s), ``wheel_x`` (nw,) longitudinal wheel positions relative to the body CG
    (m, +forward: a rear wheel at -b sees the profile wheelbase/speed later than the front),
    ``wheel_track`` (nw,) index of the track under each wheel (0 left, 1 right), ``s0`` (m)
    distance of the CG along the road at t = 0.
    Returns ``(q, qdot)``, each shape (nw, nt), in m and m/s.  The profile is treated as
    periodic with period len(x)*dx, linear between samples.
    """
    dx = x[1] - x[0]
    period = x.size * dx
    q = np.empty((len(wheel_x), t.size))
    qd = np.empty_like(q)
    for i, (xw, tr) in enumerate(zip(wheel_x, wheel_track)):
        s = (s0 + speed * t + xw) % period
        zp = np.append(z[tr], z[tr][0])
        xp = np.append(x, period)
        q[i] = np.interp(s, xp, zp)
        slope = np.diff(zp) / dx
        qd[i] = speed * slope[np.minimum((s // dx).astype(int), x.size - 1)]
    return q, qd
