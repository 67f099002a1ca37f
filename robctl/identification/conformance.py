"""The conformance problem of seed 001 eq. (36) and its global solution (LP or QP) with HiGHS.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C,
eq. (36) and the cost after it, Remark 5.

The inverse-dynamics model ``τ* = M(q,Δ)q̈ + C(q,q̇,Δ)q̇ + f(q̇,Δ) + g(q,Δ) − d``
is *reachset conformant* on measured samples k = 1…L when every measured
torque lies in the interval the model predicts for the measured state
(eq. (36)). robctl's model is linear in the parameters, so with the
regressor ``Y_k = Y(q_k, q̇_k, q̈_k)`` (`robctl.robots.Regressor`), a
structure ``θ = θ0 + G·δ`` (generators G, p×k, `robctl.identification.structure`)
and the per-joint disturbance box ``d ∈ d_c ± d_r``, the identified set is

    θ = θ_c + G·diag(r)·δ,  δ ∈ [-1, 1]^k,   θ_c = θ0 + G·c,   r ≥ 0

and its predicted interval at sample k, joint i is
``Y_ki θ_c − d_c,i ± (|Y_ki G| r + d_r,i)`` (exact hull). Then eq. (36)
reads ``|τ_ki − Y_ki θ_c + d_c,i| ≤ |Y_ki G| r + d_r,i``: linear in
``x = (c, r, d_c, d_r)``. The summed width ``Σ_ki 2(|Y_ki G| r + d_r,i)`` is
linear too (the paper's Remark 5: the 1-norm problem is an LP, solved
globally), and the paper's 2-norm cost ``Σ_ki (τ̄ − τ̲)²`` is a convex QP.
The paper solved the problem locally with fmincon; robctl solves both
globally. The prior ("manually determined bounds", §IV) limits the search:
the identified coefficient box ``c ± r`` lies in the prior's box, the
disturbance box in the prior disturbance box.

Scale (L = 22254 samples × 6 joints ≈ 2.7·10⁵ two-sided rows in the paper):
both problems are solved by constraint generation — solve on a subset of
rows, add the most violated rows, repeat until no row is violated; the
result is the optimum of the full problem (each round's optimum is a lower
bound, the last one is feasible for all rows). A long recording
(`robctl.identification.stream.ChunkedProblem`, past
`robctl.identification.stream.IN_MEMORY_SAMPLES` samples) is never held whole:
the scaling sums and each violation check are passes over chunks of
samples (`_StreamScaled`, whose per-chunk sums and violations are in
`robctl.identification.stream`), the rows added are rebuilt from their samples'
regressors, and since a pass costs more than a solve, the most violated
rows of the last pass are kept in a pool (`POOL_BATCHES` batches) that the
next rounds check first, `POOL_BATCH_FACTOR` batches at a time; a full
pass that finds no violated row still ends the generation, so the result
is the same optimum (within the solver's tolerance: 1e-13 relative on the
200 s benchmark of `benchmarks/identify_speed.py`).

Numerics: torques are scaled by rms(τ − Yθ0), each generator by the RMS of
its regressor column, and the centre coefficients are whitened with the
eigen-decomposition of the column Gram matrix, so that the identifiable
directions (base parameters) are well conditioned. The 2-norm QP is solved
by Wolfe's minimum-norm-point algorithm with HiGHS's simplex as the linear
oracle (`_min_norm_point`; the HiGHS model of the working set is
`robctl.identification.highs._Highs`); the intermediate rounds stop at a loose gap
(`WOLFE_RTOL_ROUNDS`: they only choose the rows to add) and the working set
that is feasible for every row is then solved to `WOLFE_RTOL`, so the result
carries the same optimality certificate. HiGHS's own active-set QP solver stalls or
fails ("Solve error", 10⁵⁺ iterations) on this degenerate problem, measured
on robctl data. `enforce_containment` then adds any residual excess of a
training sample (solver tolerance, ~1e-12 N·m) to the disturbance radius.

The HiGHS model, its status check and version are `robctl.identification.highs`,
which imports highspy only when a solver is built, so that loading a spec
(`robctl.identification.spec`) never loads the solver.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .highs import _check_status, _Highs
from .stream import ChunkedProblem, _chunk_violation, _si_pass, problem_sums
from .structure import Structure

EXCITED_RTOL = 1e-10
"""A generator whose regressor column RMS is below this × the largest is 'not excited'."""
WOLFE_RTOL = 1e-9
"""Wolfe's algorithm stops when the optimality gap is below this × the objective."""
WOLFE_RTOL_ROUNDS = 1e-4
"""The gap of intermediate constraint-generation rounds: they only pick violated rows."""
WOLFE_MAX_MAJOR = 5000
"""Major iterations of Wolfe's algorithm per working set."""
WOLFE_PROGRESS = 8 * float(np.finfo(float).eps)
"""A major iteration makes progress only if it lowers the objective by more than this, relative: a
smaller change is the rounding of the minor cycle's least-squares solve (which differs between LAPACK
builds), not progress."""
POOL_BATCHES = 128
"""A chunked problem keeps this many batches of the most violated rows of its last full pass (the pool)."""
POOL_BATCH_FACTOR = 4
"""A chunked problem adds this many times the batch per round."""


@dataclass
class ConformanceProblem:
    """Eq. (36) on data: rows ``|b − Z c + d_c| ≤ |Z| r + d_r`` per sample and joint.

    Attributes
    ----------
    Z : ndarray, shape (M, n, k)
        ``Y G`` at every sample, N·m per unit coefficient.
    b : ndarray, shape (M, n)
        ``τ − Y θ0``, N·m.
    lower, upper : ndarray, shape (k,)
        Prior on the coefficient box (may be infinite).
    d_lower, d_upper : ndarray, shape (n,)
        Prior on the disturbance box, N·m.
    """

    Z: np.ndarray
    b: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    d_lower: np.ndarray
    d_upper: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        """(M samples, n joints, k generators)."""
        return self.Z.shape  # type: ignore[return-value]

    def head(self, count: int) -> ConformanceProblem:
        """The problem on the first ``count`` samples."""
        return ConformanceProblem(self.Z[:count], self.b[:count], self.lower, self.upper, self.d_lower, self.d_upper)


def build_problem(Y: np.ndarray, tau: np.ndarray, structure: Structure) -> ConformanceProblem:
    """The conformance problem of regressors Y (M, n, p) and torques τ (M, n) N·m."""
    Z = Y @ structure.G
    b = tau - Y @ structure.theta0
    return ConformanceProblem(Z, b, structure.lower, structure.upper, structure.d_lower, structure.d_upper)


@dataclass
class ConformanceSolution:
    """Optimal ``(c, r, d_c, d_r)`` and how it was found.

    ``objective`` is the paper's cost on the problem's samples: Σ widths
    (N·m, norm 1) or Σ widths² (N²·m², norm 2), without the safety factor.
    """

    c: np.ndarray
    r: np.ndarray
    d_c: np.ndarray
    d_r: np.ndarray
    objective: float
    status: str
    norm: int
    method: str
    rounds: int
    rows: int
    total_rows: int
    solve_time_s: float
    excited: np.ndarray
    identifiable: int = 0
    adjustment: np.ndarray = field(default_factory=lambda: np.zeros(0))
    passes: int = 0
    """Violation checks over every row: one per round in memory; a chunked problem's full passes."""


class _Scaled:
    """The problem in normalised units (module docstring, "Numerics").

    Torques are divided by ``s_b = rms(b)``; coefficient j by its column RMS
    ``σ_j``; the centre coefficients are whitened, ``ĉ = T c̃`` with
    ``T = V Λ^{-1/2}`` from the eigen-decomposition of the Gram matrix of
    the normalised columns (identifiable directions get unit RMS, the null
    space keeps unit scale), so that the LP/QP is well conditioned.
    Variables ``x = [c̃ (k), r̂ (k), d̂_c (n), d̂_r (n)]``.
    """

    def __init__(self, prob: ConformanceProblem, excited: np.ndarray) -> None:
        Z = prob.Z[:, :, excited]
        M, n, k = Z.shape
        self.M, self.n, self.k = M, n, k
        self.s_b = float(np.sqrt(np.mean(prob.b**2))) or 1.0
        self.sigma = np.sqrt(np.mean(Z**2, axis=(0, 1)))
        self.Zn = Z / self.sigma
        self.absZ = np.abs(self.Zn)
        self.b = prob.b / self.s_b
        flat = self.Zn.reshape(M * n, k)
        gram = flat.T @ flat / (M * n)
        lam, V = np.linalg.eigh(gram)
        good = lam > 1e-12 * max(float(lam.max(initial=0.0)), 1e-300)
        scale = np.where(good, 1.0 / np.sqrt(np.where(good, lam, 1.0)), 1.0)
        self.T = V * scale
        self.rank = int(good.sum())
        self.W = self.Zn @ self.T
        self.lower = prob.lower[excited] * self.sigma / self.s_b
        self.upper = prob.upper[excited] * self.sigma / self.s_b
        self.d_lower, self.d_upper = prob.d_lower / self.s_b, prob.d_upper / self.s_b
        self.nvar = 2 * k + 2 * n

    def lp_cost(self) -> np.ndarray:
        """Mean width (normalised) as a linear cost on x."""
        k, n = self.k, self.n
        cost = np.zeros(self.nvar)
        cost[k : 2 * k] = 2.0 * self.absZ.mean(axis=(0, 1))
        cost[2 * k + n :] = 2.0 / n
        return cost

    @property
    def width_index(self) -> np.ndarray:
        """Indices of the width variables w = (r̂, d̂_r) in x."""
        k, n = self.k, self.n
        return np.r_[np.arange(k, 2 * k), np.arange(2 * k + n, 2 * k + 2 * n)]

    def width_metric(self) -> np.ndarray:
        """H (k+n, k+n) with wᵀHw = mean squared width (normalised): 4/R · AᵀA, A rows [|Ẑ_ki|, e_i]."""
        k, n, R = self.k, self.n, self.M * self.n
        A = self.absZ
        flat = A.reshape(self.M * n, k)
        H = np.zeros((k + n, k + n))
        H[:k, :k] = flat.T @ flat
        H[:k, k:] = A.sum(axis=0).T
        H[k:, :k] = H[:k, k:].T
        H[k:, k:] = self.M * np.eye(n)
        return H * (4.0 / R)

    def violations(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(|e| − w, sign(e)) per (sample, joint), flattened; e = b − Zc + d_c, w = |Z| r + d_r."""
        k, n = self.k, self.n
        e = self.b - self.W @ x[:k] + x[2 * k : 2 * k + n]
        w = self.absZ @ x[k : 2 * k] + x[2 * k + n :]
        return (np.abs(e) - w).ravel(), np.where(e >= 0, 1.0, -1.0).ravel()

    @staticmethod
    def select(v: np.ndarray, tol: float, batch: int) -> tuple[int, np.ndarray]:
        """(number of rows violated by more than ``tol``, flat ids of at most ``batch`` most violated)."""
        bad = np.flatnonzero(v > tol)
        count = bad.size
        if bad.size > batch:
            bad = bad[np.argpartition(-v[bad], batch)[:batch]]
        return count, bad

    def rows(self, flat: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, ...]:
        """CSR data of eq.-(36) rows (lower bounds, starts, indices, values) for (sample·n + joint, ±1)."""
        k, n = self.k, self.n
        sample, joint = np.divmod(flat, n)
        width = 2 * k + 2
        values = np.empty((flat.size, width))
        values[:, :k] = side[:, None] * self.W[sample, joint]
        values[:, k : 2 * k] = self.absZ[sample, joint]
        values[:, 2 * k] = -side
        values[:, 2 * k + 1] = 1.0
        index = np.empty((flat.size, width), dtype=np.int32)
        index[:, : 2 * k] = np.arange(2 * k)
        index[:, 2 * k] = 2 * k + joint
        index[:, 2 * k + 1] = 2 * k + n + joint
        starts = np.arange(0, values.size, width, dtype=np.int32)
        return side * self.b[sample, joint], starts, index.ravel(), values.ravel()

    def prior_rows(self) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
        """Rows (lo, hi, indices, values) of the prior: lower ≤ ĉ ∓ r̂ ≤ upper, same for d."""
        k, n = self.k, self.n
        out = []
        for j in range(k):
            cols = np.r_[np.arange(k), k + j].astype(np.int32)
            if np.isfinite(self.lower[j]):
                out.append((self.lower[j], np.inf, cols, np.r_[self.T[j], -1.0]))
            if np.isfinite(self.upper[j]):
                out.append((-np.inf, self.upper[j], cols, np.r_[self.T[j], 1.0]))
        for i in range(n):
            cols = np.array([2 * k + i, 2 * k + n + i], dtype=np.int32)
            if np.isfinite(self.d_lower[i]):
                out.append((self.d_lower[i], np.inf, cols, np.array([1.0, -1.0])))
            if np.isfinite(self.d_upper[i]):
                out.append((-np.inf, self.d_upper[i], cols, np.array([1.0, 1.0])))
        return out

    def unscale(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(c, r, d_c, d_r) in SI units from normalised x."""
        k, n = self.k, self.n
        c = self.T @ x[:k] * self.s_b / self.sigma
        r = x[k : 2 * k] * self.s_b / self.sigma
        return c, r, x[2 * k : 2 * k + n] * self.s_b, x[2 * k + n :] * self.s_b


class _StreamScaled(_Scaled):
    """`_Scaled` of a `ChunkedProblem`: the same normalisation from sums over chunks, rows gathered on demand.

    The sums are those of `_Scaled` accumulated chunk by chunk (`problem_sums`),
    so the normalised problem is the same up to rounding; a violation pass
    computes ``Ẑ T c̃`` as ``Z (T c̃ / σ)`` (a matrix-vector product per chunk),
    and the rows added to the working set are rebuilt from their samples'
    regressors (`ChunkedProblem.gather`).
    """

    def __init__(self, prob: ChunkedProblem, excited: np.ndarray, second: bool = False) -> None:
        """The normalisation of ``prob`` from its chunk sums (|Z|ᵀ|Z| too when ``second``: the QP)."""
        sb2, _, _, ZtZ, Asum, AtA, Ajoint = problem_sums(prob, second)
        M, n, _ = prob.shape
        k = int(excited.sum())
        self.prob, self.excited = prob, excited
        self.M, self.n, self.k = M, n, k
        R = M * n
        self.s_b = float(np.sqrt(sb2 / R)) or 1.0
        zz = problem_sums(prob)[2][excited]
        self.sigma = np.sqrt(zz / R)
        outer = np.outer(self.sigma, self.sigma)
        gram = ZtZ[np.ix_(excited, excited)] / outer / R
        lam, V = np.linalg.eigh(gram)
        good = lam > 1e-12 * max(float(lam.max(initial=0.0)), 1e-300)
        scale = np.where(good, 1.0 / np.sqrt(np.where(good, lam, 1.0)), 1.0)
        self.T = V * scale
        self.rank = int(good.sum())
        self._abs_mean = Asum[excited] / self.sigma / R
        self._AtA = None if AtA is None else AtA[np.ix_(excited, excited)] / outer
        self._Ajoint = Ajoint[:, excited] / self.sigma
        self.lower = prob.lower[excited] * self.sigma / self.s_b
        self.upper = prob.upper[excited] * self.sigma / self.s_b
        self.d_lower, self.d_upper = prob.d_lower / self.s_b, prob.d_upper / self.s_b
        self.nvar = 2 * k + 2 * n
        self.pool_size = 0
        self._pool: tuple[np.ndarray, ...] | None = None

    def lp_cost(self) -> np.ndarray:
        """Mean width (normalised) as a linear cost on x."""
        k, n = self.k, self.n
        cost = np.zeros(self.nvar)
        cost[k : 2 * k] = 2.0 * self._abs_mean
        cost[2 * k + n :] = 2.0 / n
        return cost

    def width_metric(self) -> np.ndarray:
        """H (k+n, k+n) with wᵀHw = mean squared width (normalised), from the chunk sums."""
        k, n, R = self.k, self.n, self.M * self.n
        H = np.zeros((k + n, k + n))
        H[:k, :k] = self._AtA
        H[:k, k:] = self._Ajoint.T
        H[k:, :k] = H[:k, k:].T
        H[k:, k:] = self.M * np.eye(n)
        return H * (4.0 / R)

    def violations(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(|e| − w as float32, ±1 as int8) per (sample, joint), flattened: one pass over the chunks."""
        k, n = self.k, self.n
        excited = None if self.excited.all() else self.excited
        v, sign = np.empty(self.M * n, dtype=np.float32), np.empty(self.M * n, dtype=np.int8)
        start = 0
        for part_v, part_sign in self.prob.map(
            _chunk_violation,
            excited,
            (self.T @ x[:k]) / self.sigma,
            x[k : 2 * k] / self.sigma,
            x[2 * k : 2 * k + n],
            x[2 * k + n :],
            self.s_b,
        ):
            v[start : start + part_v.size], sign[start : start + part_v.size] = part_v, part_sign
            start += part_v.size
        if self.pool_size:
            self._refresh_pool(v)
        return v, sign

    @staticmethod
    def select(v: np.ndarray, tol: float, batch: int) -> tuple[int, np.ndarray]:
        """`_Scaled.select` without (M·n) index arrays: the batch-th largest violation as a threshold."""
        count = int(np.count_nonzero(v > tol))
        if count <= batch:
            return count, np.flatnonzero(v > tol)
        threshold = np.partition(v, v.size - batch)[v.size - batch]
        return count, np.flatnonzero(v >= threshold)[:batch]

    def _refresh_pool(self, v: np.ndarray) -> None:
        """Keep the ``pool_size`` rows of largest violation ``v`` (their normalised row data, gathered by chunk)."""
        size = self.pool_size
        if v.size <= size:
            ids = np.arange(v.size)
        else:  # the size-th largest violation as a threshold: no (M·n) index array
            threshold = np.partition(v, v.size - size)[v.size - size]
            ids = np.flatnonzero(v >= threshold)[:size]
        sample, joint = np.divmod(ids, self.n)
        k = self.k
        W, A, b = np.empty((ids.size, k)), np.empty((ids.size, k)), np.empty(ids.size)
        step = self.prob.chunk * self.n  # rows of about one chunk's samples at a time
        for lo in range(0, ids.size, step):
            part = slice(lo, lo + step)
            unique, inverse = np.unique(sample[part], return_inverse=True)
            Z, bz = self.prob.gather(unique)
            Zn = Z[:, :, self.excited][inverse, joint[part]] / self.sigma
            W[part], A[part], b[part] = Zn @ self.T, np.abs(Zn), bz[inverse, joint[part]] / self.s_b
        self._pool = (ids, joint, W, A, b)

    def pool_violations(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row ids, |e| − w, ±1) of the pool's rows at x (`violations` without a pass; empty before one)."""
        if self._pool is None:
            return np.zeros(0, dtype=int), np.zeros(0), np.zeros(0, dtype=np.int8)
        k, n = self.k, self.n
        ids, joint, W, A, b = self._pool
        e = b - W @ x[:k] + x[2 * k : 2 * k + n][joint]
        w = A @ x[k : 2 * k] + x[2 * k + n :][joint]
        return ids, np.abs(e) - w, np.where(e >= 0, 1, -1).astype(np.int8)

    def rows(self, flat: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, ...]:
        """CSR data of eq.-(36) rows (`_Scaled.rows`) rebuilt from the regressors of their samples."""
        k, n = self.k, self.n
        sample, joint = np.divmod(flat, n)
        unique, inverse = np.unique(sample, return_inverse=True)
        Z, b = self.prob.gather(unique)
        Zn = Z[:, :, self.excited] / self.sigma
        W, absZ = Zn @ self.T, np.abs(Zn)
        side = np.asarray(side, dtype=float)
        width = 2 * k + 2
        values = np.empty((flat.size, width))
        values[:, :k] = side[:, None] * W[inverse, joint]
        values[:, k : 2 * k] = absZ[inverse, joint]
        values[:, 2 * k] = -side
        values[:, 2 * k + 1] = 1.0
        index = np.empty((flat.size, width), dtype=np.int32)
        index[:, : 2 * k] = np.arange(2 * k)
        index[:, 2 * k] = 2 * k + joint
        index[:, 2 * k + 1] = 2 * k + n + joint
        starts = np.arange(0, values.size, width, dtype=np.int32)
        return side * (b[inverse, joint] / self.s_b), starts, index.ravel(), values.ravel()


def solve_conformance(
    prob: ConformanceProblem | ChunkedProblem,
    norm: int = 1,
    method: str = "generation",
    batch: int | None = None,
    max_rounds: int = 500,
    tol: float = 1e-7,
    time_limit_s: float | None = None,
    initial: np.ndarray | None = None,
) -> ConformanceSolution:
    """Minimum-width reachset-conformant set (seed 001 eq. (36), cost after it, Remark 5).

    Parameters
    ----------
    prob : ConformanceProblem or ChunkedProblem
        In memory, or (a long recording) by chunk: each round's violation
        check is then one pass over the chunks (`robctl.identification.stream`).
    norm : {1, 2}
        1: minimise the summed interval width (LP); 2: the summed squared
        width (the paper's cost; QP, by `_min_norm_point` on each working set).
    method : {"generation", "full"}
        ``generation``: constraint generation (start on a stride subset of
        samples, add up to ``batch`` most violated rows per round until none
        exceeds ``tol``); ``full``: every row at once (for checking).
    batch : int, optional
        Rows added per round; default ``max(200, 2·nvar)``.
    tol : float
        Violation tolerance in units of rms(τ − Yθ0).
    time_limit_s : float, optional
        HiGHS time limit per solve.
    initial : ndarray of int, optional
        Flat row ids (sample·n + joint) to start from (warm start of nested fits).

    Returns
    -------
    ConformanceSolution
        In SI units, before the containment adjustment (see `identify`).

    Raises
    ------
    SpecError
        The prior admits no conformant set (infeasible).
    """
    t0 = _time.perf_counter()
    M, n, k_all = prob.shape
    if isinstance(prob, ChunkedProblem):  # a long recording: sums and violations chunk by chunk
        rms = np.sqrt(problem_sums(prob, norm == 2)[2] / (M * n)) if k_all else np.zeros(0)
    else:
        rms = np.sqrt(np.mean(prob.Z**2, axis=(0, 1))) if k_all else np.zeros(0)
    excited = rms > EXCITED_RTOL * max(float(rms.max(initial=0.0)), 1e-300)
    if isinstance(prob, ChunkedProblem):
        scaled: _Scaled = _StreamScaled(prob, excited, norm == 2)
    else:
        scaled = _Scaled(prob, excited)
    # the QP's oracle re-solves run faster without HiGHS's own scaling (measured)
    lp = _Highs(scaled, scaled.lp_cost(), time_limit_s, rescale=norm == 1)
    H = scaled.width_metric() if norm == 2 else None
    flat = np.arange(M * n) if method == "full" else _initial_rows(scaled, initial)
    lp.add(*scaled.rows(np.r_[flat, flat], np.r_[np.ones(flat.size), -np.ones(flat.size)]))
    batch = batch or max(200, 2 * scaled.nvar)
    rounds, passes, x = 0, 0, None
    rtol = WOLFE_RTOL if method == "full" else WOLFE_RTOL_ROUNDS
    pooled = isinstance(scaled, _StreamScaled) and method != "full"
    if pooled:  # a full pass costs more than a solve: keep a pool, add more rows per round
        scaled.pool_size = POOL_BATCHES * batch
        batch *= POOL_BATCH_FACTOR
    while True:  # constraint generation (one pass for method="full")
        rounds += 1
        if H is None:
            status, x = lp.solve()
        else:
            status, x = _min_norm_point(lp, scaled, H, x, rtol)
        limited = not _check_status(status)
        if pooled and not limited and rounds < max_rounds:  # a chunked problem: the pool before a full pass
            ids, v, sign = scaled.pool_violations(x)
            bad = np.flatnonzero(v > tol)
            if bad.size:
                if bad.size > batch:
                    bad = bad[np.argpartition(-v[bad], batch)[:batch]]
                lp.add(*scaled.rows(ids[bad], sign[bad]))
                continue
        v, sign = scaled.violations(x)
        passes += 1
        count, bad = scaled.select(v, tol, batch)
        del v
        if H is not None and count == 0 and rtol > WOLFE_RTOL and not limited:
            rtol = WOLFE_RTOL  # feasible for every row: now solve this working set exactly
            continue
        if method == "full" or limited or count == 0 or rounds >= max_rounds:
            break
        lp.add(*scaled.rows(bad, sign[bad]))
    if count and method != "full" and not limited:
        status = f"{status} (round limit {max_rounds}: {count} rows still violated)"
    sol = _solution(prob, scaled, x, excited, status, norm, method, rounds, lp.n_rows, _time.perf_counter() - t0)
    sol.passes = passes
    return sol


def _min_norm_point(
    lp: _Highs, scaled: _Scaled, H: np.ndarray, x_prev: np.ndarray | None, rtol: float = WOLFE_RTOL
) -> tuple[str, np.ndarray]:
    """Minimise wᵀHw (mean squared width) over the working set: Wolfe's algorithm, HiGHS as oracle.

    P. Wolfe, "Finding the nearest point in a polytope", Math. Programming
    11 (1976) 128–149, in the metric H: keep a corral S of LP vertices and
    the H-nearest point x of its convex hull; the oracle ``min (Hx_w)ᵀw``
    over the working set (an LP, warm-started) either certifies optimality
    (gap ``x_wᵀHx_w − q_wᵀHx_w`` below ``rtol`` × objective: first-order
    optimality of the convex QP) or returns a vertex q to add; minor cycles
    move x to the affine minimiser of S, dropping vertices. The centre part
    (c, d_c) of x is the same convex combination of the vertices', hence
    feasible. Start: the LP optimum (first round) or the oracle at the
    previous round's point (the cost is unchanged and only rows were added,
    so the dual simplex restores feasibility from the previous basis).
    """
    wi = scaled.width_index
    cost = np.zeros(scaled.nvar)
    if x_prev is None:
        lp.set_cost(scaled.lp_cost())
        status, q = lp.solve()
    else:
        cost[wi] = H @ x_prev[wi]
        lp.set_cost(cost)
        status, q = lp.solve()
    if status != "Optimal":
        return status, q
    corral, lam = q[None, :], np.ones(1)
    x, best, stalled = q, np.inf, 0
    for _ in range(WOLFE_MAX_MAJOR):
        g = H @ x[wi]
        cost[wi] = g
        lp.set_cost(cost)
        status, q = lp.solve(primal=True)
        if status != "Optimal":
            return status, x
        objective = float(x[wi] @ g)
        gap = objective - float(q[wi] @ g)
        if gap <= rtol * max(objective, 1e-300):
            return "Optimal", x
        stalled = stalled + 1 if objective >= best * (1.0 - WOLFE_PROGRESS) else 0
        if stalled >= 3:  # no progress at the solver's precision
            return ("Optimal" if gap <= 1e-6 * objective else "Iteration limit reached"), x
        best = min(best, objective)
        corral, lam = np.vstack([corral, q]), np.r_[lam, 0.0]
        corral, lam = _wolfe_minor(corral, lam, H, wi)
        x = lam @ corral
    return "Iteration limit reached", x


def _wolfe_minor(corral: np.ndarray, lam: np.ndarray, H: np.ndarray, wi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wolfe's minor cycles: move the weights λ to the affine H-minimiser of the corral, dropping points."""
    while True:
        P = corral[:, wi]
        m = P.shape[0]
        system = np.zeros((m + 1, m + 1))
        system[:m, :m] = P @ H @ P.T
        system[:m, m] = system[m, :m] = 1.0
        alpha = np.linalg.lstsq(system, np.r_[np.zeros(m), 1.0], rcond=None)[0][:m]
        if np.all(alpha > 1e-14):
            return corral, alpha
        neg = alpha <= 1e-14
        theta = float(np.min(lam[neg] / (lam[neg] - alpha[neg])))
        lam = theta * alpha + (1.0 - theta) * lam
        keep = lam > 1e-14
        corral, lam = corral[keep], lam[keep] / lam[keep].sum()


def _initial_rows(scaled: _Scaled, initial: np.ndarray | None) -> np.ndarray:
    """Flat row ids of the first working set: every joint of a stride subset, plus ``initial``."""
    M, n = scaled.M, scaled.n
    stride = max(1, M // max(1, (4 * scaled.nvar) // n + 1))
    flat = (np.arange(0, M, stride)[:, None] * n + np.arange(n)).ravel()
    return flat if initial is None else np.union1d(flat, initial[initial < M * n])


def _solution(
    prob: ConformanceProblem | ChunkedProblem,
    scaled: _Scaled,
    x: np.ndarray,
    excited: np.ndarray,
    status: str,
    norm: int,
    method: str,
    rounds: int,
    rows: int,
    elapsed: float,
) -> ConformanceSolution:
    """SI solution for all k generators and the paper's objective.

    Generators the data do not excite keep their prior: centre 0 and the
    largest radius inside the prior box (0 when the prior is unbounded).
    """
    n = scaled.n
    c, r, d_c, d_r = scaled.unscale(x)
    c_all = np.zeros(excited.size)
    r_all = np.minimum(-prob.lower, prob.upper)
    r_all[~np.isfinite(r_all)] = 0.0
    c_all[excited], r_all[excited] = c, r
    sol = ConformanceSolution(
        c_all,
        r_all,
        d_c,
        d_r,
        0.0,
        status,
        norm,
        method,
        rounds,
        rows,
        2 * prob.shape[0] * n,
        elapsed,
        excited,
        identifiable=scaled.rank,
    )
    sol.objective = conformance_objective(prob, sol, norm)
    return sol


def conformance_objective(prob: ConformanceProblem | ChunkedProblem, sol: ConformanceSolution, norm: int) -> float:
    """The paper's cost of ``sol`` on ``prob``: Σ widths (norm 1) or Σ widths² (norm 2), SI."""
    if isinstance(prob, ChunkedProblem):
        total, squares, _ = _si_pass(prob, sol)
        return float(total if norm == 1 else squares)
    width = 2.0 * (np.abs(prob.Z) @ sol.r + sol.d_r)
    return float(width.sum() if norm == 1 else (width**2).sum())


def enforce_containment(prob: ConformanceProblem | ChunkedProblem, sol: ConformanceSolution) -> None:
    """Widen ``d_r`` per joint by any residual excess (solver tolerance), so every sample is inside."""
    if isinstance(prob, ChunkedProblem):
        excess = _si_pass(prob, sol)[2]
    else:
        e = prob.b - prob.Z @ sol.c + sol.d_c
        excess = np.max(np.abs(e) - (np.abs(prob.Z) @ sol.r + sol.d_r), axis=0)
    sol.adjustment = np.maximum(excess, 0.0) * (1 + 1e-9)
    sol.d_r = sol.d_r + sol.adjustment
