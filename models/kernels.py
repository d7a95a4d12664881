"""Compiled batch kernels for the hot loops: static Newton, the congruences that assemble the
stiffness matrices, and the sweep solves.

They loop over the batch in parallel (numba ``prange``, all cores) and keep each item's
small matrices in registers and cache, which numpy's per-matrix LAPACK calls cannot: a
batched ``numpy.linalg.solve`` of 12×12 complex systems costs about 2.2 µs each here, the
sweep kernel 0.35–0.44 µs per solve per core (``SWEEP_LANES`` frequencies of an item
factored together). See docs/benchmarks.md.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

#: The batch kernels' numba options: parallel over the batch, cached on disk, without the GIL.
COMPILE_OPTIONS: dict[str, Any] = dict(parallel=True, cache=True, nogil=True)
#: Frequencies factored together by :func:`sweep_solve`: 4 AVX-512 vectors, no remainder loop.
SWEEP_LANES = 32


@nb.njit(inline="always")
def _pow(base, exponent):
    """base**exponent for base >= 0, with the usual integer exponents done without pow()."""
    if exponent == 3.0:
        return base * base * base
    if exponent == 2.0:
        return base * base
    if exponent == 1.0:
        return base
    if exponent == 4.0:
        sq = base * base
        return sq * sq
    if exponent == 0.0:
        return 1.0
    return base**exponent


@nb.njit(inline="always")
def _potential(d, k0, a, n_exp, load, i, c, q, deflection):
    """The potential E(q) of load case c of item i, with the local deflections d·q written
    to deflection (m, 3)."""
    energy = 0.0
    for k in range(6):
        energy -= load[i, c, k] * q[k]
    for j in range(d.shape[1]):
        for ax in range(3):
            l = 0.0
            for k in range(6):
                l += d[i, j, ax, k] * q[k]
            deflection[j, ax] = l
            ne = n_exp[i, j, ax]
            energy += 0.5 * k0[i, j, ax] * l * l + a[i, j, ax] * _pow(abs(l), ne + 1.0) / (ne + 1.0)
    return energy


@nb.njit(inline="always")
def cholesky_lower(a, out):
    """The lower Cholesky factor L (A = L Lᵀ) of the symmetric a (n, n), read from a's lower
    triangle and written to out's (out may be a itself): False, out partly written, where
    a is not positive definite."""
    n = a.shape[0]
    for r in range(n):
        for s in range(r + 1):
            acc = a[r, s]
            for k in range(s):
                acc -= out[r, k] * out[s, k]
            if r == s:
                if not acc > 0.0:
                    return False
                out[r, r] = np.sqrt(acc)
            else:
                out[r, s] = acc / out[s, s]
    return True


@nb.njit(inline="always")
def _newton_case(d, k0, a, n_exp, load, i, c, q, tol, max_iter):
    """Newton's method for load case c of item i from the start q (6,), which it overwrites
    with the working point; the iterations used, or -1 where it did not converge."""
    n_mount = d.shape[1]
    trial = np.zeros(6)
    dq = np.zeros(6)
    res = np.zeros(6)
    kmat = np.zeros((6, 6))
    deflection = np.zeros((n_mount, 3))  # d·q at q, kept from the accepted line-search trial
    energy = _potential(d, k0, a, n_exp, load, i, c, q, deflection)
    for it in range(max_iter):
        res[:] = -load[i, c]
        kmat[:, :] = 0.0
        for j in range(n_mount):
            for ax in range(3):
                l = deflection[j, ax]
                al = abs(l)
                ne = n_exp[i, j, ax]
                f = k0[i, j, ax] * l + a[i, j, ax] * np.sign(l) * _pow(al, ne)
                kt = k0[i, j, ax] + ne * a[i, j, ax] * _pow(al, ne - 1.0)
                for r in range(6):
                    dr = d[i, j, ax, r]
                    res[r] += dr * f
                    for s in range(r + 1):  # the lower triangle: all the Cholesky reads
                        kmat[r, s] += dr * kt * d[i, j, ax, s]
        # Solve K dq = -res by Cholesky (K is SPD for a carrying mount system).
        if not cholesky_lower(kmat, kmat):
            return -1  # a tangent that is not positive definite: no stable equilibrium here
        for r in range(6):
            acc = -res[r]
            for k in range(r):
                acc -= kmat[r, k] * dq[k]
            dq[r] = acc / kmat[r, r]
        for r in range(5, -1, -1):
            acc = dq[r]
            for k in range(r + 1, 6):
                acc -= kmat[k, r] * dq[k]
            dq[r] = acc / kmat[r, r]
        # Step halving on the potential; near convergence the full step is kept.
        step = 1.0
        for _ in range(40):
            for k in range(6):
                trial[k] = q[k] + step * dq[k]
            e_new = _potential(d, k0, a, n_exp, load, i, c, trial, deflection)
            if e_new <= energy + 1e-12 * abs(energy) + 1e-300:
                break
            step *= 0.5
        if not np.isfinite(e_new):
            return -1  # singular tangent (e.g. a softening law past its peak): no equilibrium
        energy = e_new
        change = 0.0
        for k in range(3):
            change = max(change, abs(step * dq[k]))
        for j in range(n_mount):
            for ax in range(3):
                dl = 0.0
                for k in range(6):
                    dl += d[i, j, ax, k] * dq[k]
                change = max(change, abs(step * dl))
        for k in range(6):
            q[k] = trial[k]
        if change < tol:
            return it + 1
    return -1


@nb.njit(**COMPILE_OPTIONS)
def newton_statics(d, k0, a, n_exp, load, tol, max_iter, start_case):
    """Static equilibrium ``Σ Dᵀ f(D q) = F`` of the powertrain on its mounts, chassis fixed.

    Parameters
    ----------
    d : (N, m, 3, 6) local deflection maps ``Rᵀ T_p(r)``
    k0, a, n_exp : (N, m, 3) force law ``f(l) = k0 l + a sign(l)|l|ⁿ`` per local axis
    load : (N, L, 6) generalised load per load case, N and N·m
    tol : convergence on the largest change of a deflection or translation, m
    max_iter : Newton iteration limit
    start_case : a load case solved first, from q = 0, whose working point starts the
        item's other cases (from q = 0 where it did not converge); -1: every case from 0

    Returns
    -------
    q : (N, L, 6) working point; iters : (N, L) iterations used (-1 = not converged)

    Notes
    -----
    Newton's method on the strictly convex potential
    ``E(q) = Σ (½ k0 l² + a|l|ⁿ⁺¹/(n+1)) − Fᵀq`` with step halving when E rises, so it
    converges from any start for every stiffening law (a ≥ 0), and to the same working
    point within round-off: Newton's last step is below ``tol``, and the error after it
    below ``tol`` squared over the deflection scale. Started at the idle point, the load
    cases of the paper's study take 5.4 instead of 6.7 iterations each.
    """
    n_batch = d.shape[0]
    n_case = load.shape[1]
    q_out = np.zeros((n_batch, n_case, 6))
    iters = np.full((n_batch, n_case), -1, dtype=np.int64)
    for i in nb.prange(n_batch):
        q = np.zeros(6)
        start = np.zeros(6)
        if start_case >= 0:
            iters[i, start_case] = _newton_case(d, k0, a, n_exp, load, i, start_case, start, tol, max_iter)
            q_out[i, start_case] = start
            if iters[i, start_case] < 0:
                start[:] = 0.0
        for c in range(n_case):
            if c == start_case:
                continue
            q[:] = start
            iters[i, c] = _newton_case(d, k0, a, n_exp, load, i, c, q, tol, max_iter)
            q_out[i, c] = q
    return q_out, iters


@nb.njit(**COMPILE_OPTIONS)
def congruence(maps, weights):
    """``Σ_j w_j b_j b_jᵀ`` per item: maps (N, J, n) real rows b_j, weights (N, J) real or
    complex -> (N, n, n) of the weights' type, symmetric.

    Notes
    -----
    ``Σ_m Dᵀ diag(k) D`` of local maps D (m, 3, n) and axis stiffnesses k (m, 3), with the
    (m, 3) axes flattened to J. The lower triangle is summed over j in order and mirrored;
    a zero weight or map entry adds nothing and is skipped (a rod's transverse axes, a
    mount's zero rows on the other body's coordinates).
    """
    n_batch, n_rows, n = maps.shape
    out = np.zeros((n_batch, n, n), dtype=weights.dtype)
    for i in nb.prange(n_batch):
        for j in range(n_rows):
            w = weights[i, j]
            if w == 0:
                continue
            for r in range(n):
                wr = w * maps[i, j, r]
                if wr == 0:
                    continue
                for s in range(r + 1):
                    out[i, r, s] += wr * maps[i, j, s]
        for r in range(n):
            for s in range(r):
                out[i, s, r] = out[i, r, s]
    return out


@nb.njit(inline="always")
def _cabs1(v):
    return abs(v.real) + abs(v.imag)


@nb.njit(inline="always")
def _lu_solve(z, x, n):
    """LU with partial pivoting (pivots on |Re| + |Im|, as LAPACK does), then solve in x;
    x is NaN if z is exactly singular (the caller's metrics then mark the sample failed)."""
    for p in range(n):
        piv = p
        best = _cabs1(z[p, p])
        for r in range(p + 1, n):
            v = _cabs1(z[r, p])
            if v > best:
                best = v
                piv = r
        if piv != p:
            for c in range(n):
                t = z[p, c]
                z[p, c] = z[piv, c]
                z[piv, c] = t
            t = x[p]
            x[p] = x[piv]
            x[piv] = t
        if best == 0.0:  # exactly singular (an undamped mode on a sweep point): no finite response
            for r in range(n):
                x[r] = complex(np.nan, np.nan)
            return
        inv = 1.0 / z[p, p]
        for r in range(p + 1, n):
            f = z[r, p] * inv
            if f != 0:
                for c in range(p + 1, n):
                    z[r, c] -= f * z[p, c]
                x[r] -= f * x[p]
    for p in range(n - 1, -1, -1):
        s = x[p]
        for c in range(p + 1, n):
            s -= z[p, c] * x[c]
        x[p] = s / z[p, p]


@nb.njit(**COMPILE_OPTIONS)
def sweep_solve(stiff, damp, mass, omega, force_quadratic, force_constant, energy_mass, term_vectors, term_gains):
    """Solve ``(A + iωC − ω²M + Σ_t g_t(ω) b_t b_tᵀ) X = F(ω)`` at every frequency of every
    batch item, and the kinetic energy ``½ω² Re(Xᴴ E X)`` of the part that E weighs.

    Parameters
    ----------
    stiff : (N, n, n) complex frequency-independent stiffness A (hysteretic damping inside)
    damp : (N, n, n) real viscous damping C, N·s/m
    mass : (N, n, n) real mass matrix M
    omega : (N, W) circular frequencies, rad/s
    force_quadratic, force_constant : (N, n) complex; the force is
        ``F(ω) = ω² f_q + f_c`` (inertia forces grow with speed², gas torque does not)
    energy_mass : (N, n, n) real E, e.g. the chassis block of M with zeros elsewhere
    term_vectors : (N, T, n) real b_t, e.g. local mount-axis maps of frequency-dependent mounts
    term_gains : (N, W, T) complex g_t(ω), their dynamic stiffness at each frequency

    Returns
    -------
    X : (N, W, n) complex displacement phasors; energy : (N, W) J.

    Notes
    -----
    Z is complex symmetric, so it is factored as LDLᵀ without pivoting (half the work of LU),
    for ``SWEEP_LANES`` frequencies of an item at once: real and imaginary parts in separate
    (n, n, SWEEP_LANES) arrays with the frequency innermost, so the compiler vectorises the
    complex arithmetic without a remainder loop (the last block repeats the last frequency
    and drops it); docs/benchmarks.md, "Why the kernels are built as they are". Each
    frequency's arithmetic is the same, in the same order, whatever its block. A pivot smaller than
    1e-10 of the largest diagonal entry (possible without damping near a sub-system
    resonance), or one whose |d|² would under- or overflow, falls back to LU with partial
    pivoting for that frequency; an exactly singular Z gives NaN there. No
    ``fastmath``: it let the JIT-compiled and the cache-loaded code round differently (1 ulp),
    which broke bit-identical fronts across processes (tests/test_dask.py, tests/test_local_parallel.py).
    """
    n_batch, n = stiff.shape[0], stiff.shape[1]
    n_freq = omega.shape[1]
    n_terms = term_vectors.shape[1]
    n_blocks = (n_freq + SWEEP_LANES - 1) // SWEEP_LANES
    out = np.empty((n_batch, n_freq, n), dtype=np.complex128)
    energy = np.empty((n_batch, n_freq))
    for i in nb.prange(n_batch):
        zr = np.empty((n, n, SWEEP_LANES))
        zi = np.empty((n, n, SWEEP_LANES))
        xr = np.empty((n, SWEEP_LANES))
        xi = np.empty((n, SWEEP_LANES))
        w = np.empty(SWEEP_LANES)
        w2 = np.empty(SWEEP_LANES)
        fr = np.empty(SWEEP_LANES)
        fi = np.empty(SWEEP_LANES)
        en = np.empty(SWEEP_LANES)
        scale = np.empty(SWEEP_LANES)
        pivot_ok = np.empty(SWEEP_LANES, dtype=np.bool_)
        lane = np.empty(SWEEP_LANES, dtype=np.int64)  # the frequency index of each lane
        for b in range(n_blocks):
            for k in range(SWEEP_LANES):
                lane[k] = min(b * SWEEP_LANES + k, n_freq - 1)
                w[k] = omega[i, lane[k]]
                w2[k] = w[k] * w[k]
                scale[k] = 0.0
                pivot_ok[k] = True
            for r in range(n):
                for c in range(r + 1):
                    ar, ai = stiff[i, r, c].real, stiff[i, r, c].imag
                    m, cd = mass[i, r, c], damp[i, r, c]
                    for k in range(SWEEP_LANES):
                        zr[r, c, k] = ar - w2[k] * m
                        zi[r, c, k] = ai + w[k] * cd
                qr, qi = force_quadratic[i, r].real, force_quadratic[i, r].imag
                cr, ci = force_constant[i, r].real, force_constant[i, r].imag
                for k in range(SWEEP_LANES):
                    xr[r, k] = w2[k] * qr + cr
                    xi[r, k] = w2[k] * qi + ci
            for t in range(n_terms):
                for r in range(n):
                    br = term_vectors[i, t, r]
                    if br != 0.0:
                        for c in range(r + 1):
                            bb = br * term_vectors[i, t, c]
                            if bb != 0.0:
                                for k in range(SWEEP_LANES):
                                    g = term_gains[i, lane[k], t]
                                    zr[r, c, k] += g.real * bb
                                    zi[r, c, k] += g.imag * bb
            for r in range(n):
                for k in range(SWEEP_LANES):
                    scale[k] = max(scale[k], abs(zr[r, r, k]) + abs(zi[r, r, k]))
            # LDL^T without pivoting, the block's frequencies at once
            for p in range(n):
                for k in range(SWEEP_LANES):
                    dr, di = zr[p, p, k], zi[p, p, k]
                    den = dr * dr + di * di
                    # a tiny pivot, or one whose unscaled |d|² under- or overflows: LU for this lane
                    if abs(dr) + abs(di) <= 1e-10 * scale[k] or not (1e-290 < den < 1e290):
                        pivot_ok[k] = False
                        dr, di, den = 1.0, 0.0, 1.0
                    zr[p, p, k] = dr / den  # store 1/d on the diagonal
                    zi[p, p, k] = -di / den
                for r in range(p + 1, n):
                    for k in range(SWEEP_LANES):
                        a, bi = zr[r, p, k], zi[r, p, k]
                        fr[k] = a * zr[p, p, k] - bi * zi[p, p, k]
                        fi[k] = a * zi[p, p, k] + bi * zr[p, p, k]
                    for c in range(p + 1, r + 1):
                        for k in range(SWEEP_LANES):
                            zr[r, c, k] -= fr[k] * zr[c, p, k] - fi[k] * zi[c, p, k]
                            zi[r, c, k] -= fr[k] * zi[c, p, k] + fi[k] * zr[c, p, k]
                    for k in range(SWEEP_LANES):
                        xr[r, k] -= fr[k] * xr[p, k] - fi[k] * xi[p, k]
                        xi[r, k] -= fr[k] * xi[p, k] + fi[k] * xr[p, k]
                for r in range(p + 1, n):
                    for k in range(SWEEP_LANES):
                        a, bi = zr[r, p, k], zi[r, p, k]
                        zr[r, p, k] = a * zr[p, p, k] - bi * zi[p, p, k]
                        zi[r, p, k] = a * zi[p, p, k] + bi * zr[p, p, k]
            for p in range(n - 1, -1, -1):
                for k in range(SWEEP_LANES):
                    a, bi = xr[p, k], xi[p, k]
                    fr[k] = a * zr[p, p, k] - bi * zi[p, p, k]
                    fi[k] = a * zi[p, p, k] + bi * zr[p, p, k]
                for c in range(p + 1, n):
                    for k in range(SWEEP_LANES):
                        fr[k] -= zr[c, p, k] * xr[c, k] - zi[c, p, k] * xi[c, k]
                        fi[k] -= zr[c, p, k] * xi[c, k] + zi[c, p, k] * xr[c, k]
                for k in range(SWEEP_LANES):
                    xr[p, k] = fr[k]
                    xi[p, k] = fi[k]
            for k in range(min(SWEEP_LANES, n_freq - b * SWEEP_LANES)):  # not the repeated lanes
                if not pivot_ok[k]:  # a tiny pivot: LU with partial pivoting for this frequency
                    z = np.empty((n, n), dtype=np.complex128)
                    x = np.empty(n, dtype=np.complex128)
                    for r in range(n):
                        for c in range(n):
                            z[r, c] = stiff[i, r, c] - w2[k] * mass[i, r, c] + 1j * w[k] * damp[i, r, c]
                        x[r] = w2[k] * force_quadratic[i, r] + force_constant[i, r]
                    for t in range(n_terms):
                        g = term_gains[i, lane[k], t]
                        for r in range(n):
                            for c in range(n):
                                z[r, c] += g * term_vectors[i, t, r] * term_vectors[i, t, c]
                    _lu_solve(z, x, n)
                    for r in range(n):
                        xr[r, k] = x[r].real
                        xi[r, k] = x[r].imag
            for k in range(SWEEP_LANES):
                en[k] = 0.0
            for r in range(n):
                for c in range(n):
                    e = energy_mass[i, r, c]
                    if e != 0.0:
                        for k in range(SWEEP_LANES):
                            en[k] += e * (xr[r, k] * xr[c, k] + xi[r, k] * xi[c, k])
            for k in range(min(SWEEP_LANES, n_freq - b * SWEEP_LANES)):
                energy[i, lane[k]] = en[k] * (0.5 * w2[k])
                for r in range(n):
                    out[i, lane[k], r] = complex(xr[r, k], xi[r, k])
    return out, energy


def threading_layer() -> str:
    """The compiled kernels' threading layer (``omp``, ``tbb`` or ``workqueue``; only the
    first two may be entered from several threads at once). Numba picks it at the first
    parallel call, so an empty Newton solve makes that call if none has been made yet."""
    try:
        return nb.threading_layer()
    except ValueError:
        empty = np.zeros((0, 1, 3))
        newton_statics(np.zeros((0, 1, 3, 6)), empty, empty, empty, np.zeros((0, 1, 6)), 1e-12, 1, -1)
        return nb.threading_layer()
