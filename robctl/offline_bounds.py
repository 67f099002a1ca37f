"""Offline constants of the benchmark controllers, by sampling the set over a state box.

The classical robust controller (seed 001_061f90cfaac33ab3.txt §IV-A-1) and
the r-α tracker (seed 001 §IV-A-2; seed 002_116e717fbd0db67c.txt §3) need
constants that bound state-dependent model terms over the reachable state
space and the whole parameter set. Seed 001 obtained them "using a sampling
procedure with 10^5 samples within the identified sets of inertial
parameters" (§IV-B, §IV-C); robctl does the same, vectorised:

* ``samples`` (state, parameter) pairs are drawn from a seeded generator:
  `STATES_PER_CHUNK` states at a time, each state ``(q, q̇)`` uniform in the
  `StateBox` and paired with `PARAMS_PER_STATE` parameter vectors of the told
  zonotope ``θ = c + G δ``, ``δ`` uniform in ``[-1, 1]^k`` and pushed to the
  vertex ``sign(δ)`` for every second vector (``all_vertices``: for all):
  λ_max(M), −λ_min(M), ‖g + f − d‖, ‖n0 − n‖ and the β2 expression are
  convex in θ, so at a fixed state their maximum over the set sits on a
  vertex; only α_cr (classical, model M0) is not convex, hence the interior
  samples. Disturbances are drawn at random vertices of the disturbance box
  for the same reason. β2 uses the first `CHRISTOFFEL_PARAMS_PER_STATE`
  vectors of each state only (its eigenproblems dominate the cost).
* Everything the constants need is linear in θ, so per state robctl
  evaluates the joint-torque regressor a few times (Pinocchio) and the
  θ-dependence is one batched matrix product: M(q, θ) e_j = [Y(q, 0, e_j) −
  Y(q, 0, 0)] θ, g(q) + f(q̇) = [Y(q, 0, 0) + Y_f(q̇)] θ, n(q, q̇) = C q̇ + g + f
  = Y(q, q̇, 0) θ, and the Christoffel tensor by polarisation of h(v) = C(q, v) v
  (docs/architecture.md; C(q, v) w is symmetric in v and w for the Christoffel form).

A sampled supremum under-approximates the true one: these constants are
what the papers used, not a guarantee (robctl's exact, sound bounds are in
robctl.bounds).

The state box (`StateBoxSpec`, a controller's ``state_box:`` key) is taken
from the reference trajectory's per-joint range plus a margin unless given
explicitly; ``q: full`` samples every joint over [-π, π] (global bounds, as
seed 002 §6 computes them).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from .errors import SpecError
from .kernels.inertia_regressors import BodyRegressor, christoffel_regressor, mass_regressor
from .robots import Robot
from .schema import SpecModel
from .uncertainty import UncertaintySet

Interval = tuple[float, float]

PARAMS_PER_STATE = 40
"""Parameter vectors paired with each sampled state (the θ-dependence is cheap, states are not)."""

CHRISTOFFEL_PARAMS_PER_STATE = 8
"""Of those, how many also get the Christoffel tensor (β2 needs n symmetric eigenproblems each)."""

STATES_PER_CHUNK = 250
"""States whose regressor tensors are held in memory at once."""


# -- the state box --------------------------------------------------------------


class StateBoxSpec(SpecModel):
    """Where the offline constants are sampled: joint positions, velocities, Q_M.

    ``reference`` takes the per-joint range of the experiment's desired
    trajectory, widened by the margin on each side; ``full`` (positions
    only) is [-π, π] for every joint; a list gives one [lo, hi] per joint.
    ``ddq_norm`` is Q_M of seed 001 §IV-A-1, ``max_t ‖q̈_d(t)‖`` of the
    reference unless given, rad/s².
    """

    q: Literal["reference", "full"] | list[Interval] = Field("reference", description="joint positions, rad")
    q_margin: float = Field(0.2, ge=0, description="added to both ends of the reference's q range, rad")
    dq: Literal["reference"] | list[Interval] = Field("reference", description="joint velocities, rad/s")
    dq_margin: float = Field(0.5, ge=0, description="added to both ends of the reference's q̇ range, rad/s")
    ddq_norm: Literal["reference"] | float = Field("reference", description="Q_M ≥ ‖q̈_d‖, rad/s²")


@dataclass(frozen=True)
class StateBox:
    """Per-joint position and velocity intervals (n,) rad, rad/s, and Q_M rad/s²."""

    q_lo: np.ndarray
    q_hi: np.ndarray
    dq_lo: np.ndarray
    dq_hi: np.ndarray
    ddq_norm_max: float

    CONSTANT_UNITS = {"box_q_lo": "rad", "box_q_hi": "rad", "box_dq_lo": "rad/s", "box_dq_hi": "rad/s"}
    """Units of `as_constants`' keys (for a controller's ``tags.logging.constant_units``)."""

    def contains(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray | None = None) -> np.ndarray:
        """Which samples lie in the box: q, dq (N, n) rad, rad/s; with ddq (N, n) rad/s² also ‖q̈‖ ≤ Q_M.

        Returns a bool array (N,); a relative slack of 1e-12 absorbs rounding.
        """

        def within(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
            slack = 1e-12 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
            return np.all((x >= lo - slack) & (x <= hi + slack), axis=1)

        inside = within(q, self.q_lo, self.q_hi) & within(dq, self.dq_lo, self.dq_hi)
        if ddq is not None:
            inside &= np.linalg.norm(ddq, axis=1) <= self.ddq_norm_max * (1 + 1e-12) + 1e-12
        return inside

    def as_constants(self) -> dict[str, list[float] | float]:
        """The box as loggable constants (lists of floats)."""
        return {
            "box_q_lo": self.q_lo.tolist(),
            "box_q_hi": self.q_hi.tolist(),
            "box_dq_lo": self.dq_lo.tolist(),
            "box_dq_hi": self.dq_hi.tolist(),
        }


def build_state_box(spec: StateBoxSpec, n: int, reference: object | None, path: str = "state_box") -> StateBox:
    """The `StateBox` a spec describes for an n-joint robot.

    Parameters
    ----------
    spec : StateBoxSpec
    n : int
        Number of joints.
    reference : Reference or None
        The desired trajectory on the time grid (``q, dq, ddq`` each (N, n));
        needed by every ``reference`` entry.
    path : str
        Key path for error messages.

    Raises
    ------
    SpecError
        A ``reference`` entry without a reference, a wrong number of
        intervals, or an interval with lo > hi.
    """

    def need_reference(key: str) -> object:
        if reference is None:
            raise SpecError(
                "'reference' needs the experiment's reference trajectory; give explicit per-joint intervals",
                path=f"{path}.{key}",
            )
        return reference

    if spec.q == "full":
        q_lo, q_hi = np.full(n, -np.pi), np.full(n, np.pi)
    elif spec.q == "reference":
        q_ref = need_reference("q").q
        q_lo, q_hi = q_ref.min(axis=0) - spec.q_margin, q_ref.max(axis=0) + spec.q_margin
    else:
        q_lo, q_hi = _intervals(spec.q, n, f"{path}.q")
    if spec.dq == "reference":
        dq_ref = need_reference("dq").dq
        dq_lo, dq_hi = dq_ref.min(axis=0) - spec.dq_margin, dq_ref.max(axis=0) + spec.dq_margin
    else:
        dq_lo, dq_hi = _intervals(spec.dq, n, f"{path}.dq")
    if spec.ddq_norm == "reference":
        ddq_max = float(np.linalg.norm(need_reference("ddq_norm").ddq, axis=1).max())
    elif spec.ddq_norm < 0:
        raise SpecError("must be non-negative", path=f"{path}.ddq_norm")
    else:
        ddq_max = float(spec.ddq_norm)
    return StateBox(q_lo, q_hi, dq_lo, dq_hi, ddq_max)


def _intervals(value: list[Interval], n: int, path: str) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n, 2):
        raise SpecError(f"expected {n} intervals [lo, hi] (one per joint), got {len(value)}", path=path)
    if np.any(arr[:, 0] > arr[:, 1]):
        raise SpecError("an interval has its lower bound above its upper bound", path=path)
    return arr[:, 0].copy(), arr[:, 1].copy()


# -- sampling -----------------------------------------------------------------


@dataclass
class SampleChunk:
    """Sampled states and parameters with the model terms evaluated on them.

    ``c`` states, ``K`` parameter vectors each; joint count ``n``.

    Attributes
    ----------
    q, dq : ndarray, shape (c, n)
        Joint positions (rad) and velocities (rad/s).
    theta : ndarray, shape (c, K, p)
        Parameter vectors of the set.
    d : ndarray, shape (c, K, n)
        Disturbances (vertices of the disturbance box), N·m.
    M : ndarray, shape (c, K, n, n)
        Joint-space inertia M(q, θ), kg·m² (armature included).
    gf : ndarray, shape (c, K, n)
        g(q, θ) + f(q̇, θ), gravity plus friction, N·m.
    nle : ndarray, shape (c, K, n)
        n(q, q̇, θ) = C(q, q̇) q̇ + g + f, N·m.
    M0 : ndarray, shape (c, n, n)
        Nominal inertia M(q, θ0).
    nle0 : ndarray, shape (c, n)
        Nominal n(q, q̇, θ0).
    christoffel : ndarray, shape (c, Kc, n, n, n), or None
        Γ[i, j, k] with (C(q, v) w)_i = Σ_jk Γ[i, j, k] w_j v_k, symmetric in
        (j, k) (the Christoffel form), for ``theta[:, :Kc]``; only when requested.
    """

    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    d: np.ndarray
    M: np.ndarray
    gf: np.ndarray
    nle: np.ndarray
    M0: np.ndarray
    nle0: np.ndarray
    christoffel: np.ndarray | None


def sample_chunks(
    robot: Robot,
    uset: UncertaintySet,
    box: StateBox,
    theta0: np.ndarray,
    samples: int,
    seed: int,
    christoffel: bool = False,
    all_vertices: bool = False,
) -> Iterator[SampleChunk]:
    """Draw ``samples`` (state, parameter) pairs and evaluate the model terms, chunk by chunk.

    Deterministic for fixed (``samples``, ``seed``): one generator, drawn in
    chunk order.

    Parameters
    ----------
    robot : Robot
    uset : UncertaintySet
        The told set (parameters zonotope and disturbance box).
    box : StateBox
    theta0 : ndarray, shape (p,)
        Nominal parameters (for ``M0``, ``nle0``).
    samples : int
        Total number of (state, parameter) pairs, ≥ 1.
    seed : int
        Seed of the generator.
    christoffel : bool
        Also evaluate the Christoffel tensor for the first
        `CHRISTOFFEL_PARAMS_PER_STATE` parameter vectors of each state (β2).
    all_vertices : bool
        Draw every parameter vector at a vertex of the set (else every second).
    """
    rng = np.random.default_rng(seed)
    per_state = min(PARAMS_PER_STATE, samples)
    n_states = -(-samples // per_state)
    tensors = _RegressorTensors(robot)
    Z, dist = uset.parameters, uset.disturbance
    for start in range(0, n_states, STATES_PER_CHUNK):
        c = min(STATES_PER_CHUNK, n_states - start)
        q = rng.uniform(box.q_lo, box.q_hi, size=(c, robot.n))
        dq = rng.uniform(box.dq_lo, box.dq_hi, size=(c, robot.n))
        delta = rng.uniform(-1.0, 1.0, size=(c, per_state, Z.k))
        step = 1 if all_vertices else 2
        delta[:, ::step] = np.where(delta[:, ::step] >= 0, 1.0, -1.0)
        theta = Z.center + delta @ Z.generators.T
        signs = np.where(rng.random((c, per_state, robot.n)) < 0.5, -1.0, 1.0)
        d = dist.center + dist.radius * signs
        yield _evaluate(tensors, q, dq, theta, d, np.asarray(theta0, dtype=float), christoffel)


def _evaluate(
    tensors: _RegressorTensors,
    q: np.ndarray,
    dq: np.ndarray,
    theta: np.ndarray,
    d: np.ndarray,
    theta0: np.ndarray,
    christoffel: bool,
) -> SampleChunk:
    c, n = q.shape
    YM = np.zeros((c, n, n, tensors.p))
    Ygf = np.zeros((c, n, tensors.p))
    Yn = np.zeros((c, n, tensors.p))
    YC = np.zeros((c, n, n, n, tensors.p)) if christoffel else None
    for s in range(c):
        tensors.fill(q[s], dq[s], YM[s], Ygf[s], Yn[s], None if YC is None else YC[s])
    theta_t = np.swapaxes(theta, 1, 2)  # (c, p, K)
    M = np.moveaxis((YM.reshape(c, n * n, -1) @ theta_t).reshape(c, n, n, -1), -1, 1)
    gf = np.swapaxes(Ygf @ theta_t, 1, 2)
    nle = np.swapaxes(Yn @ theta_t, 1, 2)
    gamma = None
    if YC is not None:
        theta_c = theta_t[:, :, :CHRISTOFFEL_PARAMS_PER_STATE]
        gamma = np.moveaxis((YC.reshape(c, n**3, -1) @ theta_c).reshape(c, n, n, n, -1), -1, 1)
    return SampleChunk(q, dq, theta, d, M, gf, nle, YM @ theta0, Yn @ theta0, gamma)


class _RegressorTensors:
    """Per-state regressor tensors whose products with θ give M, g + f, n and Γ.

    `fill` writes YM, the body and friction columns of Ygf and Yn, and the
    body columns of YC (robctl.kernels.inertia_regressors); the other
    columns of Ygf, Yn and YC must be zero on entry, as `_evaluate`
    allocates them.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        n = robot.n
        self.n, self.nb, self.p = n, robot.n_body_params, robot.n_params
        self.body = BodyRegressor(robot.model)
        self._diag = np.arange(n)
        self._viscous = self.nb + n
        self._coulomb = self.nb + 2 * n

    def fill(
        self, q: np.ndarray, dq: np.ndarray, YM: np.ndarray, Ygf: np.ndarray, Yn: np.ndarray, YC: np.ndarray | None
    ) -> None:
        """Fill YM (n, n, p), Ygf (n, p), Yn (n, p) and, if given, YC (n, n, n, p) at (q, q̇)."""
        nb, idx, body = self.nb, self._diag, self.body
        g = body(q, body.zero, body.zero)
        mass_regressor(body, q, g, YM)
        Ygf[:, :nb] = g
        Ygf[idx, self._viscous + idx] = dq
        Ygf[idx, self._coulomb + idx] = np.tanh(dq / self.robot.coulomb_velocity_scale)
        Yn[...] = Ygf
        Yn[:, :nb] = body(q, dq, body.zero)
        if YC is not None:
            christoffel_regressor(body, q, g, YC)


# -- the constants ----------------------------------------------------------------


@dataclass(frozen=True)
class ClassicalRobustConstants:
    """Constants of seed 001 §IV-A-1 (assumptions on M, n and q̈_d).

    Attributes
    ----------
    B_m, B_M : float
        min and max of the eigenvalues of M(q, θ)^-1 over the samples, 1/(kg·m²):
        B_m ≤ ‖M^-1‖ ≤ B_M.
    alpha : float
        max ‖I − M(q, θ)^-1 M0(q)‖ (spectral norm) with the chosen M0.
    eta : float
        max ‖n0(q, q̇) − n(q, q̇, θ)‖, N·m.
    Q_M : float
        max ‖q̈_d‖ of the reference (or the box's value), rad/s².
    beta_d : float
        max ‖d‖ over the disturbance box (exact: its farthest vertex), N·m.
    scalar_inertia : float or None
        2/(B_M + B_m), kg·m², the scalar M0 of footnote 5 when chosen.
    """

    B_m: float
    B_M: float
    alpha: float
    eta: float
    Q_M: float
    beta_d: float
    scalar_inertia: float | None


def classical_robust_constants(
    robot: Robot, uset: UncertaintySet, box: StateBox, theta0: np.ndarray, samples: int, seed: int, scalar: bool
) -> ClassicalRobustConstants:
    """B_m, B_M, α_cr, η_cr, Q_M, β_d of seed 001 §IV-A-1 by sampling.

    With ``scalar`` the nominal inertia is M0 = 2/(B_M + B_m) I (seed 001
    footnote 5, Spong & Vidyasagar [9]); α_cr is then
    max_i |1 − M0 μ_i| over the sampled eigenvalues μ_i of M^-1. Otherwise
    M0 = M(q, θ0), the nominal model's inertia at the same q.
    """
    lam_min, lam_max, alpha_model, eta = [], [], 0.0, 0.0
    for chunk in sample_chunks(robot, uset, box, theta0, samples, seed):
        eig = np.linalg.eigvalsh(chunk.M)
        lam_min.append(eig[..., 0].ravel())
        lam_max.append(eig[..., -1].ravel())
        eta = max(eta, float(np.linalg.norm(chunk.nle0[:, None, :] - chunk.nle, axis=-1).max()))
        if not scalar:
            X = np.linalg.solve(chunk.M, np.broadcast_to(chunk.M0[:, None], chunk.M.shape))
            residual = np.eye(robot.n) - X
            alpha_model = max(alpha_model, float(np.linalg.norm(residual, ord=2, axis=(-2, -1)).max()))
    lmin, lmax = np.concatenate(lam_min), np.concatenate(lam_max)
    B_m, B_M = float(1.0 / lmax.max()), float(1.0 / lmin.min())
    scalar_inertia = None
    alpha = alpha_model
    if scalar:
        scalar_inertia = 2.0 / (B_M + B_m)
        alpha = float(max(np.abs(1.0 - scalar_inertia / lmin).max(), np.abs(1.0 - scalar_inertia / lmax).max()))
    beta_d = float(np.linalg.norm(np.abs(uset.disturbance.center) + uset.disturbance.radius))
    return ClassicalRobustConstants(B_m, B_M, alpha, eta, box.ddq_norm_max, beta_d, scalar_inertia)


@dataclass(frozen=True)
class RAlphaBounds:
    """β0…β3 of seed 002 §3 (Assumption) / seed 001 §IV-A-2.

    λ_min(M) ≥ β0, λ_max(M) ≤ β1 (kg·m²), ‖C(q, q̇)‖ ≤ β2 ‖q̇‖ (kg·m²),
    ‖g(q) + f(q̇) − d‖ ≤ β3 (N·m), sampled maxima / minima.
    """

    beta0: float
    beta1: float
    beta2: float
    beta3: float


def r_alpha_bounds(
    robot: Robot, uset: UncertaintySet, box: StateBox, samples: int, seed: int, joint_map: np.ndarray | None = None
) -> RAlphaBounds:
    """β0…β3 of the r-α tracker by sampling (seed 002 §3 Assumption, §4; seed 001 §IV-A-2).

    β2 follows seed 002 §4: with (C(q, q̇) ν)_i = q̇ᵀ L_i(q, θ) ν,
    ‖C(q, q̇) ν‖ ≤ sqrt(Σ_i ‖L_i‖²) ‖q̇‖ ‖ν‖, so β2 = max sqrt(Σ_i ‖L_i‖²)
    over the samples; L_i[k, j] = Γ[i, j, k] is symmetric, its spectral norm
    its largest |eigenvalue|. C is the Christoffel form (Ṁ − 2C skew).
    β3 bounds ‖g(q) + f(q̇) − d‖: seed 001 writes ‖g − d‖, seed 002's G(q, q̇)
    holds "all generalised forces" (friction too), so robctl includes the
    friction f(q̇) over the velocity box.

    Parameters
    ----------
    joint_map : ndarray, shape (n, n), optional
        T with q_robctl = T q_other: the bounds are computed in the other
        joint coordinates (M' = Tᵀ M T, g' = Tᵀ g, Γ' = Tᵀ Γ(T·, T·)), to
        compare with a paper that uses another convention (seed 002 measures
        q2 absolutely). Default: robctl's coordinates.
    """
    T = None if joint_map is None else np.asarray(joint_map, dtype=float)
    theta0 = uset.parameters.center
    beta0, beta1, beta2, beta3 = np.inf, 0.0, 0.0, 0.0
    for chunk in sample_chunks(robot, uset, box, theta0, samples, seed, christoffel=True, all_vertices=True):
        M, gfd, gamma = chunk.M, chunk.gf - chunk.d, chunk.christoffel
        if T is not None:
            M = T.T @ M @ T
            gfd = gfd @ T
            gamma = _transform_christoffel(gamma, T)
        eig = np.linalg.eigvalsh(M)
        beta0 = min(beta0, float(eig[..., 0].min()))
        beta1 = max(beta1, float(eig[..., -1].max()))
        L_norm = np.abs(np.linalg.eigvalsh(gamma)).max(axis=-1)  # (c, K, n): ‖L_i‖
        beta2 = max(beta2, float(np.sqrt((L_norm**2).sum(axis=-1)).max()))
        beta3 = max(beta3, float(np.linalg.norm(gfd, axis=-1).max()))
    return RAlphaBounds(beta0, beta1, beta2, beta3)


def _transform_christoffel(gamma: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Γ'[i, j, k] = Σ T[a, i] Γ[a, b, c] T[b, j] T[c, k] over the leading (c, K) axes."""
    return np.einsum("ai,...abc,bj,ck->...ijk", T, gamma, T, T, optimize=True)
