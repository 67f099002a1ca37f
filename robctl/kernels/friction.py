"""Joint friction ``f(v) = viscous · v + coulomb · tanh(v / v_s)`` evaluated into a buffer.

The one implementation of robctl's friction model (robctl/robots.py, module
docstring): `robctl.robots.Dynamics.friction` returns a copy of it, the
simulator's integrators and every controller step call it in place.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class FrictionCoefficients(Protocol):
    """What `InPlaceFriction` reads from a model (`robctl.robots.Dynamics` has it)."""

    n: int
    viscous: np.ndarray
    coulomb: np.ndarray
    v_s: float


class InPlaceFriction:
    """Joint friction f(v), N·m, evaluated into a buffer without temporaries.

    Same operations as ``viscous · v + coulomb · tanh(v / v_s)`` (bitwise
    equal). The Coulomb term is skipped when every Coulomb coefficient is
    zero (adding ``0 · tanh`` changes nothing); a model without friction
    gives zeros.

    Parameters
    ----------
    plant : FrictionCoefficients
        Model whose friction coefficients are used (a `robctl.robots.Dynamics`).
    """

    def __init__(self, plant: FrictionCoefficients) -> None:
        self.viscous, self.coulomb, self.v_s = plant.viscous, plant.coulomb, plant.v_s
        self.has_coulomb = bool(np.any(plant.coulomb))
        self.active = self.has_coulomb or bool(np.any(plant.viscous))
        self.out = np.zeros(plant.n)
        self._work = np.zeros(plant.n)

    def __call__(self, v: np.ndarray) -> np.ndarray:
        """f(v) (n,) N·m at joint velocity v (n,) rad/s: a buffer, valid until the next call."""
        out = self.out
        if not self.active:
            return out
        np.multiply(self.viscous, v, out=out)
        if self.has_coulomb:
            work = self._work
            np.divide(v, self.v_s, out=work)
            np.tanh(work, out=work)
            work *= self.coulomb
            out += work
        return out
