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
current the drive will not deliver. The wrapper forwards one object, the inner controller: its tags (with
``command_kind = "voltage"``, the channels the loop reads and the loop's
constant units added, `dataclasses.replace`), parameters, signals and their
units, constants, state box and, for a `BoundingController`, its bound and
perturbation point (`BoundingCurrentLoop`). It adds the signal
``current_des`` (I*, A) and exposes the inner torque as ``torque_command``
(logged as ``/tau_command``). Its per-run state holds the inner controller's
and the current integral.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SpecError
from ..offline_bounds import StateBox
from .base import (
    BoundingController,
    CapabilityTags,
    Controller,
    ControllerContext,
    ControllerTags,
    Measurement,
    ReferenceSample,
)

LOOP_CONSTANT_UNITS = {"current_loop_kp": "V/A", "current_loop_ki": "V/(A*s)"}
"""Units of the constants the current loop adds."""


@dataclass(slots=True)
class CurrentLoopState:
    """Per-run state of `CurrentLoop`: the inner controller's state and ∫(I* − I) dt (n,) A·s."""

    inner: Any
    integral: np.ndarray


def loop_tags(inner: ControllerTags) -> ControllerTags:
    """The tags of a current loop around a controller with tags ``inner``.

    A voltage command; the channels the inner controller reads plus q, q̇
    and the current; the inner constant units plus the loop's gains.
    """
    measures = tuple(dict.fromkeys((*inner.capability.measures, "q", "dq", "current")))
    return inner.replace(
        capability={"command_kind": "voltage", "measures": measures},
        logging={"constant_units": {**inner.logging.constant_units, **LOOP_CONSTANT_UNITS}},
    )


class CurrentLoop(Controller):
    """v = R0 I* + N K_B0 q̇ + kp (I* − I) + ki ∫(I* − I) dt, I* = sat(τ/(N K_T0)), V (seed 004 eq. (2)-(3))."""

    tags = ControllerTags(
        description="PI current loop around a torque controller (seed 004 eq. (2)-(3))",
        capability=CapabilityTags(command_kind="voltage"),
    )

    def __init__(self, inner: Controller, ctx: ControllerContext) -> None:
        spec = inner.params.current_loop
        if spec is None or ctx.motors is None:
            raise ValueError("CurrentLoop needs a current_loop spec and a motor-driven robot")
        self.tags = loop_tags(inner.tags)
        super().__init__(inner.params, ctx)
        self.inner = inner
        motors = ctx.motors
        self.kp, self.ki = spec.kp, spec.ki
        self.kt, self.kb, self.R = motors.torque_constant, motors.emf_constant, motors.R.copy()
        self.voltage_limit = motors.voltage_limit
        self.dt = ctx.dt
        self.torque_command = inner.command
        self.current_limit = ctx.torque_limit / self.kt  # nominal I_max, A (inf: none)
        self._current_floor = -self.current_limit
        self.limit_current = bool(np.any(np.isfinite(self.current_limit)))
        for name, buf in inner.signals.items():
            if not isinstance(self, BoundingController) or name not in self.BOUND_SIGNALS:
                self.add_signal(name, unit=inner.signal_units[name], buffer=buf)
        if isinstance(self, BoundingController):
            assert isinstance(inner, BoundingController)
            self.add_bound(inner.perturbation_lower, inner.perturbation_upper, inner.tags.theory.bound_method)
        self.current_des = self.add_signal("current_des", (self.n,), unit="A")
        self._error, self._term, self._step = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        self._free, self._held = np.zeros(self.n, dtype=bool), np.zeros(self.n, dtype=bool)

    def initial_state(self) -> CurrentLoopState:
        """The inner controller's initial state; the current integral at zero."""
        return CurrentLoopState(inner=self.inner.initial_state(), integral=np.zeros(self.n))

    def reset(self) -> None:
        """Reset the inner controller, then the current integral (one state object holding both)."""
        self.inner.reset()
        self.state = CurrentLoopState(inner=self.inner.state, integral=np.zeros(self.n))

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        tau = self.inner.step(t, meas, ref).command
        np.divide(tau, self.kt, out=self.current_des)
        if self.limit_current:  # sat(): np.clip's operations, without its temporaries
            np.maximum(self.current_des, self._current_floor, out=self.current_des)
            np.minimum(self.current_des, self.current_limit, out=self.current_des)
        error, term = self._error, self._term
        np.subtract(self.current_des, meas.current, out=error)
        integral = self.state.integral
        v = self.command
        np.multiply(self.R, self.current_des, out=v)
        v += np.multiply(self.kb, meas.dq, out=term)
        v += np.multiply(self.kp, error, out=term)
        v += np.multiply(self.ki, integral, out=term)
        free = np.less(np.abs(v, out=term), self.voltage_limit, out=self._free)  # conditional integration:
        step = np.multiply(self.dt, error, out=self._step)  # dt (I* − I) where |v| is
        np.copyto(step, 0.0, where=np.logical_not(free, out=self._held))  # below the limit, else 0
        integral += step

    def constants(self) -> dict[str, Any]:
        """The inner controller's constants plus the current-loop gains."""
        return {**self.inner.constants(), "current_loop_kp": self.kp, "current_loop_ki": self.ki}

    def state_box(self) -> StateBox | None:
        """The inner controller's."""
        return self.inner.state_box()


class BoundingCurrentLoop(CurrentLoop, BoundingController):
    """A `CurrentLoop` around a `BoundingController`: its bound and perturbation point are the inner one's."""

    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The inner controller's."""
        return self.inner.perturbation_point()


def current_loop(inner: Controller, ctx: ControllerContext) -> CurrentLoop:
    """A current loop around ``inner``: a `BoundingCurrentLoop` when ``inner`` bounds its perturbation."""
    return (BoundingCurrentLoop if isinstance(inner, BoundingController) else CurrentLoop)(inner, ctx)


def adapt_to_actuators(controller: Controller, ctx: ControllerContext) -> Controller:
    """The controller to run on the robot of ``ctx``: wrapped in a current loop where needed.

    Raises `SpecError` for a command the robot cannot take: a torque
    controller on a motor-driven robot without ``current_loop``, a voltage
    controller on a torque-driven robot, or ``current_loop`` where it has no
    meaning.
    """
    loop = controller.params.current_loop
    name = ctx.robot.name
    if controller.tags.capability.command_kind == "voltage":  # on a motor-driven robot (the Controller base checks)
        if loop is not None:
            raise SpecError("current_loop is for torque controllers; this one commands voltages", path="current_loop")
        return controller
    if ctx.motors is None:
        if loop is not None:
            raise SpecError(
                f"robot {name} is torque-driven (no sidecar `motors:`): remove current_loop", path="current_loop"
            )
        return controller
    if loop is None:
        raise SpecError(
            f"robot {name} is driven by DC motors and {controller.params.kind} commands "
            "torques: give `current_loop: {kp: ..., ki: ...}` (V/A, V/(A·s))"
        )
    return current_loop(controller, ctx)
