"""Seed 000 mount-characteristic fits: parameter recovery and R^2 on noisy data."""

import numpy as np
import pytest

from models.ride import characterisation as ch

# Seed 000 test range: 1-40 Hz.
W = 2 * np.pi * np.linspace(1, 40, 60)


def test_power_law_recovers_seed000_eq2_parameters():
    # Seed 000 eq. 2: K_case1 = 2648.5 omega^0.807 (N/m, omega in rad/s).
    fit = ch.fit_power_law(W, 2648.5 * W**0.807)
    assert fit["b1"] == pytest.approx(2648.5, rel=0.01)
    assert fit["b2"] == pytest.approx(0.807, rel=0.01)


def test_logarithmic_recovers_known_parameters():
    # Seed 000 eq. 3 form; the sign of its first coefficient is lost in the text
    # ("3899.2 ln(w) + 128820"); a decrement is described, so s1 = -3899.2 is used.
    fit = ch.fit_logarithmic(W, -3899.2 * np.log(W) + 128820)
    assert fit["s1"] == pytest.approx(-3899.2, rel=0.01)
    assert fit["s2"] == pytest.approx(128820, rel=0.01)


def test_elastomer_fits_on_noisy_data_reach_r2():
    rng = np.random.default_rng(4)
    k = 2648.5 * W**0.807 * (1 + 0.01 * rng.standard_normal(W.size))
    c = (-3899.2 * np.log(W) + 128820) + 100 * rng.standard_normal(W.size)
    fk, fc = ch.fit_power_law(W, k), ch.fit_logarithmic(W, c)
    assert fk["r2"] >= 0.985 and fc["r2"] >= 0.985
    assert fk["b2"] == pytest.approx(0.807, rel=0.01)
    assert fc["s1"] == pytest.approx(-3899.2, rel=0.05)


def test_sigmoid_network_fits_a_hydraulic_shaped_curve():
    # A curve of the seed's network shape (two logistic steps on a plateau, like its
    # hydraulic-mount stiffness around the fluid resonance), 1 % noise of its range.
    true = ([150e3, -60e3], [-0.12, -0.2], [9.0, 30.0], 200e3)
    y0 = ch.sigmoid_net(W, true)
    rng = np.random.default_rng(5)
    y = y0 + 0.01 * np.ptp(y0) * rng.standard_normal(W.size)
    fit = ch.fit_sigmoid_net(W, y, n_units=3)  # the seed uses 5 units; 3 suffice here and run in 0.03 s
    assert fit["r2"] >= 0.985
    pred = ch.sigmoid_net(W, (fit["d1"], fit["d2"], fit["d3"], fit["d4"]))
    assert np.max(np.abs(pred - y0)) < 0.05 * np.ptp(y0)


def test_dynamic_stiffness_of_a_fitted_mount():
    kd = ch.dynamic_stiffness(W, lambda w: 2648.5 * w**0.807, lambda w: 500.0 + 0 * w)
    assert np.allclose(kd.imag, W * 500.0)


# --- CSV loader, fitted mounts, seed 000's own network curves -------------------------

DATA = __import__("pathlib").Path(__file__).parent / "data" / "ride" / "ride-seed000-mount-elastomer.csv"


def test_csv_loader_reads_shipped_example():
    d = ch.load_mount_csv(DATA)
    assert sorted(set(d["amplitude_m"])) == [1e-5, 2e-4, 2e-3]
    assert d["K"].size == 45 and np.all(d["C"] > 0)
    fit = ch.fit_mount(d, "elastomer", amplitude_m=1e-5)
    # generator: K = 120e3 w^0.05, C = -203 ln w + 1274 with 1 % scatter (make_example_mount_csv.py)
    assert fit["K"]["b2"] == pytest.approx(0.05, rel=0.05)
    assert fit["C"]["s1"] == pytest.approx(-203, rel=0.05)
    assert fit["C"]["r2"] >= 0.985


def test_csv_loader_errors_name_line_and_column():
    text = "# comment\nfrequency_hz,amplitude_m,K_n_per_m,C_ns_per_m\n1,1e-4,1e5,100\n2,x,1e5,100\n3,1e-4,-5,100\n4,1e-4,1e5\n"
    with pytest.raises(ch.MountDataError) as e:
        ch.parse_mount_csv(text, source="m.csv")
    assert e.value.errors == [
        "m.csv: line 4, column amplitude_m: not a number: 'x'",
        "m.csv: line 5, column K_n_per_m: must be > 0 (got -5)",
        "m.csv: line 6, column -: expected 4 values (got 3)",
    ]
    with pytest.raises(ch.MountDataError) as e:
        ch.parse_mount_csv("frequency_hz,K_n_per_m,C_ns_per_m\n", source="")
    assert e.value.errors == [
        "line 1, column amplitude_m: missing from the header "
        "(expected columns frequency_hz, amplitude_m, K_n_per_m, C_ns_per_m)"
    ]


def test_network_recovers_parameters_within_1_percent():
    # Two-unit curve of the seed 000 eq. 4 shape; compared in canonical form (d2 > 0).
    true = ([150e3, -60e3], [-0.12, -0.2], [9.0, 30.0], 200e3)
    fit = ch.fit_sigmoid_net(W, ch.sigmoid_net(W, true), n_units=2, restarts=5)
    got, ref = ch.canonical_net((fit["d1"], fit["d2"], fit["d3"], fit["d4"])), ch.canonical_net(true)
    for g, r in zip(got[:3], ref[:3]):
        np.testing.assert_allclose(g, r, rtol=0.01)
    assert got[3] == pytest.approx(ref[3], rel=0.01)


def test_network_fits_seed000_eq6_curve_with_noise():
    # Seed 000 eq. 6 (case 2 stiffness, signs restored: SEED000_CURVES), 2 % seeded noise;
    # the seed reports R^2 = 0.9999 for its case 2 and 3 networks, >= 0.985 for all.
    y0 = ch.evaluate_form(ch.SEED000_CURVES["case2"]["K"], W)
    y = y0 * (1 + 0.02 * np.random.default_rng(1).standard_normal(W.size))
    fit = ch.fit_sigmoid_net(W, y, n_units=5)
    assert fit["r2"] >= 0.985


def test_fitted_dynamic_stiffness_from_fit_mount():
    f = np.array([1.0, 10.0, 40.0])
    w = 2 * np.pi * f
    d = {"frequency_hz": np.tile(np.linspace(1, 40, 20), 1), "amplitude_m": np.full(20, 1e-4)}
    wd = 2 * np.pi * d["frequency_hz"]
    d["K"], d["C"] = 2648.5 * wd**0.807, -3899.2 * np.log(wd) + 128820  # seed 000 eqs. 2-3
    kd = ch.fitted_dynamic_stiffness(ch.fit_mount(d, "elastomer"), f)
    np.testing.assert_allclose(kd.real, 2648.5 * w**0.807, rtol=1e-6)
    np.testing.assert_allclose(kd.imag, w * (-3899.2 * np.log(w) + 128820), rtol=1e-6)
