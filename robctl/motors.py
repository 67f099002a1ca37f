"""Brushed DC motors: the sidecar ``motors:`` section, motor parameters, their uncertainty, the plant step.

A rigid-link electrically driven (RLED) robot obeys, per joint
(seed 004_7707b4f7c75821ae.txt, eq. (1)-(3), with a gear ratio N added)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) + f(q̇) = τ + d₁ ,    τ = N K_T I
    L İ + R I + N K_B q̇ = v + d₂

I (A) the armature current, v (V) the armature voltage, d₂ (V) a voltage
disturbance. With N = 1 (direct drive) these are exactly the seed's
equations; with a gear the motor turns N times faster than the link, so the
back-EMF is ``N K_B q̇`` and the link torque ``N K_T I`` (the reflected
rotor inertia stays the sidecar's ``armature``).

Parameter layout. The motor parameters are kept out of the rigid-body vector
``theta`` (whose layout the regressors, identification and the zonotope
algebra rely on) in their own vector::

    phi = [R (n), L (n), K_B (n), K_T (n)]        Ω, H, V·s/rad, N·m/A

(gear ratios and voltage limits are known constants, not parameters). Their
uncertainty is a small interval box `MotorBox` (centre ± radius per
coordinate), carried by `robctl.uncertainty.UncertaintySet.motors`; its
generator coefficients (one per coordinate with a non-zero radius) come
after those of the parameter zonotope wherever a spec lists coefficients
(``plant: {vertex: [...]}``), so the whole set is the product
``theta-zonotope × motor box``.

The plant step `ElectromechanicalRK4` integrates (q, q̇, I) jointly with
classical RK4; the simulator picks enough substeps for the electrical time
constant L/R (`substeps_for_motors`). The armature current starts at
``initial.current`` (default 0 A).

Actuator limits. The voltage limit |v| ≤ v_max is the sidecar motor's
``voltage_limit``, or ``actuators.voltage_limit`` (per joint) when given; the
command is clipped to it. A torque limit τ_max (sidecar ``torque_limit`` or
``actuators.torque_limit``) has no voltage meaning: on a motor-driven robot
robctl reads it as the drive's current limit

    I_max = τ_max / (N K_T)        (true K_T of the plant)

so that the link torque N K_T I never exceeds τ_max, as on a torque-driven
robot. The drive is an ideal current limiter: while |I| = I_max and the
applied voltage would drive |I| further up, it lowers the terminal voltage
to hold the current (İ = 0, i.e. v_terminal = R I + N K_B q̇ − d₂); the
current is clipped to ±I_max after each RK4 step (the switching makes that
step first-order accurate, as any limiter does). ``/voltage`` logs the
voltage after the voltage limit, not the lowered terminal voltage;
``/saturated`` flags samples where either limit acted. Without a torque
limit (the default for ``rled1``) there is no current limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from pydantic import Field, ValidationError

from .broadcast import PerJointInterval, per_joint_intervals
from .errors import SpecError
from .kernels.friction import InPlaceFriction
from .kernels.rk4 import StageTable
from .robots import Dynamics, Robot
from .schema import SpecModel

MOTOR_PARAM_NAMES = ("R", "L", "K_B", "K_T")
#: RK4 steps per electrical time constant L/R (accuracy ~1e-6 per step at 0.2 L/R).
STEPS_PER_TIME_CONSTANT = 5
#: Longest RK4 step accepted, in electrical time constants (an explicit ``substeps``).
MAX_STEP_TIME_CONSTANTS = 1.0


class MotorSpec(SpecModel):
    """One joint's brushed DC motor in the sidecar ``motors:`` section (seed 004 eq. (2)-(3))."""

    R: float = Field(gt=0, description="armature resistance, Ω")
    L: float = Field(gt=0, description="armature inductance, H")
    K_B: float = Field(gt=0, description="back-EMF constant (motor side), V·s/rad")
    K_T: float = Field(gt=0, description="torque constant (motor side), N·m/A")
    gear_ratio: float = Field(1.0, gt=0, description="motor turns per link turn N (1: direct drive)")
    voltage_limit: float | None = Field(None, gt=0, description="|v| limit, V (none: unlimited)")


@dataclass(frozen=True)
class MotorParameters:
    """Motor parameters of every joint, arrays of shape (n,).

    Attributes
    ----------
    R, L, K_B, K_T : ndarray, shape (n,)
        Ω, H, V·s/rad, N·m/A (motor side).
    gear : ndarray, shape (n,)
        Gear ratio N (known, not uncertain).
    voltage_limit : ndarray, shape (n,)
        |v| limits, V (inf where none).
    """

    R: np.ndarray
    L: np.ndarray
    K_B: np.ndarray
    K_T: np.ndarray
    gear: np.ndarray
    voltage_limit: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.R.size

    @property
    def torque_constant(self) -> np.ndarray:
        """Link-side torque per ampere N·K_T (n,), N·m/A."""
        return self.gear * self.K_T

    @property
    def emf_constant(self) -> np.ndarray:
        """Link-side back-EMF per link speed N·K_B (n,), V·s/rad."""
        return self.gear * self.K_B

    @property
    def time_constant(self) -> np.ndarray:
        """Electrical time constants L/R (n,), s."""
        return self.L / self.R

    def vector(self) -> np.ndarray:
        """phi = [R, L, K_B, K_T] (4n,) in the layout of the module docstring."""
        return np.concatenate([self.R, self.L, self.K_B, self.K_T])

    def with_vector(self, phi: np.ndarray) -> MotorParameters:
        """Same gears and limits, parameters from phi (4n,)."""
        phi = np.asarray(phi, dtype=float)
        n = self.n
        if phi.shape != (4 * n,):
            raise ValueError(f"motor parameter vector has shape {phi.shape}, expected ({4 * n},)")
        R, L, K_B, K_T = (phi[i * n : (i + 1) * n].copy() for i in range(4))
        return MotorParameters(R, L, K_B, K_T, self.gear.copy(), self.voltage_limit.copy())

    def current_derivative(self, current: np.ndarray, dq: np.ndarray, voltage: np.ndarray) -> np.ndarray:
        """İ (n,) A/s = (v − R I − N K_B q̇) / L: seed 004 eq. (2) (v includes d₂)."""
        return (voltage - self.R * current - self.emf_constant * dq) / self.L


def motor_param_names(joint_names: list[str]) -> list[str]:
    """Names of the phi entries: ``joint1.R``, …, ``joint1.K_T``, … (layout order)."""
    return [f"{j}.{kind}" for kind in MOTOR_PARAM_NAMES for j in joint_names]


def robot_motors(robot: Robot) -> MotorParameters | None:
    """The motors a robot's sidecar declares (validated), or None for a torque-driven robot.

    Every joint needs a motor; the sidecar maps joint name → `MotorSpec`.
    """
    raw = robot.sidecar.motors
    if raw is None:
        return None
    specs: dict[str, MotorSpec] = {}
    for joint, value in raw.items():
        if joint not in robot.joint_names:
            raise SpecError(
                f"unknown joint {joint!r} (joints: {', '.join(robot.joint_names)})",
                path=f"motors.{joint}",
                file=_sidecar_file(robot),
            )
        try:
            specs[joint] = MotorSpec.model_validate(value)
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(x) for x in (joint, *first["loc"]))
            raise SpecError(first["msg"], path=f"motors.{where}", file=_sidecar_file(robot)) from None
    missing = [j for j in robot.joint_names if j not in specs]
    if missing:
        raise SpecError(
            f"joint {missing[0]!r} has no motor: a motor-driven robot needs one per joint",
            path="motors",
            file=_sidecar_file(robot),
        )
    ordered = [specs[j] for j in robot.joint_names]

    def column(attr: str) -> np.ndarray:
        return np.array([getattr(m, attr) for m in ordered], dtype=float)

    limit = np.array([np.inf if m.voltage_limit is None else m.voltage_limit for m in ordered])
    return MotorParameters(column("R"), column("L"), column("K_B"), column("K_T"), column("gear_ratio"), limit)


def _sidecar_file(robot: Robot) -> str:
    return str(robot.urdf_path.with_suffix(".yaml"))


# -- uncertainty ------------------------------------------------------------------


class MotorIntervals(SpecModel):
    """``uncertainty.motors``: intervals on the motor parameters (others stay at the sidecar value).

    ``scale`` puts ± that fraction on every motor parameter first; an explicit
    interval (one ``[lo, hi]`` for all joints or one per joint) then
    replaces that coordinate. Bounds must be positive.
    """

    scale: float | None = Field(None, ge=0, lt=1, description="± fraction on every motor parameter")
    R: PerJointInterval | None = Field(None, description="Ω")
    L: PerJointInterval | None = Field(None, description="H")
    K_B: PerJointInterval | None = Field(None, description="V·s/rad")
    K_T: PerJointInterval | None = Field(None, description="N·m/A")


@dataclass(frozen=True)
class MotorBox:
    """Interval box ``phi ∈ center ± radius`` (4n,) on the motor parameters.

    Each coordinate with a non-zero radius is one generator (coefficient in
    [-1, 1]); `names` lists them in order.
    """

    center: np.ndarray
    radius: np.ndarray
    param_names: tuple[str, ...]

    @property
    def active(self) -> np.ndarray:
        """Indices (k,) of the uncertain coordinates."""
        return np.flatnonzero(self.radius > 0)

    @property
    def k(self) -> int:
        """Number of generators."""
        return int(np.count_nonzero(self.radius > 0))

    @property
    def names(self) -> tuple[str, ...]:
        """Generator names (the uncertain parameters)."""
        return tuple(self.param_names[i] for i in self.active)

    @property
    def lower(self) -> np.ndarray:
        """Lower corner (4n,)."""
        return self.center - self.radius

    @property
    def upper(self) -> np.ndarray:
        """Upper corner (4n,)."""
        return self.center + self.radius

    def point(self, delta: np.ndarray) -> np.ndarray:
        """phi (4n,) at generator coefficients delta (k,)."""
        phi = self.center.copy()
        active = self.active
        phi[active] += self.radius[active] * np.asarray(delta, dtype=float)
        return phi

    def contains(self, phi: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether phi (4n,) lies in the box (relative tolerance)."""
        slack = tol * np.maximum(np.abs(self.center), 1e-12)
        return bool(np.all(np.abs(np.asarray(phi) - self.center) <= self.radius + slack))

    def inflate(self, beta: float) -> MotorBox:
        """The box enlarged about its centre by factor beta."""
        return MotorBox(self.center, beta * self.radius, self.param_names)


def build_motor_box(
    spec: MotorIntervals | None, motors: MotorParameters, joint_names: list[str], path: str = "uncertainty.motors"
) -> MotorBox:
    """The box of ``spec`` around the sidecar motors (a point box when ``spec`` is None)."""
    n = motors.n
    center = motors.vector()
    lo, hi = center.copy(), center.copy()
    if spec is not None and spec.scale:
        lo, hi = center * (1 - spec.scale), center * (1 + spec.scale)
    for i, kind in enumerate(MOTOR_PARAM_NAMES):
        value = None if spec is None else getattr(spec, kind)
        if value is None:
            continue
        intervals = per_joint_intervals(value, n, f"{path}.{kind}")
        lo[i * n : (i + 1) * n], hi[i * n : (i + 1) * n] = intervals[:, 0], intervals[:, 1]
    if np.any(lo <= 0):
        bad = MOTOR_PARAM_NAMES[int(np.flatnonzero(lo <= 0)[0]) // n]
        raise SpecError("motor parameters must stay positive over the whole interval", path=f"{path}.{bad}")
    return MotorBox(0.5 * (lo + hi), 0.5 * (hi - lo), tuple(motor_param_names(joint_names)))


def choose_motor_parameters(
    choice: Any,
    box: MotorBox,
    sidecar_phi: np.ndarray,
    theta_k: int,
    rng: np.random.Generator,
    plant_phi: np.ndarray | None,
    path: str,
) -> np.ndarray:
    """Motor parameters phi (4n,) for a ``plant:`` / ``nominal:`` choice (see `choose_parameters`).

    ``center`` / ``lower`` / ``upper`` / ``random`` apply to the motor box as
    to the zonotope (``random``: uniform, from ``rng``); ``urdf`` is the
    robot's own (sidecar) motors ``sidecar_phi`` (4n,); a fraction scales
    the plant's motors ``plant_phi``; ``vertex`` / ``delta`` take the
    coefficients after the first ``theta_k`` (those of the parameter
    zonotope); ``theta: {joint1.R: …}`` sets named motor parameters of the
    centre; ``payload`` leaves the motors at the centre.
    """
    if isinstance(choice, str):
        if choice == "urdf":
            return np.array(sidecar_phi, dtype=float)
        if choice == "random":
            return box.point(rng.uniform(-1.0, 1.0, box.k))
        coefficient = {"center": 0.0, "lower": -1.0, "upper": 1.0}[choice]
        return box.point(np.full(box.k, coefficient))
    fraction = float(choice) if isinstance(choice, (int, float)) else choice.fraction
    if fraction is not None:
        if plant_phi is None:
            raise SpecError("a fraction is relative to the plant: use it for `nominal`, not `plant`", path=path)
        return fraction * plant_phi
    if choice.theta is not None:
        phi = box.center.copy()
        for name, value in choice.theta.items():
            if name in box.param_names:
                phi[box.param_names.index(name)] = value
        return phi
    coefficients = choice.delta if choice.delta is not None else choice.vertex
    if coefficients is None:  # payload: motors at the centre
        return box.center.copy()
    return box.point(np.asarray(coefficients, dtype=float)[theta_k:])


# -- the plant step --------------------------------------------------------------


class ElectromechanicalRK4:
    """Classical RK4 for (q, q̇, I) of an RLED robot under a held voltage, step h (seed 004 eq. (1)-(3)).

    Mechanical acceleration by Pinocchio ABA of ``N K_T I + d₁ − f(q̇)``,
    current derivative ``İ = (v − R I − N K_B q̇) / L``
    (`MotorParameters.current_derivative`). The state lives in the
    integrator (`q`, `v`, `current`), set by `reset` and advanced in place by
    `step`.

    With a current limit I_max (n,) A (module docstring, "Actuator limits")
    a stage whose |I| is at or beyond I_max has İ set to 0 where it points
    outward, and the current is clipped to ±I_max after the step;
    `at_limit` (n,) bool tells which joints end the step on the limit.

    Written like `robctl.integrators.RK4` (see there): row i of one stage
    table holds ``[q_i, I_i, q̇_i, İ_i, q̈_i]``, so that the stage state
    ``(q_i, I_i, q̇_i) = row[:3n]`` and its derivative
    ``(q̇_i, İ_i, q̈_i) = row[2n:]`` are contiguous views, with the same
    floating-point operations as the textbook formulas.

    Parameters
    ----------
    plant : Dynamics
        True rigid-body dynamics.
    motors : MotorParameters
        True motor parameters.
    h : float
        Step, s.
    current_limit : ndarray, shape (n,), optional
        |I| limit, A (inf where none; None: no limit).
    """

    def __init__(
        self, plant: Dynamics, motors: MotorParameters, h: float, current_limit: np.ndarray | None = None
    ) -> None:
        n = plant.n
        self.model, self.data, self.h = plant.model, plant.data, h
        self.friction = InPlaceFriction(plant)
        self.kt, self.emf, self.R, self.L = motors.torque_constant, motors.emf_constant, motors.R, motors.L
        table = StageTable(n, 5, 3, h)  # row i: [q_i, I_i, v_i, İ_i, a_i]: x_i = row[:3n], k_i = row[2n:]
        self._x, self._k, self._c, self._parts = table.x, table.k, table.c, table.parts
        self._combine = table.combine
        self.state = self._x[0]
        self.q, self.current, self.v = self._parts[0][:3]
        self._tau, self._emf_v = np.zeros(n), np.zeros(n)
        limited = current_limit is not None and bool(np.any(np.isfinite(current_limit)))
        self.current_limit = np.asarray(current_limit, dtype=float) if limited else None
        self._lower_limit = None if self.current_limit is None else -self.current_limit
        self.at_limit = np.zeros(n, dtype=bool)
        self._abs, self._push = np.zeros(n), np.zeros(n)
        self._beyond, self._outward = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)

    def reset(self, q: np.ndarray, v: np.ndarray, current: np.ndarray) -> None:
        """Set the state to q (n,) rad, q̇ (n,) rad/s, I (n,) A."""
        self.q[:], self.v[:], self.current[:] = q, v, current

    def _derivatives(self, stage: tuple[np.ndarray, ...], voltage: np.ndarray, tau_d: np.ndarray | None) -> None:
        """q̈_i and İ_i of one stage into its row."""
        q, current, v, dcurrent, a = stage
        tau = np.multiply(self.kt, current, out=self._tau)  # N K_T I − f(q̇) + d₁
        if self.friction.active:
            tau -= self.friction(v)
        if tau_d is not None:
            tau += tau_d
        a[:] = pin.aba(self.model, self.data, q, v, tau)
        np.multiply(self.R, current, out=dcurrent)  # İ = (v − R I − N K_B q̇) / L
        np.subtract(voltage, dcurrent, out=dcurrent)
        dcurrent -= np.multiply(self.emf, v, out=self._emf_v)
        dcurrent /= self.L
        if self.current_limit is not None:
            self._hold(current, dcurrent)

    def _hold(self, current: np.ndarray, dcurrent: np.ndarray) -> None:
        """İ = 0 where |I| ≥ I_max and İ points outward (the drive holds the current)."""
        np.greater_equal(np.abs(current, out=self._abs), self.current_limit, out=self._beyond)
        np.greater(np.multiply(current, dcurrent, out=self._push), 0.0, out=self._outward)
        self._outward &= self._beyond
        np.copyto(dcurrent, 0.0, where=self._outward)

    def step(self, voltage: np.ndarray, tau_d: np.ndarray | None) -> None:
        """Advance the state by h under the armature voltage v + d₂ (n,) V and joint torque d₁ (n,) N·m."""
        x, (_, x2, x3, x4), (k1, k2, k3, _), (c2, c3, c4) = self.state, self._x, self._k, self._c
        s1, s2, s3, s4 = self._parts
        derivatives = self._derivatives
        derivatives(s1, voltage, tau_d)
        np.multiply(k1, c2, out=x2)  # x2 = x + h/2 k1
        x2 += x
        derivatives(s2, voltage, tau_d)
        np.multiply(k2, c3, out=x3)  # x3 = x + h/2 k2
        x3 += x
        derivatives(s3, voltage, tau_d)
        np.multiply(k3, c4, out=x4)  # x4 = x + h k3
        x4 += x
        derivatives(s4, voltage, tau_d)
        self._combine()  # x += h/6 ((k1 + k4) + 2 (k2 + k3))
        if self.current_limit is not None:
            np.clip(self.current, self._lower_limit, self.current_limit, out=self.current)
            np.greater_equal(np.abs(self.current, out=self._abs), self.current_limit, out=self.at_limit)


def substeps_for_motors(dt: float, motors: MotorParameters, max_substep_s: float, substeps: int | None) -> int:
    """RK4 substeps per sample dt (s) resolving the fastest electrical time constant.

    Default: the step is at most ``max_substep_s`` and at most
    L/R / `STEPS_PER_TIME_CONSTANT`. An explicit ``substeps`` whose step
    exceeds `MAX_STEP_TIME_CONSTANTS` · L/R is rejected (the current would
    be integrated inaccurately or unstably).
    """
    tau_e = float(np.min(motors.time_constant))
    if substeps is None:
        h_max = min(max_substep_s, tau_e / STEPS_PER_TIME_CONSTANT)
        return max(1, int(np.ceil(dt / h_max - 1e-9)))
    if dt / substeps > MAX_STEP_TIME_CONSTANTS * tau_e:
        need = int(np.ceil(dt / (tau_e / STEPS_PER_TIME_CONSTANT) - 1e-9))
        raise SpecError(
            f"RK4 step {dt / substeps:g} s is longer than the electrical time constant "
            f"L/R = {tau_e:g} s; use about {need} substeps (or leave it unset)",
            path="simulation.substeps",
        )
    return substeps
