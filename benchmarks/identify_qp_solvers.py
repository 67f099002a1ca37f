"""The 2-norm identification QP by constraint generation: robctl's method against well-kept QP solvers.

Issue 13 asks for ``--norm 2`` in at most 2× the LP's time at the size of
seed 001 §IV (22254 samples × 6 joints, `identify_speed.py`). This script
runs the same constraint generation as `robctl.identification.solve_conformance`
(same scaling, start rows, batch and tolerance) with each round's QP solved
by Clarabel (interior point) or proxsuite's dense ProxQP, next to robctl's
LP and its Wolfe minimum-norm-point QP, and prints times and optima.
Clarabel and proxsuite are not robctl dependencies: install them to run
this. Run: ``.venv/bin/python benchmarks/identify_qp_solvers.py [--samples N]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from identify_speed import L_PAPER, collect

import robctl.identification as ident
from robctl.identification import conformance as core
from robctl.robots import load_robot

BIG = 1e20  # proxsuite's infinity


def dense_rows(scaled: core._Scaled, flat: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq.-(36) rows ``lower ≤ A x`` as a dense A (m, nvar) and lower (m,)."""
    lower, _, index, values = scaled.rows(flat, side)
    A = np.zeros((lower.size, scaled.nvar))
    np.put_along_axis(A, index.reshape(lower.size, -1), values.reshape(lower.size, -1), axis=1)
    return A, lower


def prior_rows(scaled: core._Scaled) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The prior as dense rows ``lo ≤ A x ≤ hi``."""
    rows = scaled.prior_rows()
    A = np.zeros((len(rows), scaled.nvar))
    lo, hi = np.empty(len(rows)), np.empty(len(rows))
    for i, (low, high, cols, vals) in enumerate(rows):
        A[i, cols], lo[i], hi[i] = vals, low, high
    return A, lo, hi


def clarabel_qp(P: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray, nonneg: np.ndarray) -> np.ndarray:
    """min ½xᵀPx s.t. lo ≤ Ax ≤ hi, x[nonneg] ≥ 0, by Clarabel (tolerances 1e-9)."""
    import clarabel

    nv = P.shape[0]
    blocks, b = [], []
    for sign, bound in ((-1.0, lo), (1.0, hi)):  # Clarabel: A x + s = b, s ≥ 0
        keep = np.isfinite(bound)
        blocks.append(sp.csr_matrix(sign * A[keep]))
        b.append(sign * bound[keep])
    blocks.append(sp.csr_matrix((-np.ones(nonneg.size), (np.arange(nonneg.size), nonneg)), shape=(nonneg.size, nv)))
    b.append(np.zeros(nonneg.size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-9
    rhs = np.concatenate(b)
    solver = clarabel.DefaultSolver(
        sp.triu(sp.csc_matrix(P)).tocsc(),
        np.zeros(nv),
        sp.vstack(blocks).tocsc(),
        rhs,
        [clarabel.NonnegativeConeT(rhs.size)],
        settings,
    )
    return np.array(solver.solve().x)


def proxsuite_qp(P: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray, nonneg: np.ndarray) -> np.ndarray:
    """The same QP by proxsuite's dense ProxQP (eps_abs 1e-9)."""
    import proxsuite

    nv = P.shape[0]
    qp = proxsuite.proxqp.dense.QP(nv, 0, A.shape[0], True)
    qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.verbose = 1e-9, 0.0, False
    lbox = np.full(nv, -BIG)
    lbox[nonneg] = 0.0
    qp.init(
        P,
        np.zeros(nv),
        None,
        None,
        A,
        np.nan_to_num(lo, neginf=-BIG),
        np.nan_to_num(hi, posinf=BIG),
        lbox,
        np.full(nv, BIG),
    )
    qp.solve()
    return qp.results.x.copy()


def generation(prob: ident.ConformanceProblem, qp, tol: float = 1e-7) -> tuple[float, int]:
    """Constraint generation as in `solve_conformance`, each round's QP by ``qp``; (objective, rounds)."""
    rms = np.sqrt(np.mean(prob.Z**2, axis=(0, 1)))
    excited = rms > core.EXCITED_RTOL * rms.max()
    scaled = core._Scaled(prob, excited)
    wi = scaled.width_index
    P = np.zeros((scaled.nvar, scaled.nvar))
    P[np.ix_(wi, wi)] = 2.0 * scaled.width_metric()
    Ap, lo_p, hi_p = prior_rows(scaled)
    flat = core._initial_rows(scaled, None)
    A, lower = dense_rows(scaled, np.r_[flat, flat], np.r_[np.ones(flat.size), -np.ones(flat.size)])
    batch, rounds = max(200, 2 * scaled.nvar), 0
    while True:
        rounds += 1
        x = qp(P, np.vstack([Ap, A]), np.r_[lo_p, lower], np.r_[hi_p, np.full(lower.size, np.inf)], wi)
        v, sign = scaled.violations(x)
        bad = np.flatnonzero(v > tol)
        if bad.size == 0:
            break
        bad = bad[np.argpartition(-v[bad], batch)[:batch]] if bad.size > batch else bad
        A2, lower2 = dense_rows(scaled, bad, sign[bad])
        A, lower = np.vstack([A, A2]), np.r_[lower, lower2]
    sol = core._solution(prob, scaled, x, excited, "", 2, "generation", rounds, lower.size, 0.0)
    return sol.objective, rounds


def timed(func, *args):
    t0 = time.perf_counter()
    out = func(*args)
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=L_PAPER, help="samples used (default: the paper's L)")
    args = parser.parse_args()
    robot = load_robot("ur5")
    with tempfile.TemporaryDirectory() as tmp:
        samples = ident.prepare_samples(collect(Path(tmp)), robot, ident.DerivativeFilter(cutoff_hz=10.0))
    samples = samples.head(args.samples)
    prob = ident.build_problem(ident.regressor_stack(robot, samples), samples.tau, ident.box_structure(robot))
    lp, t_lp = timed(ident.solve_conformance, prob, 1)
    print(f"LP (HiGHS simplex)              {t_lp:8.2f} s   {lp.rounds} rounds")
    wolfe, t_wolfe = timed(ident.solve_conformance, prob, 2)
    print(
        f"QP, Wolfe + HiGHS oracle        {t_wolfe:8.2f} s   {wolfe.rounds} rounds  objective {wolfe.objective:.12e}"
        f"  ({t_wolfe / t_lp:.1f}× LP)"
    )
    for name, qp in (("Clarabel", clarabel_qp), ("proxsuite ProxQP dense", proxsuite_qp)):
        (objective, rounds), t = timed(generation, prob, qp)
        print(
            f"QP, {name:<27s} {t:8.2f} s   {rounds} rounds  objective {objective:.12e}  ({t / t_lp:.1f}× LP, "
            f"relative difference {(objective - wolfe.objective) / wolfe.objective:+.1e})"
        )


if __name__ == "__main__":
    main()
