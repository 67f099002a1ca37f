"""The one controller interface: everything the runner and the simulator read from a controller.

Life cycle
----------
A controller is built from its validated, frozen parameters (``<Class>Params``,
a `ControllerParams`) and a `ControllerContext` — the nominal model, the
uncertainty set it is told, the sampling time, the limits and the desired
trajectory, never the true plant. Everything that depends only on those is
computed in ``__init__`` (offline constants, gains broadcast to (n,), signal
buffers); a wrong spec raises `robctl.errors.SpecError` naming the field.
Checks that do not need the joint count live in the Params model as pydantic
validators. ``reset()`` creates the per-run state (integrators, estimates)
and forgets the last run; ``step(t, meas, ref)`` calls ``compute``, which
fills ``self.command`` (n,) — joint torque N·m, or armature voltage V for
``command_kind = "voltage"`` — and the signal buffers, and returns a
`StepOut` of views into buffers that stay valid until the next call (the run
log copies them). ``Measurement`` and ``ReferenceSample`` are buffers the
simulator refills every sample: copy what you keep across samples.
``compute`` is the hot path: it allocates nothing (preallocate in
``__init__``, use ``out=`` and the in-place kernels of `robctl.kernels`).

What the runner and the simulator read (declared on `Controller`)
------------------------------------------------------------------
Class attributes (set in the class body; an instance may override them)::

    Params                type[ControllerParams]      required
    description           str                         ""          one line for `robctl list controllers`
    command_kind          "torque" | "voltage"        "torque"
    measures              tuple[str, ...]             all four    Measurement channels read (others NaN)
    bounds_perturbation   bool                        False       log the true perturbation next to the bound
    state_box_covers_ddq  bool                        False       the state box also bounds ‖q̈_d‖
    signal_units          Mapping[str, str]           {}          unit of each signal ("" if absent)
    constant_units        dict[str, str]              {}          unit of each key of constants()
    ultimate_signal       str | None                  None        signal with a theoretical ultimate bound
    ultimate_bound        float                       nan         that bound, in the signal's unit
    bound_method          str                         "exact"     how the logged bound is computed
                                                                  (exact | interval_rnea | sampling; sampling
                                                                  is not a guarantee)

Instance attributes (set by ``Controller.__init__``)::

    params   ControllerParams    the validated parameters
    ctx      ControllerContext   what the controller may know
    n        int                 number of joints
    command  ndarray (n,)        the command buffer ``compute`` fills
    signals  dict[str, ndarray]  the logged signal buffers (`add_signal`)
    state    Any                 per-run state (None before ``reset()``)
    torque_command  ndarray (n,) or None   voltage controllers: the torque they asked for, N·m,
                                           logged as ``/tau_command`` (None: the applied torque is)

Methods with defaults: ``constants()`` (offline constants to show and log,
default none), ``state_box()`` (the state box they rest on, default None),
``perturbation_point()`` (where the last step bounded its perturbation,
default None).

Signals named ``perturbation_lower`` / ``perturbation_upper`` are the bound a
controller used on its perturbation; the run log stores them under
``/perturbation``. Everything else goes under ``/controller``.

Adding a controller: subclass `ControllerParams` (with ``kind:
Literal["..."]`` for a built-in one) and `Controller`, set ``Params``, and
register the class in `robctl.controllers`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from ..broadcast import per_joint, positive_per_joint  # noqa: F401  (re-exported for controllers)
from ..errors import SpecError
from ..motors import MotorParameters
from ..offline_bounds import StateBox
from ..robots import Dynamics, Robot
from ..schema import SpecModel
from ..text import control_characters
from ..trajectories import Reference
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

    @field_validator("label")
    @classmethod
    def _printable_label(cls, label: str | None) -> str | None:
        """A label is printed and names files: no control characters, NUL or lone surrogates (`robctl.text`)."""
        bad = control_characters(label) if label is not None else []
        if bad:
            raise ValueError(f"a label may not hold control characters ({', '.join(bad)})")
        return label

    @property
    def display_name(self) -> str:
        """Label shown in tables and used in file names."""
        return self.label or getattr(self, "kind", type(self).__name__)


@dataclass(frozen=True)
class ControllerContext:
    """What a controller may know: the nominal model, the told set, the sample time, the reference.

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
    reference : Reference or None
        The desired trajectory on the run's time grid (``q, dq, ddq, dddq``
        each (N, n)), for controllers whose offline constants depend on the
        range of the motion (robctl.offline_bounds); None when unknown.
    motors : MotorParameters or None
        The nominal motor parameters of a motor-driven robot (None: torque-driven).
    """

    robot: Robot
    nominal: Dynamics
    uncertainty: UncertaintySet
    dt: float
    torque_limit: np.ndarray
    reference: Reference | None = None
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
        What ``step`` returns. A voltage controller needs a motor-driven robot (refused otherwise).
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
    signal_units : mapping of str to str
        Unit of every signal (absent: ``""``); a class or an instance assigns its own dict.
    ultimate_signal : str or None
        Name of a signal the theory bounds ultimately (after the settle time);
        the summary compares its observed maximum with `ultimate_bound`.
    ultimate_bound : float
        That bound, in the signal's unit (NaN when unknown).
    bound_method : str
        How the logged perturbation bound is computed (``exact``,
        ``interval_rnea`` or ``sampling``: not a guarantee); read only when
        `bounds_perturbation`.

    Instance attributes
    -------------------
    torque_command : ndarray, shape (n,), or None
        For voltage controllers, the torque they asked for (N·m), logged as
        ``/tau_command``; None: the simulator logs the applied torque there.
    """

    Params: ClassVar[type[ControllerParams]]
    description: ClassVar[str] = ""
    command_kind: ClassVar[Literal["torque", "voltage"]] = "torque"
    bounds_perturbation: ClassVar[bool] = False
    measures: ClassVar[tuple[str, ...]] = ("q", "dq", "tau", "current")
    constant_units: ClassVar[dict[str, str]] = {}
    state_box_covers_ddq: ClassVar[bool] = False
    signal_units: Mapping[str, str] = MappingProxyType({})  # read-only; assign a dict to set
    ultimate_signal: str | None = None
    ultimate_bound: float = float("nan")
    bound_method: str = "exact"

    def __init__(self, params: ControllerParams, ctx: ControllerContext) -> None:
        if self.command_kind == "voltage" and ctx.motors is None:
            raise SpecError(f"{type(self).__name__} commands armature voltages; robot {ctx.robot.name} "
                            "declares no motors (sidecar `motors:`)")
        self.params = params
        self.ctx = ctx
        self.n = ctx.n
        self.command = np.zeros(self.n)
        self.torque_command: np.ndarray | None = None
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
        the disturbance) there, for the soundness check of the run log. The
        arrays may be buffers of the controller or of the last `Measurement`:
        valid until the next sample.
        """
        return None
