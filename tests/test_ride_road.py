"""ISO 8608 road generation: PSD, reproducibility, tracks, wheelbase delay."""

import numpy as np
import pytest
from scipy import signal

from models.ride import road

# Octave bands spanning the ISO 8608 classification band 0.011-2.83 cycles/m.
EDGES = np.geomspace(road.ISO_BAND[0], road.ISO_BAND[1], 9)


def _band_ratios(method, road_class, seed, realisations):
    """Mean of estimated PSD / Gd(n) in each octave band, averaged over realisations and
    both (independent) tracks.

    Estimator: the harmonic profile is L-periodic by construction, so the rectangular-window
    periodogram of one period is its exact line spectrum; the filtered-white-noise profile
    is not periodic, so it gets a Hann-window periodogram (a rectangular window would leak
    the steep n^-2 spectrum upward by ~15 %).
    """
    dx, length = 0.02, 4096.0
    gd0 = road.class_gd0(road_class)
    rng = np.random.default_rng(seed)
    acc = 0.0
    for _ in range(realisations):
        _, z = road.generate(method, length, dx, gd0, rng, n_tracks=2)
        window = "boxcar" if method == "harmonic" else "hann"
        f, p = signal.periodogram(z, fs=1 / dx, window=window, axis=-1)
        acc = acc + p.sum(axis=0)
    p = acc / (2 * realisations)
    out = []
    for lo, hi in zip(EDGES[:-1], EDGES[1:]):
        m = (f >= lo) & (f < hi)
        out.append(np.mean(p[m] / road.gd(f[m], gd0)))
    return np.array(out)


@pytest.mark.parametrize("method,realisations", [("harmonic", 2), ("white_noise", 20)])
@pytest.mark.parametrize("road_class", ["A", "B", "C", "D"])
def test_psd_reproduces_iso8608_within_10_percent(method, road_class, realisations):
    # Reference: ISO 8608 Gd(n) = Gd(n0) (n/n0)^-2, n0 = 0.1 cycles/m, Gd(n0) the class's
    # geometric mean (A 16e-6 ... D 1024e-6 m^3, as seed 001 quotes).
    seed = 100 + "ABCD".index(road_class)
    r = _band_ratios(method, road_class, seed, realisations)
    assert np.all(np.abs(r - 1) < 0.10), r


def test_class_values_follow_iso8608():
    # ISO 8608 Table 1 geometric means: A 16, B 64, ..., H 262144 (x1e-6 m^3).
    assert road.class_gd0("A") == pytest.approx(16e-6)
    assert road.class_gd0("B") == pytest.approx(64e-6)
    assert road.class_gd0("D") == pytest.approx(1024e-6)
    assert road.class_gd0("H") == pytest.approx(262144e-6)
    with pytest.raises(ValueError, match="class"):
        road.class_gd0("J")


@pytest.mark.parametrize("method", ["harmonic", "white_noise"])
def test_same_seed_same_road(method):
    a = road.generate(method, 500.0, 0.05, 64e-6, np.random.default_rng(7), n_tracks=2)[1]
    b = road.generate(method, 500.0, 0.05, 64e-6, np.random.default_rng(7), n_tracks=2)[1]
    c = road.generate(method, 500.0, 0.05, 64e-6, np.random.default_rng(8), n_tracks=2)[1]
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize("method", ["harmonic", "white_noise"])
@pytest.mark.parametrize("coh", [0.0, 0.5, 1.0])
def test_track_coherence_option(method, coh):
    rng = np.random.default_rng(3)
    dx = 0.05
    _, z = road.generate(method, 8192.0, dx, 256e-6, rng, n_tracks=2, coherence=coh)
    f, c = signal.coherence(z[0], z[1], fs=1 / dx, nperseg=4096)
    m = (f > 0.05) & (f < 2.0)
    assert abs(np.mean(c[m]) - coh) < 0.05


def test_rear_wheel_sees_front_input_delayed_by_wheelbase_over_speed():
    rng = np.random.default_rng(0)
    x, z = road.generate("harmonic", 1000.0, 0.02, 64e-6, rng, n_tracks=2)
    speed, a, b = 20.0, 1.0, 1.56
    dt = 0.001
    t = np.arange(0, 5, dt)
    q, _ = road.wheel_inputs(x, z, t, speed, np.array([a, -b]), np.array([0, 0]))
    lag = int(round((a + b) / speed / dt))  # 0.128 s = 128 samples
    assert np.allclose(q[1, lag:], q[0, :-lag], atol=1e-12)
