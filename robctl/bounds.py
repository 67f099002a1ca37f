"""Worst-case perturbation bounds: exact zonotope hull, interval RNEA, sampling.

Every perturbation the interval-arithmetic controllers of seed
001_061f90cfaac33ab3.txt bound is the passivity-form inverse dynamics of the
true parameters minus that of the nominal ones, minus the disturbance
(eq. (7), (23), (34), (35))::

    w = M~(q) a_a + C~(q, v) v_a + f~(v) + g~(q) - d
      = Y(q, v, v_a, a_a) (theta - theta_0) - d,

with ``Y(q, v, v, y)`` the ordinary joint-torque regressor (IA-ID, eq. (7))
and ``Y(q, v, q̇_a, q̈_a)`` its passivity form (IA-PB, eq. (23)). Over the
uncertainty set ``theta = theta_c + G delta``, ``delta ∈ [-1, 1]^k``,
``d ∈ d_c ± d_r`` (robctl/uncertainty.py) robctl offers three interval
enclosures ``[Phi] = [lower, upper]`` (n,) N·m, one function family used by
every bounding controller (docs/architecture.md, "The one idea"):

``exact``
    The interval hull of the image of the zonotope: centre
    ``Y (theta_c - theta_0) - d_c``, radius ``|Y G| 1 + d_r``. Sound and
    tight: each bound is attained by a vertex of the set.
``interval_rnea``
    The paper's own method (§III-D, its ref. [53], IANEA): the recursive
    Newton-Euler algorithm evaluated in interval arithmetic over the box hull
    of the parameter set. Sound, wider than ``exact`` (box hull plus the
    wrapping of rotated interval forces in the backward pass).
``sampling``
    Min/max of ``Y (theta_s - theta_0)`` over N parameter vectors drawn once,
    uniformly in delta (the disturbance box added exactly). What the paper's
    benchmarks did offline with 10^5 samples; an inner approximation, NOT a
    guarantee.

``inflate: β`` scales the generators and the disturbance radius about the
centre before bounding (seed 001, §IV-D).

The passivity regressor uses the polarisation identity of the Christoffel
form (docs/architecture.md): with ``h(x) = C(q, x) x``, ``C(q, v) w = (h(v+w) - h(v-w))/4``,
so ``M a + C(q, v) w + g = (rnea(q, v+w, 2a) - rnea(q, v-w, -2a))/4 + g(q)``.
The regressor carries g in the same two calls, on two copies of the model
with gravity ``2g`` and ``-2g`` (RNEA is linear in the acceleration and the
gravity together): ``(Y(q, v+w, 2a; 2g) - Y(q, v-w, -2a; -2g))/4``, two calls
to Pinocchio's ``computeJointTorqueRegressor``. This equals
Pinocchio's ``computeCoriolisMatrix`` (which ``Dynamics.passivity_inverse_dynamics``
uses) because that matrix is the Christoffel one: ``C(q, v) w = C(q, w) v``
(checked in tests/test_bounds.py on planar2, puma560 and ur5).

The exact hull shares its regressor with the nominal law: the IA controllers
apply ``Y θ0`` (`PerturbationBound.nominal`) from the Y the bound was built from.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection
from typing import Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

from .kernels.compiled import compile_kernel
from .kernels.inertia_regressors import BodyRegressor, mass_regressor
from .kernels.passivity_regressor import FILL_SIGNATURE, POLARISED_INPUTS_SIGNATURE, fill_regressor, polarised_inputs
from .kernels.zonotope_hull import HULL_SIGNATURE, hull_parameters, zonotope_hull
from .robots import JOINT_PARAM_NAMES, N_BODY_PARAMS, RegressorWorkspace, Robot
from .schema import Seed, SpecModel
from .uncertainty import UncertaintySet

BoundMethod = Literal["exact", "interval_rnea", "sampling"]

_joint_torque_regressor = pin.computeJointTorqueRegressor  # one lookup, not two, per call on the hot path


def _torque_regressor_for(n: int) -> Callable[..., np.ndarray]:
    """Pinocchio's joint-torque regressor, always (n, 10·bodies): eigenpy returns a one-joint robot's as (p,)."""
    if n > 1:
        return _joint_torque_regressor
    return lambda *args: _joint_torque_regressor(*args).reshape(1, -1)


class BoundSettings(SpecModel):
    """Bound options shared by every bounding controller (a mixin of its ``Params``)."""

    bounds: BoundMethod = Field("exact", description="exact | interval_rnea | sampling (not a guarantee)")
    inflate: float = Field(1.0, ge=1.0, description="β: enlarge the told set about its centre (§IV-D)")
    bound_samples: int = Field(1000, ge=1, le=1_000_000, description="parameter samples of `sampling`")
    bound_seed: Seed = Field(0, description="seed of the `sampling` parameter draw")


# -- regressors -------------------------------------------------------------------


class PassivityRegressor(RegressorWorkspace):
    """Passivity-form regressor ``Y(q, v, v_a, a_a)`` (n, p), armature and friction included.

    ``Y @ theta == Dynamics(robot, theta).passivity_inverse_dynamics(q, v, v_a, a_a)``
    ``= M(q) a_a + C(q, v) v_a + g(q) + f(v)`` (seed 001 eq. (23)), built from
    two Pinocchio regressor calls by polarisation, gravity carried in both
    (module docstring). The returned array is a buffer overwritten by the next call.

    Parameters
    ----------
    robot : Robot
    joint_columns : collection of str
        The joint-parameter kinds (``armature``, ``viscous``, ``coulomb``)
        whose columns are filled; the others stay zero. A user that only
        multiplies Y by parameter vectors that are zero there (the bound of a
        set without Coulomb friction) skips their per-call work.

    Attributes
    ----------
    gravity_models : tuple of (pinocchio.Model, pinocchio.Data)
        The two armature-free model copies with gravity ``2g`` and ``-2g``
        that the polarised calls use, each with its own Data.
    """

    def __init__(self, robot: Robot, joint_columns: Collection[str] = JOINT_PARAM_NAMES) -> None:
        super().__init__(robot)
        self._fill = np.array([kind in joint_columns for kind in JOINT_PARAM_NAMES])
        self._inputs = np.zeros((4, robot.n))  # v + v_a, v - v_a, 2 a_a, -2 a_a
        self._input_rows = tuple(self._inputs)  # views made once (unpacking the array per call makes four)
        self._no_regressor = np.zeros((robot.n, robot.n_body_params))
        self._first = np.zeros((robot.n, robot.n_body_params))  # the first polarised regressor
        self._coulomb_scale = float(robot.coulomb_velocity_scale)
        self.gravity_models = tuple(_with_gravity(self.model, scale) for scale in (2.0, -2.0))
        self._pinocchio = _torque_regressor_for(robot.n)
        self._polarise = compile_kernel(polarised_inputs, POLARISED_INPUTS_SIGNATURE)
        self._fill_regressor = compile_kernel(fill_regressor, FILL_SIGNATURE)

    def __call__(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray) -> np.ndarray:
        """Y (n, p) at q (rad), v (rad/s), v_a (rad/s), a_a (rad/s²), each (n,)."""
        (m_plus, d_plus), (m_minus, d_minus) = self.gravity_models
        inputs, pinocchio = self._inputs, self._pinocchio
        self._polarise(v, v_a, a_a, inputs)
        plus, minus, a2, a2neg = self._input_rows
        first = self._first
        first[:] = pinocchio(m_plus, d_plus, q, plus, a2)  # one of Pinocchio's returned copies alive at a time
        self._fill_regressor(
            first, pinocchio(m_minus, d_minus, q, minus, a2neg), 0.25, v, a_a, self._coulomb_scale, self._fill, self.Y
        )
        return self.Y

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y (n, p) of ``M(q) a + C(q, v) v + g(q) + f(v)`` (``v_a = v``): one Pinocchio call."""
        self._fill_regressor(
            self._pinocchio(self.model, self.data, q, v, a),
            self._no_regressor,
            1.0,
            v,
            a,
            self._coulomb_scale,
            self._fill,
            self.Y,
        )
        return self.Y


def _with_gravity(model: pin.Model, scale: float) -> tuple[pin.Model, pin.Data]:
    """A copy of ``model`` with its gravity scaled by ``scale``, and the copy's own Data."""
    copy = model.copy()
    copy.gravity.linear = scale * model.gravity.linear
    return copy, copy.createData()


def passivity_torque(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    v_a: np.ndarray,
    a_a: np.ndarray,
    out: np.ndarray,
    work: np.ndarray,
) -> np.ndarray:
    """``M(q) a_a + C(q, v) v_a + g(q)`` (n,) N·m without friction, by polarisation.

    ``(rnea(q, v+v_a, 2a_a) - rnea(q, v-v_a, -2a_a)) / 4 + g(q)`` (module
    docstring); armature of ``model`` included. ``work`` is an (n, 4) scratch
    buffer.
    """
    plus, minus, a2, a2neg = work.T
    np.add(v, v_a, out=plus)
    np.subtract(v, v_a, out=minus)
    np.multiply(a_a, 2.0, out=a2)
    np.negative(a2, out=a2neg)
    np.subtract(pin.rnea(model, data, q, plus, a2), pin.rnea(model, data, q, minus, a2neg), out=out)
    out *= 0.25
    out += pin.computeGeneralizedGravity(model, data, q)
    return out


# -- the exact hull -----------------------------------------------------------------

# -- interval RNEA (the paper's IANEA) ------------------------------------------------


def _skew(x: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def _motion_cross(V: np.ndarray) -> np.ndarray:
    """crm(V) (6, 6): ``V × M`` for motions in Pinocchio's (linear, angular) order."""
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = _skew(V[3:])
    out[:3, 3:] = _skew(V[:3])
    return out


def _spatial_inertia(pi: np.ndarray) -> np.ndarray:
    """Spatial inertia (6, 6) at the body frame, linear in the 10 dynamic parameters."""
    out = np.zeros((6, 6))
    out[:3, :3] = pi[0] * np.eye(3)
    out[:3, 3:] = -_skew(pi[1:4])
    out[3:, :3] = _skew(pi[1:4])
    Ixx, Ixy, Iyy, Ixz, Iyz, Izz = pi[4:]
    out[3:, 3:] = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]
    return out


# T[(r, c), l] = I(e_c)[r, l]: (I(pi) X)_r = sum_c K(X)[r, c] pi_c with K(X) = T X.
_INERTIA_OP = np.stack([_spatial_inertia(e) for e in np.eye(N_BODY_PARAMS)], axis=1).reshape(6 * N_BODY_PARAMS, 6)
# U[(r, s), l] = crf(e_l)[r, s] with crf(V) = -crm(V)ᵀ the force cross product V ×*.
_FORCE_CROSS_OP = np.stack([-_motion_cross(e).T for e in np.eye(6)], axis=2).reshape(36, 6)


class IntervalRNEA:
    """Interval recursive Newton-Euler (IANEA) of seed 001 §III-D and its ref. [53].

    Evaluates ``M(q) a_a + C(q, v) v_a + g(q) + f(v)`` - ``(same at theta_0)``
    over the box ``theta - theta_0 ∈ [dtheta_c - r, dtheta_c + r]`` in interval
    arithmetic. The kinematics (body velocities V of v, W of v_a, the
    polarised acceleration A) are exact point values; each body force is
    linear in its 10 parameters, ``f_i = K_i(V_i, W_i, A_i) pi_i`` with
    ``K = I(·)A + ½(V ×* I(·)W + W ×* I(·)V)`` (the polarised Newton-Euler
    equation, so that C is the Christoffel matrix), giving the interval
    ``K_i c_i ± |K_i| r_i``. The backward pass ``f_parent += X_iᵀ f_i`` then
    rotates interval vectors (radius ``|X_i|ᵀ r``): the wrapping effect that
    makes IANEA wider than the exact hull. Joint torques are ``S_iᵀ f_i``;
    armature and friction terms are added exactly.

    Choices (the paper does not print [53]'s algorithm): intervals live on
    Pinocchio's dynamic parameters (m, m·c, inertia about the joint frame),
    not on mass, centre of mass and inertia about it as in [53]; the box is
    the interval hull of the zonotope. Each joint is 1-DoF (robots.py), the
    tree is given by ``model.parents``. The two recursions are Python loops
    over bodies (inherently sequential, n small matrix products each); the
    body forces, their intervals and the joint terms are vectorised over
    bodies. Joint placements come from Pinocchio's ``forwardKinematics``.

    Parameters
    ----------
    robot : Robot
    dtheta_center, dtheta_radius : ndarray, shape (p,)
        Box of ``theta - theta_0``.
    """

    def __init__(self, robot: Robot, dtheta_center: np.ndarray, dtheta_radius: np.ndarray) -> None:
        self.robot = robot
        self.model = robot.model.copy()
        self.data = self.model.createData()
        model, nb, n = self.model, len(robot.bodies), robot.n
        self.joint_ids = [b.joint_id for b in robot.bodies]
        index_of = {jid: i for i, jid in enumerate(self.joint_ids)}
        self.parent = [index_of.get(model.parents[jid], -1) for jid in self.joint_ids]
        self.dof = np.array([model.joints[jid].idx_v for jid in self.joint_ids])
        self.S = self._motion_subspaces()
        self.crm_S = np.stack([_motion_cross(s) for s in self.S])
        self.abs_S = np.abs(self.S)
        body = slice(0, robot.n_body_params)
        self.pi_c = dtheta_center[body].reshape(nb, N_BODY_PARAMS, 1).copy()
        self.pi_r = np.abs(dtheta_radius[body]).reshape(nb, N_BODY_PARAMS, 1).copy()
        self.joint_c = dtheta_center[robot.n_body_params :].reshape(3, n).copy()  # armature, viscous, coulomb
        self.joint_r = np.abs(dtheta_radius[robot.n_body_params :]).reshape(3, n).copy()
        self.Z0 = np.zeros((6, 3))
        self.Z0[:, 2] = -model.gravity.vector  # base "acceleration" -g carries gravity (as Pinocchio's rnea)
        self.X = np.zeros((nb, 6, 6))
        self.absX = np.zeros((nb, 6, 6))
        self.Z = np.zeros((nb, 6, 3))  # columns V, W, A per body
        self.SJ = np.zeros((nb, 6, 3))
        self.vwa = np.zeros((nb, 3))
        self.wv = np.zeros((nb, 2))
        self.iop = np.zeros((nb, 6 * N_BODY_PARAMS, 3))
        self.crf = np.zeros((nb, 36, 2))
        self.K = np.zeros((nb, 6, N_BODY_PARAMS))
        self.absK = np.zeros((nb, 6, N_BODY_PARAMS))
        self._tmp = np.zeros((nb, 6, N_BODY_PARAMS))
        self.fc = np.zeros((nb, 6, 1))
        self.fr = np.zeros((nb, 6, 1))
        self.center = np.zeros(n)
        self.radius = np.zeros(n)
        self._coef = np.zeros((3, n))
        self._bil = np.zeros(6)

    def _motion_subspaces(self) -> np.ndarray:
        """S_i (nb, 6) in the joint frame: the body velocity when only joint i moves at 1."""
        out = np.zeros((len(self.joint_ids), 6))
        q0 = pin.neutral(self.model)
        for i, jid in enumerate(self.joint_ids):
            v = np.zeros(self.model.nv)
            v[self.dof[i]] = 1.0
            pin.forwardKinematics(self.model, self.data, q0, v)
            out[i] = self.data.v[jid].vector
        return out

    def __call__(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(centre, radius), each (n,) N·m, of the interval torque difference at one point."""
        self._kinematics(q, v, v_a, a_a)
        self._body_forces()
        self._backward()
        self._joint_terms(v, a_a)
        return self.center, self.radius

    def _kinematics(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        liMi = self.data.liMi
        for i, jid in enumerate(self.joint_ids):
            self.X[i] = liMi[jid].actionInverse  # parent motion -> joint frame i
        np.abs(self.X, out=self.absX)
        vwa, wv, Z, SJ = self.vwa, self.wv, self.Z, self.SJ
        vwa[:, 0], vwa[:, 1], vwa[:, 2] = v[self.dof], v_a[self.dof], a_a[self.dof]
        wv[:, 0], wv[:, 1] = vwa[:, 1], vwa[:, 0]
        np.multiply(self.S[:, :, None], vwa[:, None, :], out=SJ)
        for i, p in enumerate(self.parent):
            np.matmul(self.X[i], self.Z0 if p < 0 else Z[p], out=Z[i])
            Z[i] += SJ[i]
            # polarised velocity-product term ½(V_i × S_i w_i + W_i × S_i v_i)
            np.matmul(self.crm_S[i], Z[i, :, :2] @ wv[i], out=self._bil)
            Z[i, :, 2] -= 0.5 * self._bil

    def _body_forces(self) -> None:
        Z, nb = self.Z, len(self.joint_ids)
        np.matmul(_INERTIA_OP, Z, out=self.iop)
        np.matmul(_FORCE_CROSS_OP, Z[:, :, :2], out=self.crf)
        iop = self.iop.reshape(nb, 6, N_BODY_PARAMS, 3)
        crf = self.crf.reshape(nb, 6, 6, 2)
        K, tmp = self.K, self._tmp
        np.matmul(crf[..., 0], iop[..., 1], out=K)  # V ×* I W
        np.matmul(crf[..., 1], iop[..., 0], out=tmp)  # W ×* I V
        K += tmp
        K *= 0.5
        K += iop[..., 2]  # I A
        np.matmul(K, self.pi_c, out=self.fc)
        np.abs(K, out=self.absK)
        np.matmul(self.absK, self.pi_r, out=self.fr)

    def _backward(self) -> None:
        fc, fr = self.fc, self.fr
        for i in range(len(self.joint_ids) - 1, -1, -1):
            p = self.parent[i]
            if p >= 0:
                fc[p] += self.X[i].T @ fc[i]
                fr[p] += self.absX[i].T @ fr[i]
        self.center[self.dof] = np.einsum("bl,bl->b", self.S, fc[:, :, 0])
        self.radius[self.dof] = np.einsum("bl,bl->b", self.abs_S, fr[:, :, 0])

    def _joint_terms(self, v: np.ndarray, a_a: np.ndarray) -> None:
        coef = self._coef
        coef[0], coef[1] = a_a, v
        np.tanh(v / self.robot.coulomb_velocity_scale, out=coef[2])
        self.center += np.einsum("kj,kj->j", coef, self.joint_c)
        self.radius += np.einsum("kj,kj->j", np.abs(coef), self.joint_r)


# -- the bound every controller uses -------------------------------------------------------


class PerturbationBound:
    """Interval ``[lower, upper]`` (n,) N·m enclosing ``w = Y(q, v, v_a, a_a)(theta - theta_0) - d``.

    Seed 001_061f90cfaac33ab3.txt: ``[Phi_ID]`` of eq. (8)/(34) via
    `inverse_dynamics`, ``[Phi_PB]`` of eq. (24)/(35) via `passivity`, and the
    worst-case measure ``rho = max(|lower|, |upper|)`` of eq. (8)/(25). The
    method (module docstring) is fixed at construction; buffers are
    preallocated and overwritten by each call. With the regressor methods
    (`uses_regressor`: exact, sampling) each call also leaves `nominal`
    (n,) N·m, ``Y θ0``: the nominal passivity (or inverse-dynamics) torque at
    the bounded point, friction and armature included.

    Parameters
    ----------
    robot : Robot
    uncertainty : UncertaintySet
        The told set (inflated here by ``inflate``).
    theta0 : ndarray, shape (p,)
        Nominal parameters.
    method : {"exact", "interval_rnea", "sampling"}
    inflate : float
        β ≥ 1 of seed 001 §IV-D.
    samples, seed : int
        Draw of the ``sampling`` method.
    """

    def __init__(
        self,
        robot: Robot,
        uncertainty: UncertaintySet,
        theta0: np.ndarray,
        method: BoundMethod = "exact",
        inflate: float = 1.0,
        samples: int = 1000,
        seed: int = 0,
    ) -> None:
        if method not in ("exact", "interval_rnea", "sampling"):
            raise ValueError(f"unknown bound method {method!r}")
        uset = uncertainty.inflate(inflate) if inflate != 1.0 else uncertainty
        n = robot.n
        self.method, self.inflate, self.n = method, inflate, n
        self.uses_regressor = method != "interval_rnea"
        self._exact = method == "exact"
        Z = uset.parameters
        self.G = np.ascontiguousarray(Z.generators)
        self.theta0 = np.array(theta0, dtype=float)
        self.dtheta = Z.center - self.theta0
        self.d_center = uset.disturbance.center.copy()
        self.d_radius = uset.disturbance.radius.copy()
        self.regressor = PassivityRegressor(robot, _joint_kinds_used(robot, self.theta0, self.dtheta, self.G))
        self._out = np.zeros((6, n))  # the exact hull's rows (robctl.kernels.zonotope_hull)
        self.nominal, self.center, self.radius, self.lower, self.upper, self.rho = self._out
        if self._exact:
            parameters = hull_parameters(self.theta0, self.dtheta, self.G)
            products = np.zeros(parameters.dense.shape[1])
            self._hull_arguments = (*parameters, np.array([self.d_center, self.d_radius]), products, self._out)
            self._hull = compile_kernel(zonotope_hull, HULL_SIGNATURE)
        if method == "interval_rnea":
            self.ianea = IntervalRNEA(robot, self.dtheta, Z.radius)
        if method == "sampling":
            rng = np.random.default_rng(seed)
            delta = rng.uniform(-1.0, 1.0, (Z.k, samples))
            self.samples = self.dtheta[:, None] + self.G @ delta  # (p, N): theta_s - theta_0
            self._sampled = np.zeros((n, samples))

    def passivity(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray) -> float:
        """Bound ``w_PB`` (eq. (23)) at q (rad), v, v_a (rad/s), a_a (rad/s²), each (n,); return ‖ρ‖ (N·m)."""
        if self.uses_regressor:
            return self.from_regressor(self.regressor(q, v, v_a, a_a))
        return self._from_interval(*self.ianea(q, v, v_a, a_a))

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
        """Bound ``w_ID`` (eq. (7)) at q (rad), v (rad/s), the outer-loop acceleration a (rad/s²); return ‖ρ‖."""
        if self.uses_regressor:
            return self.from_regressor(self.regressor.inverse_dynamics(q, v, a))
        return self._from_interval(*self.ianea(q, v, v, a))

    def from_regressor(self, Y: np.ndarray) -> float:
        """The bound (and `nominal`) from the regressor Y (n, p) of the bounded point; return ‖ρ‖ (N·m).

        ``exact``: the interval hull of ``{Y (theta - theta_0) - d}`` over the zonotope
        and the disturbance box, centre ``Y dtheta - d_c`` and radius ``|Y G| 1 + d_r``,
        in one compiled pass (`robctl.kernels.zonotope_hull`; docs/architecture.md).
        ``sampling``: min and max over the drawn parameters.
        """
        if self._exact:
            return self._hull(Y, *self._hull_arguments)
        Y.dot(self.theta0, self.nominal)  # ndarray.dot: np.dot's result, without the module lookup
        np.matmul(Y, self.samples, out=self._sampled)
        self._sampled.min(axis=1, out=self.lower)
        self._sampled.max(axis=1, out=self.upper)
        self.lower -= self.d_center + self.d_radius
        self.upper += self.d_radius - self.d_center
        np.maximum(np.abs(self.lower), np.abs(self.upper), out=self.rho)
        return self._norm_of_rho()

    def _from_interval(self, center: np.ndarray, radius: np.ndarray) -> float:
        np.subtract(center, self.d_center, out=self.center)
        np.add(radius, self.d_radius, out=self.radius)
        np.subtract(self.center, self.radius, out=self.lower)
        np.add(self.center, self.radius, out=self.upper)
        np.abs(self.center, out=self.rho)  # max(|c - r|, |c + r|) = |c| + r for r >= 0
        self.rho += self.radius
        return self._norm_of_rho()

    def _norm_of_rho(self) -> float:
        return math.sqrt(self.rho.dot(self.rho))


def _joint_kinds_used(robot: Robot, *thetas: np.ndarray) -> tuple[str, ...]:
    """The joint-parameter kinds on which some of ``thetas`` (p,) or (p, k) is non-zero.

    Y's other joint columns multiply zeros in every product the bound forms
    (Y θ0, Y dθ, Y G, Y θ_s), so leaving them zero changes no result.
    """
    return tuple(
        kind for kind in JOINT_PARAM_NAMES if any(np.any(theta[robot.joint_param_slice(kind)]) for theta in thetas)
    )


def perturbation_bound(
    robot: Robot, uncertainty: UncertaintySet, theta0: np.ndarray, settings: BoundSettings
) -> PerturbationBound:
    """The `PerturbationBound` a controller's `BoundSettings` ask for."""
    return PerturbationBound(
        robot, uncertainty, theta0, settings.bounds, settings.inflate, settings.bound_samples, settings.bound_seed
    )


# -- inertia eigenvalue range (for theoretical ultimate bounds) ------------------------------


def inertia_eigen_range(
    robot: Robot, uncertainty: UncertaintySet, n_configurations: int = 256, seed: int = 0, iterations: int = 4
) -> tuple[float, float]:
    """Estimated (λ_m, λ_M), kg·m², of M(q, theta) over q and the parameter set (seed 001 eq. (3)).

    q is drawn uniformly within the joint limits clipped to [-π, π]; for
    each q, λ_max (convex in theta) and λ_min (concave) are pushed to a
    vertex of the zonotope by alternating eigenvector / vertex updates
    (``delta = ±sign(xᵀ M_k x)``), starting from the centre. An estimate by
    sampling of q, not a guarantee.
    """
    rng = np.random.default_rng(seed)
    model, n = robot.model, robot.n
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    qs = rng.uniform(lo, hi, (n_configurations, n))
    body = BodyRegressor(model)
    Mreg = np.empty((n_configurations, n, n, robot.n_params))  # M(q) e_j = Mreg[s, :, j] theta
    for s, q in enumerate(qs):
        mass_regressor(body, q, body(q, body.zero, body.zero), Mreg[s])
    Z = uncertainty.parameters
    Mc = Mreg @ Z.center  # (S, n, n)
    Mk = np.moveaxis(Mreg @ Z.generators, -1, 1)  # (S, k, n, n)
    extremes = []
    for pick, sign in ((-1, 1.0), (0, -1.0)):  # λ_max (last eigenvector), λ_min (first)
        M = Mc.copy()
        for _ in range(iterations):
            _, vecs = np.linalg.eigh(0.5 * (M + np.swapaxes(M, 1, 2)))
            x = vecs[:, :, pick]
            delta = sign * np.sign(np.einsum("si,skij,sj->sk", x, Mk, x))
            M = Mc + np.einsum("sk,skij->sij", delta, Mk)
        eig = np.linalg.eigvalsh(0.5 * (M + np.swapaxes(M, 1, 2)))
        extremes.append(eig[:, pick])
    return float(extremes[1].min()), float(extremes[0].max())
