"""Coulomb–Stribeck–viscous joint friction of the true plant only, evaluated into a buffer.

    f(v) = (f_c + f_s · exp(−(v / v_st)²)) · tanh(v / v_ε) + b · v

f_c the Coulomb level, f_s the Stribeck peak above it (the break-away
torque is f_c + f_s), v_st the Stribeck velocity, b the viscous
coefficient (the exponential Stribeck curve of Armstrong-Hélouvry's survey,
Automatica 30(7), 1994, eq. (2.1)). The sign function of the textbook model
is smoothed by tanh(v / v_ε) with a small velocity scale v_ε
(``unmodelled.friction.smoothing_velocity``, default 1e-3 rad/s) so that the
plant stays Lipschitz and the fixed-step RK4 exact to its order. The cost of
the smoothing is creep: under a constant torque |τ| below break-away, a joint
at rest does not stick but slides at the velocity where f balances τ,
|v| ≈ v_ε · atanh(|τ| / (f_c + f_s)) (for v_ε ≪ v_st).

This is added to the friction of the plant's θ (robctl.robots, viscous and
Coulomb columns), which the controllers' models share; this one they do not know.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PlantFriction", "StribeckFriction"]


@dataclass(frozen=True)
class PlantFriction:
    """Per-joint coefficients of the plant-only friction (module docstring), each (n,).

    Attributes
    ----------
    coulomb : ndarray, shape (n,)
        f_c, N·m.
    stribeck_torque : ndarray, shape (n,)
        f_s, N·m (zero: no Stribeck peak).
    stribeck_velocity : ndarray, shape (n,)
        v_st, rad/s.
    viscous : ndarray, shape (n,)
        b, N·m·s/rad.
    smoothing_velocity : float
        v_ε, rad/s.
    """

    coulomb: np.ndarray
    stribeck_torque: np.ndarray
    stribeck_velocity: np.ndarray
    viscous: np.ndarray
    smoothing_velocity: float

    @property
    def breakaway(self) -> np.ndarray:
        """Break-away torque f_c + f_s (n,) N·m."""
        return self.coulomb + self.stribeck_torque


class StribeckFriction:
    """f(v) (n,) N·m of a `PlantFriction` into a buffer, without temporaries.

    Parameters
    ----------
    friction : PlantFriction
        Coefficients.
    """

    active = True

    def __init__(self, friction: PlantFriction) -> None:
        n = friction.coulomb.shape[0]
        self.fc, self.fs = friction.coulomb.copy(), friction.stribeck_torque.copy()
        self.inv_vst = 1.0 / friction.stribeck_velocity
        self.inv_ve = np.full(n, 1.0 / friction.smoothing_velocity)
        self.b = friction.viscous.copy()
        self.has_stribeck = bool(np.any(self.fs))
        self.out, self._level, self._sign = np.zeros(n), np.zeros(n), np.zeros(n)

    def __call__(self, v: np.ndarray) -> np.ndarray:
        """f(v) (n,) N·m at velocity v (n,) rad/s: a buffer, valid until the next call."""
        level, sign, out = self._level, self._sign, self.out
        if self.has_stribeck:
            np.multiply(v, self.inv_vst, out=level)
            level *= level
            np.negative(level, out=level)
            np.exp(level, out=level)
            level *= self.fs
            level += self.fc
        else:
            level[:] = self.fc
        np.multiply(v, self.inv_ve, out=sign)
        np.tanh(sign, out=sign)
        np.multiply(level, sign, out=out)
        np.multiply(self.b, v, out=sign)
        out += sign
        return out


class CombinedFriction:
    """The plant's θ friction plus the plant-only friction, f_θ(v) + f_u(v) (n,) N·m, into a buffer.

    Stands in for `robctl.kernels.friction.InPlaceFriction` in `robctl.integrators.RK4`
    (same call, ``active`` always true).
    """

    active = True

    def __init__(self, model_friction, plant_friction: StribeckFriction) -> None:
        self.model, self.extra = model_friction, plant_friction
        self.out = np.zeros(plant_friction.out.shape[0])

    def __call__(self, v: np.ndarray) -> np.ndarray:
        """f_θ(v) + f_u(v) at velocity v (n,) rad/s: a buffer, valid until the next call."""
        return np.add(self.model(v), self.extra(v), out=self.out)
