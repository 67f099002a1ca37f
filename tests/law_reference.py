"""Independent reference computations for the printed-law tests (tests/controllers/test_printed_laws.py).

Nothing here calls robctl's regressors, bounds or controller helpers: the
nominal model is rebuilt from the robot's Pinocchio model and a parameter
vector with ``pin.Inertia.FromDynamicParameters``, the dynamics come from
Pinocchio's ``crba``, ``computeCoriolisMatrix``, ``computeGeneralizedGravity``
and ``rnea``, regressors from ``computeJointTorqueRegressor`` or from the
linearity of the dynamics in the parameters, and bounds from the vertices
of the told zonotope. The parameter layout (10 dynamic parameters per body,
then armature, viscous, Coulomb per joint) is the documented one of
robctl/robots.py.
"""

from __future__ import annotations

import itertools
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml
from scipy.integrate import quad

from robctl.controllers.base import Measurement, ReferenceSample
from robctl.experiment import build_experiment
from robctl.spec import load_spec


def experiment(spec: dict):
    """The experiment of a spec dict, by the public path: a spec file → load_spec → build_experiment."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "printed-law.yaml"
        path.write_text(yaml.safe_dump(spec, sort_keys=False))
        return build_experiment(load_spec(path))


def controller(spec: dict, index: int = 0):
    """(experiment, controller) of a spec dict, the controller reset."""
    exp = experiment(spec)
    ctrl = exp.make_controller(index)
    ctrl.reset()
    return exp, ctrl


def step(ctrl, t: float, q, dq, ref_q, ref_dq, ref_ddq, ref_dddq=None, tau=None, current=None) -> np.ndarray:
    """One controller step at t (s); returns a copy of the command."""
    n = len(q)
    meas = Measurement(
        np.array(q, float),
        np.array(dq, float),
        np.full(n, np.nan) if tau is None else np.array(tau, float),
        None if current is None else np.array(current, float),
    )
    ref = ReferenceSample(
        np.array(ref_q, float),
        np.array(ref_dq, float),
        np.array(ref_ddq, float),
        np.zeros(n) if ref_dddq is None else np.array(ref_dddq, float),
    )
    return ctrl.step(t, meas, ref).command.copy()


def lyapunov(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P with Aᵀ P + P A = −Q by the Kronecker form (vec(AᵀP + PA) = (I⊗Aᵀ + Aᵀ⊗I) vec P)."""
    m = A.shape[0]
    K = np.kron(np.eye(m), A.T) + np.kron(A.T, np.eye(m))
    P = np.linalg.solve(K, -Q.reshape(-1, order="F")).reshape(m, m, order="F")
    return 0.5 * (P + P.T)


def error_matrix(kp, kd) -> np.ndarray:
    """A = [[0, I], [−KP, −KD]] (seed 001 eq. (12); seed 003 eq. (22))."""
    kp, kd = np.atleast_1d(kp), np.atleast_1d(kd)
    n = kp.size
    return np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kd)]])


class Model:
    """The dynamics of one parameter vector, rebuilt from the robot's Pinocchio model.

    Parameters
    ----------
    robot : robctl.robots.Robot
        Only its Pinocchio model (kinematics, gravity), its body list and v_s are used.
    theta : ndarray, shape (p,)
    """

    def __init__(self, robot, theta: np.ndarray) -> None:
        n, nb = robot.n, len(robot.bodies)
        self.n, self.v_s = n, robot.coulomb_velocity_scale
        self.model = robot.model.copy()
        for i, body in enumerate(robot.bodies):
            self.model.inertias[body.joint_id] = pin.Inertia.FromDynamicParameters(theta[10 * i : 10 * i + 10])
        joint = np.asarray(theta[10 * nb :], float).reshape(3, n)
        self.model.armature = joint[0].copy()
        self.viscous, self.coulomb = joint[1].copy(), joint[2].copy()
        self.data = self.model.createData()

    def M(self, q) -> np.ndarray:
        """Joint-space inertia (armature included), symmetrised from crba's upper triangle."""
        M = pin.crba(self.model, self.data, np.asarray(q, float))
        return np.triu(M) + np.triu(M, 1).T

    def C(self, q, v) -> np.ndarray:
        """Pinocchio's Coriolis matrix C(q, v)."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, float), np.asarray(v, float)).copy()

    def g(self, q) -> np.ndarray:
        """Gravity torque."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)).copy()

    def f(self, v) -> np.ndarray:
        """Friction viscous·v + coulomb·tanh(v/v_s)."""
        v = np.asarray(v, float)
        return self.viscous * v + self.coulomb * np.tanh(v / self.v_s)

    def passivity(self, q, v, v_a, a_a) -> np.ndarray:
        """M(q) a_a + C(q, v) v_a + g(q) + f(v) (seed 001 eq. (19), (23))."""
        return self.M(q) @ a_a + self.C(q, v) @ v_a + self.g(q) + self.f(v)

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """rnea(q, v, a) + f(v)."""
        tau = pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(v, float), np.asarray(a, float))
        return tau.copy() + self.f(v)


def vertices(exp) -> np.ndarray:
    """All 2^k vertices (2^k, p) of the told parameter zonotope centre + G δ, δ ∈ {−1, 1}^k."""
    Z = exp.uncertainty.parameters
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=Z.k)))
    return Z.center + signs @ Z.generators.T


def vertex_hull(exp, torque) -> tuple[np.ndarray, np.ndarray]:
    """[lower, upper] of torque(θ) − torque(θ0) − d over the vertices and the disturbance box.

    ``torque(model)`` evaluates one `Model`. The image of a zonotope under a
    linear map is a zonotope whose interval hull is attained at vertices, so
    this is the exact hull that seed 001's bounds must equal.
    """
    base = torque(Model(exp.robot, exp.nominal.theta))
    values = np.array([torque(Model(exp.robot, th)) - base for th in vertices(exp)])
    d = exp.uncertainty.disturbance
    return values.min(axis=0) - d.center - d.radius, values.max(axis=0) - d.center + d.radius


def joint_torque_regressor(robot, q, v, a) -> np.ndarray:
    """Y(q, v, a) (n, p) with Y θ = M a + C v + g + f: Pinocchio's regressor plus the joint columns."""
    model = robot.model.copy()
    model.armature = np.zeros(robot.n)
    data = model.createData()
    q, v, a = (np.asarray(x, float) for x in (q, v, a))
    body = np.atleast_2d(pin.computeJointTorqueRegressor(model, data, q, v, a)).reshape(robot.n, -1)
    return np.hstack([body, np.diag(a), np.diag(v), np.diag(np.tanh(v / robot.coulomb_velocity_scale))])


def passivity_regressor(robot, theta0, q, v, v_a, a_a) -> np.ndarray:
    """Y (n, p) of M(q) a_a + C(q, v) v_a + g(q) + f(v), column by column from its linearity in θ.

    Column j = (F(θ0 + s e_j) − F(θ0 − s e_j)) / (2 s) with F the passivity
    torque of `Model`: exact for a linear F (up to rounding); s keeps masses positive.
    """
    theta0 = np.asarray(theta0, float)
    cols = []
    for j in range(theta0.size):
        s = 0.5 * abs(theta0[j]) if j % 10 == 0 and j < 10 * len(robot.bodies) else 1.0
        e = np.zeros(theta0.size)
        e[j] = s
        plus = Model(robot, theta0 + e).passivity(q, v, v_a, a_a)
        minus = Model(robot, theta0 - e).passivity(q, v, v_a, a_a)
        cols.append((plus - minus) / (2 * s))
    return np.array(cols).T


def ramp_observer_step(eta0, x1_prev, x1_now, p, k0, dt) -> np.ndarray:
    """η(dt) of η̇ = (p k0 − k0²) x̄1 − k0 η (seed 004 eq. (18)) for x̄1 linear between samples, by quadrature."""
    out = []
    for e0, a, b, pj, kj in zip(eta0, x1_prev, x1_now, p, k0):
        c = pj * kj - kj * kj
        integral, _ = quad(
            lambda s, kj=kj, c=c, a=a, b=b: np.exp(-kj * (dt - s)) * c * (a + (b - a) * s / dt),
            0.0,
            dt,
            epsabs=1e-15,
            epsrel=1e-13,
        )
        out.append(np.exp(-kj * dt) * e0 + integral)
    return np.array(out)
