"""How well the data of the synthetic matrix determine an extra path's stiffness (the one
unmet point of docs/model-gap.md, "Unmet targets").

For the matrix case ``extra_path`` (``--magnitude``, ``--noise``): the 1-σ of every fitted
parameter from the Fisher matrix JᵀJ of the normalised residuals at the true parameters
(with the position fitted, and with it known), their correlations with k_x, and Box's
second-order bias of the least-squares estimate there (from the model's curvature: Box, "Bias
in nonlinear estimation", J. R. Stat. Soc. B 33, 1971; Bates & Watts, *Nonlinear Regression
Analysis*, 1988, sec. 7.3); then, for each
``--seeds``, the fit as the workflow makes it (screen, refine the two best starts) and a
refine from the true parameters, with k_x's error. Usage:
``python bench/gap_extra_path.py [--seeds 2000-2011] [--magnitude small] [--noise 0.03]``.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from solver.gap.candidates import build_candidates
from solver.gap.matrix import _measurement, cases
from solver.gap.naming import REFINE_STARTS, FitProblem
from solver.gap.residuals import Target


def problem(case: dict) -> tuple[FitProblem, np.ndarray]:
    """The extra_path fit of the case's measurement and the true parameter vector."""
    meas = _measurement(case)
    f = meas.frequency_hz
    cand = next(c for c in build_candidates(meas.system, (float(f.min()), float(f.max()))) if c.type == "extra_path")
    eff = case["effect"]
    truth = np.array([*eff["position"], *eff["k"], eff.get("loss_angle_deg", 0.0)])
    return FitProblem(Target(meas), meas.system, cand), truth


def fisher_sigma(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1-σ and correlations from the (n, p) Jacobian of normalised residuals."""
    jtj = jac.T @ jac
    d = 1.0 / np.sqrt(np.diag(jtj))  # equilibrated: N/m next to metres
    cov = d[:, None] * np.linalg.inv(d[:, None] * jtj * d[None]) * d[None]
    sigma = np.sqrt(np.diag(cov))
    return sigma, cov / np.outer(sigma, sigma)


def box_bias(prob: FitProblem, theta: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``b = -½ (JᵀJ)⁻¹ Jᵀ a`` with ``a_i = tr((JᵀJ)⁻¹ H_i)`` (residuals in units of their
    noise); the Hessians H_i by central differences of the Jacobian, steps 1e-3 · ``scale``."""
    _, jac = prob.value_and_jacobian(theta[None])
    jac = jac[0]
    p = theta.size
    steps = 1e-3 * scale
    shifted = np.repeat(theta[None], 2 * p, axis=0)
    shifted[np.arange(0, 2 * p, 2), np.arange(p)] += steps
    shifted[np.arange(1, 2 * p, 2), np.arange(p)] -= steps
    _, jacs = prob.value_and_jacobian(shifted)
    hess = np.stack([(jacs[2 * j] - jacs[2 * j + 1]) / (2 * steps[j]) for j in range(p)], axis=2)  # (n, p, p)
    hess = 0.5 * (hess + np.swapaxes(hess, 1, 2))
    jtj = jac.T @ jac
    d = 1.0 / np.sqrt(np.diag(jtj))
    cov = d[:, None] * np.linalg.inv(d[:, None] * jtj * d[None]) * d[None]
    return -0.5 * cov @ (jac.T @ np.einsum("jk,njk->n", cov, hess))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--magnitude", choices=("small", "large"), default="small")
    ap.add_argument("--noise", type=float, choices=(0.01, 0.03), default=0.03)
    ap.add_argument("--seeds", default="2000-2011", help="a range a-b, or none")
    args = ap.parse_args(argv)
    case = next(
        c
        for c in cases(range(0))
        if c["truth"] == "extra_path" and c["magnitude"] == args.magnitude and c["noise"] == args.noise
    )
    prob, truth = problem(case)
    names = [q.name for q in prob.cands[0].params]
    _, jac = prob.value_and_jacobian(truth[None])
    full, corr = fisher_sigma(jac[0])
    known, _ = fisher_sigma(jac[0][:, 3:])
    kx = truth[3]
    print(f"extra_path {args.magnitude}, noise {args.noise:g}, seed {case['seed']} (the matrix case)")
    print("1-sigma at the truth:", ", ".join(f"{n} {s:.3g}" for n, s in zip(names, full)))
    print(
        f"k_x: {full[3] / kx:.1%} with the position fitted, {known[0] / kx:.1%} with it known; its correlations:",
        ", ".join(f"{n} {c:+.2f}" for n, c in zip(names, corr[3])),
    )
    # off the loss angle's bound (0) so that the central differences stay inside it
    inside = truth + np.array([0, 0, 0, 0, 0, 0, 0.5]) * (truth[6] < 0.5)
    bias = box_bias(prob, inside, np.maximum(np.abs(inside), [0.1, 0.1, 0.1, 1e3, 1e3, 1e3, 1.0]))
    print(f"Box's bias of k_x at the truth: {bias[3] / kx:+.2%}")
    if args.seeds == "none":
        return 0
    lo, hi = (int(v) for v in args.seeds.split("-"))
    errors = []
    for seed in range(lo, hi + 1):
        prob, truth = problem({**case, "seed": seed})
        starts, _ = prob.screen()
        fit = min((prob.refine(t) for t in starts[:REFINE_STARTS]), key=lambda r: r[1])
        from_truth = prob.refine(truth)
        r = prob.residuals(truth[None])[0]
        errors.append(fit[0][3] / kx - 1)
        print(
            f"seed {seed}: k_x {fit[0][3]:.0f} ({errors[-1]:+.1%}, reported 1-sigma {np.sqrt(fit[2][3, 3]) / kx:.1%}); "
            f"chi2 {fit[1]:.2f}, from the truth {from_truth[1]:.2f}, at the truth {r @ r:.2f}",
            flush=True,
        )
    print(
        f"{len(errors)} seeds: mean {statistics.mean(errors):+.1%}, standard deviation "
        f"{statistics.stdev(errors):.1%}, outside 10 %: {sum(abs(e) > 0.10 for e in errors)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
