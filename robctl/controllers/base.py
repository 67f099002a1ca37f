"""The one controller interface: everything the runner and the simulator read from a controller.

Life cycle
----------
A controller is built from its validated, frozen parameters (``<Class>Params``,
a `ControllerParams`) and a `ControllerContext` — the nominal model, the
uncertainty set it is told, the sampling time, the limits and the desired
trajectory, never the true plant. Everything that depends only on those is
computed in ``__init__`` (offline constants, gains broadcast to (n,), signal
buffers, the instance's `ControllerTags`); a wrong spec raises
`robctl.errors.SpecError` naming the field. Checks that do not need the joint
count live in the Params model as pydantic validators.

``reset()`` creates the per-run state: a fresh object from
``initial_state()`` (a typed dataclass per family, e.g.
``IaPbState(integral)``; cf. Drake's Context, scikit-learn's learned
attributes) stored in ``self.state``. Everything a run changes lives in that
object and nowhere else, so a reset forgets the last run whole and one built
controller serves many runs. ``step(t, meas, ref)`` calls ``compute``, which
reads and updates ``self.state``, fills ``self.command`` (n,) — joint torque
N·m, or armature voltage V for ``tags.capability.command_kind = "voltage"`` —
and the signal buffers, and returns a `StepOut` of views into buffers that
stay valid until the next call (the run log copies them). ``Measurement`` and
``ReferenceSample`` are buffers the simulator refills every sample: copy what
you keep across samples. ``compute`` is the hot path: it allocates nothing
(preallocate in ``__init__``, use ``out=`` and the in-place kernels of
`robctl.kernels`); the contract measures it (``no_per_step_allocation``).

What the runner and the simulator read
--------------------------------------
``Params`` (class attribute, required) and ``tags``, a frozen
`ControllerTags` (class attribute; ``__init__`` may replace it once with
instance values, ``self.tags = dataclasses.replace(self.tags, ...)``; it is
read-only after construction)::

    description                       str       one line for `robctl list controllers`
    capability.command_kind           "torque" | "voltage"
    capability.measures               tuple     Measurement channels read (others NaN)
    logging.constant_units            mapping   unit of each key of constants()
    theory.ultimate_signal            str|None  signal with a theoretical ultimate bound
    theory.ultimate_bound             float     that bound, in the signal's unit (NaN: unknown)
    theory.state_box_covers_ddq       bool      the state box also bounds ‖q̈_d‖
    theory.bound_method               str|None  how the perturbation bound is computed (exact |
                                                interval_rnea | sampling; None: no bound)

Instance attributes (set by ``Controller.__init__``)::

    params   ControllerParams    the validated parameters
    ctx      ControllerContext   what the controller may know
    n        int                 number of joints
    command  ndarray (n,)        the command buffer ``compute`` fills
    signals  mapping str → ndarray   the logged signal buffers (read-only; `add_signal`)
    signal_units  mapping str → str  the unit of each signal, given to `add_signal`
    state    per-run state object    None before ``reset()``
    torque_command  ndarray (n,) or None   voltage controllers: the torque they asked for, N·m,
                                           logged as ``/tau_command`` (None: the applied torque is)

Methods with defaults: ``initial_state()`` (the per-run state, default an
empty `NoState`), ``constants()`` (offline constants to show and log, default
none), ``state_box()`` (the state box they rest on, default None).

A controller that bounds its perturbation derives from `BoundingController`
as well: it registers the bound's buffers with ``add_bound`` (the signals
``perturbation_lower`` / ``perturbation_upper``, N·m, which the run log
stores under ``/perturbation``) and implements ``perturbation_point()``; the
simulator and the run log recognise it by ``isinstance``.

Adding a controller: subclass `ControllerParams` (with ``kind:
Literal["..."]`` for a built-in one) and `Controller`, set ``Params`` and
``tags``, and register the class in `robctl.controllers`. The flat class
attributes of earlier versions (``description``, ``command_kind``,
``measures``, ``signal_units``, …) are refused at class creation with the
new spelling.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, ABCMeta, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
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

CHANNELS = ("q", "dq", "tau", "current")
"""The `Measurement` channels."""


@dataclass(frozen=True)
class CapabilityTags:
    """What a controller commands and reads.

    Attributes
    ----------
    command_kind : {"torque", "voltage"}
        What ``step`` returns: joint torques, N·m, or armature voltages, V
        (a voltage controller needs a motor-driven robot; refused otherwise).
    measures : tuple of str
        The `Measurement` channels the controller may read (``q``, ``dq``,
        ``tau``, ``current``); the sensors set the others to NaN.
    """

    command_kind: Literal["torque", "voltage"] = "torque"
    measures: tuple[str, ...] = CHANNELS


@dataclass(frozen=True)
class LoggingTags:
    """How a controller's constants are labelled in the run file and the tables.

    Attributes
    ----------
    constant_units : mapping of str to str
        Unit of every key `Controller.constants` returns (``""``:
        dimensionless or text; where no SI unit fits, what the quantity is).
        The units of the signals are given with each signal (`Controller.add_signal`).
    """

    constant_units: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        object.__setattr__(self, "constant_units", MappingProxyType(dict(self.constant_units)))

    def __reduce__(self) -> tuple[type, tuple[dict[str, str]]]:
        return type(self), (dict(self.constant_units),)  # a read-only mapping does not pickle


@dataclass(frozen=True)
class TheoryTags:
    """What the theory behind a controller promises, for the run summary.

    Attributes
    ----------
    ultimate_signal : str or None
        Name of a signal the theory bounds ultimately (after the settle
        time); the summary compares its observed maximum with `ultimate_bound`.
    ultimate_bound : float
        That bound, in the signal's unit (NaN when unknown).
    state_box_covers_ddq : bool
        Whether the `Controller.state_box` also bounds ‖q̈_d‖ (its ``ddq_norm_max``).
    bound_method : str or None
        How the logged perturbation bound of a `BoundingController` is
        computed (``exact``, ``interval_rnea`` or ``sampling``: not a
        guarantee); None for a controller that bounds no perturbation.
    """

    ultimate_signal: str | None = None
    ultimate_bound: float = float("nan")
    state_box_covers_ddq: bool = False
    bound_method: str | None = None


@dataclass(frozen=True)
class ControllerTags:
    """Everything the runner, the simulator and the contract read about a controller, in one frozen object.

    After scikit-learn's estimator tags (``sklearn/utils/_tags.py``): a
    class declares its tags as a class attribute; values that depend on the
    instance (an ultimate bound computed from the set, the bound method from
    the parameters) are set once in ``__init__`` with `dataclasses.replace`
    (or `ControllerTags.replace`), never later.

    Attributes
    ----------
    description : str
        One line for ``robctl list controllers``.
    capability : CapabilityTags
        Command kind and measured channels.
    logging : LoggingTags
        Units of the constants.
    theory : TheoryTags
        Ultimate bound, state box, perturbation bound method.
    """

    description: str = ""
    capability: CapabilityTags = CapabilityTags()
    logging: LoggingTags = LoggingTags()
    theory: TheoryTags = TheoryTags()

    def replace(self, *, description: str | None = None, **groups: Mapping[str, Any]) -> ControllerTags:
        """A copy with fields of the named groups replaced: ``tags.replace(theory={"ultimate_bound": 2.0})``."""
        changes: dict[str, Any] = {} if description is None else {"description": description}
        for group, values in groups.items():
            changes[group] = dataclasses.replace(getattr(self, group), **values)
        return dataclasses.replace(self, **changes)


FLAT_ATTRIBUTES = {
    "description": "tags = ControllerTags(description=...)",
    "command_kind": "tags = ControllerTags(capability=CapabilityTags(command_kind=...))",
    "measures": "tags = ControllerTags(capability=CapabilityTags(measures=...))",
    "constant_units": "tags = ControllerTags(logging=LoggingTags(constant_units=...))",
    "signal_units": "add_signal(name, shape, unit=...)",
    "ultimate_signal": "tags = ControllerTags(theory=TheoryTags(ultimate_signal=...))",
    "ultimate_bound": "tags = ControllerTags(theory=TheoryTags(ultimate_bound=...)) "
    "(or self.tags = self.tags.replace(theory={...}) in __init__)",
    "state_box_covers_ddq": "tags = ControllerTags(theory=TheoryTags(state_box_covers_ddq=...))",
    "bound_method": "BoundingController.add_bound(lower, upper, method)",
    "bounds_perturbation": "derive from BoundingController and call add_bound(lower, upper, method)",
}
"""The flat class attributes of robctl < 0.2 and their new spelling (refused at class creation)."""


@dataclass(frozen=True)
class NoState:
    """The per-run state of a controller that keeps none between samples."""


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
    ``Controller.tags.capability.measures``) is NaN.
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


class _ControllerMeta(ABCMeta):
    """Seals an instance's `ControllerTags` and signals once its ``__init__`` has returned."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        obj = super().__call__(*args, **kwargs)
        obj.__dict__["_sealed"] = True
        return obj


class _Tags:
    """The ``tags`` attribute: the class's `ControllerTags`, or the instance's, set in ``__init__`` only."""

    def __get__(self, obj: Any, owner: type) -> ControllerTags:
        if obj is not None:
            found = obj.__dict__.get("_tags")
            if found is not None:
                return found
        return owner._class_tags

    def __set__(self, obj: Any, value: ControllerTags) -> None:
        if obj.__dict__.get("_sealed"):
            raise AttributeError(
                f"{type(obj).__name__}.tags are fixed once the controller is built (replace them in __init__)"
            )
        if not isinstance(value, ControllerTags):
            raise TypeError(f"{type(obj).__name__}.tags must be a ControllerTags")
        obj.__dict__["_tags"] = value


class Controller(ABC, metaclass=_ControllerMeta):
    """Base class: construction from (params, ctx), ``reset()``, ``step()``.

    Class attributes
    ----------------
    Params : type[ControllerParams]
        The validated-parameter model of this controller.
    tags : ControllerTags
        What the runner and the simulator read (see the module docstring);
        ``__init__`` may replace it with instance values, nothing later.

    Instance attributes
    -------------------
    signals : mapping of str to ndarray
        The logged signal buffers, registered with `add_signal` (read-only mapping).
    signal_units : mapping of str to str
        The unit of each signal, as given to `add_signal`.
    state : object or None
        The per-run state `reset` creates (`initial_state`); None before.
    torque_command : ndarray, shape (n,), or None
        For voltage controllers, the torque they asked for (N·m), logged as
        ``/tau_command``; None: the simulator logs the applied torque there.
    """

    Params: ClassVar[type[ControllerParams]]
    _class_tags: ClassVar[ControllerTags] = ControllerTags()
    tags = _Tags()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        old = [name for name in FLAT_ATTRIBUTES if name in vars(cls)]
        if old:
            spelled = "; ".join(f"{name} → {FLAT_ATTRIBUTES[name]}" for name in old)
            raise TypeError(
                f"controller class {cls.__module__}.{cls.__qualname__} sets the class attribute(s) "
                f"{', '.join(old)}, which robctl no longer reads; write instead: {spelled}"
            )
        declared = vars(cls).get("tags")
        if declared is not None and not isinstance(declared, _Tags):
            if not isinstance(declared, ControllerTags):
                raise TypeError(
                    f"{cls.__qualname__}.tags must be a robctl ControllerTags, not {type(declared).__name__}"
                )
            cls._class_tags = declared
            cls.tags = _TAGS

    def __init__(self, params: ControllerParams, ctx: ControllerContext) -> None:
        if self.tags.capability.command_kind == "voltage" and ctx.motors is None:
            raise SpecError(
                f"{type(self).__name__} commands armature voltages; robot {ctx.robot.name} "
                "declares no motors (sidecar `motors:`)"
            )
        self.params = params
        self.ctx = ctx
        self.n = ctx.n
        self.command = np.zeros(self.n)
        self.torque_command: np.ndarray | None = None
        self._signals: dict[str, np.ndarray] = {}
        self._signal_units: dict[str, str] = {}
        self.signals: Mapping[str, np.ndarray] = MappingProxyType(self._signals)
        self.signal_units: Mapping[str, str] = MappingProxyType(self._signal_units)
        self.state: Any = None
        self._out = StepOut(self.command, self.signals)

    def __getstate__(self) -> dict[str, Any]:
        """The instance's attributes without the read-only views (rebuilt by ``__setstate__``): copy and pickle."""
        return {k: v for k, v in self.__dict__.items() if k not in ("signals", "signal_units", "_out")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.__dict__["signals"] = MappingProxyType(self._signals)
        self.__dict__["signal_units"] = MappingProxyType(self._signal_units)
        self.__dict__["_out"] = StepOut(self.command, self.signals)

    def add_signal(
        self, name: str, shape: tuple[int, ...] = (), unit: str = "", buffer: np.ndarray | None = None
    ) -> np.ndarray:
        """Register a logged signal (call in ``__init__`` only); the one way to declare a signal.

        Parameters
        ----------
        name : str
            The signal's name (``/controller/<name>`` in the run file).
        shape : tuple of int
            Shape of one sample (``()`` for a scalar); ignored when ``buffer`` is given.
        unit : str
            Its unit (``""``: dimensionless; where no SI unit fits, what the quantity is).
        buffer : ndarray, optional
            An existing float64 buffer to log (a view the controller fills); default a new zero buffer.

        Returns
        -------
        ndarray
            The buffer, which ``compute`` fills in place.
        """
        if self.__dict__.get("_sealed"):
            raise RuntimeError(f"{type(self).__name__}.add_signal({name!r}) after construction")
        if name in self._signals:
            raise ValueError(f"signal {name!r} registered twice")
        buf = np.zeros(shape) if buffer is None else buffer
        self._signals[name] = buf
        self._signal_units[name] = unit
        return buf

    def initial_state(self) -> Any:
        """The per-run state at the start of a run (a fresh object each call); default `NoState`."""
        return NoState()

    def reset(self) -> None:
        """Create the per-run state (``initial_state()``), forgetting the last run."""
        self.state = self.initial_state()

    def step(self, t: float, meas: Measurement, ref: ReferenceSample) -> StepOut:
        """The command for sample time t (s); see `compute`."""
        if self.state is None:
            raise RuntimeError(f"{type(self).__name__}.step called before reset()")
        self.compute(t, meas, ref)
        return self._out

    @abstractmethod
    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        """Fill ``self.command`` (n,) and the signal buffers for one sample, updating ``self.state``."""

    def constants(self) -> dict[str, Any]:
        """Offline constants worth showing and logging (bounds, gains); default none."""
        return {}

    def state_box(self) -> StateBox | None:
        """The state box the offline constants were computed over, if they rest on one.

        Their guarantee holds only while the true (q, q̇) stay inside (and
        ‖q̈_d‖ ≤ its Q_M when ``tags.theory.state_box_covers_ddq``); the run
        summary reports the fraction of samples that do (``state_box_inside``).
        """
        return None


_TAGS = Controller.__dict__["tags"]


class BoundingController(ABC):
    """Mixin of a `Controller` that bounds its perturbation: it owns the perturbation signals.

    In ``__init__`` (after ``Controller.__init__``) call `add_bound` with the
    bound's own buffers and how they are computed; implement
    `perturbation_point`. The simulator then logs the true perturbation next
    to the bound (``/perturbation/true``, ``lower``, ``upper``) for the
    soundness check; the run log recognises such a controller by
    ``isinstance(controller, BoundingController)``.

    Attributes
    ----------
    perturbation_lower, perturbation_upper : ndarray, shape (n,)
        The bound's buffers, N·m (also the signals of `BOUND_SIGNALS`).
    """

    BOUND_SIGNALS: ClassVar[tuple[str, str]] = ("perturbation_lower", "perturbation_upper")
    """The names under which `add_bound` registers the bound's buffers."""

    perturbation_lower: np.ndarray
    perturbation_upper: np.ndarray

    def add_bound(self, lower: np.ndarray, upper: np.ndarray, method: str) -> None:
        """Register the bound's buffers (n,) N·m, refilled by each step, and its method (call in ``__init__``).

        ``method`` is ``exact``, ``interval_rnea`` or ``sampling`` (not a
        guarantee); it becomes ``tags.theory.bound_method``.
        """
        assert isinstance(self, Controller), "BoundingController is a mixin of Controller"
        low_name, up_name = self.BOUND_SIGNALS
        self.perturbation_lower = self.add_signal(low_name, unit="N*m", buffer=lower)
        self.perturbation_upper = self.add_signal(up_name, unit="N*m", buffer=upper)
        self.tags = self.tags.replace(theory={"bound_method": method})

    @abstractmethod
    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, v_a, a_a) at which the last step bounded its perturbation.

        The simulator evaluates the true perturbation
        ``w = M(q) a_a + C(q, v) v_a + g(q) + f(v)`` (true minus nominal, minus
        the disturbance) there, for the soundness check of the run log. The
        arrays may be buffers of the controller or of the last `Measurement`:
        valid until the next sample.
        """
