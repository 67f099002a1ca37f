"""Hyperstable robust inverse dynamics (unit-vector robustifying term).

Source: seeds/003_9cfbf1fee71bece6.txt (Mahmoud & Kotob 1995). With the
paper's error e = x − x_d = [e1; e2], e1 = q − q_d, e2 = q̇ − q̇_d (eq. (14)):

    T  = D0(q)[a + u0] + C0(q, q̇) q̇ + g0(q)                           (10)
    a  = q̈_d − A1 e2 − A0 e1                                           (9a)
    A  = [[0, I], [−A0, −A1]],  B = [0; I]                             (22)
    v  = Bᵀ P e,   P A + Aᵀ P = −Q                              (24), (26), (27)
    u0 = −(v/‖v‖) [c1‖e‖ + c2‖e‖² + c4] / (1 − c3)                    (31)

The OCR of (31) lost the symbols; the law above is the one (32)-(34) verify:
‖u0‖ = ρ/(1 − c3) solves ‖u0‖ = ρ + c3‖u0‖, so ‖u0‖ ≥ ‖d(e, u0)‖ under the
bound (19) and vᵀw ≥ 0 in (35). ``boundary_layer`` δ > 0 replaces v/‖v‖ by
v/δ when ‖v‖ < δ (robctl's option; δ = 0, the paper's discontinuous law,
is the default). robctl adds the nominal friction f0(q̇) to (10) (zero for
the seed's rigid-body models).

The constants c1…c4 of the residual bound (19),
‖d(e, u0)‖ ≤ c1‖e‖ + c2‖e‖² + c3‖u0‖ + c4 with
d = E(a + u0) + D⁻¹[(C0 − C) q̇ + (g0 − g) + (f0 − f) + d_ext] (17), E = D⁻¹D0 − I
(12), are computed from the told set as eq. (18)-(21) describe:

* c3 = max ‖D⁻¹D0 − I‖ (18). robctl writes D = Dc(I + X), X = Dc⁻¹ΔD, and
  takes the smaller of the sound ‖E‖ ≤ max‖Ec − X‖ / (1 − max‖X‖),
  Ec = Dc⁻¹D0 − I, and ‖E‖ ≤ max‖D0 − D‖ / min λmin(D);
* c1 = c5 + max‖E[A0 A1]‖ ≤ c5 + c3‖[A0 A1]‖ (20);
* c2, c5, c6 from ‖D⁻¹C̃ q̇‖ ≤ c5‖e‖ + c2‖e‖² + c6 (21): with the symmetric
  Christoffel form Γ̃ of C̃ and q̇ = q̇_d + e2, c2 = k_c, c5 = 2 k_c ‖q̇_d‖ + k_v,
  k_c ≥ ‖D⁻¹Γ̃(u, w)‖/(‖u‖‖w‖), k_v ≥ ‖D⁻¹ diag(viscous0 − viscous)‖;
* c4 = c6 + max_t ‖E q̈_d + D⁻¹ g̃‖ (20), evaluated as one term,
  max_t ‖D⁻¹ Y(q_d, q̇_d, q̈_d)(θ0 − θ)‖, plus the Coulomb slack
  2‖D⁻¹ |coulomb0 − coulomb|‖ and the disturbance box ‖D⁻¹(|d_c| + d_r)‖.

Every maximum over the parameter set is sound. Norms of affine functions of
the coefficients δ are convex, so their maximum is the one over the 2^k
vertices for k ≤ `VERTEX_LIMIT` generators, else bounded by the interval
hull (‖|c| + Σ|g_i|‖); λmin(D) is concave, so its minimum is at a vertex
(Weyl's bound for many generators). Products of such maxima bound the D⁻¹
terms; where that is loose (badly conditioned D, e.g. a stretched arm), the
coefficient box is split into sub-boxes and each is bounded about its own
centre (``subboxes``). Maxima over the motion are taken, as in (20), over the
desired trajectory's samples (q = q_d): the dependence of D, C, g on the
configuration error is not expanded, as in the paper. ``c3_sampled`` (constants)
is ‖E‖ at the vertices (or random vertices), a lower estimate, to show the
conservatism of the sound c3. A set with c3 ≥ 1 violates Assumption 1 (18):
the controller refuses it (`SpecError`, exit code 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

from ..errors import SpecError
from ..kernels.friction import InPlaceFriction
from ..kernels.inertia_regressors import BodyRegressor, christoffel_regressor, mass_regressor
from ..kernels.lyapunov import error_model, lyapunov_solution
from ..robots import Regressor, Robot
from ..schema import PerJoint
from ..trajectories import Reference
from ..uncertainty import UncertaintySet
from .base import (
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    positive_per_joint,
)

VERTEX_LIMIT = 10
"""Largest number of generators for which set maxima are taken over all vertices."""

SUBBOX_BUDGET = 32
"""Default largest number of sub-boxes the coefficient box is split into for the D⁻¹ bounds."""

BETA_TARGET = 0.1
"""Sub-boxes are made small enough for the Neumann factor β to approach this value."""


class HyperstableParams(ControllerParams):
    """Gains of `Hyperstable` (seed 003 eq. (9a), (27), (31))."""

    kind: Literal["hyperstable"] = "hyperstable"
    kp: PerJoint = Field(100.0, description="A0 of the error model (8), 1/s²")
    kd: PerJoint = Field(20.0, description="A1 of the error model (8), 1/s")
    Q: PerJoint = Field(1.0, description="diagonal of Q in PA + AᵀP = −Q (27): 1 or 2n values (position errors first)")
    boundary_layer: float = Field(0.0, ge=0, description="δ on ‖v‖ (0: the paper's unit vector)")
    bound_samples: int = Field(
        400, ge=1, le=20000, description="desired-trajectory samples over which c1…c4 are maximised"
    )
    subboxes: int = Field(
        SUBBOX_BUDGET, ge=1, le=4096, description="most sub-boxes of the parameter set for the sound D⁻¹ bounds"
    )


# -- the equations -------------------------------------------------------------------


def unit_vector_term(
    v: np.ndarray, e_norm: float, c: tuple[float, float, float, float], boundary_layer: float, out: np.ndarray
) -> np.ndarray:
    """u0 (n,) of eq. (31) into ``out``, from v (n,) and ‖e‖; c = (c1, c2, c3, c4)."""
    c1, c2, c3, c4 = c
    gain = (c1 * e_norm + c2 * e_norm * e_norm + c4) / (1.0 - c3)
    v_norm = float(np.sqrt(v.dot(v)))
    if v_norm > boundary_layer:
        np.multiply(v, -gain / v_norm, out=out)
    elif boundary_layer > 0:
        np.multiply(v, -gain / boundary_layer, out=out)
    else:
        out[:] = 0.0
    return out


# -- the constants (18)-(21) ------------------------------------------------------------


def max_norm_affine(c: np.ndarray, G: np.ndarray) -> float:
    """max over δ ∈ [−1, 1]^k of ‖c + G δ‖₂ for c (m,), G (m, k); sound, exact for small k."""
    k = G.shape[1]
    if k == 0:
        return float(np.linalg.norm(c))
    if k <= VERTEX_LIMIT:
        return float(np.linalg.norm(c + _signs(k) @ G.T, axis=1).max())
    return float(np.linalg.norm(np.abs(c) + np.abs(G).sum(axis=1)))


def max_norm_affine_matrix(A: np.ndarray, B: np.ndarray) -> float:
    """max over δ ∈ [−1, 1]^k of the spectral norm ‖A + Σ δ_i B_i‖ for A (n, m), B (n, m, k)."""
    k = B.shape[2]
    if k == 0:
        return float(np.linalg.norm(A, 2))
    if k <= VERTEX_LIMIT:
        stack = A + np.einsum("ijk,sk->sij", B, _signs(k))
        return float(np.linalg.norm(stack, 2, axis=(1, 2)).max())
    return float(np.linalg.norm(np.abs(A) + np.abs(B).sum(axis=2), 2))


def _signs(k: int) -> np.ndarray:
    """All 2^k sign vectors (2^k, k); one empty vector for k = 0."""
    if k == 0:
        return np.zeros((1, 0))
    return np.array(np.meshgrid(*[[-1.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T


@dataclass(frozen=True)
class HyperstableConstants:
    """c1…c4 of eq. (19) and what they were made of (all maxima over the samples)."""

    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c3_sampled: float
    samples: int
    subboxes: int  # most sub-boxes used at one configuration


class _RegressorParts:
    """Mass, Christoffel and full regressors of one robot at a configuration (robctl.kernels.inertia_regressors)."""

    def __init__(self, robot: Robot) -> None:
        self.reg = Regressor(robot)
        self.body = BodyRegressor(robot.model)
        self.n, self.nb, self.p = robot.n, robot.n_body_params, robot.n_params
        self.zero = np.zeros(self.n)

    def mass(self, q: np.ndarray) -> np.ndarray:
        """YM (n, n, p): D(q, θ)[:, j] = YM[:, j, :] θ (armature included)."""
        gravity = self.body(q, self.zero, self.zero)
        return mass_regressor(self.body, q, gravity, np.empty((self.n, self.n, self.p)))

    def christoffel(self, q: np.ndarray) -> np.ndarray:
        """YC (n, n, n, p_body): Γ(q; e_j, e_k)_i = YC[i, j, k, :] θ_body (body columns only)."""
        gravity = self.body(q, self.zero, self.zero)
        return christoffel_regressor(self.body, q, gravity, np.empty((self.n, self.n, self.n, self.nb)))

    def full(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̈) (n, p), a copy."""
        return self.reg(q, dq, ddq).copy()


def hyperstable_constants(
    robot: Robot,
    theta0: np.ndarray,
    uset: UncertaintySet,
    reference: Reference,
    A0A1_norm: float,
    max_samples: int,
    subbox_budget: int = SUBBOX_BUDGET,
    rng: np.random.Generator | None = None,
) -> HyperstableConstants:
    """c1…c4 of eq. (19) via (18)-(21), maximised over the told set and the desired motion.

    Where the Neumann series of `_InverseBound` is loose (β = max‖Dc⁻¹ΔD‖ >
    `BETA_TARGET`, typically near singular configurations), the coefficient
    box [−1, 1]^k is split into equal sub-boxes (⌈β/BETA_TARGET⌉ pieces per
    generator, at most ``subbox_budget`` boxes); every bound is computed
    soundly on each sub-box, about its centre, and the largest is kept.

    Parameters
    ----------
    robot : Robot
    theta0 : ndarray, shape (p,)
        Nominal parameters (the controller's D0, C0, g0).
    uset : UncertaintySet
        Told parameter zonotope and disturbance box.
    reference : Reference
        Desired motion; at most ``max_samples`` evenly spaced samples (plus the
        samples of largest ‖q̇_d‖ and ‖q̈_d‖) are used.
    A0A1_norm : float
        ‖[A0 A1]‖₂, 1/s² (for c1).
    max_samples : int
    subbox_budget : int

    Raises
    ------
    SpecError
        When D⁻¹ cannot be bounded over the set, or c3 ≥ 1 (Assumption 1).
    """
    rng = rng or np.random.default_rng(0)
    parts = _RegressorParts(robot)
    Z = uset.parameters
    G = Z.generators
    d_abs = np.abs(uset.disturbance.center) + uset.disturbance.radius
    vertex_signs = _signs(Z.k) if Z.k <= VERTEX_LIMIT else rng.choice([-1.0, 1.0], size=(256, Z.k))
    max_pieces = max(1, int(np.floor(subbox_budget ** (1.0 / max(Z.k, 1)) + 1e-9)))
    indices = _sample_indices(reference, max_samples)
    c2 = c3 = c4 = c5 = c3_sampled = 0.0
    most_boxes = 1
    for i in indices:
        q, dq, ddq = reference.q[i], reference.dq[i], reference.ddq[i]
        YM, YC, Yd = parts.mass(q), parts.christoffel(q), parts.full(q, dq, ddq)
        D0 = YM @ theta0
        Dv = YM @ Z.center + np.einsum("ijg,sg->sij", YM @ G, vertex_signs) if Z.k else (YM @ Z.center)[None]
        Ev = np.linalg.solve(Dv, np.broadcast_to(D0, Dv.shape)) - np.eye(robot.n)
        c3_sampled = max(c3_sampled, float(np.linalg.norm(Ev, 2, axis=(1, 2)).max()))
        whole = _SubsetBounds(robot, YM, YC, Yd, theta0, Z.center, G, q)
        pieces = min(max_pieces, int(np.ceil(whole.inv.beta / BETA_TARGET))) if Z.k else 1
        subsets = (
            [whole]
            if pieces <= 1
            else [
                _SubsetBounds(robot, YM, YC, Yd, theta0, Z.center + G @ centre, G / pieces, q)
                for centre in _subbox_centres(Z.k, pieces)
            ]
        )
        most_boxes = max(most_boxes, len(subsets))
        for sub in subsets:
            c3 = max(c3, sub.c3)
            k_c = sub.christoffel()
            c2 = max(c2, k_c)
            c5 = max(c5, 2.0 * k_c * float(np.linalg.norm(dq)) + sub.viscous())
            c4 = max(c4, sub.residual(d_abs))
    if c3 >= 1.0:
        raise SpecError(
            f"c3 = max‖D⁻¹D0 − I‖ ≤ {c3:.3g} is not below 1 (seed 003 Assumption 1, "
            f"eq. (18); at the vertices: {c3_sampled:.3g}): the nominal model is too far "
            "from the set, or the set too wide, for the hyperstable controller"
        )
    c1 = c5 + c3 * A0A1_norm
    return HyperstableConstants(c1, c2, c3, c4, c5, c3_sampled, len(indices), most_boxes)


def _subbox_centres(k: int, pieces: int) -> np.ndarray:
    """Centres (pieces^k, k) of the uniform split of [−1, 1]^k into boxes of half-width 1/pieces."""
    mids = -1.0 + (2.0 * np.arange(pieces) + 1.0) / pieces
    return np.array(np.meshgrid(*[mids] * k, indexing="ij")).reshape(k, -1).T


class _SubsetBounds:
    """The per-configuration bounds of (18)-(21) over one sub-box θ = θc + G δ, δ ∈ [−1, 1]^k."""

    def __init__(
        self,
        robot: Robot,
        YM: np.ndarray,
        YC: np.ndarray,
        Yd: np.ndarray,
        theta0: np.ndarray,
        center: np.ndarray,
        G: np.ndarray,
        q: np.ndarray,
    ) -> None:
        self.robot, self.YC, self.Yd = robot, YC, Yd
        self.t0, self.G = theta0 - center, G  # θ̃ = θ0 − θ = t0 − G δ
        DG = YM @ G
        self.inv = _InverseBound(YM @ center, DG, q)
        D0 = YM @ theta0
        self.c3 = self.inv.matrix(D0 - self.inv.Dc, -DG, identity_offset=True, D0=D0)

    def christoffel(self) -> float:
        """k_c: ‖D⁻¹Γ̃(u, w)‖ ≤ k_c ‖u‖‖w‖ (c2 of (19), part of c5 of (21))."""
        nb = self.robot.n_body_params
        return _christoffel_bound(self.inv, self.YC, self.t0[:nb], self.G[:nb])

    def viscous(self) -> float:
        """k_v ≥ ‖D⁻¹ diag(viscous0 − viscous)‖ (part of c5 of (21))."""
        visc, eye = self.robot.joint_param_slice("viscous"), np.eye(self.robot.n)
        return self.inv.matrix(np.diag(self.t0[visc]), -np.einsum("jg,jk->jkg", self.G[visc], eye))

    def residual(self, d_abs: np.ndarray) -> float:
        """c4 at this sample: ‖D⁻¹Y(q_d, q̇_d, q̈_d)θ̃‖ + Coulomb slack + disturbance (20)."""
        coul = self.robot.joint_param_slice("coulomb")
        coulomb_abs = np.abs(self.t0[coul]) + np.abs(self.G[coul]).sum(axis=1)
        return self.inv.vector(self.Yd @ self.t0, -(self.Yd @ self.G)) + self.inv.box(2.0 * coulomb_abs + d_abs)


class _InverseBound:
    """Sound bounds on ‖D⁻¹ L(δ)‖ over δ ∈ [−1, 1]^k, D = Dc + Σ δ_i D_i, L affine in δ.

    The smaller of two sound bounds: the Neumann series around the centre,
    max‖Dc⁻¹L‖ / (1 − β) with β = max‖Dc⁻¹ΔD‖ < 1, and max‖L‖ / λ_lo with
    λ_lo ≤ min λmin(D) (exact over the vertices for small k, λmin being
    concave in δ; Weyl's λmin(Dc) − max‖ΔD‖ otherwise).
    """

    def __init__(self, Dc: np.ndarray, DG: np.ndarray, q: np.ndarray) -> None:
        self.Dc, self.n = Dc, Dc.shape[0]
        try:
            self.Dc_inv = np.linalg.inv(Dc)
        except np.linalg.LinAlgError:
            raise SpecError("the inertia matrix of the set's centre is singular") from None
        self.beta = max_norm_affine_matrix(np.zeros_like(Dc), np.einsum("ij,jkg->ikg", self.Dc_inv, DG))
        k = DG.shape[2]
        if k == 0:
            self.lam = float(np.linalg.eigvalsh(Dc)[0])
        elif k <= VERTEX_LIMIT:
            vertices = Dc + np.einsum("ijg,sg->sij", DG, _signs(k))
            self.lam = float(np.linalg.eigvalsh(vertices)[:, 0].min())
        else:
            self.lam = float(np.linalg.eigvalsh(Dc)[0]) - max_norm_affine_matrix(np.zeros_like(Dc), DG)
        if self.beta >= 1.0 and self.lam <= 0.0:
            raise SpecError(
                f"the parameter set is too wide to bound D⁻¹ at q = {np.round(q, 3).tolist()} "
                f"(λmin(D) ≥ {self.lam:.3g}, ‖Dc⁻¹ΔD‖ ≤ {self.beta:.3g})"
            )

    def combine(self, centred: float, plain: float) -> float:
        """The smaller sound bound from max‖Dc⁻¹L‖ (``centred``) and max‖L‖ (``plain``)."""
        bounds = []
        if self.beta < 1.0:
            bounds.append(centred / (1.0 - self.beta))
        if self.lam > 0.0:
            bounds.append(plain / self.lam)
        return min(bounds)

    def vector(self, L0: np.ndarray, LG: np.ndarray) -> float:
        """Bound on ‖D⁻¹(L0 + LG δ)‖, L0 (n,), LG (n, k)."""
        return self.combine(max_norm_affine(self.Dc_inv @ L0, self.Dc_inv @ LG), max_norm_affine(L0, LG))

    def box(self, radius: np.ndarray) -> float:
        """Bound on ‖D⁻¹ x‖ over the box |x| ≤ radius (n,)."""
        return self.combine(float(np.linalg.norm(np.abs(self.Dc_inv) @ radius)), float(np.linalg.norm(radius)))

    def matrix(
        self, L0: np.ndarray, LG: np.ndarray, identity_offset: bool = False, D0: np.ndarray | None = None
    ) -> float:
        """Bound on ‖D⁻¹(L0 + Σ δ_i LG_i)‖, L0 (n, m), LG (n, m, k).

        With ``identity_offset`` (L0 = D0 − Dc, LG = −D_i, so the quantity is
        D⁻¹D0 − I), the Neumann bound uses the exact centred form
        ‖D⁻¹D0 − I‖ ≤ max‖(Dc⁻¹D0 − I) − Dc⁻¹ΔD‖ / (1 − β).
        """
        centred_G = np.einsum("ij,jkg->ikg", self.Dc_inv, LG)
        if identity_offset:
            centred = max_norm_affine_matrix(self.Dc_inv @ D0 - np.eye(self.n), centred_G)
        else:
            centred = max_norm_affine_matrix(self.Dc_inv @ L0, centred_G)
        return self.combine(centred, max_norm_affine_matrix(L0, LG))


def _christoffel_bound(inv: _InverseBound, YC: np.ndarray, t0: np.ndarray, G: np.ndarray) -> float:
    """k_c with ‖D⁻¹Γ̃(u, w)‖ ≤ k_c‖u‖‖w‖ for all θ̃ = t0 − Gδ (body parameters).

    For a bilinear T, ‖T(u, w)‖² = Σ_i (uᵀT_i w)² ≤ Σ_i ‖T_i‖²‖u‖²‖w‖²; each
    ‖T_i‖ is bounded through the entrywise interval hull over δ, once with
    T = Dc⁻¹Γ̃ (then divided by 1 − β) and once with T = Γ̃ (then divided by λ_lo).
    """

    def tensor_bound(A: np.ndarray) -> float:
        T0 = np.einsum("ai,ijkp,p->ajk", A, YC, t0)
        TG = np.einsum("ai,ijkp,pg->ajkg", A, YC, G)
        hull = np.abs(T0) + np.abs(TG).sum(axis=3)
        return float(np.sqrt(np.sum(np.linalg.norm(hull, 2, axis=(1, 2)) ** 2)))

    return inv.combine(tensor_bound(inv.Dc_inv), tensor_bound(np.eye(inv.n)))


def _sample_indices(reference: Reference, max_samples: int) -> np.ndarray:
    """Evenly spaced sample indices plus those of largest ‖q̇_d‖ and ‖q̈_d‖."""
    N = reference.q.shape[0]
    even = np.linspace(0, N - 1, min(N, max_samples)).round().astype(int)
    extra = [
        int(np.argmax(np.linalg.norm(reference.dq, axis=1))),
        int(np.argmax(np.linalg.norm(reference.ddq, axis=1))),
    ]
    return np.unique(np.concatenate([even, extra]))


# -- the controller ---------------------------------------------------------------------------


class Hyperstable(Controller):
    """T = D0(q)[a + u0] + C0 q̇ + g0 (+ f0), N·m (seed 003 eq. (10), (24)-(31))."""

    Params = HyperstableParams
    tags = ControllerTags(
        description="hyperstable robust inverse dynamics, unit-vector term, c1…c4 from the set (seed 003)",
        logging=LoggingTags(
            constant_units={
                "c1": "rad/s^2 per ‖e‖ (e mixes rad, rad/s)",
                "c2": "rad/s^2 per ‖e‖²",
                "c3": "",
                "c4": "rad/s^2",
                "c3_sampled": "",
                "bound_samples": "count",
                "bound_subboxes": "count",
            }
        ),
    )

    def __init__(self, params: HyperstableParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.A0, self.A1 = positive_per_joint({"kp": params.kp, "kd": params.kd}, n)
        Q = np.atleast_1d(np.asarray(params.Q, dtype=float))
        if Q.size not in (1, 2 * n) or np.any(Q <= 0):
            raise SpecError(f"Q needs one positive value or {2 * n} (2n) positive values", path="Q")
        A, B = error_model(self.A0, self.A1)
        self.P = lyapunov_solution(A, np.diag(np.broadcast_to(Q, (2 * n,))))
        self._BtP = (B.T @ self.P).copy()
        reference = ctx.reference
        if reference is None:
            raise SpecError("needs the desired trajectory in the controller context (c4, eq. (20))")
        A0A1 = float(np.linalg.norm(np.hstack([np.diag(self.A0), np.diag(self.A1)]), 2))
        self.bounds = hyperstable_constants(
            ctx.robot, ctx.nominal.theta, ctx.uncertainty, reference, A0A1, params.bound_samples, params.subboxes
        )
        b = self.bounds
        self.c = (b.c1, b.c2, b.c3, b.c4)
        nominal = ctx.nominal
        self._model, self._data = nominal.model, nominal.model.createData()
        self._friction = InPlaceFriction(nominal)
        self._e = np.zeros(2 * n)
        self._y, self._tmp = np.zeros(n), np.zeros(n)
        self.u0 = self.add_signal("u0", (n,), unit="rad/s^2")
        self.v = self.add_signal("v", (n,), unit="B^T P e (e mixes rad, rad/s)")
        self.u0_norm = self.add_signal("u0_norm", unit="rad/s^2")

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        n, e = self.n, self._e
        np.subtract(meas.q, ref.q, out=e[:n])  # e1 = q − q_d (eq. (7), (14))
        np.subtract(meas.dq, ref.dq, out=e[n:])  # e2 = q̇ − q̇_d
        np.dot(self._BtP, e, out=self.v)  # v = BᵀP e (24), (26)
        unit_vector_term(self.v, float(np.sqrt(e.dot(e))), self.c, self.params.boundary_layer, self.u0)
        y = self._y
        np.multiply(self.A1, e[n:], out=y)
        y += np.multiply(self.A0, e[:n], out=self._tmp)
        np.subtract(ref.ddq, y, out=y)  # a = q̈_d − A1 e2 − A0 e1 (9a)
        y += self.u0
        self.command[:] = pin.rnea(self._model, self._data, meas.q, meas.dq, y)  # (10)
        if self._friction.active:
            self.command += self._friction(meas.dq)
        self.u0_norm[...] = np.sqrt(self.u0.dot(self.u0))

    def constants(self) -> dict[str, object]:
        """c1…c4 of eq. (19), the vertex estimate of c3, the number of motion samples."""
        b = self.bounds
        return {
            "c1": b.c1,
            "c2": b.c2,
            "c3": b.c3,
            "c4": b.c4,
            "c3_sampled": b.c3_sampled,
            "bound_samples": b.samples,
            "bound_subboxes": b.subboxes,
        }
