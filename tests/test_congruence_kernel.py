"""The compiled congruence ``Σ_j w_j b_j b_jᵀ`` (models/kernels.py) against the sum written
out with ``numpy.einsum``, for the real weights of the modes and the complex (hysteretic)
weights of the dynamic stiffness."""

from __future__ import annotations

import numpy as np
import pytest

from models.kernels import congruence
from models.mounts import stiffness_congruence


@pytest.mark.parametrize("complex_weights", [False, True])
def test_congruence_is_the_weighted_sum_of_outer_products(complex_weights):
    rng = np.random.default_rng(3)
    maps = rng.standard_normal((50, 12, 12))
    maps[:, 4] = 0.0  # a rod's transverse rows
    weights = rng.uniform(1e4, 1e6, (50, 12))
    if complex_weights:
        weights = weights * (1 + 1j * rng.uniform(0, 0.3, (50, 12)))
    weights[:, 7] = 0.0
    expected = np.einsum("njr,nj,njs->nrs", maps, weights, maps)
    got = congruence(maps, weights)
    assert got.dtype == weights.dtype
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-9)
    assert np.array_equal(got, np.swapaxes(got, 1, 2))


def test_stiffness_congruence_takes_local_maps_per_mount_and_axis():
    rng = np.random.default_rng(4)
    d = rng.standard_normal((5, 4, 3, 6))
    k = rng.uniform(1e4, 1e6, (5, 4, 3))
    expected = np.einsum("nmar,nma,nmas->nrs", d, k, d)
    np.testing.assert_allclose(stiffness_congruence(d, k), expected, rtol=1e-13, atol=1e-9)
