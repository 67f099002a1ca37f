"""The rigid-body true plant: `robctl.integrators.RK4` behind the plant interface.

Without plant-only friction this is today's integrator, step for step and
bit for bit (the torque plus the disturbance is formed with the same one
addition, now once per substep instead of once per sample: the same value).
"""

from __future__ import annotations

import numpy as np

from ..integrators import RK4
from ..robots import Dynamics
from .friction import CombinedFriction, StribeckFriction

__all__ = ["RigidPlant"]


class RigidPlant:
    """M(q) q̈ + C q̇ + g + f_θ(q̇) [+ f_u(q̇)] = τ + d, classical RK4 at step h.

    Parameters
    ----------
    plant : Dynamics
        The true rigid-body plant (θ).
    h : float
        Substep, s.
    friction : StribeckFriction, optional
        Plant-only friction f_u (robctl.plant.friction), added to f_θ.

    Attributes
    ----------
    q, v : ndarray, shape (n,)
        Link position (rad) and velocity (rad/s), views updated in place.
    q_sensed, v_sensed : ndarray, shape (n,)
        What the sensors read: `q` and `v` themselves.
    """

    def __init__(self, plant: Dynamics, h: float, friction: StribeckFriction | None = None) -> None:
        self.integrator = RK4(plant, h)
        if friction is not None:
            self.integrator.friction = CombinedFriction(self.integrator.friction, friction)
        self.h = h
        self.q, self.v = self.integrator.q, self.integrator.v
        self.q_sensed, self.v_sensed = self.q, self.v
        self._tau = np.zeros(plant.n)
        self._step = self.integrator.step

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start at q0 (n,) rad, q̇0 (n,) rad/s."""
        self.integrator.reset(q0, dq0)

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Advance by h under joint torque tau (n,) N·m plus disturbance d (n,) N·m, both held."""
        if d is None:
            self._step(tau)
        else:
            self._step(np.add(tau, d, out=self._tau))
