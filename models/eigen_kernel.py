"""Compiled batch kernel for the on-ground modes: ``K φ = λ M φ`` of many small systems.

numpy's batched ``eigh`` calls LAPACK once per 6×6 matrix, about 5.4 µs each here, most of
it the call; the same method compiled on the item's own small arrays takes about 2.3 µs
(docs/benchmarks.md, "Why the kernels are built as they are").
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import COMPILE_OPTIONS, cholesky_lower

#: QL iterations per eigenvalue before an item counts as not converged (NaN), as in EISPACK.
MAX_ITERATIONS = 30


@nb.njit(inline="always")
def _cholesky_inverse(m, i, chol, inv):
    """L⁻¹ (n, n) of the Cholesky factor L of m[i] (M = L Lᵀ), written to inv, L to chol;
    False where M is not positive definite."""
    n = m.shape[1]
    if not cholesky_lower(m[i], chol):
        return False
    inv[:, :] = 0.0
    for c in range(n):  # forward substitution of L inv[:, c] = e_c
        for r in range(c, n):
            acc = 1.0 if r == c else 0.0
            for k in range(c, r):
                acc -= chol[r, k] * inv[k, c]
            inv[r, c] = acc / chol[r, r]
    return True


@nb.njit(inline="always")
def _tridiagonalise(a, d, e):
    """Householder reduction of the symmetric a (n, n) to tridiagonal form: diagonal d (n,),
    sub-diagonal e (n,) with e[0] = 0, and a overwritten by the orthogonal Q (Numerical
    Recipes' ``tred2``)."""
    n = a.shape[0]
    for i in range(n - 1, 0, -1):
        h = 0.0
        if i > 1:
            scale = 0.0
            for k in range(i):
                scale += abs(a[i, k])
            if scale == 0.0:
                e[i] = a[i, i - 1]
            else:
                for k in range(i):
                    a[i, k] /= scale
                    h += a[i, k] * a[i, k]
                f = a[i, i - 1]
                g = -np.sqrt(h) if f >= 0.0 else np.sqrt(h)
                e[i] = scale * g
                h -= f * g
                a[i, i - 1] = f - g
                f = 0.0
                for j in range(i):
                    a[j, i] = a[i, j] / h
                    g = 0.0
                    for k in range(j + 1):
                        g += a[j, k] * a[i, k]
                    for k in range(j + 1, i):
                        g += a[k, j] * a[i, k]
                    e[j] = g / h
                    f += e[j] * a[i, j]
                hh = f / (h + h)
                for j in range(i):
                    f = a[i, j]
                    g = e[j] - hh * f
                    e[j] = g
                    for k in range(j + 1):
                        a[j, k] -= f * e[k] + g * a[i, k]
        else:
            e[i] = a[i, i - 1]
        d[i] = h
    d[0] = 0.0
    e[0] = 0.0
    for i in range(n):
        if d[i] != 0.0:
            for j in range(i):
                g = 0.0
                for k in range(i):
                    g += a[i, k] * a[k, j]
                for k in range(i):
                    a[k, j] -= g * a[k, i]
        d[i] = a[i, i]
        a[i, i] = 1.0
        for j in range(i):
            a[j, i] = 0.0
            a[i, j] = 0.0


@nb.njit(inline="always")
def _tridiagonal_ql(d, e, z):
    """Eigenvalues of the tridiagonal (d, e) from :func:`_tridiagonalise` into d, the
    rotations accumulated in z (n, n): its columns become the eigenvectors (QL with
    implicit shifts, Numerical Recipes' ``tqli``). False if an eigenvalue took more than
    ``MAX_ITERATIONS`` iterations."""
    n = d.shape[0]
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    for l in range(n):
        iterations = 0
        while True:
            m = l
            while m < n - 1:
                dd = abs(d[m]) + abs(d[m + 1])
                if abs(e[m]) <= 1.1e-16 * dd:
                    break
                m += 1
            if m == l:
                break
            iterations += 1
            if iterations > MAX_ITERATIONS:
                return False
            g = (d[l + 1] - d[l]) / (2.0 * e[l])
            r = np.sqrt(g * g + 1.0)
            g = d[m] - d[l] + e[l] / (g + (r if g >= 0.0 else -r))
            s = 1.0
            c = 1.0
            p = 0.0
            i = m - 1
            underflow = False
            while i >= l:
                f = s * e[i]
                b = c * e[i]
                r = np.sqrt(f * f + g * g)  # eigenvalues far from overflow: (rad/s)² of mounts
                e[i + 1] = r
                if r == 0.0:  # recover from underflow
                    d[i + 1] -= p
                    e[m] = 0.0
                    underflow = True
                    break
                s = f / r
                c = g / r
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * b
                p = s * r
                d[i + 1] = g + p
                g = c * r - b
                for k in range(n):
                    f = z[k, i + 1]
                    z[k, i + 1] = s * z[k, i] + c * f
                    z[k, i] = c * z[k, i] - s * f
                i -= 1
            if underflow:
                continue
            d[l] -= p
            e[l] = g
            e[m] = 0.0
    return True


@nb.njit(**COMPILE_OPTIONS)
def generalized_eigh(stiffness, mass):
    """Eigenvalues and M-orthonormal eigenvectors of ``K φ = λ M φ`` for every item.

    Parameters
    ----------
    stiffness : (N, n, n) symmetric K
    mass : (N, n, n) symmetric positive definite M

    Returns
    -------
    eigenvalues : (N, n) ascending, (rad/s)² for K in N/m and M in kg; shapes : (N, n, n),
    columns the eigenvectors with ``φᵀ M φ = I``. NaN for an item whose M is not positive
    definite, whose K is not finite, or whose QL iterations did not converge.

    Notes
    -----
    With ``M = L Lᵀ``, ``A = L⁻¹ K L⁻ᵀ`` (symmetric) is reduced to tridiagonal form by
    Householder reflections and diagonalised by QL iterations with implicit shifts, the
    method of LAPACK's ``dsteqr`` (Press et al., *Numerical Recipes*, 3rd ed., §11.3–11.4,
    ``tred2`` and ``tqli``); then ``φ = L⁻ᵀ y``. The eigenvalues are accurate to round-off
    relative to ‖A‖, as LAPACK's (tests/test_eigen_kernel.py compares them with
    ``numpy.linalg.eigh``).
    """
    n_batch, n = stiffness.shape[0], stiffness.shape[1]
    values = np.empty((n_batch, n))
    shapes = np.empty((n_batch, n, n))
    for i in nb.prange(n_batch):
        chol = np.zeros((n, n))
        inv = np.empty((n, n))
        a = np.empty((n, n))
        d = np.empty(n)
        e = np.empty(n)
        order = np.empty(n, dtype=np.int64)
        ok = _cholesky_inverse(mass, i, chol, inv)
        if ok:
            for r in range(n):  # A = L⁻¹ K L⁻ᵀ, L⁻¹ lower triangular
                for s in range(r + 1):
                    acc = 0.0
                    for k in range(r + 1):
                        row = 0.0
                        for l in range(s + 1):
                            row += stiffness[i, k, l] * inv[s, l]
                        acc += inv[r, k] * row
                    a[r, s] = acc
                    a[s, r] = acc
                    ok = ok and np.isfinite(acc)
        if ok:
            _tridiagonalise(a, d, e)
            ok = _tridiagonal_ql(d, e, a)
        if not ok:
            values[i] = np.nan
            shapes[i] = np.nan
            continue
        for c in range(n):  # ascending, ties in index order
            order[c] = c
            k = c
            while k > 0 and d[order[k - 1]] > d[c]:
                order[k] = order[k - 1]
                k -= 1
            order[k] = c
        for c in range(n):
            values[i, c] = d[order[c]]
            for r in range(n):  # φ = L⁻ᵀ y
                acc = 0.0
                for k in range(r, n):
                    acc += inv[k, r] * a[k, order[c]]
                shapes[i, r, c] = acc
    return values, shapes
