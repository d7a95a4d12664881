"""ISO 2631-1:1997 weightings against the standard's tabulated factors and closed forms."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from models.ride import iso2631

DATA = Path(__file__).parent / "data" / "ride" / "iso2631_1997_weighting_factors.csv"

# The tabulated factors (x1000) of ISO 2631-1:1997, Table 3 (Wk, Wd, Wf: principal
# frequency weightings in one-third octaves) and Table 4 (We: additional weightings), at
# the nominal band centres printed in the tables, are in DATA (0.1-80 Hz for Wk, Wd, We;
# 0.02-4 Hz for Wf).  The standard computed these factors at the nominal frequencies, not
# at the exact 10**(n/10) ones (e.g. Wk at 0.125 Hz: 48.6 matches f = 0.125, not 0.1259).
#
# One entry is excluded: Wd at 10 Hz is printed as 212 while the standard's own transfer
# function (and the smooth -20 dB/decade run of its neighbours 253 at 8 Hz and 161 at
# 12.5 Hz, geometric mean 201.8) gives 201.7; every other Wd entry agrees within 0.35 %.
# That entry is a misprint, and test_wd_10hz_table_entry_is_the_outlier pins it down.
EXCLUDED = {("Wd", 10.0)}


def _table():
    lines = [ln for ln in DATA.read_text().splitlines() if ln and not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    out = {}
    for name in ("Wk", "Wd", "We", "Wf"):
        pairs = [(float(r["f_hz"]), float(r[name]) / 1000.0) for r in rows if r[name]]
        out[name] = pairs
    return out


TABLE = _table()


@pytest.mark.parametrize("name", ["Wk", "Wd", "We", "Wf"])
def test_magnitude_matches_iso2631_tables_3_and_4_within_1_percent(name):
    pairs = [(f, w) for f, w in TABLE[name] if (name, f) not in EXCLUDED]
    f = np.array([p[0] for p in pairs])
    w_tab = np.array([p[1] for p in pairs])
    w = iso2631.weighting_magnitude(name, f)
    rel = np.abs(w / w_tab - 1.0)
    assert len(f) >= 24
    assert rel.max() < 0.01, (name, f[rel.argmax()], w[rel.argmax()], w_tab[rel.argmax()])


def test_wd_10hz_table_entry_is_the_outlier():
    w = float(iso2631.weighting_magnitude("Wd", 10.0))
    assert abs(w - 0.2017) < 0.0005
    assert abs(0.212 / w - 1) > 0.04


def test_closed_form_limits():
    # Closed forms of Annex A: Wk upward step ratio (f6/f5)^2 between its plateaus, We and
    # Wd fall as 1/f (velocity proportional) well inside the band, Wf peaks near 0.16 Hz.
    wk = iso2631.weighting_magnitude("Wk", [1.0, 6.3])
    assert 1.9 < wk[1] / wk[0] < 2.3
    we = iso2631.weighting_magnitude("We", [10.0, 20.0])
    assert abs(we[0] / we[1] - 2.0) < 0.01
    f = np.logspace(-2, 1, 2000)
    assert 0.13 < f[np.argmax(iso2631.weighting_magnitude("Wf", f))] < 0.2


@pytest.mark.parametrize("name", ["Wk", "Wd", "We", "Wf"])
@pytest.mark.parametrize("fs", [500.0, 1000.0])
def test_digital_gain_matches_analogue_below_nyquist(name, fs):
    # Bilinear transform with prewarping: the error grows like (f/fs)^2; at f <= fs/25
    # it stays below 0.5 % (measured: 0.39 % for Wd at 40 Hz, fs = 1000 Hz).
    hi = fs / 25 if name != "Wf" else 2.0
    f = np.geomspace(0.05 if name != "Wf" else 0.02, hi, 12)
    _, h = signal.sosfreqz(iso2631.digital_sos(name, fs), worN=f, fs=fs)
    rel = np.abs(np.abs(h) / iso2631.weighting_magnitude(name, f) - 1)
    assert rel.max() < 0.005 if fs == 1000.0 else rel.max() < 0.02


def test_weighted_rms_of_a_sine_is_amplitude_times_gain_over_root_two():
    fs, f0, amp = 1000.0, 5.0, 2.0
    t = np.arange(0, 30.0, 1 / fs)
    x = amp * np.sin(2 * math.pi * f0 * t)
    aw = iso2631.weighted_rms("Wk", x, fs, discard_s=10.0)
    expect = amp / math.sqrt(2) * float(iso2631.weighting_magnitude("Wk", f0))
    assert abs(aw / expect - 1) < 2e-3


def test_welch_psd_integrates_to_variance():
    rng = np.random.default_rng(1)
    fs = 200.0
    x = rng.standard_normal(200_000)
    f, p = iso2631.psd_welch(x, fs)
    assert abs(np.trapezoid(p, f) / np.var(x) - 1) < 0.02


def test_unknown_weighting_is_refused():
    with pytest.raises(ValueError, match="unknown weighting"):
        iso2631.weighting_magnitude("Wq", 1.0)
