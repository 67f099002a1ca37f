"""Fixed-step classical RK4 of the true plant, written for the simulator's hot path.

The simulator advances the plant a few thousand times per simulated second,
so these steps avoid what costs time in Python on arrays of 2–6 numbers: not
the arithmetic but the number of numpy calls, temporary arrays and Python
floats broadcast into arrays. Two devices keep that number low.

**One stage table** (`robctl.kernels.rk4.StageTable`). Row i of a
preallocated table holds ``[q_i, q̇_i, q̈_i]`` (3n numbers), so that both
``x_i = (q_i, q̇_i) = row[:2n]`` and ``k_i = (q̇_i, q̈_i) = row[n:]`` are
contiguous views of it: the velocity is stored once and serves as part of
the state and of the derivative. Every stage update ``x_{i+1} = x + c·k_i``
is two numpy calls on 2n-vectors instead of a pair of calls for q and for
q̇, and the final ``x += h/6 (k_1 + 2k_2 + 2k_3 + k_4)`` is the table's
`combine` (one bound method shared with robctl.motors). Row 0 is the integrated state itself: `RK4.q` and
`RK4.v` are views of it, updated in place by every step.

**The same floating-point operations.** Each element goes through exactly
the operations of the textbook formulas (``v + (h/2)·a``, then
``h/6 · ((v₁ + v₄) + 2 (v₂ + v₃))``, friction ``b v + c tanh(v/v_s)``
(`robctl.kernels.friction.InPlaceFriction`)), in the same order, so the trajectories are bitwise identical to a straightforward
implementation (tests/test_sim_equivalence.py checks this against one).

`robctl.motors.ElectromechanicalRK4` applies the same scheme to the
(q, q̇, I) state of a motor-driven robot.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .kernels.friction import InPlaceFriction
from .kernels.rk4 import StageTable
from .robots import Dynamics


class RK4:
    """Classical RK4 for (q, q̇) of a `Dynamics` under a held torque, step h.

    ``M(q) q̈ + C(q, q̇) q̇ + g(q) + f(q̇) = τ`` with q̈ from Pinocchio ABA
    (armature included). The state lives in the integrator (`q`, `v`,
    `state`), set by `reset` and advanced in place by `step`.

    Parameters
    ----------
    plant : Dynamics
        The true plant (its model and Pinocchio workspace are used).
    h : float
        Step, s.
    """

    def __init__(self, plant: Dynamics, h: float) -> None:
        n = plant.n
        self.model, self.data, self.h = plant.model, plant.data, h
        self.friction = InPlaceFriction(plant)
        table = StageTable(n, 3, 2, h)  # row i: [q_i, v_i, a_i]; x_i = (q_i, v_i), k_i = (v_i, a_i)
        self._x, self._k, self._c, self._qva = table.x, table.k, table.c, table.parts
        self._combine = table.combine
        self.state = self._x[0]
        self.q, self.v = self._qva[0][0], self._qva[0][1]
        self._tau = np.zeros(n)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the state to q (n,) rad, q̇ (n,) rad/s."""
        self.q[:], self.v[:] = q, v

    def _minus_friction(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """τ − f(v) (n,) N·m into a buffer."""
        return np.subtract(tau, self.friction(v), out=self._tau)

    def step(self, tau: np.ndarray) -> None:
        """Advance the state by h under the torque tau (n,) N·m, held over the step.

        Stage i: q̈_i = ABA(q_i, v_i, τ − f(v_i)) into its row, then
        x_{i+1} = x + c_{i+1} k_i; finally x += h/6 ((k1 + k4) + 2 (k2 + k3)).
        """
        x, (_, x2, x3, x4), (k1, k2, k3, _), (c2, c3, c4) = self.state, self._x, self._k, self._c
        (q1, v1, a1), (q2, v2, a2), (q3, v3, a3), (q4, v4, a4) = self._qva
        aba, model, data = pin.aba, self.model, self.data
        f = self._minus_friction if self.friction.active else None
        a1[:] = aba(model, data, q1, v1, tau if f is None else f(tau, v1))
        np.multiply(k1, c2, out=x2)
        x2 += x
        a2[:] = aba(model, data, q2, v2, tau if f is None else f(tau, v2))
        np.multiply(k2, c3, out=x3)
        x3 += x
        a3[:] = aba(model, data, q3, v3, tau if f is None else f(tau, v3))
        np.multiply(k3, c4, out=x4)
        x4 += x
        a4[:] = aba(model, data, q4, v4, tau if f is None else f(tau, v4))
        self._combine()
