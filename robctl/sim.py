"""Closed-loop simulation: fixed-step RK4 of the true plant, controller under zero-order hold.

Per controller sample k (t_k = k·dt): the sensors measure the true state,
the disturbance d_k is evaluated (and held over the sample), the controller
computes its command, the actuators saturate it, the row is logged, and the
plant is integrated over [t_k, t_k + dt] with ``substeps`` RK4 steps of
``M(q)q̈ + C q̇ + g + f(q̇) = τ + d`` (Pinocchio ABA, armature included;
`robctl.integrators.RK4`). That plant comes from one factory,
`robctl.plant.build_plant`: the spec's ``unmodelled:`` section (delays,
actuator lag, plant-only friction, elastic joints, MuJoCo) changes the
object integrated and what the sensors read (``q_sensed``, ``v_sensed``),
never the loop. ‖q̇‖ above ``simulation.velocity_limit`` ends the
run as ``diverged``, and so does lost tracking: a tracking error norm
‖q_d − q‖ above ``simulation.max_error`` (rad) or a non-finite state.
SIGINT and SIGTERM end it as ``interrupted`` (`robctl.interrupts`). The
simulator never raises for any of these.

The simulator takes a built `robctl.experiment.Experiment` and never reads
the spec: sensors, disturbances and run limits come from the experiment's
`robctl.experiment.SimulationSetup`, which hands each run a fresh sensor
model and fresh disturbances (their noise streams from the start).

A motor-driven robot (`Experiment.plant_motors`) is commanded in armature
voltage: the command is saturated at the motors' voltage limits, the
voltage disturbance d₂ is added, and (q, q̇, I) are integrated together
from I(0) = ``initial.current`` (`robctl.motors.ElectromechanicalRK4`, seed
004_7707b4f7c75821ae.txt eq. (1)-(3)), the current held within the drive's
current limit τ_max / (N K_T) where a torque limit is given (robctl.motors,
"Actuator limits"); the logged torque is N K_T I at the sample.

The loop is the hot path of every run: per sample it makes a fixed, small
number of numpy calls into preallocated buffers and skips what the
experiment does not need (no disturbance, no limits, no bound to check).
benchmarks/sim_speed.py measures it against a bare Pinocchio loop.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from .bounds import passivity_torque
from .controllers import BoundingController, Controller, Measurement, ReferenceSample
from .experiment import Experiment
from .integrators import RK4, InPlaceFriction
from .interrupts import StopRequest, stop_on_signals
from .motors import ElectromechanicalRK4
from .plant import build_plant
from .robots import Dynamics
from .runlog import CHUNK_ROWS
from .status import RunStatus

__all__ = ["RK4", "SimResult", "simulate"]

#: Rows between run-file flushes: the run file's chunk length, so that each gzip-compressed
#: chunk is written once, complete (a flush of a partly filled chunk compresses it again at
#: every later flush: twice the file-writing time at 2000 rows).
FLUSH_EVERY = CHUNK_ROWS
PROGRESS_EVERY = 200  # rows between progress callbacks


@dataclass
class SimResult:
    """How a simulation ended."""

    status: RunStatus  # ok | diverged | interrupted
    n_rows: int
    wall_time_s: float
    diverged_at_s: float | None = None
    reason: str = ""


def simulate(
    exp: Experiment,
    controller: Controller,
    buffers: dict[str, np.ndarray],
    flush: Callable[[int], None] = lambda k: None,
    progress: Callable[[int, int], None] | None = None,
    stop: StopRequest | None = None,
) -> SimResult:
    """Run the closed loop of ``exp`` with ``controller``, writing rows into ``buffers``.

    ``buffers`` maps run-log series names to preallocated (N, ...) arrays
    (see `series_layout`); ``flush(k)`` is called every `FLUSH_EVERY` rows.
    Rows of series the run leaves constant (the disturbance when there is
    none, the saturation flags without limits) are set once, up front.
    ``stop`` is the caller's `StopRequest` (checked once per sample); without
    one, SIGINT and SIGTERM are caught for the duration of the call.
    """
    setup, n, dt = exp.setup, exp.robot.n, exp.dt
    drive = (_MotorDrive if exp.plant_motors is not None else _TorqueDrive)(exp, controller, buffers)
    q, v = drive.q, drive.v  # views of the integrated state, updated in place
    q_sensed, v_sensed = drive.q_sensed, drive.v_sensed  # what the sensors read (q, v unless delayed or motor-side)
    sensors = setup.sensors(controller.tags.capability.measures)  # fresh per run: its noise stream starts over
    disturbance = setup.disturbance()
    d = disturbance.out  # zero unless active
    buffers["disturbance"][:] = 0.0
    reference = _ReferenceRows(exp)
    sample = reference.sample
    e, de = np.zeros(n), np.zeros(n)  # tracking error q_d − q, q̇_d − q̇ (error-dependent disturbances)
    need_error = disturbance.active or drive.needs_error
    signal_buffers = [
        (buffers[f"controller/{name}"], value)
        for name, value in controller.signals.items()
        if f"controller/{name}" in buffers
    ]
    bound_log = _BoundLog(exp, controller, buffers) if isinstance(controller, BoundingController) else None
    step_time, d_log = buffers["controller/step_time_s"], buffers["disturbance"]
    q_log, dq_log = buffers["q"], buffers["dq"]
    qm_log, dqm_log, taum_log = buffers["q_meas"], buffers["dq_meas"], buffers["tau_meas"]
    vlimit, max_error = setup.limits.velocity_limit, setup.limits.max_error
    vlimit2, max_error2 = vlimit * vlimit, max_error * max_error
    times, clock = exp.time, _time.perf_counter
    step, measure, load_reference = controller.step, sensors.measure, reference.load
    sample_torque, apply, integrate = drive.sample_torque, drive.apply, drive.integrate
    controller.reset()
    sensors.reset(q_sensed, v_sensed)
    start = clock()
    k = 0
    with stop_on_signals() if stop is None else nullcontext(stop) as interrupted:
        try:
            for k in range(exp.n_samples):
                if interrupted.is_set():
                    return SimResult(RunStatus.INTERRUPTED, k, clock() - start, None, interrupted.reason)
                t = times[k]
                load_reference(k)
                np.subtract(sample.q, q, out=e)
                error2 = e.dot(e)
                if not error2 <= max_error2:  # NaN fails too
                    return SimResult(
                        RunStatus.DIVERGED, k, clock() - start, float(t), _lost_tracking(error2, max_error)
                    )
                q_log[k], dq_log[k] = q, v
                meas = measure(q_sensed, v_sensed, sample_torque(), drive.current)
                qm_log[k], dqm_log[k], taum_log[k] = meas.q, meas.dq, meas.tau
                if need_error:
                    np.subtract(sample.dq, v, out=de)
                if disturbance.active:
                    d = disturbance(k, t, e, de)
                    d_log[k] = d
                t0 = clock()
                out = step(t, meas, sample)
                step_time[k] = clock() - t0
                apply(k, t, out.command, meas, e, de)
                for buf, value in signal_buffers:
                    buf[k] = value
                if bound_log is not None:
                    bound_log(k, d)
                integrate(d if disturbance.active else None)
                speed2 = v.dot(v)
                if not speed2 <= vlimit2:  # NaN fails too; a non-finite q fails the next sample's error check
                    why = f"‖q̇‖ > {vlimit:g} rad/s" if math.isfinite(speed2) else _lost_tracking(math.nan, max_error)
                    return SimResult(RunStatus.DIVERGED, k + 1, clock() - start, float(t + dt), why)
                if (k + 1) % FLUSH_EVERY == 0:
                    flush(k + 1)
                if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
                    progress(k + 1, exp.n_samples)
        except KeyboardInterrupt:  # raised by code that runs its own SIGINT handler
            interrupted.set("SIGINT")
            return SimResult(RunStatus.INTERRUPTED, k, clock() - start, None, interrupted.reason)
    if interrupted.is_set():
        return SimResult(RunStatus.INTERRUPTED, exp.n_samples, clock() - start, None, interrupted.reason)
    if progress is not None:
        progress(exp.n_samples, exp.n_samples)
    return SimResult(RunStatus.OK, exp.n_samples, clock() - start)


def _lost_tracking(error2: float, max_error: float) -> str:
    """The ``reason`` of a run that lost tracking, from ‖e‖² (rad², NaN: a non-finite state)."""
    if not math.isfinite(error2):
        return "lost tracking (non-finite state)"
    return f"lost tracking (‖e‖ = {math.sqrt(error2):.3g} rad > simulation.max_error = {max_error:g} rad)"


class _ReferenceRows:
    """The reference as one (N, 4n) table; `load(k)` refills `sample` with row k.

    `sample` is one `ReferenceSample` whose q, dq, ddq, dddq (n,) are views
    of a buffer refilled in place each sample (like `Measurement`): one copy
    per sample instead of four views and a new object.
    """

    def __init__(self, exp: Experiment) -> None:
        ref, n = exp.reference, exp.robot.n
        self.rows = np.concatenate([ref.q, ref.dq, ref.ddq, ref.dddq], axis=1)
        self.buffer = np.zeros(4 * n)
        self.sample = ReferenceSample(*(self.buffer[i * n : (i + 1) * n] for i in range(4)))

    def load(self, k: int) -> None:
        """Refill `sample` with the reference at sample k."""
        self.buffer[:] = self.rows[k]


class _TorqueDrive:
    """Torque actuators and the true plant over one run.

    Saturates the command at the torque limits (`SimulationLimits.torque_limit`,
    where finite), logs ``tau_command``, ``tau`` (the applied
    torque) and ``saturated``, and integrates the plant under the applied
    torque plus the disturbance. The plant is `robctl.plant.build_plant`'s
    (the rigid-body RK4 without an ``unmodelled:`` section); the sensors read
    its ``q_sensed``, ``v_sensed`` (delayed or motor-side where the section says so).
    """

    needs_error = False
    current = None

    def __init__(self, exp: Experiment, controller: Controller, buffers: dict[str, np.ndarray]) -> None:
        n = exp.robot.n
        # rigid, elastic or MuJoCo, with delays and lag (robctl.plant)
        self.plant = build_plant(exp.plant, exp.dt / exp.substeps, exp.unmodelled)
        self.plant.reset(exp.q0, exp.dq0)
        self.q, self.v = self.plant.q, self.plant.v
        self.q_sensed, self.v_sensed = self.plant.q_sensed, self.plant.v_sensed
        self.substeps = exp.substeps
        self.tau = np.zeros(n)  # applied over the current sample, N·m
        limit = exp.setup.limits.torque_limit
        self.upper, self.lower = limit, -limit
        self.limited = bool(np.any(np.isfinite(limit)))
        self.commanded, self.applied, self.saturated = buffers["tau_command"], buffers["tau"], buffers["saturated"]
        if not self.limited:
            self.saturated[:] = 0.0

    def sample_torque(self) -> np.ndarray:
        """The torque applied over the last interval (n,) N·m, what the torque sensor sees."""
        return self.tau

    def apply(self, k: int, t: float, command: np.ndarray, meas: Measurement, e: np.ndarray, de: np.ndarray) -> None:
        """Saturate and log the commanded torque (n,) N·m of sample k."""
        self.commanded[k] = command
        tau = self.tau
        if self.limited:
            np.minimum(command, self.upper, out=tau)
            np.maximum(tau, self.lower, out=tau)
            np.not_equal(tau, command, out=self.saturated[k])
        else:
            tau[:] = command
        self.applied[k] = tau

    def integrate(self, d: np.ndarray | None) -> None:
        """Advance the plant over one sample under τ (+ d (n,) N·m at the joint, if given)."""
        tau, step = self.tau, self.plant.step
        for _ in range(self.substeps):
            step(tau, d)


class _MotorDrive:
    """Voltage, current and d₂ of a motor-driven plant over one run (seed 004 eq. (2)-(3)).

    Holds the armature current I (n,) A (``initial.current`` at t = 0; a view
    of the integrated state), saturates the commanded voltage at the motors'
    limits and holds the current within the current limit
    (`SimulationLimits.voltage_limit` and ``current_limit``; a sample
    where either acts is flagged in ``saturated``), adds the voltage
    disturbance d₂ and logs
    ``current``, ``voltage``, ``voltage_command``, ``voltage_disturbance``,
    ``current_meas``, ``saturated``, ``tau`` (N K_T I at the sample) and
    ``tau_command`` (the torque a current-loop wrapper requested, else N K_T I).
    """

    def __init__(self, exp: Experiment, controller: Controller, buffers: dict[str, np.ndarray]) -> None:
        n, motors, limits = exp.robot.n, exp.plant_motors, exp.setup.limits
        self.integrator = ElectromechanicalRK4(exp.plant, motors, exp.dt / exp.substeps, limits.current_limit)
        self.integrator.reset(exp.q0, exp.dq0, np.zeros(n) if exp.current0 is None else exp.current0)
        self.current_limited = self.integrator.current_limit is not None
        self._saturated_row = None
        self.q, self.v, self.current = self.integrator.q, self.integrator.v, self.integrator.current
        self.q_sensed, self.v_sensed = self.q, self.v
        self.substeps = exp.substeps
        self.kt = motors.torque_constant
        self.tau = np.zeros(n)
        self.voltage = np.zeros(n)
        self.plant_voltage = np.zeros(n)
        limit = limits.voltage_limit
        self.upper, self.lower = limit, -limit
        self.limited = bool(np.any(np.isfinite(limit)))
        self.d2 = exp.setup.voltage_disturbance()
        self.needs_error = self.d2.active
        self.torque_command = controller.torque_command
        self.logs = (
            buffers["current"],
            buffers["voltage"],
            buffers["voltage_command"],
            buffers["voltage_disturbance"],
            buffers["saturated"],
            buffers["tau_command"],
            buffers["current_meas"],
            buffers["tau"],
        )
        buffers["voltage_disturbance"][:] = 0.0
        if not (self.limited or self.current_limited):
            buffers["saturated"][:] = 0.0

    def sample_torque(self) -> np.ndarray:
        """The motor torque N K_T I (n,) N·m at the sample."""
        return np.multiply(self.kt, self.current, out=self.tau)

    def apply(self, k: int, t: float, command: np.ndarray, meas: Measurement, e: np.ndarray, de: np.ndarray) -> None:
        """Saturate and log the commanded voltage (n,) V of sample k; add d₂ for the plant.

        ``meas.current`` is the controller's current measurement (A), ``e``
        and ``de`` the tracking error (rad, rad/s) for error-dependent d₂.
        """
        current_log, voltage_log, command_log, d2_log, saturated, tau_command, measured_log, applied = self.logs
        current_log[k], command_log[k], measured_log[k], applied[k] = self.current, command, meas.current, self.tau
        if self.limited:
            np.clip(command, self.lower, self.upper, out=self.voltage)
            np.not_equal(self.voltage, command, out=saturated[k])
        else:
            self.voltage[:] = command
            if self.current_limited:
                saturated[k] = 0.0
        if self.current_limited:  # integrate() adds the current limit's flags
            self._saturated_row = saturated[k]
        voltage_log[k] = self.voltage
        tau_command[k] = self.tau if self.torque_command is None else self.torque_command
        if self.d2.active:
            d2 = self.d2(k, t, e, de)
            d2_log[k] = d2
            np.add(self.voltage, d2, out=self.plant_voltage)
        else:
            self.plant_voltage[:] = self.voltage

    def integrate(self, d: np.ndarray | None) -> None:
        """Advance (q, q̇, I) over one sample under the held voltage (and joint torque d (n,) N·m)."""
        if self.current_limited:
            row, at_limit = self._saturated_row, self.integrator.at_limit
            for _ in range(self.substeps):
                self.integrator.step(self.plant_voltage, d)
                np.logical_or(row, at_limit, out=row)
            return
        for _ in range(self.substeps):
            self.integrator.step(self.plant_voltage, d)


class _BoundLog:
    """Logs a controller's perturbation bound and the true perturbation it bounds.

    The true perturbation at the controller's point (q, q̇, q̇_a, q̈_a)
    (`BoundingController.perturbation_point`) is
    ``w = P_plant − P_nominal − d`` with ``P = M(q) q̈_a + C(q, q̇) q̇_a + g(q) + f(q̇)``
    (seed 001 eq. (23)), each P by polarisation of Pinocchio's RNEA
    (`robctl.bounds.passivity_torque`, three Pinocchio calls; equal to the
    matrix form `Dynamics.passivity_inverse_dynamics` to rounding), NaN when
    the controller reports no point.
    """

    def __init__(self, exp: Experiment, controller: Controller, buffers: dict[str, np.ndarray]) -> None:
        n = exp.robot.n
        self.controller = controller
        self.plant = _PassivityTorque(exp.plant)
        self.nominal = _PassivityTorque(exp.nominal)
        self.lower, self.upper = controller.perturbation_lower, controller.perturbation_upper
        self.lower_log, self.upper_log = buffers["perturbation/lower"], buffers["perturbation/upper"]
        self.true_log = buffers["perturbation/true"]
        self._p_nominal = np.zeros(n)

    def __call__(self, k: int, d: np.ndarray) -> None:
        """Log row k: the bound and w (n,) N·m under the disturbance d (n,) N·m of the sample."""
        self.lower_log[k], self.upper_log[k] = self.lower, self.upper
        point = self.controller.perturbation_point()
        if point is None:
            self.true_log[k] = np.nan
            return
        w = self.true_log[k]
        self.plant(point, w)
        w -= self.nominal(point, self._p_nominal)
        w -= d


class _PassivityTorque:
    """P = M(q) q̈_a + C(q, q̇) q̇_a + g(q) + f(q̇) (n,) N·m of one model, into a buffer."""

    def __init__(self, model: Dynamics) -> None:
        self.model, self.data = model.model, model.data
        self.friction = InPlaceFriction(model)
        self._work = np.zeros((model.n, 4))

    def __call__(self, point: tuple[np.ndarray, ...], out: np.ndarray) -> np.ndarray:
        """P at point = (q, q̇, q̇_a, q̈_a), each (n,), into ``out``."""
        q, v, v_a, a_a = point
        passivity_torque(self.model, self.data, q, v, v_a, a_a, out, self._work)
        if self.friction.active:
            out += self.friction(v)
        return out
