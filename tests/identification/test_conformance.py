"""The conformance LP/QP of seed 001 eq. (36) on tiny synthetic problems, against independent solutions.

Source: seeds/001_061f90cfaac33ab3.txt §III-C, eq. (36), the cost after it and
Remark 5. Every expected value is computed here without robctl's scaling,
whitening or constraint generation: the plain SI formulation in
``x = (c, r, d_c, d_r)`` solved by `scipy.optimize.linprog`, sums written
out by hand, or a documented rule (the prior radius of a generator the data
do not excite, the default batch of constraint generation).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import linprog

from robctl.errors import SpecError
from robctl.identification import (
    ConformanceProblem,
    ConformanceSolution,
    conformance,
    conformance_objective,
    enforce_containment,
)
from robctl.identification import solve_conformance as solve
from robctl.identification.conformance import _min_norm_point, _Scaled, _wolfe_minor
from robctl.identification.highs import _check_status, _Highs
from tests.helpers import ROOT

INF = np.inf


def problem(
    M: int = 60,
    n: int = 2,
    k: int = 2,
    seed: int = 0,
    torque_scale: float = 1.0,
    column_scale: tuple[float, ...] = (5.0, 2.0),
) -> ConformanceProblem:
    """Random regressors (columns of different scale), torques from a varying parameter plus a box disturbance."""
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(M, n, k)) * np.resize(np.asarray(column_scale), k)
    theta = np.linspace(0.4, -1.2, k) * (1 + 0.5 * rng.uniform(-1, 1, (M, k)))
    b = np.einsum("mik,mk->mi", Z, theta) + np.linspace(1.0, -2.0, n) + 0.5 * rng.uniform(-1, 1, (M, n))
    return ConformanceProblem(Z, torque_scale * b, np.full(k, -INF), np.full(k, INF), np.full(n, -INF), np.full(n, INF))


def with_prior(prob: ConformanceProblem, lower=None, upper=None, d_lower=None, d_upper=None) -> ConformanceProblem:
    """The same data under another prior (None keeps the current one)."""

    def pick(new, old):
        return old if new is None else np.asarray(new, dtype=float)

    return ConformanceProblem(
        prob.Z,
        prob.b,
        pick(lower, prob.lower),
        pick(upper, prob.upper),
        pick(d_lower, prob.d_lower),
        pick(d_upper, prob.d_upper),
    )


def reference(prob: ConformanceProblem, cost_w: np.ndarray | None = None):
    """min cost_w·(r, d_r) of the plain SI problem (default: Σ widths), by linprog: (objective, c, r, d_c, d_r)."""
    M, n, k = prob.shape
    Z, A = prob.Z.reshape(-1, k), np.abs(prob.Z).reshape(-1, k)
    E = np.tile(np.eye(n), (M, 1))
    b = prob.b.ravel()
    Ik, In = np.eye(k), np.eye(n)
    # |b − Zc + d_c| ≤ |Z|r + d_r, as two rows ≤; then the prior c ∓ r, d_c ∓ d_r inside its box
    A_ub = [
        np.hstack([-Z, -A, E, -E]),
        np.hstack([Z, -A, -E, -E]),
        np.hstack([-Ik, Ik, np.zeros((k, 2 * n))]),
        np.hstack([Ik, Ik, np.zeros((k, 2 * n))]),
        np.hstack([np.zeros((n, 2 * k)), -In, In]),
        np.hstack([np.zeros((n, 2 * k)), In, In]),
    ]
    b_ub = np.r_[-b, b, -prob.lower, prob.upper, -prob.d_lower, prob.d_upper]
    A_ub = np.vstack(A_ub)
    finite = np.isfinite(b_ub)
    if cost_w is None:
        cost_w = 2.0 * np.r_[A.sum(axis=0), np.full(n, M)]
    cost = np.r_[np.zeros(k), cost_w[:k], np.zeros(n), cost_w[k:]]
    bounds = [(None, None)] * k + [(0, None)] * k + [(None, None)] * n + [(0, None)] * n
    res = linprog(cost, A_ub=A_ub[finite], b_ub=b_ub[finite], bounds=bounds, method="highs")
    assert res.status == 0, res.message
    x = res.x
    return res.fun, x[:k], x[k : 2 * k], x[2 * k : 2 * k + n], x[2 * k + n :]


def worst_excess(prob: ConformanceProblem, c, r, d_c, d_r) -> float:
    """Largest |b − Zc + d_c| − (|Z|r + d_r) over samples and joints, N·m (≤ 0: all inside)."""
    e = prob.b - prob.Z @ c + d_c
    return float(np.max(np.abs(e) - (np.abs(prob.Z) @ r + d_r)))


def assert_feasible(prob: ConformanceProblem, sol: ConformanceSolution, rtol: float = 1e-6) -> None:
    """Every sample inside (to rtol × rms(b)) and the box c ± r, d_c ± d_r inside the prior."""
    scale = float(np.sqrt(np.mean(prob.b**2)))
    assert worst_excess(prob, sol.c, sol.r, sol.d_c, sol.d_r) <= rtol * scale
    assert np.all(sol.r >= 0) and np.all(sol.d_r >= 0)
    assert np.all(sol.c - sol.r >= prob.lower - rtol * scale)
    assert np.all(sol.c + sol.r <= prob.upper + rtol * scale)
    assert np.all(sol.d_c - sol.d_r >= prob.d_lower - rtol * scale)
    assert np.all(sol.d_c + sol.d_r <= prob.d_upper + rtol * scale)


def prior_cases():
    """Priors that cut into the free optimum: the coefficient box from below, above, both; the disturbance box."""
    prob = problem(torque_scale=30.0)
    _, c, r, d_c, d_r = reference(prob)
    yield "c lower", with_prior(prob, lower=[c[0] - 0.5 * r[0], -INF])
    yield "c upper", with_prior(prob, upper=[INF, c[1] + 0.5 * r[1]])
    yield "c both", with_prior(prob, lower=[-INF, c[1] - 0.4 * r[1]], upper=[c[0] + 0.3 * r[0], c[1] + 0.6 * r[1]])
    yield "d lower", with_prior(prob, d_lower=[-INF, d_c[1] - 0.5 * d_r[1]])
    yield "d upper", with_prior(prob, d_upper=[d_c[0] + 0.5 * d_r[0], INF])
    yield (
        "d both",
        with_prior(
            prob,
            d_lower=[d_c[0] - 0.8 * d_r[0], d_c[1] - 0.9 * d_r[1]],
            d_upper=[d_c[0] + 0.9 * d_r[0], d_c[1] + 0.7 * d_r[1]],
        ),
    )
    c_both = with_prior(prob, lower=[-INF, c[1] - 0.4 * r[1]], upper=[c[0] + 0.3 * r[0], c[1] + 0.6 * r[1]])
    _, c, r, d_c, d_r = reference(c_both)
    yield "all", with_prior(c_both, d_lower=d_c - 1.5 * d_r, d_upper=d_c + 1.2 * d_r)  # d finite, not binding


PRIORS = dict(prior_cases())
FREE = reference(problem(torque_scale=30.0))[0]


@pytest.mark.parametrize("case", list(PRIORS))
def test_lp_with_a_binding_prior_equals_linprog(case):
    prob = PRIORS[case]
    expected = reference(prob)[0]
    assert expected > FREE * (1 + 1e-3)  # the prior binds
    for method in ("generation", "full"):
        sol = solve(prob, 1, method)
        assert sol.status == "Optimal"
        assert sol.objective == pytest.approx(expected, rel=1e-7)
        assert_feasible(prob, sol)


def qp_gradient(prob: ConformanceProblem, sol: ConformanceSolution) -> np.ndarray:
    """∂/∂(r, d_r) of Σ_ki (2 w_ki)², w = |Z| r + d_r (the paper's 2-norm cost)."""
    A = np.abs(prob.Z)
    w = A @ sol.r + sol.d_r
    return 8.0 * np.r_[np.einsum("mi,mij->j", w, A), w.sum(axis=0)]


@pytest.mark.parametrize("case", ["c both", "d both", "all"])
def test_qp_with_a_binding_prior_is_feasible_and_first_order_optimal(case):
    prob = PRIORS[case]
    for method in ("generation", "full"):
        sol = solve(prob, 2, method)
        assert sol.status == "Optimal"
        assert_feasible(prob, sol)
        grad = qp_gradient(prob, sol)
        value = grad @ np.r_[sol.r, sol.d_r]
        # no feasible point has a lower linearised cost (convex QP: the optimum)
        assert reference(prob, grad)[0] >= value * (1 - 1e-7)
        assert sol.objective == pytest.approx(4.0 * np.sum((np.abs(prob.Z) @ sol.r + sol.d_r) ** 2), rel=1e-12)


@pytest.mark.parametrize("scale", [1e-9, 1e5])
def test_torque_units_do_not_matter(scale):
    """The tolerance is relative to rms(τ − Yθ0): nN·m and 10⁵ N·m data give the same (scaled) optimum."""
    prob = PRIORS["all"]
    scaled = ConformanceProblem(
        prob.Z, scale * prob.b, scale * prob.lower, scale * prob.upper, scale * prob.d_lower, scale * prob.d_upper
    )
    expected = reference(prob)[0] * scale
    for norm in (1, 2):
        sol = solve(scaled, norm)
        assert_feasible(scaled, sol, rtol=1e-6)
        if norm == 1:
            assert sol.objective == pytest.approx(expected, rel=1e-6)
        else:
            assert sol.objective == pytest.approx(solve(prob, 2).objective * scale**2, rel=1e-6)


def test_qp_optimum_of_a_problem_with_many_active_rows():
    """The QP on a problem whose optimum touches many rows: equal to the full QP and first-order optimal."""
    prob = problem(M=300, n=3, k=4, seed=5, column_scale=(1.0, 3.0, 0.5, 2.0))
    generation, full = solve(prob, 2), solve(prob, 2, "full")
    for sol in (generation, full):
        assert sol.status == "Optimal"
        assert_feasible(prob, sol)
        grad = qp_gradient(prob, sol)
        assert reference(prob, grad)[0] >= grad @ np.r_[sol.r, sol.d_r] * (1 - 1e-7)
    assert generation.objective == pytest.approx(full.objective, rel=1e-7)


def test_identifiable_counts_independent_columns_of_any_scale():
    """Columns 10⁷ apart in scale are both identifiable; two equal columns are one combination."""
    prob = problem(column_scale=(1e4, 1e-3))
    sol = solve(prob)
    assert sol.identifiable == 2 and sol.excited.tolist() == [True, True]
    assert sol.objective == pytest.approx(reference(prob)[0], rel=1e-7)
    Z = np.concatenate([prob.Z[:, :, :1], prob.Z[:, :, :1]], axis=2)
    twin = ConformanceProblem(Z, prob.b, prob.lower, prob.upper, prob.d_lower, prob.d_upper)
    assert solve(twin).identifiable == 1


def test_identifiable_threshold_is_relative_to_the_largest_gram_eigenvalue():
    """Normalised columns with correlation ρ: Gram eigenvalues 1 ± ρ; 1 − ρ = 1e-12 < 1e-12 · (1 + ρ) is dropped."""
    rng = np.random.default_rng(1)
    M, n = 200, 1
    u, v = np.linalg.qr(rng.normal(size=(M, 2)))[0].T * np.sqrt(M)  # orthogonal, unit RMS
    rho = 1.0 - 1e-12
    Z = np.stack([u, rho * u + np.sqrt(1 - rho**2) * v], axis=1)[:, None, :]
    b = 3.0 * u[:, None] + rng.uniform(-1, 1, (M, n))
    prob = ConformanceProblem(Z, b, np.full(2, -INF), np.full(2, INF), np.full(n, -INF), np.full(n, INF))
    assert solve(prob).identifiable == 1
    rho = 1.0 - 1e-11  # 1e-11 > 2e-12: kept
    Z = np.stack([u, rho * u + np.sqrt(1 - rho**2) * v], axis=1)[:, None, :]
    assert solve(ConformanceProblem(Z, b, prob.lower, prob.upper, prob.d_lower, prob.d_upper)).identifiable == 2


@pytest.mark.parametrize(
    "big, weak, excited",
    [
        (1e3, 1e-9, False),  # 1e-9 < 1e-10 · 1e3: not excited
        (1e-3, 1e-12, True),  # 1e-12 > 1e-10 · 1e-3: excited, however small the regressors are
    ],
)
def test_a_generator_is_excited_relative_to_the_largest_column(big, weak, excited):
    prob = problem(k=3, column_scale=(big, weak, big))
    prob = with_prior(prob, lower=[-INF, -2.0, -INF], upper=[INF, 3.0, INF])
    sol = solve(prob)
    assert sol.excited.tolist() == [True, excited, True]
    if not excited:  # kept at the prior: centre 0, the largest radius inside [-2, 3]
        assert sol.c[1] == 0.0 and sol.r[1] == 2.0
        assert sol.identifiable == 2


def test_an_unexcited_generator_without_a_prior_gets_zero_radius():
    prob = problem(k=3, column_scale=(1.0, 0.0, 1.0))
    sol = solve(with_prior(prob, lower=[-INF, -INF, -9.0], upper=[INF, INF, 9.0]))
    assert sol.excited.tolist() == [True, False, True] and sol.c[1] == 0.0 and sol.r[1] == 0.0
    assert sol.total_rows == 2 * 60 * 2
    half = solve(with_prior(prob, lower=[-INF, -INF, -9.0], upper=[INF, 4.0, 9.0]))
    assert half.c[1] == 0.0 and half.r[1] == 4.0  # the largest radius about 0 inside (−∞, 4]


def test_defaults_full_method_and_warm_start():
    prob = problem()
    sol = solve(prob)
    assert (sol.norm, sol.method, sol.status) == (1, "generation", "Optimal")
    assert sol.total_rows == 2 * 60 * 2 and sol.rows < sol.total_rows
    for norm in (1, 2):  # one pass with every row
        full = solve(prob, norm, "full")
        assert (full.rounds, full.rows, full.method, full.norm) == (1, full.total_rows, "full", norm)
    warm = solve(prob, 1, initial=np.arange(2 * 60 + 7))  # ids past the last row are ignored
    assert (warm.rounds, warm.rows) == (1, warm.total_rows)
    assert warm.objective == pytest.approx(sol.objective, rel=1e-9)


@pytest.mark.parametrize("k, batch", [(2, None), (50, None), (2, 7)])
def test_each_round_adds_batch_rows(k, batch):
    """A round adds the ``batch`` most violated rows; the default batch is max(200, 2·nvar), nvar = 2k + 2n."""
    prob = problem(M=3000, k=k, column_scale=tuple(np.linspace(0.5, 2.0, k)))
    one = solve(prob, 1, batch=batch, max_rounds=1)
    two = solve(prob, 1, batch=batch, max_rounds=2)
    assert (one.rounds, two.rounds) == (1, 2)
    nvar = 2 * k + 2 * 2
    # the first working set: both joints of every stride-th sample, stride M // (4·nvar/n + 1): ≈ 4 rows a variable
    assert one.rows == 2 * 2 * len(range(0, 3000, 3000 // ((4 * nvar) // 2 + 1)))
    expected = batch or max(200, 2 * nvar)
    assert two.rows - one.rows == expected
    assert "round limit 2:" in two.status and "rows still violated" in two.status


def test_a_time_limit_is_passed_to_highs():
    for norm in (1, 2):
        sol = solve(problem(), norm, time_limit_s=0.0)
        assert sol.status == "Time limit reached" and sol.rounds == 1


def test_an_infeasible_prior_is_a_spec_error():
    prob = with_prior(problem(), lower=[0.0, 0.0], upper=[0.0, 0.0], d_lower=[0.0, 0.0], d_upper=[0.0, 0.0])
    with pytest.raises(SpecError) as err:
        solve(prob)
    assert err.value.path == "structure"
    assert str(err.value) == (
        "structure: infeasible prior: no parameter set inside the prior bounds (and disturbance "
        "bound) contains every measured torque; widen the prior or allow a disturbance"
    )


def test_objective_is_the_sum_of_widths_or_of_squared_widths():
    """Σ_ki 2(|Z_ki|·r + d_r,i) and Σ_ki (2(|Z_ki|·r + d_r,i))², written out for 2 samples, 2 joints, 1 generator."""
    Z = np.array([[[1.0], [-2.0]], [[0.5], [3.0]]])
    prob = ConformanceProblem(Z, np.zeros((2, 2)), np.full(1, -INF), np.full(1, INF), np.full(2, -INF), np.full(2, INF))
    sol = ConformanceSolution(
        np.zeros(1), np.array([0.5]), np.zeros(2), np.array([0.1, 0.2]), 0.0, "", 1, "", 0, 0, 0, 0.0, np.ones(1, bool)
    )
    widths = 2 * np.array([0.5 + 0.1, 1.0 + 0.2, 0.25 + 0.1, 1.5 + 0.2])
    assert conformance_objective(prob, sol, 1) == pytest.approx(widths.sum(), rel=1e-15)
    assert conformance_objective(prob, sol, 2) == pytest.approx((widths**2).sum(), rel=1e-15)


def test_enforce_containment_widens_each_joint_by_its_excess():
    """Joint 0 has a sample 0.3 N·m outside, joint 1 none: d_r[0] grows by 0.3 (1 + 1e-9), d_r[1] stays."""
    Z = np.array([[[1.0], [2.0]], [[-1.0], [0.5]]])
    b = np.array([[1.8, 0.0], [0.2, 0.4]])
    prob = ConformanceProblem(Z, b, np.full(1, -INF), np.full(1, INF), np.full(2, -INF), np.full(2, INF))
    # c = 1, r = 0.5, d_c = 0, d_r = 0: |e| = |b − Z| = [[0.8, 2], [1.2, 0.1]], w = [[0.5, 1], [0.5, 0.25]]
    sol = ConformanceSolution(
        np.array([1.0]),
        np.array([0.5]),
        np.zeros(2),
        np.array([0.4, 1.0]),
        0.0,
        "",
        1,
        "",
        0,
        0,
        0,
        0.0,
        np.ones(1, bool),
    )
    enforce_containment(prob, sol)
    excess = 1.2 - (0.5 + 0.4)
    assert sol.adjustment[0] >= excess and sol.adjustment[0] == pytest.approx(excess * (1 + 1e-9), rel=1e-12)
    assert sol.adjustment[1] == 0.0  # joint 1: |e| − w = 2 − 2 and 0.1 − 1.25
    np.testing.assert_allclose(sol.d_r, [0.4 + sol.adjustment[0], 1.0], rtol=0, atol=0)
    assert worst_excess(prob, sol.c, sol.r, sol.d_c, sol.d_r) <= 0.0


class VertexOracle:
    """An exact LP oracle over the convex hull of a few points (min cost·q is attained at one of them)."""

    def __init__(self, points) -> None:
        self.points = np.asarray(points, dtype=float)
        self.cost = np.zeros(self.points.shape[1])
        self.primal: list[bool] = []
        self.costs: list[np.ndarray] = []

    def set_cost(self, cost) -> None:
        self.cost = np.array(cost, dtype=float)
        self.costs.append(self.cost)

    def solve(self, primal: bool = False):
        self.primal.append(primal)
        return "Optimal", self.points[np.argmin(self.points @ self.cost)].copy()


class StuckOracle(VertexOracle):
    """An oracle at the end of its precision (H = I): for the cost g = x it offers
    ``g + far·u − gap·e₂`` with u ⊥ g, a point whose gap stays ≈ ``gap`` while the step towards it
    lowers the objective by ~(gap/far)², nothing in floating point."""

    def __init__(self, x0, far: float, gap: float) -> None:
        super().__init__([x0])
        self.far, self.gap = far, gap

    def solve(self, primal: bool = False):
        self.primal.append(primal)
        if len(self.primal) == 1:
            return "Optimal", self.points[0].copy()
        g = self.cost[1:]
        u = np.array([g[1], -g[0]]) / np.linalg.norm(g)
        return "Optimal", np.r_[0.0, g + self.far * u - self.gap * np.array([0.0, 1.0])]


WIDTHS = SimpleNamespace(width_index=np.array([1, 2]), nvar=3, lp_cost=lambda: np.array([0.0, 1.0, 1.0]))
H2 = np.array([[2.0, 0.5], [0.5, 1.0]])


def min_norm_over_hull(points: np.ndarray, H: np.ndarray) -> float:
    """min wᵀHw over the convex hull of 2-D points not containing 0: the best point of any edge, by hand."""
    best = np.inf
    for p in points:
        for q in points:
            d = q - p
            t = 0.0 if not d.any() else float(np.clip(-(p @ H @ d) / (d @ H @ d), 0.0, 1.0))
            w = p + t * d
            best = min(best, float(w @ H @ w))
    return best


@pytest.mark.parametrize("start", [None, np.array([0.0, 4.0, 4.0])])
def test_wolfe_finds_the_min_norm_point_of_a_polytope(start):
    """Wolfe's algorithm with an exact oracle: the H-nearest point of a hexagon's hull, to 1e-9."""
    w = np.array([[3.0, 1.0], [1.0, 3.0], [4.0, 4.0], [2.0, 0.5], [0.6, 2.5], [1.5, 1.2]])
    points = np.c_[np.arange(6.0), w]  # coordinate 0: a centre variable, carried along
    oracle = VertexOracle(points)
    status, x = _min_norm_point(oracle, WIDTHS, H2, start)
    assert status == "Optimal"
    assert float(x[1:] @ H2 @ x[1:]) == pytest.approx(min_norm_over_hull(w, H2), rel=1e-9)
    weights = np.linalg.lstsq(np.r_[points.T, np.ones((1, 6))], np.r_[x, 1.0], rcond=None)[0]
    assert np.allclose(np.r_[points.T, np.ones((1, 6))] @ weights, np.r_[x, 1.0])  # x is in the affine hull
    # the first solve follows added rows (dual simplex), the others a cost change (primal)
    assert oracle.primal[0] is False and all(oracle.primal[1:]) and len(oracle.primal) >= 3
    # the start: the LP cost (first round) or the linearised cost at the previous round's point
    first = WIDTHS.lp_cost() if start is None else np.r_[0.0, H2 @ start[1:]]
    np.testing.assert_array_equal(oracle.costs[0], first)


def test_wolfe_reports_its_major_iteration_limit(monkeypatch):
    monkeypatch.setattr(conformance, "WOLFE_MAX_MAJOR", 1)
    w = np.array([[3.0, 1.0], [1.0, 3.0], [4.0, 4.0], [2.0, 0.5], [0.6, 2.5], [1.5, 1.2]])
    status, _ = _min_norm_point(VertexOracle(np.c_[np.zeros(6), w]), WIDTHS, H2, None)
    assert status == "Iteration limit reached"


@pytest.mark.parametrize(
    "size, gap, status, solves",
    [
        (1.0, 1e-7, "Optimal", 5),
        (1.0, 1e-5, "Iteration limit reached", 5),
        (10.0, 1e-10, "Optimal", 2),  # objective 100: gap 1e-9 ≤ 1e-9 × 100 at once
        (10.0, 1e-7, "Optimal", 5),  # gap 1e-6 ≤ 1e-6 × 100 after the stall
        (0.1, 1e-9, "Optimal", 5),  # objective 0.01: gap 1e-10 > 1e-9 × 0.01, stalls, ≤ 1e-6 × 0.01
    ],
)
def test_wolfe_stops_on_its_gap_or_after_three_rounds_without_progress(size, gap, status, solves):
    """The oracle's offer never closes the gap (gap × size, relative to the objective size²) at machine
    precision: stop at once when the gap is below 1e-9 × objective; otherwise after three stalled rounds,
    "Optimal" when the gap is below 1e-6 × objective."""
    oracle = StuckOracle(np.array([0.0, 0.0, size]), 1e6, gap)
    got, x = _min_norm_point(oracle, WIDTHS, np.eye(2), None)
    assert got == status
    assert len(oracle.primal) == solves  # the start, one round that sets the best, three stalled rounds
    assert float(x[1:] @ x[1:]) == pytest.approx(size**2, rel=1e-9)


def test_wolfe_minor_cycle_drops_an_old_point_whose_weight_reaches_zero():
    """Corral {A, B} at x = (0, 2), their nearest point (weights 1/4, 3/4), and a new C = (1, −0.5): the origin,
    the affine minimiser of {A, B, C}, lies beyond edge BC, so A is dropped and x becomes the nearest point of
    BC, B + t (C − B) with t = −B·(C − B)/|C − B|² = 7/10.25."""
    A, B, C = np.array([3.0, 2.0]), np.array([-1.0, 2.0]), np.array([1.0, -0.5])
    corral = np.c_[np.arange(3.0), np.array([A, B, C])]
    corral, lam = _wolfe_minor(corral, np.array([0.25, 0.75, 0.0]), np.eye(2), np.array([1, 2]))
    np.testing.assert_array_equal(corral[:, 0], [1.0, 2.0])  # B and C remain
    t = 7 / 10.25
    np.testing.assert_allclose(lam, [1 - t, t], rtol=1e-12)


def test_wolfe_minor_cycle_drops_the_point_with_negative_weight():
    """Corral {A, B} with x their H-nearest point and a new C: the affine minimiser of {A, B, C} (the origin)
    lies outside the triangle, so a point is dropped and x becomes the nearest point of the remaining edge."""
    A, B, C = np.array([2.0, 1.0]), np.array([-2.0, 1.0]), np.array([3.0, 0.5])
    corral = np.c_[np.zeros(3), np.array([A, B, C])]
    corral, lam = _wolfe_minor(corral, np.array([0.5, 0.5, 0.0]), np.eye(2), np.array([1, 2]))
    assert corral.shape[0] == 2 and np.all(lam > 0) and lam.sum() == pytest.approx(1.0, rel=1e-15)
    x = lam @ corral[:, 1:]
    assert float(x @ x) == pytest.approx(min_norm_over_hull(np.array([A, B, C]), np.eye(2)), rel=1e-12)


def test_building_a_solver_leaves_stdout_and_stderr_as_they_were(capfd):
    """HiGHS's banner goes to /dev/null while the solver is built; fds 1 and 2 are restored afterwards."""
    solve(problem(), 1)
    solve(problem(), 2)
    os.write(1, b"out\n")
    os.write(2, b"err\n")
    captured = capfd.readouterr()
    assert (captured.out, captured.err) == ("out\n", "err\n")


@pytest.mark.parametrize(
    "status, expected",
    [
        ("Optimal", True),
        ("Time limit reached", False),
        ("Iteration limit reached", False),
        ("Infeasible", SpecError),
        ("Primal infeasible or unbounded", SpecError),
        ("Unbounded", RuntimeError),
        ("Solve error", RuntimeError),
    ],
)
def test_solver_status_is_optimal_limited_or_an_error(status, expected):
    if isinstance(expected, bool):
        assert _check_status(status) is expected
    else:
        with pytest.raises(expected, match="infeasible prior" if expected is SpecError else f"status: {status}"):
            _check_status(status)


@pytest.mark.parametrize(
    "name, expected",
    [
        ("kOptimal", True),
        ("kTimeLimit", False),
        ("kIterationLimit", False),
        ("kInfeasible", SpecError),
        ("kUnboundedOrInfeasible", SpecError),
        ("kUnbounded", RuntimeError),
        ("kNotset", RuntimeError),
    ],
)
def test_solver_status_is_compared_as_highs_model_status(name, expected):
    """The check takes `highspy.HighsModelStatus` values, and a text is read as one (not by substring)."""
    import highspy

    status = getattr(highspy.HighsModelStatus, name)
    if isinstance(expected, bool):
        assert _check_status(status) is expected
    else:
        with pytest.raises(expected):
            _check_status(status)
    with pytest.raises(RuntimeError, match="status: not infeasible"):  # no HiGHS status says this
        _check_status("not infeasible")


@pytest.mark.slow
def test_the_solver_modules_load_highspy_only_when_a_solver_is_built():
    """`robctl.identification.highs` (and the conformance module on it) import highspy inside the functions."""
    code = (
        "import sys, robctl.identification.conformance; from robctl.identification.highs import highs_version; "
        "print('highspy' in sys.modules); highs_version(); print('highspy' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120, cwd=ROOT
    )
    assert out.stdout.split() == ["False", "True"]


def test_an_option_highs_refuses_is_an_error_naming_it():
    prob = problem()
    lp = _Highs(_Scaled(prob, np.ones(2, bool)), np.zeros(8), None, rescale=True)
    with pytest.raises(RuntimeError, match=r"^HiGHS refused the option no_such_option = 1$"):
        lp.option("no_such_option", 1)
    with pytest.raises(RuntimeError, match=r"^HiGHS refused the option simplex_strategy = 5$"):
        lp.option("simplex_strategy", 5)


def test_a_small_problem_starts_with_every_row():
    sol = solve(problem(M=20), 1, max_rounds=1)  # 20 samples ≤ 4·nvar/n + 1 = 17 + 1: stride 1
    assert (sol.rounds, sol.rows, sol.status) == (1, sol.total_rows, "Optimal")


def test_a_round_with_exactly_batch_violated_rows_adds_them_all():
    prob = problem(M=3000)
    first = solve(prob, 1, max_rounds=1)
    e = prob.b - prob.Z @ first.c + first.d_c
    excess = np.abs(e) - (np.abs(prob.Z) @ first.r + first.d_r)
    violated = int(np.sum(excess > 1e-7 * np.sqrt(np.mean(prob.b**2))))  # tol is in units of rms(τ − Yθ0)
    assert violated > 10
    two = solve(prob, 1, batch=violated, max_rounds=2)
    assert two.rows - first.rows == violated


def test_solve_time_is_the_wall_clock_time_of_the_solve():
    start = time.perf_counter()
    sol = solve(problem(), 2)
    assert 0.0 < sol.solve_time_s <= time.perf_counter() - start
