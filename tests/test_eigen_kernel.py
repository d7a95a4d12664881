"""The compiled generalised eigen-solver (models/eigen_kernel.py) against LAPACK.

Reference: ``numpy.linalg.eigh`` (LAPACK dsyevd) of ``L⁻¹ K L⁻ᵀ`` with ``M = L Lᵀ``
(``numpy.linalg.cholesky``), the reduction of Golub & Van Loan, *Matrix Computations*, 4th
ed., §8.7.2; and an analytic case, two masses on three springs (ω² = k/m and 3k/m).
"""

from __future__ import annotations

import numpy as np
import pytest

from models.eigen_kernel import generalized_eigh


def lapack_reference(stiffness, mass):
    inv = np.linalg.inv(np.linalg.cholesky(mass))
    reduced = inv @ stiffness @ np.swapaxes(inv, -1, -2)
    values, vectors = np.linalg.eigh(0.5 * (reduced + np.swapaxes(reduced, -1, -2)))
    return values, np.swapaxes(inv, -1, -2) @ vectors


def random_pairs(rng, n_batch=200, n=6):
    a = rng.standard_normal((n_batch, n, n))
    b = rng.standard_normal((n_batch, n, n))
    stiffness = 1e5 * (a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(n))
    mass = b @ np.swapaxes(b, 1, 2) + n * np.eye(n)
    return stiffness, mass


@pytest.mark.parametrize("n", [1, 2, 6, 12])
def test_eigenvalues_and_shapes_match_lapack(n):
    stiffness, mass = random_pairs(np.random.default_rng(n), n=n)
    values, shapes = generalized_eigh(stiffness, mass)
    ref_values, ref_shapes = lapack_reference(stiffness, mass)
    scale = np.abs(ref_values).max(axis=1, keepdims=True)
    np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-13 * scale.max())
    assert np.all(np.abs(values - ref_values) <= 1e-13 * scale)
    # the same vectors up to sign where the eigenvalues are apart (random spectra are)
    overlap = np.abs(np.einsum("nkr,nkl,nlr->nr", shapes, mass, ref_shapes))
    np.testing.assert_allclose(overlap, 1.0, atol=1e-9)
    residual = stiffness @ shapes - mass @ shapes * values[:, None, :]
    assert np.max(np.abs(residual)) <= 1e-12 * np.abs(stiffness).max()
    gram = np.swapaxes(shapes, 1, 2) @ mass @ shapes
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(n), gram.shape), atol=1e-13)


def test_two_masses_on_three_springs():
    """m = 2 kg each, k = 800 N/m wall–mass–mass–wall: ω² = k/m and 3k/m, shapes (1, 1)
    and (1, −1)/√(2m) normalised to φᵀMφ = 1 (any vibrations text, e.g. Rao,
    *Mechanical Vibrations*, §5.3)."""
    k, m = 800.0, 2.0
    stiffness = np.array([[[2 * k, -k], [-k, 2 * k]]])
    mass = np.array([[[m, 0.0], [0.0, m]]])
    values, shapes = generalized_eigh(stiffness, mass)
    np.testing.assert_allclose(values[0], [k / m, 3 * k / m], rtol=1e-15)
    np.testing.assert_allclose(np.abs(shapes[0]), np.full((2, 2), 1 / np.sqrt(2 * m)), rtol=1e-15)
    assert shapes[0, 0, 1] * shapes[0, 1, 1] < 0 < shapes[0, 0, 0] * shapes[0, 1, 0]


def test_repeated_eigenvalues_give_an_orthonormal_basis():
    mass = np.diag([3.0, 3.0, 3.0, 1.0, 2.0, 2.0])[None]
    stiffness = 600.0 * mass  # every mode at ω² = 600
    values, shapes = generalized_eigh(stiffness, mass)
    np.testing.assert_allclose(values[0], 600.0, rtol=1e-15)
    np.testing.assert_allclose(shapes[0].T @ mass[0] @ shapes[0], np.eye(6), atol=1e-15)


def test_an_item_without_a_positive_mass_or_finite_stiffness_gives_nan_alone():
    stiffness, mass = random_pairs(np.random.default_rng(7), n_batch=3)
    mass[0, 2, 2] = -1.0
    stiffness[1, 0, 0] = np.nan
    values, shapes = generalized_eigh(stiffness, mass)
    assert np.isnan(values[:2]).all() and np.isnan(shapes[:2]).all()
    np.testing.assert_allclose(values[2], lapack_reference(stiffness[2:], mass[2:])[0][0], rtol=1e-12)
