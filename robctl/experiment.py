"""Build an experiment from a validated spec: robot, set, plant, nominal model, reference, simulation setup.

Pure: spec in, objects out, no I/O beyond reading the files the spec names.
The true plant (`Experiment.plant`, and `Experiment.plant_motors` for a
motor-driven robot) is held here and by the simulator only; controllers get
`Experiment.controller_context()`.

The stages are spec → `Experiment` → `robctl.sim.simulate`: everything the
simulator needs beyond plant and reference (sensors, the torque and voltage
disturbances, the run limits) is built here into the experiment's
`SimulationSetup` (`build_simulation_setup`), so the simulator never reads
the spec. Sensors are stateful (noise stream, velocity filter): the setup
hands out a fresh `Sensors` per run, so every run of an experiment (several
controllers on one plant, a rerun) sees the same noise realisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .broadcast import per_joint
from .controllers import Controller, ControllerContext, controller_class
from .controllers.current_loop import adapt_to_actuators
from .controllers.plugins import construct_controller
from .disturbance import Disturbance
from .errors import SpecError
from .limits import check_run_size
from .motors import MotorParameters, build_motor_box, choose_motor_parameters, robot_motors, substeps_for_motors
from .plant import Unmodelled, plant_substeps, resolve_unmodelled
from .reference_limits import reference_limit_violations
from .robots import Dynamics, Robot, load_robot
from .sensors import Sensors, SensorSpec
from .spec import LoadedSpec
from .trajectories import Reference, Trajectory, build_trajectory
from .uncertainty import UncertaintySet, build_uncertainty, choose_parameters

MAX_SUBSTEP_S = 1e-3

# Independent random streams, one per purpose, derived from the spec's seed.
STREAM_PLANT, STREAM_SENSORS, STREAM_DISTURBANCE, STREAM_CONTROLLER = range(4)
STREAM_MOTORS, STREAM_VOLTAGE_DISTURBANCE = 4, 5  # motor-driven robots
# A random nominal model has streams of its own: with the plant's, ``plant: random`` and
# ``nominal: random`` would draw the same parameters.
STREAM_NOMINAL, STREAM_NOMINAL_MOTORS = 6, 7


def rng_for(seed: int, stream: int) -> np.random.Generator:
    """The random stream ``stream`` of a run with seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, stream]))


@dataclass(frozen=True)
class SimulationLimits:
    """The limits the simulator applies during a run (resolved from ``actuators:`` and ``simulation:``).

    Attributes
    ----------
    velocity_limit : float
        ‖q̇‖ beyond this ends the run as diverged, rad/s (``simulation.velocity_limit``).
    max_error : float
        ‖q_d − q‖ beyond this ends the run as diverged (lost tracking), rad;
        inf: no limit (``simulation.max_error: null``).
    torque_limit : ndarray, shape (n,)
        The torque command is saturated at ±this, N·m: the experiment's torque
        limit when ``actuators.saturate``, else inf (torque-driven robots).
    voltage_limit : ndarray, shape (n,) or None
        The voltage command is saturated at ±this, V: the true motors' voltage
        limit when ``actuators.saturate``, else inf; None on a torque-driven robot.
    current_limit : ndarray, shape (n,) or None
        The drive holds |I| within this, A (`Experiment.current_limit`) when
        ``actuators.saturate``; None without saturation or motors.
    """

    velocity_limit: float
    max_error: float
    torque_limit: np.ndarray
    voltage_limit: np.ndarray | None = None
    current_limit: np.ndarray | None = None


@dataclass(frozen=True)
class SimulationSetup:
    """What a run simulates besides plant and reference: sensors, disturbances, limits.

    Built by `build_simulation_setup` with the experiment; the simulator
    takes its per-run parts from here (`sensors`, `disturbance`,
    `voltage_disturbance`, each a fresh object per call: sensors and
    disturbances hold per-run state, noise streams and buffers) and reads
    nothing of the spec.

    Attributes
    ----------
    limits : SimulationLimits
        Run-end limits and saturation.
    sensor_settings : SensorSpec
        The sensor model (``sensors:``).
    seed : int
        The run's seed: the sensor-noise and disturbance streams are
        `rng_for` (seed, `STREAM_SENSORS`, `STREAM_DISTURBANCE`, `STREAM_VOLTAGE_DISTURBANCE`).
    n : int
        Joints.
    dt : float
        Controller sampling time, s.
    n_samples : int
        Controller samples in the run.
    motors : bool
        Whether the robot is motor-driven (armature current measured, voltage disturbance applied).
    disturbance_signals, voltage_disturbance_signals : tuple of DisturbanceSignal
        d (N·m, on the joint torque) and d₂ (V, on the armature voltage).
    disturbance_paths, voltage_disturbance_paths : tuple of str
        Their spec keys.
    """

    limits: SimulationLimits
    sensor_settings: SensorSpec
    seed: int
    n: int
    dt: float
    n_samples: int
    motors: bool = False
    disturbance_signals: tuple[Any, ...] = ()
    disturbance_paths: tuple[str, ...] = ()
    voltage_disturbance_signals: tuple[Any, ...] = ()
    voltage_disturbance_paths: tuple[str, ...] = ()

    def sensors(self, measures: tuple[str, ...]) -> Sensors:
        """A fresh sensor model for one run, its noise stream at its start.

        ``measures``: the channels the run's controller reads (`Controller.measures`).
        """
        return Sensors(
            self.sensor_settings, self.n, rng_for(self.seed, STREAM_SENSORS), motors=self.motors, measures=measures
        )

    def disturbance(self) -> Disturbance:
        """A fresh joint-torque disturbance d for one run (random signals drawn from the stream's start)."""
        return self._disturbance(self.disturbance_signals, self.disturbance_paths, STREAM_DISTURBANCE)

    def voltage_disturbance(self) -> Disturbance:
        """A fresh armature-voltage disturbance d₂ for one run (none on a torque-driven robot)."""
        return self._disturbance(
            self.voltage_disturbance_signals, self.voltage_disturbance_paths, STREAM_VOLTAGE_DISTURBANCE
        )

    def _disturbance(self, signals: Any, paths: Any, stream: int) -> Disturbance:
        return Disturbance(list(signals), self.n, self.dt, self.n_samples, rng_for(self.seed, stream), paths=paths)


def build_simulation_setup(
    spec: Any,
    n: int,
    dt: float,
    n_samples: int,
    torque_limit: np.ndarray,
    plant_motors: MotorParameters | None = None,
    current_limit: np.ndarray | None = None,
) -> SimulationSetup:
    """The `SimulationSetup` of a validated `ExperimentSpec`.

    Parameters
    ----------
    spec : ExperimentSpec
        The validated spec (its ``sensors``, ``disturbance``,
        ``voltage_disturbance``, ``actuators.saturate``, ``simulation`` and ``seed``).
    n : int
        Joints.
    dt : float
        Controller sampling time, s.
    n_samples : int
        Controller samples in the run.
    torque_limit : ndarray, shape (n,)
        The experiment's torque limit, N·m (inf where none).
    plant_motors : MotorParameters, optional
        The true motors of a motor-driven robot (their voltage limit, V).
    current_limit : ndarray, shape (n,), optional
        The drive's current limit of a motor-driven robot, A.

    Raises
    ------
    SpecError
        A disturbance signal with the wrong number of joints (its key).
    """
    saturate = spec.actuators.saturate
    voltage_limit = None
    if plant_motors is not None:
        voltage_limit = plant_motors.voltage_limit if saturate else np.full(n, np.inf)
    limits = SimulationLimits(
        velocity_limit=spec.simulation.velocity_limit,
        max_error=spec.simulation.max_error or math.inf,
        torque_limit=torque_limit if saturate else np.full(n, np.inf),
        voltage_limit=voltage_limit,
        current_limit=current_limit if saturate else None,
    )
    torque = tuple(spec.disturbance_list), tuple(_signal_paths(spec.disturbance, "disturbance"))
    voltage = (
        tuple(spec.voltage_disturbance_list),
        tuple(_signal_paths(spec.voltage_disturbance, "voltage_disturbance")),
    )
    for signals, paths in (torque, voltage):  # checked here, before any run (no samples drawn)
        Disturbance(list(signals), n, dt, 0, np.random.default_rng(0), paths=paths)
    return SimulationSetup(
        limits, spec.sensors, spec.seed, n, dt, n_samples, plant_motors is not None, *torque, *voltage
    )


def _signal_paths(value: Any, key: str) -> list[str]:
    """The key of each signal of a one-or-list section: ``key[i]`` in a list, ``key`` for a single one."""
    if isinstance(value, list):
        return [f"{key}[{i}]" for i in range(len(value))]
    return [] if value is None else [key]


@dataclass
class Experiment:
    """Everything a run needs, built once per spec (and per plant).

    On a motor-driven robot, ``current0`` (n,) A is the armature current at
    t = 0 and ``current_limit`` (n,) A the drive's current limit
    τ_max / (N K_T) of the true motors (inf where no torque limit; see
    `robctl.motors`, "Actuator limits"); both None on a torque-driven robot.
    ``setup`` holds what the simulator needs besides plant and reference
    (sensors, disturbances, run limits: `SimulationSetup`). ``unmodelled``
    is the resolved ``unmodelled:`` section (None: the plain rigid plant),
    which `robctl.plant.build_plant` turns into the plant a run integrates.
    """

    loaded: LoadedSpec
    robot: Robot
    uncertainty: UncertaintySet
    plant: Dynamics
    nominal: Dynamics
    plant_in_set: bool
    trajectory: Trajectory
    dt: float
    substeps: int
    time: np.ndarray
    reference: Reference
    q0: np.ndarray
    dq0: np.ndarray
    torque_limit: np.ndarray
    setup: SimulationSetup
    plant_motors: MotorParameters | None = None
    nominal_motors: MotorParameters | None = None
    current0: np.ndarray | None = None
    current_limit: np.ndarray | None = None
    unmodelled: Unmodelled | None = None
    limit_warnings: tuple[str, ...] = ()
    """The reference outside the URDF's position or velocity limits: one line per joint and limit
    (`robctl.reference_limits`); ``robctl validate`` and ``robctl run`` print them."""

    @property
    def spec(self) -> Any:
        """The validated `ExperimentSpec`."""
        return self.loaded.spec

    @property
    def n_samples(self) -> int:
        """Controller samples in the run."""
        return len(self.time)

    def controller_context(self) -> ControllerContext:
        """What controllers may see: nominal model, told set, dt, limits; no plant.

        ``reference`` is the desired trajectory on the time grid, for
        controllers whose offline constants depend on the range of the motion
        (robctl.offline_bounds).
        """
        nominal = Dynamics(self.robot, self.nominal.theta)  # a private copy
        return ControllerContext(
            self.robot,
            nominal,
            self.uncertainty,
            self.dt,
            self.torque_limit.copy(),
            reference=self.reference,
            motors=self.nominal_motors,
        )

    def make_controller(self, index: int) -> Controller:
        """Controller ``index`` of the spec, constructed (not yet reset).

        On a motor-driven robot a torque controller comes wrapped in its
        current loop (`robctl.controllers.current_loop.adapt_to_actuators`).
        """
        cspec = self.spec.controller_list[index]
        prefix = "controller" if self.spec.controller is not None else f"controllers[{index}]"
        try:
            ctx = self.controller_context()
            return adapt_to_actuators(construct_controller(controller_class(cspec.kind), cspec, ctx), ctx)
        except SpecError as err:
            path = f"{prefix}.{err.path}" if err.path else prefix
            raise self.loaded.locate(SpecError(err.message, path=path)) from None


@dataclass(frozen=True)
class SharedParts:
    """The plant-independent parts of an experiment that are costly to build: robot, set, trajectory.

    Campaigns build them once per worker and spec (`build_shared`) and reuse
    them for every plant.
    """

    robot: Robot
    uncertainty: UncertaintySet
    trajectory: Trajectory


def build_shared(loaded: LoadedSpec) -> SharedParts:
    """Robot, uncertainty set and trajectory of a spec (the parts every plant shares)."""
    try:
        return _shared(loaded)
    except SpecError as err:
        raise loaded.locate(err) from None


def build_experiment(
    loaded: LoadedSpec, plant_theta: np.ndarray | None = None, shared: SharedParts | None = None
) -> Experiment:
    """Build the experiment of a loaded spec.

    ``plant_theta`` overrides ``plant:``; ``shared``: parts already built by
    `build_shared` for a spec with the same robot, uncertainty and
    trajectory sections (campaigns).
    """
    try:
        return _build(loaded, plant_theta, shared or _shared(loaded))
    except SpecError as err:
        raise loaded.locate(err) from None


def _shared(loaded: LoadedSpec) -> SharedParts:
    spec = loaded.spec
    robot = load_robot(spec.robot, loaded.base_dir)
    uset = build_uncertainty(spec.uncertainty, robot, loaded.base_dir)
    return SharedParts(robot, uset, build_trajectory(spec.trajectory, robot.n, loaded.base_dir))


def _build(loaded: LoadedSpec, plant_theta: np.ndarray | None, shared: SharedParts) -> Experiment:
    spec = loaded.spec
    robot, uset, trajectory = shared.robot, shared.uncertainty, shared.trajectory
    if plant_theta is None:
        plant_theta = choose_parameters(spec.plant, uset, robot, rng_for(spec.seed, STREAM_PLANT), None, "plant")
    nominal_theta = choose_parameters(
        spec.nominal, uset, robot, rng_for(spec.seed, STREAM_NOMINAL), plant_theta, "nominal"
    )
    plant = _dynamics(robot, plant_theta, "plant")
    nominal = _dynamics(robot, nominal_theta, "nominal")
    dt = spec.sensors.dt
    duration = spec.simulation.duration or trajectory.duration
    samples = duration / dt  # a float: checked against the caps before any int or array is made of it
    if not samples > 0.5:  # 0.5 rounds to no sample
        raise SpecError(f"duration {duration} s is shorter than one sample ({dt} s)", path=_samples_key(spec))
    plant_motors, nominal_motors = _motors(spec, robot, uset)
    if plant_motors is None:
        substeps = spec.simulation.substeps or max(1, int(np.ceil(min(dt / MAX_SUBSTEP_S, 2.0**62) - 1e-9)))
    else:
        substeps = substeps_for_motors(dt, plant_motors, MAX_SUBSTEP_S, spec.simulation.substeps)
    if spec.unmodelled is not None:  # stiff plant-only modes (robctl.plant): q0 from the reference at t = 0
        start, _ = _initial_state(spec, trajectory.evaluate(np.zeros(1)), robot.n)
        substeps = plant_substeps(spec.unmodelled, plant, start, dt, substeps, spec.simulation.substeps is not None)
    check_run_size(
        samples,
        substeps,
        robot.n,
        loaded.limits,
        robot.n_params,
        plant_motors is not None,
        len(spec.disturbance_list),
        _samples_key(spec),
        spec.sensors.velocity_estimator.window,
    )
    n_samples = int(round(samples))
    current0 = _initial_current(spec, plant_motors, robot.n)
    time = np.arange(n_samples) * dt
    reference = trajectory.evaluate(time)
    limit_warnings = _reference_limit_warnings(spec, robot, time, reference)
    q0, dq0 = _initial_state(spec, reference, robot.n)
    limit = (
        robot.torque_limit
        if spec.actuators.torque_limit is None
        else per_joint(spec.actuators.torque_limit, robot.n, "actuators.torque_limit")
    )
    limit = np.asarray(limit, dtype=float)
    current_limit = None if plant_motors is None else current_limit_of(limit, plant_motors)
    if current_limit is not None and spec.actuators.saturate and np.any(np.abs(current0) > current_limit):
        raise SpecError(
            "initial current exceeds the current limit τ_max / (N K_T) of the torque limit", path="initial.current"
        )
    in_set = uset.parameters.contains(plant_theta) and (
        plant_motors is None or uset.motors is None or uset.motors.contains(plant_motors.vector())
    )
    setup = build_simulation_setup(spec, robot.n, dt, n_samples, limit, plant_motors, current_limit)
    unmodelled = resolve_unmodelled(spec.unmodelled, robot, dt / substeps, plant_motors is not None)
    return Experiment(
        loaded,
        robot,
        uset,
        plant,
        nominal,
        in_set,
        trajectory,
        dt,
        substeps,
        time,
        reference,
        q0,
        dq0,
        limit,
        setup,
        plant_motors,
        nominal_motors,
        current0,
        current_limit,
        unmodelled,
        limit_warnings,
    )


def _reference_limit_warnings(spec: Any, robot: Robot, time: np.ndarray, reference: Reference) -> tuple[str, ...]:
    """The reference's excursions past the URDF limits as warnings; `SpecError` with ``simulation.enforce_limits``."""
    found = reference_limit_violations(
        robot.joint_names,
        robot.joint_types,
        time,
        reference.q,
        reference.dq,
        robot.position_limit,
        robot.velocity_limit,
    )
    if found and spec.simulation.enforce_limits:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise SpecError(
            f"{found[0].message()}{more}; simulation.enforce_limits is true: change the trajectory, "
            "or set simulation.enforce_limits: false to run with a warning",
            path="trajectory",
        )
    return tuple(v.message() for v in found)


def _samples_key(spec: Any) -> str:
    """The key that set the sample count: an explicit duration, else an explicit dt, else the trajectory's."""
    if spec.simulation.duration is not None:
        return "simulation.duration"
    return "sensors.dt" if "dt" in spec.sensors.model_fields_set else "trajectory.duration"


def _motors(spec: Any, robot: Robot, uset: UncertaintySet) -> tuple[MotorParameters | None, MotorParameters | None]:
    """True and nominal motor parameters (both None for a torque-driven robot)."""
    sidecar = robot_motors(robot)
    if sidecar is None:
        if spec.voltage_disturbance_list:
            raise SpecError(
                f"robot {robot.name} has no motors: a voltage disturbance needs them", path="voltage_disturbance"
            )
        if spec.actuators.voltage_limit is not None:
            raise SpecError(
                f"robot {robot.name} has no motors: a voltage limit needs them", path="actuators.voltage_limit"
            )
        return None, None
    if spec.actuators.voltage_limit is not None:  # a known constant: plant and nominal alike
        sidecar = replace(
            sidecar, voltage_limit=per_joint(spec.actuators.voltage_limit, robot.n, "actuators.voltage_limit")
        )
    box = uset.motors if uset.motors is not None else build_motor_box(None, sidecar, robot.joint_names)
    k = uset.parameters.k
    plant_phi = choose_motor_parameters(
        spec.plant, box, sidecar.vector(), k, rng_for(spec.seed, STREAM_MOTORS), None, "plant"
    )
    nominal_phi = choose_motor_parameters(
        spec.nominal, box, sidecar.vector(), k, rng_for(spec.seed, STREAM_NOMINAL_MOTORS), plant_phi, "nominal"
    )
    for phi, path in ((plant_phi, "plant"), (nominal_phi, "nominal")):
        if not np.all(np.isfinite(phi)) or np.any(phi <= 0):
            raise SpecError("motor parameters must be finite and positive", path=path)
    return sidecar.with_vector(plant_phi), sidecar.with_vector(nominal_phi)


def current_limit_of(torque_limit: np.ndarray, motors: MotorParameters) -> np.ndarray:
    """The drive's current limit I_max = τ_max / (N K_T) (n,) A of torque limits τ_max (n,) N·m.

    Through the motors' own (true) torque constant, so that the link torque
    N K_T I never exceeds τ_max (inf where τ_max is).
    """
    return torque_limit / motors.torque_constant


def _initial_current(spec: Any, motors: MotorParameters | None, n: int) -> np.ndarray | None:
    """I(0) (n,) A of ``initial.current`` (None on a torque-driven robot, where it must be 0)."""
    current = per_joint(spec.initial.current, n, "initial.current")
    if motors is None:
        if np.any(current != 0.0):
            raise SpecError("the robot has no motors: an initial armature current needs them", path="initial.current")
        return None
    return current


def _dynamics(robot: Robot, theta: np.ndarray, path: str) -> Dynamics:
    body = theta[: robot.n_body_params].reshape(-1, 10)
    if np.any(body[:, 0] <= 0):
        raise SpecError("a body mass is not positive for these parameters", path=path)
    if not np.all(np.isfinite(theta)):
        raise SpecError("parameters are not finite", path=path)
    return Dynamics(robot, theta)


def _initial_state(spec: Any, reference: Reference, n: int) -> tuple[np.ndarray, np.ndarray]:
    init = spec.initial
    q0 = reference.q[0].copy() if init.q == "reference" else per_joint(init.q, n, "initial.q")
    dq0 = reference.dq[0].copy() if init.dq == "reference" else per_joint(init.dq, n, "initial.dq")
    return q0 + per_joint(init.q_offset, n, "initial.q_offset"), dq0
