"""Reference trajectories: q_des(t) with three analytic time derivatives.

A trajectory spec (`TrajectorySpec`, the ``trajectory:`` key of an experiment)
is a pydantic model chosen by its ``kind``; `build_trajectory` turns it into a
`Trajectory` for a robot with ``n`` joints, and ``evaluate(t)`` returns a
`Reference` with q (rad), dq (rad/s), ddq (rad/s²) and dddq (rad/s³) on a
whole time grid at once, each shaped ``(N, n)``, time first.

Per-joint fields take a scalar (the same value for every joint) or a list of
``n`` values. ``n`` is unknown when the spec is parsed, so lengths are checked
by `build_trajectory`, which raises `SpecError` with ``path="trajectory.<field>"``.

Outside ``[0, duration]`` each kind extends itself in one of two ways:

* **hold** (``quintic``, ``from_file``, ``constant``): the end value is held
  with zero velocity, acceleration and jerk (before 0 the start value is held);
* **continue** (``sinusoid``, ``fourier``, ``critically_damped_step``): the
  formula is evaluated as is beyond ``duration`` (periodic kinds keep
  oscillating, the step keeps converging to ``start + amplitude``); before
  t = 0 the step holds ``start``.

``repeat: N`` runs the trajectory N times back to back: ``duration`` becomes
``N·T`` and on lap ``k`` (``kT <= t < (k+1)T``) the reference is the base
trajectory at ``t - kT``; beyond ``N·T`` the last lap extends as above. Laps are
only joined smoothly when the base trajectory ends as it starts: a ``fourier``
trajectory whose ``duration`` is a multiple of ``1/base_frequency``, a
``sinusoid`` with every ``omega·duration`` a multiple of 2π, or a ``quintic``
or ``from_file`` path that returns to its first point at rest. Anything else
jumps at the lap boundaries, and that is the user's choice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Protocol

import numpy as np
from pydantic import BaseModel, Field, ValidationInfo, field_validator, model_validator
from scipy.interpolate import BSpline, make_interp_spline

from .errors import SpecError
from .schema import PerJoint, SpecModel
from .trajectory_csv import read_trajectory_csv

Positive = Annotated[float, Field(gt=0)]
PositivePerJoint = Positive | list[Positive]

SPLINE_DEGREE = 5
"""Degree of the ``from_file`` and ``quintic`` (``spline``) splines: C4, dddq continuous."""


@dataclass(frozen=True)
class Reference:
    """Desired joint motion on a time grid; every array is ``(N, n)`` float64.

    Parameters
    ----------
    q : ndarray, shape (N, n)
        Position, rad.
    dq : ndarray, shape (N, n)
        Velocity, rad/s.
    ddq : ndarray, shape (N, n)
        Acceleration, rad/s².
    dddq : ndarray, shape (N, n)
        Jerk, rad/s³ (the backstepping of motor-driven robots needs it).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray


class Trajectory(Protocol):
    """What the simulator needs from a reference trajectory."""

    @property
    def n(self) -> int:
        """Number of joints."""

    @property
    def duration(self) -> float:
        """Total duration including repeats, s."""

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s, N >= 1)."""


# --------------------------------------------------------------------------
# Evaluation helpers


def _time_grid(t: np.ndarray) -> np.ndarray:
    """``t`` as a 1-D float64 array (s); anything else is a programming error."""
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"t must be a 1-D array of times, got shape {t.shape}")
    return t


def _clip(t: np.ndarray, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Times clipped to ``[0, t_end]`` (s) and the mask of those that were outside."""
    clipped = np.clip(t, 0.0, t_end)
    return clipped, clipped != t


def _zero_rates(ref: Reference, outside: np.ndarray) -> Reference:
    """Set velocity, acceleration and jerk to zero on the rows in ``outside`` (hold)."""
    for series in (ref.dq, ref.ddq, ref.dddq):
        series[outside] = 0.0
    return ref


# --------------------------------------------------------------------------
# Trajectories


@dataclass(frozen=True)
class Sinusoid:
    """``q = offset + amplitude·sin(omega·t + phase)`` per joint; continues beyond the end.

    Parameters
    ----------
    offset, amplitude : ndarray, shape (n,)
        rad.
    omega : ndarray, shape (n,)
        Angular frequency, rad/s.
    phase : ndarray, shape (n,)
        rad.
    duration : float
        s.
    """

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    duration: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.offset.size

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        arg = np.outer(_time_grid(t), self.omega) + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        a, w = self.amplitude, self.omega
        return Reference(q=self.offset + a * sin, dq=a * w * cos, ddq=-a * w**2 * sin, dddq=-a * w**3 * cos)


@dataclass(frozen=True)
class CriticallyDampedStep:
    """Critically damped second-order step response, per joint.

    ``q = start + amplitude·[1 − (1 + ωₙt)·exp(−ωₙt)]`` (seed
    003_9cfbf1fee71bece6.txt, Sec. 4.1, desired trajectory of both cases,
    there with start = 0, amplitude = π/2, ωₙ = 5 rad/s). Derivatives are
    analytic: with s = ωₙt, dq = A·ωₙ·s·e^(−s), ddq = A·ωₙ²·(1 − s)·e^(−s),
    dddq = A·ωₙ³·(s − 2)·e^(−s). The step starts at t = 0 (``start`` held
    before, so ddq jumps from 0 to A·ωₙ² there, as in the seed) and the
    formula continues beyond ``duration``, converging to ``start + amplitude``.

    Parameters
    ----------
    start, amplitude : ndarray, shape (n,)
        q(0) and the step height, rad.
    omega_n : ndarray, shape (n,)
        Natural frequency, rad/s.
    duration : float
        s.
    """

    start: np.ndarray
    amplitude: np.ndarray
    omega_n: np.ndarray
    duration: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.start.size

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        t = _time_grid(t)
        s = np.outer(np.maximum(t, 0.0), self.omega_n)
        decay = np.exp(-s)
        a, w = self.amplitude, self.omega_n
        ref = Reference(
            q=self.start + a * (1.0 - (1.0 + s) * decay),
            dq=a * w * s * decay,
            ddq=a * w**2 * (1.0 - s) * decay,
            dddq=a * w**3 * (s - 2.0) * decay,
        )
        return _zero_rates(ref, t < 0.0)


@dataclass(frozen=True)
class QuinticWaypoints:
    """Rest-to-rest quintic segments through waypoints; holds outside.

    On segment k, with h = t_{k+1} − t_k and s = (t − t_k)/h,
    ``q = q_k + (q_{k+1} − q_k)·(10s³ − 15s⁴ + 6s⁵)``: the textbook quintic
    with zero velocity and acceleration at both ends, so the robot stops at
    every waypoint. Jerk is discontinuous at the waypoints.

    Parameters
    ----------
    times : ndarray, shape (m,)
        Strictly increasing, ``times[0] = 0``, s.
    points : ndarray, shape (m, n)
        Waypoints, rad.
    """

    times: np.ndarray
    points: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.points.shape[1]

    @property
    def duration(self) -> float:
        """Time of the last waypoint, s."""
        return float(self.times[-1])

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        t, outside = _clip(_time_grid(t), self.duration)
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        h = (self.times[k + 1] - self.times[k])[:, None]
        s = (t[:, None] - self.times[k][:, None]) / h
        step = self.points[k + 1] - self.points[k]
        ref = Reference(
            q=self.points[k] + step * s**3 * (10.0 - 15.0 * s + 6.0 * s**2),
            dq=step * 30.0 * s**2 * (1.0 - s) ** 2 / h,
            ddq=step * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / h**2,
            dddq=step * 60.0 * (1.0 - 6.0 * s + 6.0 * s**2) / h**3,
        )
        return _zero_rates(ref, outside)


@dataclass(frozen=True)
class SplineTrajectory:
    """A vector-valued spline on ``[0, duration]``; holds its end values outside.

    Parameters
    ----------
    splines : tuple of 4 scipy.interpolate.BSpline
        q(t) (rad, values of shape (n,)) and its first three derivatives.
    duration : float
        s.
    """

    splines: tuple[BSpline, BSpline, BSpline, BSpline]
    duration: float

    @classmethod
    def from_spline(cls, spline: BSpline) -> SplineTrajectory:
        """Wrap ``spline`` (knots from 0 to the duration, s; values rad)."""
        derivatives = tuple(spline.derivative(order) for order in (1, 2, 3))
        return cls((spline, *derivatives), float(spline.t[-1]))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.splines[0].c.shape[1]

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        t, outside = _clip(_time_grid(t), self.duration)
        q, dq, ddq, dddq = (spline(t) for spline in self.splines)
        return _zero_rates(Reference(q=q, dq=dq, ddq=ddq, dddq=dddq), outside)


@dataclass(frozen=True)
class Fourier:
    """Finite Fourier series, the excitation trajectory of Swevers et al.; continues.

    ``q_i = q0_i + Σ_l [a_il/(ω_f l)·sin(ω_f l t) − b_il/(ω_f l)·cos(ω_f l t)]``,
    l = 1…L, so that ``dq_i = Σ_l [a_il cos(ω_f l t) + b_il sin(ω_f l t)]``
    (Swevers, Ganseman, Tükel, De Schutter, Van Brussel, "Optimal robot
    excitation and identification", IEEE Trans. Robot. Autom. 13(5), 1997).
    Periodic with period 1/f.

    Parameters
    ----------
    offset : ndarray, shape (n,)
        q0, rad.
    a, b : ndarray, shape (n, L)
        Velocity amplitudes of the sine and cosine terms of dq, rad/s.
    omega_f : float
        Base angular frequency ω_f = 2π f, rad/s.
    duration : float
        s.
    """

    offset: np.ndarray
    a: np.ndarray
    b: np.ndarray
    omega_f: float
    duration: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.offset.size

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        w = self.omega_f * np.arange(1, self.a.shape[1] + 1)[:, None]
        arg = np.outer(_time_grid(t), w)
        sin, cos = np.sin(arg), np.cos(arg)
        a, b = self.a.T, self.b.T
        return Reference(
            q=self.offset + sin @ (a / w) - cos @ (b / w),
            dq=cos @ a + sin @ b,
            ddq=-sin @ (a * w) + cos @ (b * w),
            dddq=-cos @ (a * w**2) - sin @ (b * w**2),
        )


@dataclass(frozen=True)
class Constant:
    """Hold one position (regulation).

    Parameters
    ----------
    position : ndarray, shape (n,)
        rad.
    duration : float
        s.
    """

    position: np.ndarray
    duration: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.position.size

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        shape = (_time_grid(t).size, self.n)
        return Reference(
            q=np.tile(self.position, (shape[0], 1)), dq=np.zeros(shape), ddq=np.zeros(shape), dddq=np.zeros(shape)
        )


@dataclass(frozen=True)
class Repeated:
    """``base`` run ``count`` times back to back; the last lap extends as ``base`` does.

    Parameters
    ----------
    base : Trajectory
        One lap, of duration T (s).
    count : int
        Number of laps, >= 1; the duration is ``count·T``.
    """

    base: Trajectory
    count: int

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.base.n

    @property
    def duration(self) -> float:
        """``count`` times the lap duration, s."""
        return self.count * self.base.duration

    def evaluate(self, t: np.ndarray) -> Reference:
        """Reference at the times ``t`` (shape (N,), s)."""
        t = _time_grid(t)
        period = self.base.duration
        lap = np.clip(np.floor(t / period), 0, self.count - 1)
        return self.base.evaluate(t - lap * period)


# --------------------------------------------------------------------------
# Specs


class _TrajectoryModel(SpecModel):
    """Fields and settings shared by every trajectory spec."""

    repeat: int = Field(1, ge=1, description="run the trajectory this many times back to back")


class SinusoidSpec(_TrajectoryModel):
    """offset + amplitude·sin(omega·t + phase) per joint (continues beyond the end)."""

    kind: Literal["sinusoid"]
    offset: PerJoint = Field(0.0, description="rad")
    amplitude: PerJoint = Field(description="rad")
    omega: PerJoint = Field(description="angular frequency, rad/s")
    phase: PerJoint = Field(0.0, description="rad")
    duration: Positive = Field(description="s")


class CriticallyDampedStepSpec(_TrajectoryModel):
    """start + amplitude·[1 − (1 + ωₙt)e^(−ωₙt)] per joint (seed 003)."""

    kind: Literal["critically_damped_step"]
    start: PerJoint = Field(0.0, description="q(0), rad")
    amplitude: PerJoint = Field(description="step height, rad")
    omega_n: PositivePerJoint = Field(description="natural frequency, rad/s")
    duration: Positive = Field(description="s")


class QuinticSpec(_TrajectoryModel):
    """Quintic segments through waypoints, stopping at each (or one C4 spline)."""

    kind: Literal["quintic"]
    points: list[PerJoint] = Field(min_length=2, description="waypoints, rad")
    times: list[float] = Field(description="waypoint times, s: first 0, strictly increasing")
    interpolation: Literal["stop", "spline"] = Field(
        "stop",
        description="stop: rest at every waypoint; spline: one quintic spline, "
        "rest at the first and last waypoint only",
    )

    @field_validator("times")
    @classmethod
    def _check_times(cls, times: list[float], info: ValidationInfo) -> list[float]:
        """One time per waypoint, the first 0, strictly increasing."""
        points = info.data.get("points")
        if points is not None and len(times) != len(points):
            raise ValueError(f"need one time per waypoint: {len(points)} points, {len(times)} times")
        if times and times[0] != 0.0:
            raise ValueError(f"the first time must be 0, got {times[0]}")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("times must be strictly increasing")
        return times


class FourierSpec(_TrajectoryModel):
    """Finite Fourier series for identification (Swevers et al. 1997), given or random."""

    kind: Literal["fourier"]
    base_frequency: Positive = Field(description="f, Hz (ω_f = 2πf)")
    offset: PerJoint = Field(0.0, description="q0, rad")
    a: list[list[float]] | None = Field(None, description="n×L sine coefficients of dq, rad/s")
    b: list[list[float]] | None = Field(None, description="n×L cosine coefficients of dq, rad/s")
    harmonics: int | None = Field(None, ge=1, description="L, for random coefficients")
    amplitude: PositivePerJoint | None = Field(None, description="bound on |q − q0|, rad")
    seed: int = Field(0, description="seed of the random coefficients")
    duration: Positive | None = Field(None, description="s; default one period, 1/f")

    @field_validator("a", "b")
    @classmethod
    def _check_rectangular(cls, rows: list[list[float]] | None) -> list[list[float]] | None:
        """Coefficients form a non-empty rectangular table (joints × harmonics)."""
        if rows is not None and (not rows or {len(row) for row in rows} != {len(rows[0])} or not rows[0]):
            raise ValueError("must be n rows (one per joint) of L coefficients each, L >= 1")
        return rows

    @model_validator(mode="after")
    def _check_mode(self) -> FourierSpec:
        """Either both a and b (same shape), or harmonics with amplitude (and seed)."""
        given = (self.a is not None, self.b is not None)
        if self.harmonics is None:
            if given != (True, True):
                raise ValueError("give the coefficients a and b, or harmonics and amplitude")
            if np.shape(self.a) != np.shape(self.b):
                raise ValueError("a and b must have the same shape (n×L)")
            if self.model_fields_set & {"amplitude", "seed"}:
                raise ValueError("amplitude and seed go with harmonics, not with a and b")
        elif any(given) or self.amplitude is None:
            raise ValueError("with harmonics give amplitude (and seed), not a and b")
        return self


class FromFileSpec(_TrajectoryModel):
    """CSV of t and one column per joint, interpolated by a quintic spline; holds outside."""

    kind: Literal["from_file"]
    file: str = Field(min_length=1, description="CSV path, relative to the spec's folder")


class ConstantSpec(_TrajectoryModel):
    """Hold one position (regulation)."""

    kind: Literal["constant"]
    position: PerJoint = Field(description="rad")
    duration: Positive = Field(description="s")


TrajectorySpec = Annotated[
    SinusoidSpec | CriticallyDampedStepSpec | QuinticSpec | FourierSpec | FromFileSpec | ConstantSpec,
    Field(discriminator="kind"),
]
"""The ``trajectory:`` key of an experiment spec, chosen by ``kind``."""


# --------------------------------------------------------------------------
# Builders


def _per_joint(value: float | list[float], n: int, field: str) -> np.ndarray:
    """A scalar-or-list spec value as an ``(n,)`` float64 array."""
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise SpecError(
            f"expected a number or a list of {n} (one per joint), got {array.size} values", path=f"trajectory.{field}"
        )
    return array


def _joint_arrays(spec: BaseModel, n: int, *fields: str) -> list[np.ndarray]:
    """The per-joint ``fields`` of ``spec`` as ``(n,)`` arrays."""
    return [_per_joint(getattr(spec, field), n, field) for field in fields]


def _build_sinusoid(spec: SinusoidSpec, n: int, base_dir: Path | None) -> Sinusoid:
    """`Sinusoid` from its spec."""
    return Sinusoid(*_joint_arrays(spec, n, "offset", "amplitude", "omega", "phase"), duration=spec.duration)


def _build_step(spec: CriticallyDampedStepSpec, n: int, base_dir: Path | None) -> CriticallyDampedStep:
    """`CriticallyDampedStep` from its spec."""
    return CriticallyDampedStep(*_joint_arrays(spec, n, "start", "amplitude", "omega_n"), duration=spec.duration)


def _build_quintic(spec: QuinticSpec, n: int, base_dir: Path | None) -> QuinticWaypoints | SplineTrajectory:
    """`QuinticWaypoints` (``stop``) or a C4 `SplineTrajectory` at rest at its ends (``spline``)."""
    times = np.asarray(spec.times, dtype=np.float64)
    points = np.stack([_per_joint(p, n, f"points.{i}") for i, p in enumerate(spec.points)])
    if spec.interpolation == "stop":
        return QuinticWaypoints(times, points)
    rest = [(1, np.zeros(n)), (2, np.zeros(n))]
    spline = make_interp_spline(times, points, k=SPLINE_DEGREE, bc_type=(rest, rest))
    return SplineTrajectory.from_spline(spline)


def _random_fourier_coefficients(
    amplitude: np.ndarray, harmonics: int, omega_f: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform random a, b (n×L, rad/s) scaled so that |q − q0| <= amplitude (rad).

    |q_i − q0_i| <= Σ_l sqrt(a_il² + b_il²)/(ω_f l) for all t (triangle
    inequality); each joint's coefficients are scaled so that this bound
    equals its amplitude, so the actual peak is at most the amplitude.
    """
    a, b = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(2, amplitude.size, harmonics))
    bound = (np.hypot(a, b) / (omega_f * np.arange(1, harmonics + 1))).sum(axis=1)
    scale = (amplitude / bound)[:, None]
    return a * scale, b * scale


def _fourier_coefficients(rows: list[list[float]], n: int, field: str) -> np.ndarray:
    """Given a or b as an ``(n, L)`` array (rad/s)."""
    if len(rows) != n:
        raise SpecError(f"expected {n} rows (one per joint), got {len(rows)}", path=f"trajectory.{field}")
    return np.asarray(rows, dtype=np.float64)


def _build_fourier(spec: FourierSpec, n: int, base_dir: Path | None) -> Fourier:
    """`Fourier` from given or seeded random coefficients."""
    omega_f = 2.0 * np.pi * spec.base_frequency
    if spec.harmonics is None:
        a, b = _fourier_coefficients(spec.a, n, "a"), _fourier_coefficients(spec.b, n, "b")
    else:
        amplitude = _per_joint(spec.amplitude, n, "amplitude")
        a, b = _random_fourier_coefficients(amplitude, spec.harmonics, omega_f, spec.seed)
    duration = spec.duration if spec.duration is not None else 1.0 / spec.base_frequency
    return Fourier(_per_joint(spec.offset, n, "offset"), a, b, omega_f, duration)


def _build_from_file(spec: FromFileSpec, n: int, base_dir: Path | None) -> SplineTrajectory:
    """Not-a-knot quintic spline through the samples of the spec's CSV."""
    path = (base_dir or Path()) / Path(spec.file).expanduser()
    t, q = read_trajectory_csv(path, n, SPLINE_DEGREE + 1)
    return SplineTrajectory.from_spline(make_interp_spline(t, q, k=SPLINE_DEGREE))


def _build_constant(spec: ConstantSpec, n: int, base_dir: Path | None) -> Constant:
    """`Constant` from its spec."""
    return Constant(_per_joint(spec.position, n, "position"), spec.duration)


_KINDS = {
    "sinusoid": (SinusoidSpec, _build_sinusoid),
    "critically_damped_step": (CriticallyDampedStepSpec, _build_step),
    "quintic": (QuinticSpec, _build_quintic),
    "fourier": (FourierSpec, _build_fourier),
    "from_file": (FromFileSpec, _build_from_file),
    "constant": (ConstantSpec, _build_constant),
}


def build_trajectory(spec: TrajectorySpec, n: int, base_dir: Path | None = None) -> Trajectory:
    """Build the trajectory a spec describes, for a robot with ``n`` joints.

    Parameters
    ----------
    spec : TrajectorySpec
        Validated ``trajectory:`` spec.
    n : int
        Number of joints.
    base_dir : Path, optional
        Folder relative paths (``from_file``) resolve against: the spec's
        folder. Default: the working directory.

    Returns
    -------
    Trajectory
        Wrapped in `Repeated` when ``spec.repeat > 1``.

    Raises
    ------
    SpecError
        A per-joint field of the wrong length (path ``trajectory.<field>``)
        or a bad trajectory file (path ``trajectory.file``).
    """
    base = _KINDS[spec.kind][1](spec, n, base_dir)
    return base if spec.repeat == 1 else Repeated(base, spec.repeat)


def available_trajectories() -> dict[str, str]:
    """Trajectory kinds and their one-line descriptions, for ``robctl list trajectories``."""
    return {kind: model.__doc__.splitlines()[0] for kind, (model, _) in _KINDS.items()}
