"""Fit the candidate effects and score them against the model without them.

Every candidate is fitted by weighted least squares on the normalised residuals
(:mod:`.residuals`), in two stages:

1. *screening*: from each start, ``max(2, p // 2)`` damped Gauss–Newton steps
   (Levenberg–Marquardt, with a three-point line search), with every Jacobian and every line
   search a single batched ``simulate_channels`` call. The budget grows with the number of
   parameters p because a many-parameter candidate (the body mode, p ≈ 30) needs about p/2
   steps from a generic start; with two it ranked far below its converged fit and was never
   refined (external set, B-bodymode-torsion: χ² 1.07e6 after 2 steps, 4.2e3 after 16);
2. *refinement* of the best few groups, each with all its variants, by
   ``scipy.optimize.least_squares`` (trf, bounds), from each one's ``refine_starts`` best
   screened starts (their basins differ: a body mode in the band or above it, a hydromount's
   column resonance below the band or in it), whose Jacobian is again one batched call with
   all forward-perturbed parameter vectors.

When the workflow names a further effect, :func:`add_jointly` chooses it among the step's
leading explanations by their joint fits with the effects named before, the
exchange step (:func:`exchange_first`) tries other first effects in place of the first, and
the removal step (:func:`drop_redundant`) drops an effect the others make unnecessary.

The score is ``ΔBIC = χ²_base − χ²_cand − p·ln n`` (n real residuals, p fitted parameters):
with known noise, χ² is −2 log-likelihood up to a constant, so ΔBIC > 0 favours the effect.
An effect is named when ΔBIC > ``DBIC_THRESHOLD`` (calibrated on null data, see
docs/model-gap.md and solver/gap/matrix.py). Parameter uncertainties are the square roots of
the diagonal of ``(JᵀJ)⁻¹ · max(1, χ²_red)`` at the optimum (internal coordinates: log for
log-scaled parameters, so relative there).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from models.layout import ParameterLayout
from models.system import SystemSpec, parse_system

from .candidates import Candidate, build_candidates
from .residuals import Target

# Calibrated on null synthetic data (``python -m solver.gap.matrix --calibrate``, 1000 null
# seeds 1000-1999, 1 % and 3 % noise, 38 channels): the largest first-step ΔBIC had the
# quantiles q95 = -0.06, q99 = 3.02, q99.5 = 3.83, q99.9 = 7.81, max = 8.26. The threshold is
# set just above the maximum, so about 1 in 1000 null measurements passes it (the target is
# <= 2 % "not none"); the test matrix and the clean-room set check it on other data. A hundred
# nulls (max 2.42) could not resolve that tail. It sits in the "strong" band of the
# Kass-Raftery scale (6-10). See docs/model-gap.md.
DBIC_THRESHOLD = 8.5
# Two explanations (type + mount) whose ΔBIC differ by less than this are not told apart
# ("strong" evidence on the Kass–Raftery scale starts at a BIC difference of 6).
AMBIGUITY_MARGIN = 6.0
# Variants of one explanation (same type and target) whose ΔBIC differ by less than this are
# not told apart (below 2: "not worth more than a bare mention", Kass & Raftery 1995); the
# simplest is named.
VARIANT_MARGIN = 2.0
REFINE_TOP = 6
BLIND_VARIANCE = 1e6  # internal units²: far beyond any parameter's bounds
SCREEN_ITERATIONS = 2  # the minimum; FitProblem.screen gives p // 2 to p-parameter candidates
EXCHANGE_TOP = 6  # first-step explanations (groups) tried in place of the first effect
EXCHANGE_NFEV = 15  # evaluations of each exchange trial; the winner is then refined fully
DROP_NFEV = 40  # evaluations of each removal trial
JOINT_TOP = 3  # later-step explanations (groups) each refitted jointly with the effects named


@dataclass
class FitResult:
    candidate: Candidate
    theta: np.ndarray
    chi2: float
    dbic: float
    cov: np.ndarray | None = None
    refined: bool = False
    nfev: int = 0
    effect: dict = field(default_factory=dict)
    other_starts: list = field(default_factory=list)  # the next-best screened points

    @property
    def label(self) -> str:
        return self.candidate.label

    def parameters(self) -> dict[str, dict]:
        """Per fitted parameter its ``value``, 1-σ ``std``, ``unit`` and whether the data
        ``identified`` it: a 1-σ below its magnitude (else the interval takes in zero)."""
        out = {}
        for i, q in enumerate(self.candidate.params):
            v = float(q.to_physical(self.theta[i]))
            s = float(np.sqrt(max(self.cov[i, i], 0.0))) if self.cov is not None else float("nan")
            std = v * s if q.log else s
            out[q.name] = {"value": v, "std": std, "unit": q.unit, "identified": bool(std < abs(v))}
        return out

    def summary(self) -> dict:
        name, v, s = self.candidate.main_value(self.theta, self.cov)
        return {
            "type": self.candidate.type,
            "label": self.label,
            "mount": self.candidate.mount,
            "mounts": self.candidate.mounts,
            "target": self.candidate.target,
            "axis": self.candidate.axis,
            "variant": self.candidate.variant,
            "dbic": self.dbic,
            "chi2": self.chi2,
            "n_parameters": self.candidate.p,
            "main": {"name": name, "value": v, "std": s},
            "parameters": self.parameters(),
            "effect": self.effect,
        }


class FitProblem:
    """Candidates added to the base system: residuals of batches of parameter vectors.

    ``cands`` is one candidate (the search) or several (the joint refit of the effects named
    so far, :func:`add_jointly`), whose parameter vectors are concatenated; ``thetas`` their
    internal values, used as the templates' fixed fields (default: each first start).
    """

    def __init__(
        self,
        target: Target,
        base: SystemSpec,
        cands: Candidate | list[Candidate],
        thetas: list[np.ndarray] | None = None,
    ):
        self.cands = [cands] if isinstance(cands, Candidate) else list(cands)
        self.target = target
        k = len(base.effects)
        thetas = thetas if thetas is not None else [c.starts_internal()[0] for c in self.cands]
        data = base.model_dump(mode="json")
        data["effects"] = list(data["effects"]) + [c.effect_with(c.physical(t)) for c, t in zip(self.cands, thetas)]
        self.spec = parse_system(data)
        self.layout = ParameterLayout.from_spec(self.spec)
        self.params = [
            (q, [self.layout.index(f"effects[{k + i}].{key}") for key in q.keys])
            for i, c in enumerate(self.cands)
            for q in c.params
        ]
        bounds = [c.bounds_internal() for c in self.cands]
        self.lo, self.hi = (np.concatenate([b[j] for b in bounds]) for j in (0, 1))
        self.calls = 0

    def values(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(theta)
        v = self.layout.matrix(theta.shape[0])
        for i, (q, cols) in enumerate(self.params):
            v[:, cols] = q.to_physical(theta[:, i])[:, None]
        return v

    def model(self, theta: np.ndarray) -> np.ndarray:
        self.calls += 1
        return self.target.simulate(self.layout.assemble(self.values(theta)))

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        return self.target.residuals(self.model(theta))

    def steps(self, theta: np.ndarray) -> np.ndarray:
        h = 1e-6 * np.maximum(1.0, np.abs(theta))
        flip = theta + h > self.hi
        return np.where(flip, -h, h)

    def value_and_jacobian(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """thetas (S, p) -> residuals (S, n) and forward-difference Jacobians (S, n, p),
        all S·(p+1) parameter vectors in one batched evaluation."""
        s, p = thetas.shape
        h = np.stack([self.steps(t) for t in thetas])  # (S, p)
        rows = np.repeat(thetas[:, None, :], p + 1, axis=1)
        idx = np.arange(p)
        rows[:, 1 + idx, idx] += h
        r = self.residuals(rows.reshape(-1, p)).reshape(s, p + 1, -1)
        jac = (r[:, 1:] - r[:, :1]) / h[:, :, None]
        return r[:, 0], np.swapaxes(jac, 1, 2)

    def screen(self, iterations: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Damped Gauss–Newton from every start (``max(SCREEN_ITERATIONS, p // 2)`` steps
        unless given); each start's best point and χ², (S, p) and (S,), best first."""
        (cand,) = self.cands  # screening is per candidate; a joint problem only refines
        if iterations is None:
            iterations = max(SCREEN_ITERATIONS, cand.p // 2)
        theta = cand.starts_internal()
        n_starts = theta.shape[0]
        lam = np.full(n_starts, 1e-3)
        best_theta, best_chi2 = theta.copy(), np.full(n_starts, np.inf)
        for _ in range(iterations):
            r, jac = self.value_and_jacobian(theta)
            chi2 = np.einsum("sn,sn->s", r, r)
            better = chi2 < best_chi2
            best_theta[better], best_chi2[better] = theta[better], chi2[better]
            jtj = np.einsum("snp,snq->spq", jac, jac)
            g = np.einsum("snp,sn->sp", jac, r)
            diag = np.einsum("spp->sp", jtj) + 1e-30
            steps: list[np.ndarray] = []
            for s in range(n_starts):
                a = jtj[s] + lam[s] * np.diag(diag[s])
                try:
                    d = -np.linalg.solve(a, g[s])
                except np.linalg.LinAlgError:
                    d = -np.linalg.lstsq(a, g[s], rcond=None)[0]
                for alpha in (1.0, 0.4, 0.1):
                    steps.append(np.clip(theta[s] + alpha * d, self.lo, self.hi))
            trials = np.array(steps).reshape(n_starts, 3, -1)
            rt = self.residuals(trials.reshape(n_starts * 3, -1))
            ct = np.einsum("kn,kn->k", rt, rt).reshape(n_starts, 3)
            j = np.argmin(ct, axis=1)
            new, c_new = trials[np.arange(n_starts), j], ct[np.arange(n_starts), j]
            improved = c_new < chi2
            theta = np.where(improved[:, None], new, theta)
            lam = np.where(improved, lam * 0.3, lam * 10.0)
            better = c_new < best_chi2
            best_theta[better], best_chi2[better] = new[better], c_new[better]
        order = np.argsort(best_chi2)
        return best_theta[order], best_chi2[order]

    def refine(self, theta: np.ndarray, max_nfev: int = 40) -> tuple[np.ndarray, float, np.ndarray, int]:
        """least_squares (trf, bounds) from theta; returns theta, χ², (JᵀJ)⁻¹, evaluations."""
        cache: dict[bytes, np.ndarray] = {}

        def fun(t):
            key = t.tobytes()
            if key not in cache:
                cache[key] = self.residuals(t[None])[0]
            return cache[key]

        def jac(t):
            r, j = self.value_and_jacobian(t[None])
            cache[t.tobytes()] = r[0]
            return j[0]

        x0 = np.clip(theta, self.lo + 1e-12 * (self.hi - self.lo), self.hi - 1e-12 * (self.hi - self.lo))
        res = least_squares(
            fun,
            x0,
            jac=jac,
            bounds=(self.lo, self.hi),
            method="trf",
            x_scale="jac",
            max_nfev=max_nfev,
            ftol=1e-10,
            xtol=1e-10,
            gtol=1e-10,
        )
        r, j = self.value_and_jacobian(res.x[None])
        jtj = j[0].T @ j[0]
        # Equilibrate first: parameters in N/m next to log parameters differ by ~1e14 in
        # JᵀJ, and pinv's cut-off would zero the small ones' variances.
        d = np.sqrt(np.diag(jtj))
        d = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), 0.0)
        cov = d[:, None] * np.linalg.pinv(d[:, None] * jtj * d[None], rcond=1e-12) * d[None]
        # A parameter the data do not see at all (a body mode's motion along an axis no
        # channel measures) has no information: its variance is unbounded, not the zero that
        # the pseudo-inverse gives it.
        blind = np.diag(jtj) == 0.0  # no residual moved at all when it did
        cov[blind, :] = 0.0
        cov[:, blind] = 0.0
        cov[blind, blind] = BLIND_VARIANCE
        return res.x, float(r[0] @ r[0]), cov, int(res.nfev)


def search(
    target: Target,
    base: SystemSpec,
    chi2_base: float,
    *,
    exclude_groups: frozenset[str] | set[str] = frozenset(),
    refine_top: int = REFINE_TOP,
    detail: Callable[[str], None] | None = None,
) -> list[FitResult]:
    """Fit every candidate on top of ``base``; results sorted by ΔBIC, best first.
    ``detail`` hears of each candidate as it is screened and refined (for progress bars)."""
    tell = detail or (lambda message: None)
    f = target.measurement.frequency_hz
    cands = [c for c in build_candidates(base, (float(f.min()), float(f.max()))) if c.group not in exclude_groups]
    ln_n = np.log(target.n)
    results: list[tuple[FitResult, FitProblem]] = []
    for i, cand in enumerate(cands):
        tell(f"screening {i + 1}/{len(cands)}: {cand.label}")
        if cand.type == "extra_path":
            taken = {getattr(e, "name", None) for e in base.effects}
            if "GAP_PATH" in taken:
                cand.effect["name"] = f"GAP_PATH{len(taken) + 1}"
        prob = FitProblem(target, base, cand)
        thetas, chi2s = prob.screen()
        res = FitResult(cand, thetas[0], float(chi2s[0]), chi2_base - float(chi2s[0]) - cand.p * ln_n)
        res.other_starts = list(thetas[1 : cand.refine_starts])
        results.append((res, prob))
    results.sort(key=lambda t: -t[0].dbic)
    chosen: list[tuple[FitResult, FitProblem]] = []
    groups: set[str] = set()
    for res, prob in results:  # refine the best of the leading groups
        if len(chosen) >= refine_top:
            break
        if res.candidate.group in groups and len(chosen) >= 2:
            continue
        groups.add(res.candidate.group)
        chosen.append((res, prob))
    for j, (res, prob) in enumerate(chosen):
        tell(f"refining {j + 1}/{len(chosen)}: {res.candidate.label}")
        _refine(target, res, prob, chi2_base, ln_n)
    # every variant of the refined groups, so that the simplest one the data allow is named:
    # a screen of two steps can leave the right one behind a sibling, and it undervalues a
    # many-parameter variant most (a fractional Zener law converges slowly)
    refined_groups = {res.candidate.group for res, _ in chosen}
    for res, prob in results:
        if not res.refined and res.candidate.group in refined_groups:
            tell(f"variant {res.candidate.label}")
            _refine(target, res, prob, chi2_base, ln_n)
    out = [r for r, _ in results]
    for r in out:
        r.effect = r.candidate.effect_with(r.candidate.physical(r.theta))
    order = {id(c): i for i, c in enumerate(cands)}  # the library lists the simplest variant first
    out.sort(key=lambda r: (not r.refined, -r.dbic))
    return _simplest_variant_first(out, order)


def _refine(target: Target, res: FitResult, prob: FitProblem, chi2_base: float, ln_n: float) -> None:
    """Refine one screened candidate in place, from its best screened starts (separate
    basins: a body mode in or above the band)."""
    fits = [prob.refine(t) for t in [res.theta, *res.other_starts]]
    theta, chi2, cov, _ = min(fits, key=lambda fit: fit[1])
    if chi2 <= res.chi2 + 1e-9:
        res.theta, res.chi2 = theta, chi2
    res.cov = cov * max(1.0, res.chi2 / max(target.n - target.nuisance - res.candidate.p, 1))
    res.dbic = chi2_base - res.chi2 - res.candidate.p * ln_n
    res.refined, res.nfev = True, sum(fit[3] for fit in fits)


def _simplest_variant_first(out: list[FitResult], order: dict[int, int]) -> list[FitResult]:
    """Within the leading group (one type and target), the simplest variant (fewest
    parameters, then the library's order) whose ΔBIC is within ``VARIANT_MARGIN`` of the
    group's best goes first: the data do not tell such variants apart."""
    if not out or not out[0].refined:
        return out
    group = out[0].candidate.group
    close = [r for r in out if r.refined and r.candidate.group == group and r.dbic >= out[0].dbic - VARIANT_MARGIN]
    pick = min(close, key=lambda r: (r.candidate.p, order[id(r.candidate)]))
    return [pick] + [r for r in out if r is not pick]


def _share_joint_fit(
    target: Target, fits: list[FitResult], theta: np.ndarray, chi2: float, cov: np.ndarray, nfev: int
) -> None:
    """Give each of ``fits`` its block of a joint fit's parameters ``theta`` (concatenated in
    the order of ``fits``) and covariance, the joint χ², and ``nfev`` more evaluations."""
    n_free = max(target.n - target.nuisance - len(theta), 1)
    cov = cov * max(1.0, chi2 / n_free)
    start = 0
    for f in fits:
        block = slice(start, start + f.candidate.p)
        f.theta, f.cov, f.chi2 = theta[block], cov[block, block], chi2
        f.effect = f.candidate.effect_with(f.candidate.physical(f.theta))
        f.nfev += nfev
        start = block.stop


def drop_redundant(target: Target, base: SystemSpec, fits: list[FitResult], chi2_base: float) -> list[dict]:
    """The removal step of stepwise selection (Efroymson's bidirectional procedure): with two or
    more effects named, refit the others jointly without each one (``DROP_NFEV``
    evaluations each, from their joint parameters) and drop, in place, the effect whose removal
    lowers the joint BIC (χ² + p·ln n) most; repeat while one does. The survivors are then
    refined to convergence.

    Why: the first step can name an effect that explains a sliver of the gap when the right
    one converges poorly alone (a fractional Zener law from a distant start); that one is then
    fitted on top of it, explains everything, and the first effect is no longer needed. The
    exchange step cannot see this, since it only replaces the first effect by explanations of
    other groups.

    Returns one row per effect dropped: its ``label``, ``group``, and the joint ``chi2`` and
    ``bic`` with it and without it. A lone survivor's ΔBIC is against ``chi2_base``, the
    nominal model's χ², as a first step's is.
    """
    ln_n = np.log(target.n)
    rows: list[dict] = []
    while len(fits) >= 2:
        p_all = sum(f.candidate.p for f in fits)
        current = fits[-1].chi2 + p_all * ln_n
        best = None
        for i, f in enumerate(fits):
            rest = fits[:i] + fits[i + 1 :]
            prob = FitProblem(target, base, [r.candidate for r in rest], [r.theta for r in rest])
            theta, chi2, _, nfev = prob.refine(np.concatenate([r.theta for r in rest]), max_nfev=DROP_NFEV)
            bic = chi2 + (p_all - f.candidate.p) * ln_n
            if bic < current and (best is None or bic < best[0]):
                best = (bic, i, prob, theta, nfev, chi2)
        if best is None:
            break
        bic, i, prob, theta, nfev, chi2 = best
        gone = fits.pop(i)
        theta, chi2, cov, more = prob.refine(theta)
        rows.append(
            {
                "label": gone.label,
                "group": gone.candidate.group,
                "chi2_with": gone.chi2,
                "bic_with": current,
                "chi2": chi2,
                "bic": chi2 + len(theta) * ln_n,
            }
        )
        _share_joint_fit(target, fits, theta, chi2, cov, nfev + more)
    if rows and len(fits) == 1:
        fits[0].dbic = chi2_base - fits[0].chi2 - fits[0].candidate.p * ln_n
    return rows


def _joint_trial(
    target: Target,
    base: SystemSpec,
    result: FitResult,
    candidates: list,
    thetas: list[np.ndarray],
    ln_n: float,
) -> tuple[dict, FitResult, FitProblem, np.ndarray, int]:
    """``candidates`` refitted jointly from ``thetas`` for ``EXCHANGE_NFEV`` evaluations, as a
    trial of ``result``'s explanation: its row (``label``, ``group``, joint ``chi2`` and
    ``bic`` = χ² + p·ln n), ``result``, the problem, the parameters reached and the evaluations."""
    problem = FitProblem(target, base, candidates, thetas)
    theta, chi2, _, nfev = problem.refine(np.concatenate(thetas), max_nfev=EXCHANGE_NFEV)
    p = sum(c.p for c in candidates)
    row = {"label": result.label, "group": result.candidate.group, "chi2": chi2, "bic": chi2 + p * ln_n}
    return row, result, problem, theta, nfev


def _adopt(target: Target, fits: list[FitResult], trial: tuple, ln_n: float, put) -> dict:
    """Refine the winning ``trial`` of :func:`_joint_trial` to convergence, ``put`` its effect
    into ``fits`` (in place), share the joint fit among them, and return its row updated."""
    row, result, problem, theta, nfev = trial
    theta, chi2, cov, more = problem.refine(theta)
    row["chi2"], row["bic"] = chi2, chi2 + len(theta) * ln_n
    put(FitResult(result.candidate, result.theta, result.chi2, result.dbic, result.cov, True, result.nfev))
    _share_joint_fit(target, fits, theta, chi2, cov, nfev + more)
    return row


def add_jointly(
    target: Target,
    base: SystemSpec,
    fits: list[FitResult],
    results: list[FitResult],
    threshold: float,
    top: int = JOINT_TOP,
) -> list[dict]:
    """Name the next effect by its joint fit with the effects named so far: each of the
    ``top`` leading explanations of a later step (distinct groups, refined, clearing
    ``threshold`` on top of ``fits``) is refitted jointly with them (``EXCHANGE_NFEV``
    evaluations each), and the one of lowest joint BIC (χ² + p·ln n) is appended to ``fits``,
    in place, with that fit refined to convergence.

    Why: a later step's candidates are fitted on top of the named effects held fixed, and a
    many-parameter explanation (the per-axis inertia correction) absorbs what is left of a
    first effect that bent to take up part of the second, where the right second effect
    would have let the first relax. The joint fit is what the verdict judges, so it is what
    should choose.

    Returns one row per explanation tried: its ``label``, ``group``, joint ``chi2`` and
    ``bic``; the one appended first.
    """
    ln_n = np.log(target.n)
    rows: list[dict] = []
    tried: set[str] = set()
    best = None
    for r in results:
        if len(tried) >= top:
            break
        g = r.candidate.group
        if g in tried or not r.refined or r.dbic <= threshold:
            continue
        tried.add(g)
        trial = _joint_trial(
            target, base, r, [*(f.candidate for f in fits), r.candidate], [*(f.theta for f in fits), r.theta], ln_n
        )
        rows.append(trial[0])
        if best is None or trial[0]["bic"] < best[0]["bic"]:
            best = trial
    if best is None:
        raise ValueError("add_jointly needs a refined result that clears the threshold")
    row = _adopt(target, fits, best, ln_n, fits.append)
    rows.sort(key=lambda x: x is not row)
    return rows


def exchange_first(
    target: Target, base: SystemSpec, fits: list[FitResult], alternatives: list[FitResult], top: int = EXCHANGE_TOP
) -> list[dict]:
    """The exchange step of stepwise selection: with the later effects in place, try each of
    the ``top`` leading first-step explanations of other groups in place of the first effect,
    every one refitted jointly with the others (``EXCHANGE_NFEV`` evaluations each). The first
    effect is replaced, in place, by the alternative of lowest joint BIC (χ² + p·ln n) when
    that is below the current one, and that fit is then refined to convergence.

    Why: the greedy first pick is the single effect that best explains *both* parts of a
    two-effect gap, so it can be a many-parameter variant that absorbs part of the second
    (a fractional Zener law taking up a loss-angle change); once the second is fitted, the
    right first effect fits better with fewer parameters, and BIC says so.

    Returns one row per alternative tried: its ``label``, ``group``, joint ``chi2`` and
    ``bic``, the current first effect's row first.
    """
    ln_n = np.log(target.n)
    rest = fits[1:]
    p_rest = sum(f.candidate.p for f in rest)
    current = fits[-1].chi2 + (fits[0].candidate.p + p_rest) * ln_n
    rows = [{"label": fits[0].label, "group": fits[0].candidate.group, "chi2": fits[-1].chi2, "bic": current}]
    taken = {f.candidate.group for f in fits}
    tried: set[str] = set()
    best = None
    for alt in alternatives:
        g = alt.candidate.group
        if len(tried) >= top:
            break
        if g in taken or g in tried or not alt.refined:
            continue
        tried.add(g)
        trial = _joint_trial(
            target,
            base,
            alt,
            [alt.candidate, *(f.candidate for f in rest)],
            [alt.theta, *(f.theta for f in rest)],
            ln_n,
        )
        rows.append(trial[0])
        if trial[0]["bic"] < current and (best is None or trial[0]["bic"] < best[0]["bic"]):
            best = trial
    if best is not None:
        _adopt(target, fits, best, ln_n, lambda first: fits.__setitem__(0, first))
    return rows
