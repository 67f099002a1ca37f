"""The true plant the simulator integrates, from one factory: `build_plant`.

DESIGN.md, "The plant is not the model": the spec's ``unmodelled:`` section
(`robctl.plant.spec.UnmodelledSpec`) adds what the controllers do not
know, on the true plant only. The nominal model, the uncertainty set and
every controller constant ignore it, and ``plant:`` keeps choosing the
plant's θ. The simulator sees one object with one interface (`Plant`), built
here in one stage; no flag of the simulator loop knows which effects it has.

From the command to the joint, the stages are::

    τ_c ─► ActuationDelay ─► ActuatorLag ─► plant (+ d) ─► SensingDelay ─► sensors

with the plant rigid (`RigidPlant`, Pinocchio RK4, plus plant-only friction),
elastic (`ElasticPlant`, Spong's 2n-state model) or MuJoCo
(`robctl.plant.mujoco_engine.MujocoPlant`, ``engine: mujoco``). Every stage works
on the integration substep h = ``sensors.dt / simulation.substeps``, which
`plant_substeps` chooses (without ``simulation.substeps``) or checks (with
it) so that the stiff modes of elastic joints and smoothed friction are
resolved and every delay is a whole number of substeps; a delay that is not
(with the substeps given) is refused, naming the key.

Without an ``unmodelled:`` section (or with one that adds nothing) the plant
is `RigidPlant` without extra friction: `robctl.integrators.RK4` under τ + d,
bit for bit.

In the run file, ``q`` and ``dq`` are the true link state, ``tau`` the
saturated command the actuators receive (before delay and lag), and
``perturbation/true`` the rigid-body part that the controllers' bounds are
about (the unmodelled effects are, by design, outside every bound). The
section itself is the ``/plant`` attribute ``unmodelled_json`` and is part of
``plant_sha256`` (runs on different unmodelled plants do not compare as one plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..broadcast import per_joint
from ..errors import SpecError
from .elastic import MAX_STIFF_STEP, ElasticJoints, ElasticPlant, stiff_rate
from .friction import PlantFriction, StribeckFriction
from .rigid import RigidPlant
from .spec import UnmodelledSpec
from .wrappers import ActuationDelay, ActuatorLag, SensingDelay

if TYPE_CHECKING:
    from ..robots import Dynamics, Robot

__all__ = [
    "ElasticPlant",
    "Plant",
    "RigidPlant",
    "Unmodelled",
    "UnmodelledSpec",
    "build_plant",
    "plant_substeps",
    "resolve_unmodelled",
]

DELAY_TOLERANCE = 1e-6
"""Relative tolerance for a delay to count as a whole number of substeps."""
MAX_DELAY_SEARCH = 1000
"""How many more substeps than the default `plant_substeps` tries to make the delays whole."""


class Plant(Protocol):
    """What the simulator integrates: one substep at a time, state as views updated in place."""

    h: float
    q: np.ndarray  # (n,) true link position, rad
    v: np.ndarray  # (n,) true link velocity, rad/s
    q_sensed: np.ndarray  # (n,) what the position sensors read, rad
    v_sensed: np.ndarray  # (n,) what the velocity sensors read, rad/s

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None: ...

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None: ...


@dataclass(frozen=True)
class Unmodelled:
    """A resolved ``unmodelled:`` section: per-joint arrays and delays in substeps.

    Attributes
    ----------
    engine : str
        ``pinocchio`` or ``mujoco``.
    h : float
        Integration substep, s.
    actuation_steps, sensing_steps : int
        Delays in substeps.
    bandwidth_hz : ndarray, shape (n,) or None
        Actuator corner frequencies, Hz.
    friction : PlantFriction or None
        Plant-only friction.
    elastic : ElasticJoints or None
        Flexible joints.
    """

    engine: str
    h: float
    actuation_steps: int = 0
    sensing_steps: int = 0
    bandwidth_hz: np.ndarray | None = None
    friction: PlantFriction | None = None
    elastic: ElasticJoints | None = None


def plant_substeps(
    spec: UnmodelledSpec | None, plant: Dynamics, q0: np.ndarray, dt: float, substeps: int, given: bool
) -> int:
    """The RK4 substeps per sample with the section's stiff modes resolved and its delays whole.

    Two plant-only effects are stiff. Elastic joints: the spring mode's rate
    is about √(K/B) (and D/B), rad/s (`robctl.plant.elastic.stiff_rate`).
    Smoothed friction: near zero velocity its slope is
    c = (f_c + f_s) / v_ε + b (N·m·s/rad per joint), a decay rate of the
    largest generalised eigenvalue of (diag(c), M(q0)) (1/s; M at the
    initial position, armature included; on an elastic plant, where it acts
    on the motor side, max c/B). The substep h = dt / substeps is
    kept at h · rate ≤ `MAX_STIFF_STEP` for both. Without an explicit
    ``simulation.substeps``, the count is then raised to the least one
    (within `MAX_DELAY_SEARCH` more) that makes every delay a whole number of
    substeps; an explicit count is only checked.

    Parameters
    ----------
    spec : UnmodelledSpec or None
        The ``unmodelled:`` section.
    plant : Dynamics
        The true plant (its M(q0) for the friction's rate).
    q0 : ndarray, shape (n,)
        Initial position, rad.
    dt : float
        Controller sampling time, s.
    substeps : int
        The substeps chosen without it (``simulation.substeps`` or step ≤ 1 ms).
    given : bool
        Whether ``simulation.substeps`` was set: then it is checked, not raised.

    Returns
    -------
    int
        ``substeps``, or (not given) the least count that resolves the stiff
        modes and makes the delays whole (where one exists in the search).

    Raises
    ------
    SpecError
        An explicit ``simulation.substeps`` too few for a stiff mode (the least that works in the message).
    """
    if spec is None:
        return substeps
    n, rates = plant.n, []
    if spec.elastic is not None:
        rates.append(("the joint spring (√(K/B), D/B)", stiff_rate(_elastic(spec, n))))
    if spec.friction is not None:
        f = _friction(spec, n)
        slope = f.breakaway / f.smoothing_velocity + f.viscous
        if spec.elastic is not None:  # on the motor side: against B
            rate = float(np.max(slope / _elastic(spec, n).motor_inertia))
        else:
            rate = float(np.max(np.linalg.eigvals(np.linalg.solve(plant.mass_matrix(q0), np.diag(slope))).real))
        rates.append(("the smoothed friction ((f_c + f_s)/v_ε + b against M(q0), or B)", rate))
    needed = 1
    if rates:
        what, rate = max(rates, key=lambda item: item[1])
        needed = max(1, math.ceil(dt * rate / MAX_STIFF_STEP - 1e-9))
        if given and substeps < needed:
            raise SpecError(
                f"{substeps} substeps of {dt:g} s cannot resolve {what}: its rate {rate:.4g} 1/s needs "
                f"h·rate ≤ {MAX_STIFF_STEP}: use at least {needed} (or a larger "
                "unmodelled.friction.smoothing_velocity / a softer spring)",
                path="simulation.substeps",
            )
    if given:
        return substeps  # the delays are checked by `resolve_unmodelled`
    count = max(substeps, needed)
    delays = [d for d in (spec.delay.actuation, spec.delay.sensing) if d > 0]
    for candidate in range(count, count + MAX_DELAY_SEARCH + 1) if delays else ():
        if all(_is_whole(d / (dt / candidate)) for d in delays):
            return candidate
    return count


def resolve_unmodelled(
    spec: UnmodelledSpec | None, robot: Robot, h: float, motor_driven: bool = False
) -> Unmodelled | None:
    """The resolved section (None when it adds nothing: the plain rigid plant).

    Parameters
    ----------
    spec : UnmodelledSpec or None
        The ``unmodelled:`` section.
    robot : Robot
        The robot (joint count).
    h : float
        Integration substep, s.
    motor_driven : bool
        Whether the robot is motor-driven (the section is refused there).

    Raises
    ------
    SpecError
        Wrong per-joint lengths, a delay that is not a whole number of
        substeps, a motor-driven robot, MuJoCo with elastic joints or plant-only
        friction, or MuJoCo not installed (each naming its key).
    """
    if spec is None:
        return None
    n = robot.n
    actuation = _delay_steps(spec.delay.actuation, h, "unmodelled.delay.actuation")
    sensing = _delay_steps(spec.delay.sensing, h, "unmodelled.delay.sensing")
    bandwidth = (
        None
        if spec.actuator_bandwidth is None
        else per_joint(spec.actuator_bandwidth, n, "unmodelled.actuator_bandwidth")
    )
    friction = None if spec.friction is None else _friction(spec, n)
    elastic = None if spec.elastic is None else _elastic(spec, n)
    if (
        spec.engine == "pinocchio"
        and not actuation
        and not sensing
        and bandwidth is None
        and friction is None
        and elastic is None
    ):
        return None
    if motor_driven:
        raise SpecError(
            f"robot {robot.name} is motor-driven: `unmodelled:` is for torque-driven robots "
            "(the motors' electrical dynamics are already in its plant)",
            path="unmodelled",
        )
    if spec.engine == "mujoco":
        if elastic is not None:
            raise SpecError(
                "elastic joints are a Pinocchio plant (2n states); MuJoCo's URDF joints are rigid",
                path="unmodelled.elastic",
            )
        if friction is not None:
            raise SpecError(
                "plant-only friction is a Pinocchio plant; with engine: mujoco give Coulomb friction "
                "in the robot's sidecar (MuJoCo's frictionloss)",
                path="unmodelled.friction",
            )
        from .mujoco_engine import mujoco_available

        if not mujoco_available():
            raise SpecError(
                "engine: mujoco needs the optional dependency mujoco: pip install 'robctl[mujoco]' "
                "(or pip install mujoco)",
                path="unmodelled.engine",
            )
    return Unmodelled(spec.engine, h, actuation, sensing, bandwidth, friction, elastic)


def build_plant(plant: Dynamics, h: float, unmodelled: Unmodelled | None = None) -> Plant:
    """The plant one run integrates: a fresh object (its own state and buffers), not yet reset.

    Parameters
    ----------
    plant : Dynamics
        The true rigid-body plant (the plant's θ; `robctl.experiment.Experiment.plant`).
    h : float
        Integration substep, s (``Experiment.dt / Experiment.substeps``).
    unmodelled : Unmodelled, optional
        The resolved ``unmodelled:`` section (`Experiment.unmodelled`); None: the plain rigid plant.
    """
    u = unmodelled
    if u is None:
        return RigidPlant(plant, h)
    friction = None if u.friction is None else StribeckFriction(u.friction)
    if u.engine == "mujoco":
        from .mujoco_engine import MujocoPlant

        out: Plant = MujocoPlant(plant, h, friction)
    elif u.elastic is not None:
        out = ElasticPlant(plant, u.elastic, h, friction)
    else:
        out = RigidPlant(plant, h, friction)
    if u.bandwidth_hz is not None:
        out = ActuatorLag(out, u.bandwidth_hz)
    if u.actuation_steps:
        out = ActuationDelay(out, u.actuation_steps)
    if u.sensing_steps:
        out = SensingDelay(out, u.sensing_steps)
    return out


def _delay_steps(delay: float, h: float, path: str) -> int:
    """A delay (s) as a whole number of substeps of h (s), else a `SpecError` naming ``path``."""
    steps = round(delay / h)
    if not _is_whole(delay / h):
        raise SpecError(
            f"delay {delay:g} s is not a whole number of integration substeps "
            f"(h = sensors.dt / simulation.substeps = {h:g} s): choose a multiple of h, "
            "or a simulation.substeps that makes it one",
            path=path,
        )
    return int(steps)


def _is_whole(ratio: float) -> bool:
    """Whether a delay / substep ratio is a whole number (to `DELAY_TOLERANCE`)."""
    steps = round(ratio)
    return abs(ratio - steps) <= DELAY_TOLERANCE * max(1, steps)


def _friction(spec: UnmodelledSpec, n: int) -> PlantFriction:
    f = spec.friction
    assert f is not None
    stribeck_torque = (
        np.zeros(n) if f.stribeck is None else per_joint(f.stribeck.torque, n, "unmodelled.friction.stribeck.torque")
    )
    stribeck_velocity = (
        np.ones(n) if f.stribeck is None else per_joint(f.stribeck.velocity, n, "unmodelled.friction.stribeck.velocity")
    )
    return PlantFriction(
        per_joint(f.coulomb, n, "unmodelled.friction.coulomb"),
        stribeck_torque,
        stribeck_velocity,
        per_joint(f.viscous, n, "unmodelled.friction.viscous"),
        f.smoothing_velocity,
    )


def _elastic(spec: UnmodelledSpec, n: int) -> ElasticJoints:
    e = spec.elastic
    assert e is not None
    return ElasticJoints(
        per_joint(e.stiffness, n, "unmodelled.elastic.stiffness"),
        per_joint(e.damping, n, "unmodelled.elastic.damping"),
        per_joint(e.motor_inertia, n, "unmodelled.elastic.motor_inertia"),
        e.measure,
    )
