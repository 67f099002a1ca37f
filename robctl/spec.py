"""The experiment spec: pydantic v2 models (``extra="forbid"`` everywhere) and loading.

`load_spec` reads a YAML file with the safe loader, applies ``--set``
overrides, validates, and turns every error into a `SpecError` whose lines
read ``file:line: key.path: message``. Each section's model lives with the
module that owns it (trajectories, uncertainty, sensors, disturbance,
controllers); this module composes them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .controllers import REGISTRY, ControllerSpec
from .controllers.plugins import resolve_plugin_entries
from .disturbance import DisturbanceSignal
from .errors import SpecError
from .identification.spec import IdentificationSpec
from .limits import RunLimits
from .plant.spec import UnmodelledSpec
from .robot_spec import RobotReference
from .schema import PerJoint, Seed, SpecModel
from .sensors import SensorSpec
from .specio import apply_overrides, validation_error_to_spec_error
from .trajectories import TrajectorySpec
from .uncertainty import ParameterChoice, UncertaintySpec
from .yamlio import dump_yaml, is_overridden, line_for, load_yaml

MAX_CONTROLLERS = 64
"""Most controllers one spec may list (each is a run and a file; a campaign multiplies them)."""


class InitialSpec(SpecModel):
    """Initial state; default: on the reference at t = 0."""

    q: PerJoint | Literal["reference"] = Field("reference", description="rad")
    dq: PerJoint | Literal["reference"] = Field("reference", description="rad/s")
    q_offset: PerJoint = Field(0.0, description="added to q (an initial error), rad")
    current: PerJoint = Field(0.0, description="armature current I(0), A (motor-driven robots only)")


class ActuatorSpec(SpecModel):
    """Actuator limits: the robot's (sidecar) unless given; saturation is counted.

    On a motor-driven robot the torque limit is a current limit of the drive,
    I_max = τ_max / (N K_T) (robctl.motors, "Actuator limits").
    """

    torque_limit: PerJoint | None = Field(None, description="N·m (> 0), overrides the robot's")
    voltage_limit: PerJoint | None = Field(
        None, description="|v| limit, V (> 0), overrides the sidecar motors' (motor-driven robots)"
    )
    saturate: bool = True

    @field_validator("torque_limit", "voltage_limit")
    @classmethod
    def _positive(cls, value: PerJoint | None) -> PerJoint | None:
        values = value if isinstance(value, list) else [value]
        if value is not None and any(v <= 0 for v in values):
            raise ValueError("limits must be positive")
        return value


class SimulationSpec(SpecModel):
    """Integration and run-end settings."""

    duration: float | None = Field(None, gt=0, description="s; default: the trajectory's")
    substeps: int | None = Field(None, ge=1, description="RK4 steps per sample; default: step ≤ 1 ms")
    velocity_limit: float = Field(1e3, gt=0, description="‖q̇‖ beyond this ends the run as diverged, rad/s")
    settle_time: float = Field(0.0, ge=0, description="metrics 'after settling' start here, s")
    epsilon: float = Field(0.01, gt=0, description="ε-ball radius for the time-to-ε metric, rad")
    max_error: float | None = Field(
        math.pi, gt=0, description="‖q_d − q‖ beyond this ends the run as diverged (lost tracking), rad; null: no limit"
    )
    enforce_limits: bool = Field(
        False,
        description="a reference outside the URDF's position or velocity limits "
        "is an error (exit 2) instead of a warning",
    )


class ExperimentSpec(SpecModel):
    """A whole experiment (one YAML file)."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$", max_length=100)
    description: str = ""
    seed: Seed = Field(0, description="seeds every random stream (0 to 2⁶³ − 1)")
    robot: RobotReference = Field(
        description="bundled robot name, URDF path, example-robot-data:NAME, or "
        "{urdf: PATH | name: NAME, lock: {joint: value}} (robctl.robot_spec)"
    )
    uncertainty: UncertaintySpec | None = None
    nominal: ParameterChoice = "center"
    plant: ParameterChoice = "center"
    trajectory: TrajectorySpec
    initial: InitialSpec = InitialSpec()
    disturbance: list[DisturbanceSignal] | DisturbanceSignal | None = None
    voltage_disturbance: list[DisturbanceSignal] | DisturbanceSignal | None = Field(
        None, description="d₂ of seed 004 eq. (2), V, added to the armature voltage (motor-driven robots)"
    )
    sensors: SensorSpec = SensorSpec()
    actuators: ActuatorSpec = ActuatorSpec()
    controller: ControllerSpec | None = None
    controllers: list[ControllerSpec] | None = Field(None, min_length=1, max_length=MAX_CONTROLLERS)
    simulation: SimulationSpec = SimulationSpec()
    unmodelled: UnmodelledSpec | None = Field(
        None,
        description="dynamics of the true plant only (delay, actuator lag, friction, elastic joints, "
        "MuJoCo): the nominal model and the controllers ignore it (robctl.plant)",
    )
    identification: IdentificationSpec | None = Field(
        None, description="collect data, fit the bounds (seed 001 §III-C), run with the identified set"
    )

    @model_validator(mode="after")
    def _one_controller_key(self) -> ExperimentSpec:
        if (self.controller is None) == (self.controllers is None):
            raise ValueError("give exactly one of `controller:` or `controllers:`")
        labels = [c.display_name for c in self.controller_list]
        if len(set(labels)) != len(labels):
            raise ValueError("controllers need distinct `label`s when a kind appears twice")
        return self

    @property
    def controller_list(self) -> list[Any]:
        """The controllers to run, in order."""
        return [self.controller] if self.controller is not None else list(self.controllers or [])

    @property
    def disturbance_list(self) -> list[Any]:
        """The applied disturbance signals (possibly none)."""
        if self.disturbance is None:
            return []
        return self.disturbance if isinstance(self.disturbance, list) else [self.disturbance]

    @property
    def voltage_disturbance_list(self) -> list[Any]:
        """The applied armature-voltage disturbance signals d₂ (possibly none), V."""
        value = self.voltage_disturbance
        if value is None:
            return []
        return value if isinstance(value, list) else [value]


class LoadedSpec(BaseModel):
    """A validated spec with where it came from and its resolved YAML text."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    spec: ExperimentSpec
    path: Path | None
    base_dir: Path | None
    resolved_yaml: str
    data: dict[str, Any]
    marks: Any = None
    filename: str = "<spec>"
    limits: RunLimits = RunLimits()

    def locate(self, err: SpecError) -> SpecError:
        """``err`` with this spec's file name and the YAML line of ``err.path`` filled in.

        A value set by ``--set`` has no line: the message then ends in
        ``(from --set)``, as schema errors do.
        """
        if err.file is not None or err.path is None:
            return err
        line = line_for(self.marks, path_to_loc(err.path)) if self.marks else None
        message = err.message
        if self.marks and is_overridden(self.marks, path_to_loc(err.path)):
            message += " (from --set)"
        return SpecError(message, path=err.path, file=self.filename, line=line)


def load_spec(path: Path, overrides: list[str] | None = None, limits: RunLimits | None = None) -> LoadedSpec:
    """Read, override and validate a spec file; raises `SpecError` on any problem.

    `limits` (default `RunLimits()`) caps the size of its runs (robctl.limits).
    """
    path = Path(path)
    data, marks = load_yaml(path)
    return spec_from_data(data, marks, str(path), path.resolve().parent, overrides, path, limits)


def spec_from_data(
    data: Any,
    marks: Any,
    filename: str,
    base_dir: Path | None,
    overrides: list[str] | None = None,
    path: Path | None = None,
    limits: RunLimits | None = None,
) -> LoadedSpec:
    """Validate already-loaded spec data (used by `load_spec` and campaigns)."""
    if not isinstance(data, dict):
        raise SpecError("a spec must be a YAML mapping of keys (name, robot, trajectory, …)", file=filename, line=1)
    if overrides:
        data = apply_overrides(data, overrides, marks, ExperimentSpec)
    try:
        checked = resolve_plugin_entries(data, ExperimentSpec, marks, filename, REGISTRY)
    except SpecError as err:  # an unknown controller kind: the other sections' schema errors too, at once
        raise _with_schema_errors(err, data, marks, filename) from None
    try:
        spec = ExperimentSpec.model_validate(checked)
    except ValidationError as err:
        raise validation_error_to_spec_error(err, marks, filename, model=ExperimentSpec) from None
    return LoadedSpec(
        spec=spec,
        path=path,
        base_dir=base_dir,
        resolved_yaml=dump_yaml(data),
        data=data,
        marks=marks,
        filename=filename,
        limits=limits or RunLimits(),
    )


def _with_schema_errors(first: SpecError, data: dict[str, Any], marks: Any, filename: str) -> SpecError:
    """``first`` (a controller entry's error) with the schema's errors of every other key, one line each.

    The schema errors under the entry ``first`` names (its ``kind``, or
    anything under it) are left out: ``first`` says more about them.
    """
    try:
        ExperimentSpec.model_validate(data)
    except ValidationError as err:
        others = validation_error_to_spec_error(err, marks, filename, model=ExperimentSpec)
    else:
        return first
    entry = (first.path or "").removesuffix(".kind")
    lines = [
        line for line in others.errors if not entry or not any(f" {entry}{end}" in line for end in (":", ".", "["))
    ]
    return SpecError(first.message, first.path, first.file, first.line, [*first.errors, *lines])


def path_to_loc(path: str) -> tuple[str | int, ...]:
    """``controllers[1].kp`` → ``('controllers', 1, 'kp')``."""
    loc: list[str | int] = []
    for part in path.replace("]", "").replace("[", ".").split("."):
        if part:
            loc.append(int(part) if part.isdigit() else part)
    return tuple(loc)
