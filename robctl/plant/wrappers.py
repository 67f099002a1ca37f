"""Plant-side effects that wrap any plant: actuation delay, actuator lag, sensing delay.

Each wrapper has the plant interface (`robctl.plant.Plant`): ``reset(q0,
dq0)``, ``step(tau, d)`` over one substep h, views ``q``, ``v`` (true link
state) and ``q_sensed``, ``v_sensed`` (what the sensors read). They work on
the substep grid and are exact there:

- `ActuationDelay`: a ring buffer of the last m substep torques; the plant
  receives the command of m substeps ago (zero before t = 0).
- `ActuatorLag`: τ̇_a = ω_c (τ_c − τ_a), ω_c = 2π f_c, discretised exactly
  over a substep with τ_c held (zero-order hold); the plant holds the
  substep mean of the exact response,
  τ̄ = τ_c + (τ_a,0 − τ_c) (1 − e^{−ω_c h}) / (ω_c h), and the lag state
  ends the substep at τ_c + (τ_a,0 − τ_c) e^{−ω_c h} (τ_a(0) = 0).
- `SensingDelay`: a ring buffer of the last m substep states; the sensors
  read the state of m substeps ago (the initial state before t = 0).

The disturbance d acts at the joint and passes through undelayed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ActuationDelay", "ActuatorLag", "SensingDelay"]


class _Wrapper:
    """Forwards the state views of the wrapped plant."""

    def __init__(self, inner) -> None:
        self.inner, self.h = inner, inner.h
        self.q, self.v = inner.q, inner.v
        self.q_sensed, self.v_sensed = inner.q_sensed, inner.v_sensed

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start the wrapped plant at q0 (n,) rad, q̇0 (n,) rad/s."""
        self.inner.reset(q0, dq0)


class ActuationDelay(_Wrapper):
    """The plant is driven by the torque of ``steps`` substeps ago (zero before t = 0).

    Parameters
    ----------
    inner : Plant
        The wrapped plant.
    steps : int
        Delay in substeps (≥ 1).
    """

    def __init__(self, inner, steps: int) -> None:
        super().__init__(inner)
        self.steps = steps
        self._ring = np.zeros((steps, inner.q.shape[0]))
        self._out = np.zeros(inner.q.shape[0])
        self._i = 0

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start at (q0, q̇0) with a zero torque history."""
        super().reset(q0, dq0)
        self._ring[:] = 0.0
        self._i = 0

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Queue tau (n,) N·m, apply the torque of ``steps`` substeps ago (+ d) over h."""
        row = self._ring[self._i]
        self._out[:] = row
        row[:] = tau
        self._i = (self._i + 1) % self.steps
        self.inner.step(self._out, d)


class ActuatorLag(_Wrapper):
    """First-order lag of the applied torque, corner frequency f_c (n,) Hz (module docstring).

    Parameters
    ----------
    inner : Plant
        The wrapped plant.
    bandwidth_hz : ndarray, shape (n,)
        f_c per joint, Hz (> 0).
    """

    def __init__(self, inner, bandwidth_hz: np.ndarray) -> None:
        super().__init__(inner)
        wh = 2.0 * np.pi * np.asarray(bandwidth_hz, dtype=float) * self.h
        self._decay = np.exp(-wh)
        self._mean = -np.expm1(-wh) / wh  # (1 − e^{−ωh}) / (ωh), accurate for small ωh
        self.state = np.zeros(wh.shape[0])  # τ_a, N·m
        self._gap, self._out = np.zeros(wh.shape[0]), np.zeros(wh.shape[0])

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start at (q0, q̇0) with τ_a = 0."""
        super().reset(q0, dq0)
        self.state[:] = 0.0

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Apply the substep mean of the lagged torque for command tau (n,) N·m (+ d) over h."""
        gap, out = self._gap, self._out
        np.subtract(self.state, tau, out=gap)
        np.multiply(gap, self._mean, out=out)
        out += tau
        gap *= self._decay
        np.add(tau, gap, out=self.state)
        self.inner.step(out, d)


class SensingDelay(_Wrapper):
    """The sensors read the state of ``steps`` substeps ago (the initial state before t = 0).

    Parameters
    ----------
    inner : Plant
        The wrapped plant (its ``q_sensed``, ``v_sensed`` are what is delayed).
    steps : int
        Delay in substeps (≥ 1).
    """

    def __init__(self, inner, steps: int) -> None:
        super().__init__(inner)
        n = inner.q.shape[0]
        self.steps = steps
        self._source_q, self._source_v = inner.q_sensed, inner.v_sensed
        self._ring = np.zeros((steps, 2 * n))
        self._sensed = np.zeros(2 * n)
        self.q_sensed, self.v_sensed = self._sensed[:n], self._sensed[n:]
        self._n, self._i = n, 0

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start at (q0, q̇0); the sensed history is the initial (sensed-side) state."""
        super().reset(q0, dq0)
        n = self._n
        self._sensed[:n], self._sensed[n:] = self._source_q, self._source_v
        self._ring[:] = self._sensed
        self._i = 0

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Advance the plant by h; the sensed state moves on by one substep of history."""
        n, row = self._n, self._ring[self._i]
        row[:n], row[n:] = self._source_q, self._source_v
        self.inner.step(tau, d)
        self._i = (self._i + 1) % self.steps
        self._sensed[:] = self._ring[self._i]
