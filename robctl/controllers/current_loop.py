"""Any torque controller on a motor-driven robot: a PI current loop around it.

A torque controller's command τ (N·m) becomes a desired armature current
and a voltage through the nominal motor model of seed
004_7707b4f7c75821ae.txt eq. (2)-(3) (τ = N K_T I, L İ + R I + N K_B q̇ = v)::

    I* = sat(τ / (N K_T0), ±τ_max / (N K_T0))
    v  = R0 I* + N K_B0 q̇ + kp (I* − I) + ki ∫ (I* − I) dt

the steady-state feedforward of eq. (2) (R0 I* balances the resistive drop,
N K_B0 q̇ the back-EMF, from the measured q̇) plus PI feedback on the
current error; the classical cascade (robctl's choice: the seed uses no
inner current loop; it is what lets every torque baseline run on an RLED
plant). The integral is frozen while the voltage saturates (conditional
integration). With a torque limit τ_max (``ctx.torque_limit``) the desired
current is limited to the drive's current limit, nominally τ_max / (N K_T0)
(robctl.motors, "Actuator limits"), so the PI loop does not chase a
current the drive will not deliver. The wrapper presents the inner controller's parameters,
signals (and their units), constants, state box, ultimate bound and perturbation bound as its
own, each delegated explicitly, adds the signal ``current_des`` (I*, A), and exposes the inner
torque as ``torque_command`` (logged as ``/tau_command``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SpecError
from ..offline_bounds import StateBox
from .base import Controller, ControllerContext, Measurement, ReferenceSample


class CurrentLoop(Controller):
    """v = R0 I* + N K_B0 q̇ + kp (I* − I) + ki ∫(I* − I) dt, I* = sat(τ/(N K_T0)), V (seed 004 eq. (2)-(3))."""

    command_kind = "voltage"

    def __init__(self, inner: Controller, ctx: ControllerContext) -> None:
        spec = inner.params.current_loop
        if spec is None or ctx.motors is None:
            raise ValueError("CurrentLoop needs a current_loop spec and a motor-driven robot")
        super().__init__(inner.params, ctx)
        self.inner = inner
        self.bounds_perturbation = inner.bounds_perturbation
        self.measures = tuple(dict.fromkeys((*inner.measures, "q", "dq", "current")))
        self.description = inner.description
        self.constant_units = {**inner.constant_units, "current_loop_kp": "V/A", "current_loop_ki": "V/(A*s)"}
        self.state_box_covers_ddq = inner.state_box_covers_ddq
        self.ultimate_signal, self.ultimate_bound = inner.ultimate_signal, inner.ultimate_bound
        self.bound_method = inner.bound_method
        motors = ctx.motors
        self.kp, self.ki = spec.kp, spec.ki
        self.kt, self.kb, self.R = motors.torque_constant, motors.emf_constant, motors.R.copy()
        self.voltage_limit = motors.voltage_limit
        self.torque_command = inner.command
        self.current_limit = ctx.torque_limit / self.kt  # nominal I_max, A (inf: none)
        self._current_floor = -self.current_limit
        self.limit_current = bool(np.any(np.isfinite(self.current_limit)))
        self.signals = dict(inner.signals)
        self._out.signals = self.signals
        self.current_des = self.add_signal("current_des", (self.n,))
        self.signal_units = {**inner.signal_units, "current_des": "A"}
        self._error = np.zeros(self.n)

    def reset(self) -> None:
        """Reset the inner controller; the current integral starts at zero."""
        self.inner.reset()
        self.state = {"integral": np.zeros(self.n)}

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        tau = self.inner.step(t, meas, ref).command
        np.divide(tau, self.kt, out=self.current_des)
        if self.limit_current:
            np.clip(self.current_des, self._current_floor, self.current_limit, out=self.current_des)
        np.subtract(self.current_des, meas.current, out=self._error)
        integral = self.state["integral"]
        v = self.command
        np.multiply(self.R, self.current_des, out=v)
        v += self.kb * meas.dq
        v += self.kp * self._error
        v += self.ki * integral
        free = np.abs(v) < self.voltage_limit
        integral[free] += self.ctx.dt * self._error[free]

    def constants(self) -> dict[str, Any]:
        """The inner controller's constants plus the current-loop gains."""
        return {**self.inner.constants(), "current_loop_kp": self.kp, "current_loop_ki": self.ki}

    def state_box(self) -> StateBox | None:
        """The inner controller's."""
        return self.inner.state_box()

    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The inner controller's."""
        return self.inner.perturbation_point()


def adapt_to_actuators(controller: Controller, ctx: ControllerContext) -> Controller:
    """The controller to run on the robot of ``ctx``: wrapped in a current loop where needed.

    Raises `SpecError` for a command the robot cannot take: a torque
    controller on a motor-driven robot without ``current_loop``, a voltage
    controller on a torque-driven robot, or ``current_loop`` where it has no
    meaning.
    """
    loop = controller.params.current_loop
    name = ctx.robot.name
    if controller.command_kind == "voltage":  # on a motor-driven robot (the Controller base checks)
        if loop is not None:
            raise SpecError("current_loop is for torque controllers; this one commands voltages",
                            path="current_loop")
        return controller
    if ctx.motors is None:
        if loop is not None:
            raise SpecError(f"robot {name} is torque-driven (no sidecar `motors:`): remove current_loop",
                            path="current_loop")
        return controller
    if loop is None:
        raise SpecError(f"robot {name} is driven by DC motors and {controller.params.kind} commands "
                        "torques: give `current_loop: {kp: ..., ki: ...}` (V/A, V/(A·s))")
    return CurrentLoop(controller, ctx)
