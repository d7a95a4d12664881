"""The compiled sweep kernel (models/kernels.py) against an independent dense solve.

Reference: ``numpy.linalg.solve`` (LAPACK zgesv, LU with partial pivoting) of the assembled
``Z(ω) = A + iωC − ω²M + Σ_t g_t(ω) b_t b_tᵀ`` at each frequency, and the kinetic energy
``½ω² Re(Xᴴ E X)`` written out in the test.
"""

from __future__ import annotations

import numpy as np
import pytest

from models.kernels import sweep_solve


def dense_reference(stiff, damp, mass, omega, f_q, f_c, energy_mass, vectors, gains):
    n_batch, n_freq = omega.shape
    X = np.empty((n_batch, n_freq, stiff.shape[1]), dtype=complex)
    energy = np.empty((n_batch, n_freq))
    for i in range(n_batch):
        for k, w in enumerate(omega[i]):
            Z = stiff[i] + 1j * w * damp[i] - w**2 * mass[i]
            Z = Z + np.einsum("t,tr,tc->rc", gains[i, k], vectors[i], vectors[i])
            X[i, k] = np.linalg.solve(Z, w**2 * f_q[i] + f_c[i])
            energy[i, k] = 0.5 * w**2 * np.real(X[i, k].conj() @ energy_mass[i] @ X[i, k])
    return X, energy


def random_system(rng, n_batch=5, n=12, n_freq=31, n_terms=3):
    def spd(scale):
        a = rng.standard_normal((n_batch, n, n))
        return scale * (np.einsum("nij,nkj->nik", a, a) + n * np.eye(n))

    stiff = spd(1e5) * (1 + 0.1j)  # hysteretic: complex symmetric
    damp, mass = spd(10.0), spd(1.0)
    omega = np.sort(rng.uniform(20, 400, (n_batch, n_freq)), axis=1)
    f_q = rng.standard_normal((n_batch, n)) + 1j * rng.standard_normal((n_batch, n))
    f_c = rng.standard_normal((n_batch, n)) + 1j * rng.standard_normal((n_batch, n))
    energy_mass = np.zeros((n_batch, n, n))
    energy_mass[:, 6:, 6:] = mass[:, 6:, 6:]
    vectors = rng.standard_normal((n_batch, n_terms, n)) * (rng.random((n_batch, n_terms, n)) < 0.5)
    gains = 1e4 * (rng.random((n_batch, n_freq, n_terms)) + 0.2j * rng.random((n_batch, n_freq, n_terms)))
    return stiff, damp, mass, omega, f_q, f_c, energy_mass, vectors, gains


def undamped_args(stiff, mass, omega, f_c):
    """The kernel's arguments for one undamped system of n DOF: stiffness (n, n), mass
    (n, n), frequencies (W,), rad/s, and a constant force (n,); no frequency-dependent terms,
    and the energy weighed by the whole mass matrix."""
    n = len(mass)
    mass = np.asarray(mass, dtype=float)[None]
    return (
        np.asarray(stiff, dtype=complex)[None],
        np.zeros((1, n, n)),
        mass,
        np.asarray(omega, dtype=float)[None],
        np.zeros((1, n), dtype=complex),
        np.asarray(f_c, dtype=complex)[None],
        mass.copy(),
        np.zeros((1, 0, n)),
        np.zeros((1, len(omega), 0), dtype=complex),
    )


@pytest.mark.parametrize("n_terms", [0, 3])
def test_sweep_matches_a_dense_solve(n_terms):
    args = random_system(np.random.default_rng(n_terms), n_terms=n_terms)
    X, energy = sweep_solve(*args)
    X_ref, energy_ref = dense_reference(*args)
    np.testing.assert_allclose(X, X_ref, rtol=1e-10, atol=1e-12 * np.abs(X_ref).max())
    np.testing.assert_allclose(energy, energy_ref, rtol=1e-9)


def test_a_vanishing_pivot_falls_back_to_pivoted_lu():
    # 2 DOF, no damping: Z[0, 0] = k1 − ω²m1 is exactly 0 at ω² = k1/m1 = 400, while the
    # coupling keeps Z regular (det = −c²); LDLᵀ without pivoting would divide by zero there.
    k1, k2, m1, m2, c = 4.0e4, 9.0e4, 100.0, 50.0, 2.0e4
    args = undamped_args([[k1, c], [c, k2]], [[m1, 0.0], [0.0, m2]], [10.0, 20.0, 30.0], [1.0, 0.0])
    X, energy = sweep_solve(*args)
    assert np.all(np.isfinite(X))
    # at ω = 20: Z = [[0, c], [c, k2 − 400 m2]] so x = (−(k2 − 400 m2)/c², 1/c)
    np.testing.assert_allclose(X[0, 1], [-(k2 - 400 * m2) / c**2, 1 / c], rtol=1e-12)
    X_ref, energy_ref = dense_reference(*args)
    np.testing.assert_allclose(X, X_ref, rtol=1e-12)
    np.testing.assert_allclose(energy, energy_ref, rtol=1e-12)


def test_fallback_with_terms_in_one_lane_of_a_batch():
    # Item 1 of 2: a frequency-dependent term g(ω) b bᵀ with b = (0, 1, 0) cancels the second
    # pivot exactly at one frequency, after the first elimination step. The other frequencies
    # and the other item take LDLᵀ; all must equal the dense solve.
    rng = np.random.default_rng(11)
    args = list(random_system(rng, n_batch=2, n=3, n_freq=5, n_terms=1))
    stiff, damp, mass, omega, f_q, f_c, energy_mass, vectors, gains = args
    damp[:] = 0.0
    stiff[:] = stiff.real
    vectors[:] = 0.0
    vectors[1, 0, 1] = 1.0
    k = 2
    w = omega[1, k]
    Z = stiff[1] - w**2 * mass[1]
    schur = Z[1, 1] - Z[1, 0] * Z[0, 1] / Z[0, 0]  # the second pivot of LDLᵀ without the term
    gains[1, :, 0] = 0.0
    gains[1, k, 0] = -schur
    X, energy = sweep_solve(*args)
    X_ref, energy_ref = dense_reference(*args)
    assert np.all(np.isfinite(X))
    np.testing.assert_allclose(X, X_ref, rtol=1e-8, atol=1e-12 * np.abs(X_ref).max())
    np.testing.assert_allclose(energy, energy_ref, rtol=1e-8)


def test_an_exactly_singular_frequency_gives_nan_there_only():
    # 1 DOF, k = 4e4 N/m, m = 100 kg, no damping: Z = k − ω²m = 0 at ω = 20 rad/s exactly
    args = undamped_args([[4.0e4]], [[100.0]], [10.0, 20.0, 30.0], [1.0])
    X, energy = sweep_solve(*args)
    assert np.isnan(X[0, 1, 0]) and np.isnan(energy[0, 1])
    np.testing.assert_allclose(X[0, [0, 2], 0], [1 / (4e4 - 100 * 100.0), 1 / (4e4 - 900 * 100.0)], rtol=1e-14)


def one_frequency_at_a_time(args):
    """The kernel called once per frequency: every lane of a block alone."""
    stiff, damp, mass, omega, f_q, f_c, energy_mass, vectors, gains = args
    parts = [
        sweep_solve(
            stiff, damp, mass, omega[:, k : k + 1].copy(), f_q, f_c, energy_mass, vectors, gains[:, k : k + 1].copy()
        )
        for k in range(omega.shape[1])
    ]
    return np.concatenate([p[0] for p in parts], axis=1), np.concatenate([p[1] for p in parts], axis=1)


@pytest.mark.parametrize("n_freq", [1, 32, 33, 62, 65])
def test_the_frequency_blocks_change_no_bit_of_any_frequency(n_freq):
    """Frequencies are factored SWEEP_LANES at a time, the last block padded with repeats of
    the last frequency: each frequency's result is the one it gets alone, bit for bit, and
    that of the dense solve to round-off."""
    args = random_system(np.random.default_rng(n_freq), n_batch=3, n_freq=n_freq, n_terms=2)
    X, energy = sweep_solve(*args)
    X_one, energy_one = one_frequency_at_a_time(args)
    np.testing.assert_array_equal(X, X_one)
    np.testing.assert_array_equal(energy, energy_one)
    X_ref, energy_ref = dense_reference(*args)
    np.testing.assert_allclose(X, X_ref, rtol=1e-10, atol=1e-12 * np.abs(X_ref).max())
    np.testing.assert_allclose(energy, energy_ref, rtol=1e-9)


def test_a_vanishing_pivot_in_the_last_block_falls_back_there_only():
    """The 2-DOF case of test_a_vanishing_pivot_falls_back_to_pivoted_lu with its exact zero
    pivot (ω = 20 rad/s) as the 36th of 40 frequencies, in the second, padded block."""
    k1, k2, m1, m2, c = 4.0e4, 9.0e4, 100.0, 50.0, 2.0e4
    omega = np.linspace(5.0, 24.5, 40)
    omega[35] = 20.0
    args = undamped_args([[k1, c], [c, k2]], [[m1, 0.0], [0.0, m2]], omega, [1.0, 0.0])
    X, energy = sweep_solve(*args)
    np.testing.assert_allclose(X[0, 35], [-(k2 - 400 * m2) / c**2, 1 / c], rtol=1e-12)
    X_one, energy_one = one_frequency_at_a_time(args)
    np.testing.assert_array_equal(X, X_one)
    np.testing.assert_array_equal(energy, energy_one)
