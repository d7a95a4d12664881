"""Compiled loops of the inner surrogate search (solver/surrogate.py), each reproducing
the numpy or pymoo operation it replaces bit for bit.

Single-threaded: a call is a fraction of a millisecond of work, far below what threads
would pay back. No ``fastmath``: every addition, product and division happens in
the order and precision of the numpy code it replaces, and ``x ** y`` is left to numpy
(with AVX-512 it uses SVML's ``pow``, which differs from libm's in the last bit of about
one result in twenty), so the SBX and polynomial-mutation kernels work around numpy's
``power`` calls, on the same arguments.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

_OPTIONS: dict[str, Any] = dict(cache=True, nogil=True, error_model="numpy")  # x/0 is ±inf or NaN, as in numpy


@nb.njit(**_OPTIONS)
def count_closer(products, q_norms, p_norms, n_failed, nearest, margin):
    """(closer, nearest), (n,) int64 and float32: for each query i, the points from
    ``n_failed`` on whose squared distance d has ``fl(d + margin) < nearest[i]`` in float32,
    and ``nearest`` itself, replaced by the smallest squared distance to the points before
    ``n_failed`` if there are any.

    ``products`` (P, n) float32 holds ``p @ qᵀ`` for the P points and the n queries,
    ``p_norms`` (P,) and ``q_norms`` (n,) their squared norms: the distances are rounded
    as :func:`solver.prescreen.squared_distances` rounds them in float32. Points outer,
    queries inner: the running minima and counts are then elementwise over the queries,
    which the compiler vectorises (a minimum over the points would be a reduction, which
    it does not reorder without fastmath)."""
    n_points, n = products.shape
    nearest = nearest.copy()
    closer = np.zeros(n, dtype=np.int64)
    if n_failed:
        nearest[:] = np.inf
    for j in range(n_failed):
        pn, row = p_norms[j], products[j]
        for i in range(n):
            nearest[i] = min(nearest[i], (q_norms[i] + pn) - (row[i] + row[i]))
    for j in range(n_failed, n_points):
        pn, row = p_norms[j], products[j]
        for i in range(n):
            closer[i] += ((q_norms[i] + pn) - (row[i] + row[i])) + margin < nearest[i]
    return closer, nearest


@nb.njit(**_OPTIONS)
def pareto_fronts(F, order, needed):
    """(n,) int64 Pareto ranks of the rows of F (n, m), minimised, as ``moocore.pareto_rank``
    gives them (0 for the non-dominated; equal rows share a rank), for the fronts up to the
    first that brings the ranked rows to ``needed``; −1 for the rows after those. F holds no
    NaN; ``order`` (m, n) sorts each objective (any order of equal values; numpy's sort is
    several times faster than numba's).

    Bit sets of rows: ``below[p]``, the rows no larger than row p in every objective, is the
    intersection over the objectives of a prefix of that objective's sorted order (equal
    values as one group), m n²/64 word operations in all instead of n²/2 row comparisons.
    A row of ``below[p]`` other than p dominates it unless it equals it; front by front,
    the remaining rows with no remaining dominator make the next front."""
    n, m = F.shape
    words = (n + 63) // 64
    one = np.uint64(1)
    below = np.empty((n, words), dtype=np.uint64)
    prefix = np.empty(words, dtype=np.uint64)
    for c in range(m):
        prefix[:] = 0
        start = 0
        while start < n:
            end = start + 1
            while end < n and F[order[c, end], c] == F[order[c, start], c]:
                end += 1
            for t in range(start, end):  # equal values join the prefix together
                q = order[c, t]
                prefix[q >> 6] |= one << np.uint64(q & 63)
            for t in range(start, end):
                p = order[c, t]
                for w in range(words):  # a loop: an array assignment takes numba seconds to compile
                    below[p, w] = prefix[w] if c == 0 else below[p, w] & prefix[w]
            start = end
    rank = np.full(n, -1, dtype=np.int64)
    remaining = np.empty(words, dtype=np.uint64)  # as bits, and as a list of rows in order
    remaining[:] = ~np.uint64(0)
    if n % 64:
        remaining[-1] = (one << np.uint64(n % 64)) - one
    rows = np.arange(n)
    front = np.empty(n, dtype=np.int64)
    n_remaining, ranked, r = n, 0, 0
    while ranked < needed and n_remaining > 0:
        n_front, n_left = 0, 0
        for t in range(n_remaining):
            p = rows[t]
            dominated = False
            for w in range(words):
                bits = below[p, w] & remaining[w]
                if w == p >> 6:
                    bits &= ~(one << np.uint64(p & 63))
                b = 0
                while bits and not dominated:  # each candidate q: dominates p unless equal to it
                    if bits & one:
                        q = 64 * w + b
                        for c in range(m):
                            if F[q, c] != F[p, c]:
                                dominated = True
                                break
                    bits >>= one
                    b += 1
                if dominated:
                    break
            if dominated:
                rows[n_left] = p  # n_left ≤ t: compacts in place, in order
                n_left += 1
            else:
                front[n_front] = p
                n_front += 1
        for t in range(n_front):  # out of the remaining only now: the front was judged against them
            p = front[t]
            rank[p] = r
            remaining[p >> 6] &= ~(one << np.uint64(p & 63))
        ranked += n_front
        n_remaining = n_left
        r += 1
    return rank


@nb.njit(**_OPTIONS)
def crowding_terms(F, order, front, n_fronts):
    """(n, m): for each row of F (n, m) and objective, pymoo's ``dist_to_last +
    dist_to_next`` of ``calc_crowding_distance`` run on the row's front (rows with
    ``front`` < 0 are left out, as 0); a row's sum over the objectives divided by m is its
    crowding distance. ``order`` (m, n) sorts each objective (any order of equal values:
    numpy's stable sort is four times slower than its quicksort); a counting sort by front
    then an insertion sort of each run of equal values by row give each front's stable
    sort, as pymoo's.

    The gaps to the previous and next values are divided by the front's range (``max −
    min`` of the sorted column: its last minus its first value, the same difference
    without NaN), NaN (equal values, or ∞ − ∞) counting 0; the first and last of a front
    are ∞ away from their missing neighbour."""
    n, m = F.shape
    size = np.zeros(n_fronts, dtype=np.int64)
    for i in range(n):
        if front[i] >= 0:
            size[front[i]] += 1
    start = np.zeros(n_fronts, dtype=np.int64)
    for f in range(1, n_fronts):
        start[f] = start[f - 1] + size[f - 1]
    fill = np.empty(n_fronts, dtype=np.int64)
    rows = np.empty(n, dtype=np.int64)
    out = np.zeros((n, m))
    for c in range(m):
        for f in range(n_fronts):
            fill[f] = start[f]
        for t in range(n):
            i = order[c, t]
            if front[i] >= 0:
                rows[fill[front[i]]] = i
                fill[front[i]] += 1
        for f in range(n_fronts):
            s, e = start[f], start[f] + size[f]
            if e == s:
                continue
            for t in range(s + 1, e):  # equal values in row order (runs of one, usually)
                i = rows[t]
                u = t - 1
                while u >= s and F[rows[u], c] == F[i, c] and rows[u] > i:
                    rows[u + 1] = rows[u]
                    u -= 1
                rows[u + 1] = i
            norm = F[rows[e - 1], c] - F[rows[s], c]
            if norm == 0.0:
                norm = np.nan
            for t in range(s, e):
                v = F[rows[t], c]
                to_last = (v - (F[rows[t - 1], c] if t > s else -np.inf)) / norm
                to_next = ((F[rows[t + 1], c] if t < e - 1 else np.inf) - v) / norm
                out[rows[t], c] = (0.0 if np.isnan(to_last) else to_last) + (0.0 if np.isnan(to_next) else to_next)
    return out


@nb.njit(**_OPTIONS)
def sbx_betas(u, P, xl, xu, prob_var, eps):
    """pymoo's ``cross_sbx`` up to its first ``power``: the variables that cross, (n, d)
    bool from the uniform draws u (n, d) for the parent pairs P (2, n, d), and for each
    crossing variable in row-major order the spread factors β (2, c) of the lower and
    the upper child."""
    n, d = u.shape
    cross = np.empty((n, d), dtype=np.bool_)
    count = 0
    for i in range(n):
        for j in range(d):
            c = u[i, j] < prob_var and not (abs(P[0, i, j] - P[1, i, j]) <= eps) and not (xl[j] == xu[j])
            cross[i, j] = c
            count += c
    beta = np.empty((2, count))
    t = 0
    for i in range(n):
        for j in range(d):
            if cross[i, j]:
                p1, p2 = P[0, i, j], P[1, i, j]
                y1, y2 = (p1, p2) if p1 < p2 else (p2, p1)
                delta = y2 - y1
                beta[0, t] = 1.0 + (2.0 * (y1 - xl[j]) / delta)
                beta[1, t] = 1.0 + (2.0 * (xu[j] - y2) / delta)
                t += 1
    return cross, beta


@nb.njit(inline="always")
def _clip_rows(Y, xl, xu):
    """Clip each row of Y (n, d) to [xl, xu] in place, as pymoo's ``set_to_bounds_if_outside``."""
    n, d = Y.shape
    for i in range(n):
        for j in range(d):
            if Y[i, j] < xl[j]:
                Y[i, j] = xl[j]
            if Y[i, j] > xu[j]:
                Y[i, j] = xu[j]


@nb.njit(inline="always")
def _betaq(r, alpha, spread_in, spread_out):
    """pymoo's ``calc_betaq`` for one variable: 0 where neither branch applies (NaN)."""
    inv = 1.0 / alpha
    if r <= inv:
        return spread_in
    if r > inv:
        return spread_out
    return 0.0


@nb.njit(**_OPTIONS)
def sbx_children(P, xl, xu, cross, rand, alpha, spread_in, spread_out, exchange, prob_bin):
    """The rest of ``cross_sbx``: children (2, n, d) of the parents P (2, n, d), given
    ``α = 2 − β^−(η+1)`` (2, c), ``(u α)^(1/(η+1))`` and ``(1/(2 − u α))^(1/(η+1))`` for
    the draws ``rand`` (c,), and the exchange draws (c,); clamped to the bounds."""
    _, n, d = P.shape
    Q = P.copy()
    t = 0
    for i in range(n):
        for j in range(d):
            if not cross[i, j]:
                continue
            p1, p2 = P[0, i, j], P[1, i, j]
            sm = p1 < p2
            y1, y2 = (p1, p2) if sm else (p2, p1)
            delta = y2 - y1
            betaq_low = _betaq(rand[t], alpha[0, t], spread_in[0, t], spread_out[0, t])
            betaq_high = _betaq(rand[t], alpha[1, t], spread_in[1, t], spread_out[1, t])
            c1 = 0.5 * ((y1 + y2) - betaq_low * delta)
            c2 = 0.5 * ((y1 + y2) + betaq_high * delta)
            child1, child2 = (c1, c2) if sm else (c2, c1)
            if (exchange[t] < prob_bin) != (p1 > p2):
                child1, child2 = child2, child1
            Q[0, i, j] = child1
            Q[1, i, j] = child2
            t += 1
    _clip_rows(Q[0], xl, xu)
    _clip_rows(Q[1], xl, xu)
    return Q


@nb.njit(**_OPTIONS)
def pm_bases(u, X, xl, xu, prob):
    """pymoo's ``mut_pm`` up to its first ``power``: the variables that mutate, (n, d) bool
    from the uniform draws u (n, d), and for each in row-major order ``1 − δ`` (2, c) for
    the distances δ to the lower and to the upper bound, as fractions of the range."""
    n, d = u.shape
    mutate = np.empty((n, d), dtype=np.bool_)
    count = 0
    for i in range(n):
        for j in range(d):
            mutate[i, j] = u[i, j] < prob and not (xl[j] == xu[j])
            count += mutate[i, j]
    base = np.empty((2, count))
    t = 0
    for i in range(n):
        for j in range(d):
            if mutate[i, j]:
                base[0, t] = 1.0 - (X[i, j] - xl[j]) / (xu[j] - xl[j])
                base[1, t] = 1.0 - (xu[j] - X[i, j]) / (xu[j] - xl[j])
                t += 1
    return mutate, base


@nb.njit(**_OPTIONS)
def pm_apply(X, xl, xu, mutate, rand, root):
    """The rest of ``mut_pm``: X (n, d) mutated, given ``root`` (2, c), the (η+1)-th roots
    of the two branches' ``val`` for the draws ``rand`` (c,); clamped to the bounds."""
    n, d = X.shape
    Y = X.copy()
    t = 0
    for i in range(n):
        for j in range(d):
            if not mutate[i, j]:
                continue
            deltaq = root[0, t] - 1.0 if rand[t] <= 0.5 else 1.0 - root[1, t]
            Y[i, j] = X[i, j] + deltaq * (xu[j] - xl[j])
            t += 1
    _clip_rows(Y, xl, xu)  # pymoo clips the mutated values, then all: clipping twice is once
    return Y
