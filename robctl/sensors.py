"""Sensor model: what the controller measures at each sample.

Position: true q plus Gaussian noise, then encoder quantisation. Velocity:
``exact`` (true q̇ plus optional noise), ``finite_difference`` of the measured
position, or ``moving_average`` of the last ``window`` finite differences
(the velocity filter of seed 001_061f90cfaac33ab3.txt §IV). Torque: the torque
applied over the previous interval plus Gaussian noise (logged as
``/tau_meas`` for identification). Armature current (motor-driven robots):
the true current plus Gaussian noise. A channel the controller does not
measure (`ControllerTags.capability.measures`) is NaN, so it cannot be used by mistake
(seed 004_7707b4f7c75821ae.txt: feedback from q and I only).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from .controllers.base import Measurement
from .schema import SpecModel


class VelocityEstimator(SpecModel):
    """How q̇ is obtained: ``exact``, ``finite_difference`` or ``moving_average``."""

    kind: Literal["exact", "finite_difference", "moving_average"] = "exact"
    window: int = Field(5, ge=1, description="samples averaged by moving_average")


class SensorSpec(SpecModel):
    """The ``sensors:`` section."""

    dt: float = Field(0.001, gt=0, description="controller sampling time, s")
    position_noise: float = Field(0.0, ge=0, description="std of position noise, rad")
    quantization: float = Field(0.0, ge=0, description="encoder resolution, rad (0: none)")
    velocity: VelocityEstimator | Literal["exact", "finite_difference", "moving_average"] = "exact"
    velocity_noise: float = Field(0.0, ge=0, description="std of velocity noise (exact only), rad/s")
    torque_noise: float = Field(0.0, ge=0, description="std of measured-torque noise, N·m")
    current_noise: float = Field(0.0, ge=0, description="std of armature-current noise, A (motor-driven robots)")

    @property
    def velocity_estimator(self) -> VelocityEstimator:
        """The velocity setting as a model."""
        v = self.velocity
        return v if isinstance(v, VelocityEstimator) else VelocityEstimator(kind=v)


class Sensors:
    """Stateful sensor model for one run; refills one `Measurement` in place.

    Parameters
    ----------
    spec : SensorSpec
    n : int
        Joints.
    rng : numpy.random.Generator
        The run's sensor-noise stream.
    motors : bool
        Whether the robot is motor-driven (``current`` is measured).
    measures : tuple of str
        The channels the controller reads (``controller.tags.capability.measures``); the others are NaN.

    Notes
    -----
    Per sample the noise is drawn in a fixed order (position, current,
    velocity, torque; only the channels with non-zero noise), whatever the
    controller measures, so every controller of a spec sees the same noise.
    `measure` works in the `Measurement` buffers without temporaries and does
    only what the spec needs (ideal channels are plain copies).
    """

    def __init__(
        self,
        spec: SensorSpec,
        n: int,
        rng: np.random.Generator,
        motors: bool = False,
        measures: tuple[str, ...] = ("q", "dq", "tau", "current"),
    ) -> None:
        self.spec = spec
        self.n = n
        self.rng = rng
        self.estimator = spec.velocity_estimator
        self.meas = Measurement(q=np.zeros(n), dq=np.zeros(n), tau=np.zeros(n), current=np.zeros(n) if motors else None)
        self.hide_dq = "dq" not in measures
        self.hide_tau = "tau" not in measures
        self.hide_current = "current" not in measures
        self._q_prev = np.zeros(n)
        self._diffs = np.zeros((self.estimator.window, n))
        self._diff = np.zeros(n)
        self._count = 0

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start a run at the true state (q0, dq0); the estimators start at rest in q0."""
        self._position(q0, self._q_prev)
        self._diffs[:] = dq0
        self._count = 0

    def _position(self, q: np.ndarray, out: np.ndarray) -> None:
        """Measured position of true q (n,) rad into ``out``: noise, then quantisation."""
        if self.spec.position_noise:
            np.add(q, self.rng.normal(0.0, self.spec.position_noise, self.n), out=out)
        else:
            out[:] = q
        if self.spec.quantization:
            np.divide(out, self.spec.quantization, out=out)
            np.rint(out, out=out)  # what np.round does for 0 decimals
            np.multiply(out, self.spec.quantization, out=out)

    def measure(
        self, q: np.ndarray, dq: np.ndarray, tau_applied: np.ndarray, current: np.ndarray | None = None
    ) -> Measurement:
        """Measurement of true state (q rad, dq rad/s), last applied torque (N·m), current (A)."""
        m = self.meas
        self._position(q, m.q)
        if m.current is not None:
            self._current(current, m.current)
        if self.estimator.kind == "exact":
            self._exact_velocity(dq, m.dq)
        else:
            self._estimated_velocity(m.q, m.dq)
        m.tau[:] = tau_applied
        if self.spec.torque_noise:
            m.tau += self.rng.normal(0.0, self.spec.torque_noise, self.n)
        if self.hide_dq:  # computed anyway: the same noise stream for every controller
            m.dq[:] = np.nan
        if self.hide_tau:
            m.tau[:] = np.nan
        return m

    def _exact_velocity(self, dq: np.ndarray, out: np.ndarray) -> None:
        out[:] = dq
        if self.spec.velocity_noise:
            out += self.rng.normal(0.0, self.spec.velocity_noise, self.n)

    def _estimated_velocity(self, q_meas: np.ndarray, out: np.ndarray) -> None:
        """Finite difference of the measured position, or the mean of the last ``window`` of them."""
        if self._count:
            diff = self._diff
            np.subtract(q_meas, self._q_prev, out=diff)
            diff /= self.spec.dt
        else:  # first sample: the initial velocity (the estimator starts at rest in q0)
            diff = self._diffs[-1]
        if self.estimator.kind == "finite_difference":
            out[:] = diff
        else:
            window = self.estimator.window
            self._diffs[self._count % window] = diff
            np.add.reduce(self._diffs, axis=0, out=out)  # = self._diffs.mean(axis=0), bitwise
            out /= window
        self._q_prev[:] = q_meas
        self._count += 1

    def _current(self, current: np.ndarray, out: np.ndarray) -> None:
        out[:] = current
        if self.spec.current_noise:
            out += self.rng.normal(0.0, self.spec.current_noise, self.n)
        if self.hide_current:
            out[:] = np.nan
