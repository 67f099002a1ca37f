"""The one controller interface.

A controller is built from its validated, frozen parameters (``<Class>Params``)
and a `ControllerContext` — the nominal model, the uncertainty set it is
told and the sampling time, never the true plant. ``reset()`` creates the
per-run state; ``step(t, meas, ref)`` maps one sample to a command (joint
torque, or armature voltage for motor-driven robots) and updates the
internal signals it logs. Signal names and shapes are fixed at
construction; ``step`` returns views into buffers that stay valid until the
next call (the run log copies them).

Signals named ``perturbation_lower`` / ``perturbation_upper`` are the bound a
controller used on its perturbation; the run log stores them under
``/perturbation``. Everything else goes under ``/controller``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ..broadcast import per_joint, positive_per_joint  # noqa: F401  (re-exported for controllers)
from ..motors import MotorParameters
from ..offline_bounds import StateBox
from ..robots import Dynamics, Robot
from ..schema import SpecModel
from ..uncertainty import UncertaintySet


class CurrentLoopSpec(SpecModel):
    """``current_loop:`` of a torque controller on a motor-driven robot (`robctl.controllers.current_loop`).

    v = R0 I* + N K_B0 q̇ + kp (I* − I) + ki ∫(I* − I) dt with I* = τ / (N K_T0).
    """

    kp: float = Field(gt=0, description="proportional current gain, V/A")
    ki: float = Field(0.0, ge=0, description="integral current gain, V/(A·s)")


class ControllerParams(SpecModel):
    """Base of every controller's validated parameters (frozen, no unknown keys).

    Subclasses add ``kind: Literal["..."]`` and their gains. ``label`` names
    the controller in tables and file names (default: ``kind``).
    ``current_loop`` runs a torque controller on a motor-driven robot through
    a PI current loop (required there, rejected elsewhere).
    """

    label: str | None = None
    current_loop: CurrentLoopSpec | None = None

    @property
    def display_name(self) -> str:
        """Label shown in tables and used in file names."""
        return self.label or getattr(self, "kind", type(self).__name__)


@dataclass(frozen=True)
class ControllerContext:
    """What a controller may know: the nominal model, the told set, the sample time.

    Attributes
    ----------
    robot : Robot
        Kinematic structure and parameter layout.
    nominal : Dynamics
        The nominal model (its own Pinocchio workspace; the controller may use it).
    uncertainty : UncertaintySet
        The set the controller is told (``inflate`` is the controller's business).
    dt : float
        Sampling time, s.
    torque_limit : ndarray, shape (n,)
        Actuator torque limits, N·m (inf where none).
    motors : MotorParameters or None
        The nominal motor parameters of a motor-driven robot (None: torque-driven).
    """

    robot: Robot
    nominal: Dynamics
    uncertainty: UncertaintySet
    dt: float
    torque_limit: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)
    motors: MotorParameters | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n


@dataclass
class Measurement:
    """One sample of the sensors, as buffers refilled in place.

    q (n,) rad, dq (n,) rad/s (as estimated by the sensor model), tau (n,)
    N·m (measured applied torque of the previous interval; N K_T I for a
    motor-driven robot), current (n,) A (armature current) for motor-driven
    robots, else None. A channel the controller does not measure (see
    `Controller.measures`) is NaN.
    """

    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    current: np.ndarray | None = None


@dataclass
class ReferenceSample:
    """Desired trajectory at one sample: q (n,) rad, dq rad/s, ddq rad/s², dddq rad/s³.

    Like `Measurement`, a buffer the simulator refills every sample: a
    controller that keeps reference values across samples must copy them.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray


@dataclass
class StepOut:
    """Result of one controller step: the command and the named internal signals."""

    command: np.ndarray
    signals: dict[str, np.ndarray]


class Controller(ABC):
    """Base class: construction from (params, ctx), ``reset()``, ``step()``.

    Class attributes
    ----------------
    Params : type[ControllerParams]
        The validated-parameter model of this controller.
    description : str
        One line for ``robctl list controllers``.
    command_kind : "torque" or "voltage"
        What ``step`` returns.
    bounds_perturbation : bool
        True for controllers that bound a perturbation (the simulator then
        logs the true perturbation next to the bound).
    measures : tuple of str
        The `Measurement` channels the controller may read (``q``, ``dq``,
        ``tau``, ``current``); the sensors set the others to NaN.
    constant_units : dict of str to str
        Unit of every key `constants` returns (``""``: dimensionless or text;
        where no SI unit fits, what the quantity is).
    state_box_covers_ddq : bool
        Whether the `state_box` also bounds ‖q̈_d‖ (its ``ddq_norm_max``).
    """

    Params: ClassVar[type[ControllerParams]]
    description: ClassVar[str] = ""
    command_kind: ClassVar[Literal["torque", "voltage"]] = "torque"
    bounds_perturbation: ClassVar[bool] = False
    measures: ClassVar[tuple[str, ...]] = ("q", "dq", "tau", "current")
    constant_units: ClassVar[dict[str, str]] = {}
    state_box_covers_ddq: ClassVar[bool] = False

    def __init__(self, params: ControllerParams, ctx: ControllerContext) -> None:
        self.params = params
        self.ctx = ctx
        self.n = ctx.n
        self.command = np.zeros(self.n)
        self.signals: dict[str, np.ndarray] = {}
        self.state: Any = None
        self._out = StepOut(self.command, self.signals)

    def add_signal(self, name: str, shape: tuple[int, ...] = ()) -> np.ndarray:
        """Allocate a logged signal buffer (call in ``__init__`` only)."""
        buf = np.zeros(shape)
        self.signals[name] = buf
        return buf

    def reset(self) -> None:
        """Create the per-run state (integrators, estimates, filters), forgetting the last run."""
        self.state = {}

    def step(self, t: float, meas: Measurement, ref: ReferenceSample) -> StepOut:
        """The command for sample time t (s); see `compute`."""
        if self.state is None:
            raise RuntimeError(f"{type(self).__name__}.step called before reset()")
        self.compute(t, meas, ref)
        return self._out

    @abstractmethod
    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        """Fill ``self.command`` (n,) and the signal buffers for one sample."""

    def constants(self) -> dict[str, Any]:
        """Offline constants worth showing and logging (bounds, gains); default none."""
        return {}

    def state_box(self) -> StateBox | None:
        """The state box the offline constants were computed over, if they rest on one.

        Their guarantee holds only while the true (q, q̇) stay inside (and
        ‖q̈_d‖ ≤ its Q_M when `state_box_covers_ddq`); the run summary
        reports the fraction of samples that do (``state_box_inside``).
        """
        return None

    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """(q, v, v_a, a_a) at which the last step bounded its perturbation, if any.

        The simulator evaluates the true perturbation
        ``w = M(q) a_a + C(q, v) v_a + g(q) + f(v)`` (true minus nominal, minus
        the disturbance) there, for the soundness check of the run log.
        """
        return None
