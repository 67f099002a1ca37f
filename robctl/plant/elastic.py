"""Flexible-joint true plant (Spong 1987): link q and motor θ, 2n positions, classical RK4.

    M(q) q̈ + C(q, q̇) q̇ + g(q) + f_θ(q̇) = K (θ − q) + D (θ̇ − q̇) + d
    B θ̈ + K (θ − q) + D (θ̇ − q̇) + f_u(θ̇) = τ

(M. W. Spong, "Modeling and control of elastic joint robots", ASME J. Dyn.
Syst. Meas. Control 109(4), 1987, eq. (9)-(10) with the reduced model's
assumption that the rotor's kinetic energy is that of its own spin; the
spring damper D is the usual viscous addition.) K, D, B are diagonal (n,);
the link side is the plant's rigid model (θ, armature and friction
included), f_u the plant-only friction (robctl.plant.friction) on the motor
side, d the joint torque disturbance on the link side. As K → ∞ (θ → q) the
plant tends to the rigid one with armature + B.

The state lives in one RK4 stage table (`robctl.kernels.rk4.StageTable`)
whose rows are ``[q, θ, q̇, θ̇, q̈, θ̈]``; q̈ comes from Pinocchio ABA under
the spring torque. The spring mode is stiff: its frequency is about
√(K/B) rad/s, and `stiff_rate` gives the rate the substep must resolve
(`robctl.plant.plant_substeps` keeps h · rate ≤ `MAX_STIFF_STEP`).

The motor starts at θ(0) = q(0) + K⁻¹ g(q(0)) (the spring's static
deflection under gravity), θ̇(0) = q̇(0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kernels.friction import InPlaceFriction
from ..kernels.rk4 import StageTable
from ..robots import Dynamics

__all__ = ["MAX_STIFF_STEP", "ElasticJoints", "ElasticPlant", "stiff_rate"]

MAX_STIFF_STEP = 0.5
"""Largest h · rate (rad) of the spring mode per RK4 substep: RK4's relative phase error per
step is about (hω)⁵/120, 3e-4 at 0.5 (its stability limit on the imaginary axis is 2.83)."""


@dataclass(frozen=True)
class ElasticJoints:
    """Per-joint spring, damper and motor inertia (n,) each, and the measured side.

    Attributes
    ----------
    stiffness : ndarray, shape (n,)
        K, N·m/rad.
    damping : ndarray, shape (n,)
        D, N·m·s/rad.
    motor_inertia : ndarray, shape (n,)
        B, kg·m².
    measure : str
        ``link`` or ``motor``: the side the position/velocity sensors read.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    motor_inertia: np.ndarray
    measure: str = "link"


def stiff_rate(joints: ElasticJoints) -> float:
    """The fastest rate of the motor-side spring mode, rad/s: max over joints of √(K/B) and D/B."""
    return float(
        np.max(np.maximum(np.sqrt(joints.stiffness / joints.motor_inertia), joints.damping / joints.motor_inertia))
    )


class ElasticPlant:
    """The flexible-joint plant of the module docstring, RK4 at step h.

    Parameters
    ----------
    plant : Dynamics
        The link side's rigid model (the plant's θ).
    joints : ElasticJoints
        K, D, B and the measured side.
    h : float
        Substep, s.
    friction : callable, optional
        Plant-only motor-side friction f_u(θ̇) (n,) N·m into a buffer (`robctl.plant.friction.StribeckFriction`).

    Attributes
    ----------
    q, v : ndarray, shape (n,)
        Link position (rad) and velocity (rad/s), views updated in place.
    theta, omega : ndarray, shape (n,)
        Motor position (rad) and velocity (rad/s), views.
    q_sensed, v_sensed : ndarray, shape (n,)
        The link or motor side, as ``joints.measure`` says.
    """

    def __init__(self, plant: Dynamics, joints: ElasticJoints, h: float, friction=None) -> None:
        n = plant.n
        self.model, self.data, self.h = plant.model, plant.data, h
        self.link_friction = InPlaceFriction(plant)
        self.motor_friction = friction
        self.K, self.D = joints.stiffness.copy(), joints.damping.copy()
        self.inv_B = 1.0 / joints.motor_inertia
        table = StageTable(n, 6, 4, h)  # row: [q, θ, v, ω, a, α]; x = (q, θ, v, ω), k = (v, ω, a, α)
        self._x, self._k, self._c, self._parts = table.x, table.k, table.c, table.parts
        self._combine = table.combine
        self.state = self._x[0]
        self.q, self.theta, self.v, self.omega = self._parts[0][:4]
        motor = joints.measure == "motor"
        self.q_sensed, self.v_sensed = (self.theta, self.omega) if motor else (self.q, self.v)
        self._spring, self._work, self._link = np.zeros(n), np.zeros(n), np.zeros(n)

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Link at q0 (n,) rad, q̇0 (n,) rad/s; motor at q0 + K⁻¹ g(q0), q̇0."""
        self.q[:], self.v[:] = q0, dq0
        g = pin.computeGeneralizedGravity(self.model, self.data, self.q)
        np.divide(g, self.K, out=self.theta)
        self.theta += self.q
        self.omega[:] = dq0

    def _derivative(self, i: int, tau: np.ndarray, d: np.ndarray | None) -> None:
        """Fill stage i's accelerations (q̈, θ̈) from its state under motor torque tau (+ link d)."""
        q, theta, v, omega, a, alpha = self._parts[i]
        spring, work, link = self._spring, self._work, self._link
        np.subtract(theta, q, out=spring)
        spring *= self.K
        np.subtract(omega, v, out=work)
        work *= self.D
        spring += work  # K(θ − q) + D(θ̇ − q̇)
        if d is not None:
            np.add(spring, d, out=link)
        else:
            link[:] = spring
        if self.link_friction.active:
            link -= self.link_friction(v)
        a[:] = pin.aba(self.model, self.data, q, v, link)
        np.subtract(tau, spring, out=alpha)
        if self.motor_friction is not None:
            alpha -= self.motor_friction(omega)
        alpha *= self.inv_B

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Advance (q, θ, q̇, θ̇) by h under motor torque tau (n,) N·m and link disturbance d (n,) N·m."""
        x, (_, x2, x3, x4), (k1, k2, k3, _), (c2, c3, c4) = self.state, self._x, self._k, self._c
        self._derivative(0, tau, d)
        np.multiply(k1, c2, out=x2)
        x2 += x
        self._derivative(1, tau, d)
        np.multiply(k2, c3, out=x3)
        x3 += x
        self._derivative(2, tau, d)
        np.multiply(k3, c4, out=x4)
        x4 += x
        self._derivative(3, tau, d)
        self._combine()
