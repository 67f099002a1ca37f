"""Reachset-conformant identification of guaranteed parameter and disturbance bounds.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C,
eq. (36) and the cost after it, Remark 5, and §IV ("test end", zero-phase
filtering, safety factor β of §IV-D).

The inverse-dynamics model ``τ* = M(q,Δ)q̈ + C(q,q̇,Δ)q̇ + f(q̇,Δ) + g(q,Δ) − d``
is *reachset conformant* on measured samples k = 1…L when every measured
torque lies in the interval the model predicts for the measured state
(eq. (36)). robctl's model is linear in the parameters (DESIGN.md), so with
the regressor ``Y_k = Y(q_k, q̇_k, q̈_k)`` (`robctl.robots.Regressor`), a
structure ``θ = θ0 + G·δ`` (generators G, p×k) and the per-joint
disturbance box ``d ∈ d_c ± d_r``, the identified set is

    θ = θ_c + G·diag(r)·δ,  δ ∈ [-1, 1]^k,   θ_c = θ0 + G·c,   r ≥ 0

and its predicted interval at sample k, joint i is
``Y_ki θ_c − d_c,i ± (|Y_ki G| r + d_r,i)`` (exact hull, DESIGN.md). Then
eq. (36) reads ``|τ_ki − Y_ki θ_c + d_c,i| ≤ |Y_ki G| r + d_r,i``: linear in
``x = (c, r, d_c, d_r)``. The summed width ``Σ_ki 2(|Y_ki G| r + d_r,i)`` is
linear too (the paper's Remark 5: the 1-norm problem is an LP, solved
globally), and the paper's 2-norm cost ``Σ_ki (τ̄ − τ̲)²`` is a convex QP.
The paper solved the problem locally with fmincon; robctl solves both
globally with HiGHS (highspy). The prior ("manually determined bounds",
§IV) limits the search: the identified coefficient box ``c ± r`` lies in the
prior's box, the disturbance box in the prior disturbance box.

Scale (L = 22254 samples × 6 joints ≈ 2.7·10⁵ two-sided rows in the paper):
both problems are solved by constraint generation — solve on a subset of
rows, add the most violated rows, repeat until no row is violated; the
result is the optimum of the full problem (each round's optimum is a lower
bound, the last one is feasible for all rows).

Numerics: torques are scaled by rms(τ − Yθ0), each generator by the RMS of
its regressor column, and the centre coefficients are whitened with the
eigen-decomposition of the column Gram matrix, so that the identifiable
directions (base parameters) are well conditioned. The 2-norm QP is solved
by Wolfe's minimum-norm-point algorithm with HiGHS's simplex as the linear
oracle (`_min_norm_point`): HiGHS's own active-set QP solver stalls or
fails ("Solve error", 10⁵⁺ iterations) on this degenerate problem, measured
on robctl data. After the solve, any residual excess of a training sample
(solver tolerance, ~1e-12 N·m) is added to the disturbance radius, so the
set contains every training sample exactly; containment is then checked
on the set itself (`containment`), not assumed.

Measured data: derivatives by zero-phase filtering and differentiation
(§IV: "the acceleration … is obtained through zero-phase-shift digital
filtering"); the measured torque goes through the same filter (standard
practice in identification, Swevers et al. 1997, so that torque and
acceleration see the same frequency response).
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal

import numpy as np
from pydantic import Field, ValidationError

from . import __version__
from .controllers import ControllerSpec
from .errors import SpecError
from .robots import Robot
from .schema import SpecModel
from .sensors import SensorSpec
from .trajectories import TrajectorySpec
from .uncertainty import (
    PAYLOAD_GENERATOR,
    DisturbanceBox,
    ParameterChoice,
    ParameterZonotope,
    UncertaintySet,
    UncertaintySpec,
    build_uncertainty,
    uncertainty_from_dict,
)

if TYPE_CHECKING:
    from .experiment import Experiment

SIGN_CONSTRAINED = (".m", ".armature", ".viscous", ".coulomb")
"""Parameters the default box keeps non-negative (mass, armature, friction)."""
MIN_SAMPLES = 20
"""Fewest samples a data file must keep after the filter's edge trimming."""
SAVGOL_ORDER = 5
"""Polynomial order of the Savitzky–Golay filter."""
EXCITED_RTOL = 1e-10
"""A generator whose regressor column RMS is below this × the largest is 'not excited'."""
WOLFE_RTOL = 1e-9
"""Wolfe's algorithm stops when the optimality gap is below this × the objective."""
WOLFE_MAX_MAJOR = 5000
"""Major iterations of Wolfe's algorithm per working set."""
FEASIBILITY_TOL = 1e-9
"""HiGHS primal/dual feasibility tolerance (normalised units)."""

Progress = Callable[[str, int, int], None]


# -- spec models ------------------------------------------------------------------

class DerivativeFilter(SpecModel):
    """Zero-phase filtering and differentiation of measured positions (and torque).

    ``butterworth``: ``scipy.signal.sosfiltfilt`` of an order-``order``
    Butterworth low-pass at ``cutoff_hz``, then central differences
    (``numpy.gradient``) for q̇ and q̈. ``savgol``: Savitzky–Golay
    smoothing and differentiation of polynomial order 5 (q̈ from a local
    quintic fit) over ``window`` samples, by default from the cut-off by
    Schafer's rule (R. W. Schafer, "What is a Savitzky-Golay filter?", IEEE
    Signal Processing Magazine 28(4), 2011: f_c ≈ (N+1)/(3.2M − 4.6) of
    Nyquist for a window of 2M+1 samples and order N). The first and last
    ``trim_s`` seconds (edge transients; default 4/cutoff_hz, measured on
    robctl data to bring the edge error to the noise floor) are dropped.
    """

    method: Literal["butterworth", "savgol"] = "butterworth"
    cutoff_hz: float = Field(10.0, gt=0, description="low-pass cut-off, Hz")
    order: int = Field(4, ge=1, le=10, description="Butterworth order")
    window: int | None = Field(None, ge=5, description="Savitzky–Golay window, samples (odd)")
    filter_torque: bool = Field(True, description="filter the measured torque with the same filter")
    trim_s: float | None = Field(None, ge=0, description="edge samples dropped, s; default 4/cutoff_hz")


class FitOptions(SpecModel):
    """How the bounds are fitted (``identification.fit`` of a spec; ``robctl identify`` options)."""

    structure: Literal["box", "uncertainty"] | UncertaintySpec = Field(
        "uncertainty", description="box: one generator per parameter; uncertainty: the spec's "
                                   "`uncertainty:` set (its generators and bounds are the prior); or an "
                                   "uncertainty section")
    norm: Literal[1, 2] = Field(1, description="1: summed width (LP); 2: summed squared width (QP)")
    safety_factor: float = Field(1.0, ge=1.0, description="β: the fitted set is enlarged by β (seed 001 §IV-D)")
    filter: DerivativeFilter = DerivativeFilter()
    stride: int = Field(1, ge=1, description="use every stride-th sample")
    test_end_levels: int = Field(0, ge=0, le=12, description="rows of the test-end table (0: none)")




class IdentificationSpec(SpecModel):
    """The ``identification:`` section: collect data on the true plant(s), fit, then run.

    The excitation trajectory (typically ``kind: fourier``) is tracked by the
    driving controller ``repeats`` times on each plant of ``plants`` (choices
    from the spec's ``uncertainty:`` set as for ``plant:``; an integer N means
    N random draws), with ``sensors`` (default: the spec's). The bounds are
    fitted with ``fit``; the spec's controllers then run with the identified
    set (and ``nominal:`` chosen from it) on the spec's ``plant:``.
    """

    excitation: TrajectorySpec
    controller: ControllerSpec
    repeats: int = Field(1, ge=1, description="laps of the excitation per plant")
    plants: list[ParameterChoice] | int | None = Field(
        None, description="plant variations (default: the spec's plant); N: N random draws")
    validation_plants: list[ParameterChoice] | int = Field(
        0, description="further plants whose data only check the fit (held out)")
    sensors: SensorSpec | None = Field(None, description="sensors during data collection")
    fit: FitOptions = FitOptions()


# -- data -------------------------------------------------------------------------

@dataclass(frozen=True)
class RawData:
    """One measured data file: uniformly sampled t (N,) s, q (N, n) rad, τ (N, n) N·m."""

    path: Path
    sha256: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray

    @property
    def dt(self) -> float:
        """Sampling time, s."""
        return float(self.t[1] - self.t[0])


@dataclass(frozen=True)
class Samples:
    """Processed samples of one or more files, concatenated in time order.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Sample time within its file, s.
    q, dq, ddq : ndarray, shape (M, n)
        Filtered position (rad) and its derivatives (rad/s, rad/s²).
    tau : ndarray, shape (M, n)
        (Filtered) measured torque, N·m.
    segment : ndarray of int, shape (M,)
        Index into ``files`` of each sample.
    files : list of dict
        ``{"file", "sha256", "samples"}`` per source file.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    segment: np.ndarray
    files: list[dict[str, Any]]

    @property
    def m(self) -> int:
        """Number of samples."""
        return self.t.size

    def head(self, count: int) -> "Samples":
        """The first ``count`` samples."""
        return Samples(self.t[:count], self.q[:count], self.dq[:count], self.ddq[:count],
                       self.tau[:count], self.segment[:count], self.files)


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def load_data(path: Path, robot: Robot) -> RawData:
    """Read a robctl run file (``.h5``) or a CSV of t, q…, τ… columns.

    Run files give ``/time``, ``/q_meas`` and ``/tau_meas``. robctl's
    ``/tau_meas[k]`` is the torque applied over the previous interval
    [t_{k-1}, t_k] (zero-order hold, `robctl.sensors`), so the torque at
    t_k is taken as the mean of the intervals before and after it,
    ``(tau_meas[k] + tau_meas[k+1]) / 2``, for k = 1…N−2 (on a motor-driven
    robot ``/tau_meas`` is N K_T I sampled at t_k and is used as is). CSV rows are
    taken as synchronous: header ``t, <n position columns>, <n columns whose
    names start with tau>``.

    Raises
    ------
    SpecError
        No torque, joint count different from the robot's, unreadable or
        non-uniformly sampled data, an incomplete run.
    """
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"data file not found: {path}")
    is_run = path.suffix.lower() in (".h5", ".hdf5")
    t, q, tau = _read_run_file(path, robot) if is_run else _read_csv(path, robot)
    _check_uniform(t, path)
    return RawData(path, file_sha256(path), t, q, tau)


def _read_run_file(path: Path, robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from .runlog import read_run

    run = read_run(path, series=["time", "q_meas", "tau_meas"])
    n_file = run.attrs.get("n_joints")
    if n_file is not None and int(n_file) != robot.n:
        raise SpecError(f"{path}: run of a {int(n_file)}-joint robot ({run.attrs.get('robot', '?')}), "
                        f"but robot {robot.name} has {robot.n} joints")
    if run.attrs.get("status", "ok") != "ok":
        raise SpecError(f"{path}: run did not complete (status {run.attrs.get('status')}); "
                        "identify from complete runs only")
    if "tau_meas" not in run.series:
        raise SpecError(f"{path}: no measured torque (/tau_meas) in this run file")
    t, q, tau = run.series.get("time"), run.series.get("q_meas"), run.series["tau_meas"]
    if t is None or q is None:
        raise SpecError(f"{path}: no /time or /q_meas in this run file")
    if q.ndim != 2 or q.shape[1] != robot.n:
        raise SpecError(f"{path}: {q.shape[-1]} joints in the data, robot {robot.name} has {robot.n}")
    if not np.all(np.isfinite(tau)):
        raise SpecError(f"{path}: measured torque has NaN values (not measured by this run's sensors)")
    if run.attrs.get("command_kind") == "voltage":  # motor-driven: N K_T I sampled at t_k
        return t[1:-1], q[1:-1], tau[1:-1]
    tau_sync = 0.5 * (tau[1:-1] + tau[2:])
    return t[1:-1], q[1:-1], tau_sync


def _read_csv(path: Path, robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        with path.open(newline="") as stream:
            rows = [row for row in csv.reader(stream) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SpecError(f"{path}: cannot read the data file ({err})") from None
    if not rows or rows[0][0].strip().lower() != "t":
        raise SpecError(f"{path}:1: the first row must be a header starting with the column t")
    names = [name.strip().lower() for name in rows[0][1:]]
    tau_cols = [i + 1 for i, name in enumerate(names) if name.startswith("tau")]
    q_cols = [i + 1 for i, name in enumerate(names) if not name.startswith("tau")]
    if not tau_cols:
        raise SpecError(f"{path}:1: no torque columns (names starting with 'tau'): "
                        "identification needs measured torque")
    if len(q_cols) != robot.n or len(tau_cols) != robot.n:
        raise SpecError(f"{path}:1: {len(q_cols)} position and {len(tau_cols)} torque columns, "
                        f"robot {robot.name} has {robot.n} joints")
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:]], dtype=float)
    except ValueError as err:
        raise SpecError(f"{path}: not a number ({err})") from None
    if data.ndim != 2 or data.shape[1] != len(rows[0]):
        raise SpecError(f"{path}: every row needs {len(rows[0])} values")
    if not np.all(np.isfinite(data)):
        raise SpecError(f"{path}: NaN or infinite values")
    return data[:, 0], data[:, q_cols], data[:, tau_cols]


def _check_uniform(t: np.ndarray, path: Path) -> None:
    if t.size < 3:
        raise SpecError(f"{path}: too few samples ({t.size})")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt + 1e-12:
        raise SpecError(f"{path}: samples must be uniformly spaced in time (zero-phase filtering)")


def _trim_count(filt: DerivativeFilter, dt: float) -> int:
    trim_s = filt.trim_s if filt.trim_s is not None else 4.0 / filt.cutoff_hz
    return int(np.ceil(trim_s / dt - 1e-9))


def estimate_derivatives(raw: RawData, filt: DerivativeFilter) -> tuple[np.ndarray, ...]:
    """(t, q, q̇, q̈, τ) after zero-phase filtering (`DerivativeFilter`), edges trimmed.

    Returns
    -------
    t : ndarray, shape (N',)
        s.
    q, dq, ddq, tau : ndarray, shape (N', n)
        rad, rad/s, rad/s², N·m.

    Raises
    ------
    SpecError
        The cut-off is not below Nyquist, or fewer than `MIN_SAMPLES` samples
        remain after trimming.
    """
    from scipy import signal

    dt = raw.dt
    nyquist = 0.5 / dt
    if filt.cutoff_hz >= nyquist:
        raise SpecError(f"{raw.path}: filter cut-off {filt.cutoff_hz:g} Hz is not below the Nyquist "
                        f"frequency {nyquist:g} Hz of the data", path="filter.cutoff_hz")
    trim = _trim_count(filt, dt)
    if raw.t.size < 2 * trim + MIN_SAMPLES:
        raise SpecError(f"{raw.path}: too few samples: {raw.t.size}, need at least {2 * trim + MIN_SAMPLES} "
                        f"({MIN_SAMPLES} after dropping {trim} samples at each end for the filter); "
                        "record longer data or raise the cut-off")
    if filt.method == "butterworth":
        sos = signal.butter(filt.order, filt.cutoff_hz, fs=1.0 / dt, output="sos")
        q = signal.sosfiltfilt(sos, raw.q, axis=0)
        dq = np.gradient(q, dt, axis=0)
        ddq = np.gradient(dq, dt, axis=0)
        tau = signal.sosfiltfilt(sos, raw.tau, axis=0) if filt.filter_torque else raw.tau
    else:
        window = _savgol_window(filt, dt, raw.t.size)
        sg = dict(window_length=window, polyorder=SAVGOL_ORDER, delta=dt, axis=0, mode="interp")
        q = signal.savgol_filter(raw.q, deriv=0, **sg)
        dq = signal.savgol_filter(raw.q, deriv=1, **sg)
        ddq = signal.savgol_filter(raw.q, deriv=2, **sg)
        tau = signal.savgol_filter(raw.tau, deriv=0, **sg) if filt.filter_torque else raw.tau
    keep = slice(trim, raw.t.size - trim)
    return raw.t[keep], q[keep], dq[keep], ddq[keep], np.asarray(tau)[keep]


def _savgol_window(filt: DerivativeFilter, dt: float, size: int) -> int:
    if filt.window is not None:
        window = filt.window
    else:  # Schafer (2011): f_c/f_nyquist ≈ (N+1)/(3.2 M − 4.6), window 2M+1, order N
        fc = filt.cutoff_hz / (0.5 / dt)
        window = 2 * int(np.ceil(((SAVGOL_ORDER + 1) / fc + 4.6) / 3.2)) + 1
    window += 1 - window % 2
    if window > size:
        raise SpecError(f"Savitzky–Golay window {window} longer than the data ({size} samples)",
                        path="filter.window")
    return window


def prepare_samples(paths: list[Path], robot: Robot, filt: DerivativeFilter, stride: int = 1) -> Samples:
    """Load, filter, differentiate and concatenate data files (in the given order)."""
    if not paths:
        raise SpecError("no data files given")
    parts, files = [], []
    for index, path in enumerate(paths):
        raw = load_data(path, robot)
        t, q, dq, ddq, tau = (a[::stride] for a in estimate_derivatives(raw, filt))
        parts.append((t, q, dq, ddq, tau, np.full(t.size, index)))
        files.append({"file": str(path), "sha256": raw.sha256, "samples": int(t.size)})
    arrays = [np.concatenate(column) for column in zip(*parts)]
    return Samples(*arrays[:5], arrays[5].astype(int), files)


def resolve_data_robot(paths: list[Path], ref: str | None) -> Robot:
    """The robot ``ref`` (name or URDF), or the one named in the first run file."""
    from .robots import load_robot

    if ref is not None:
        return load_robot(ref, Path.cwd())
    first = Path(paths[0]) if paths else None
    if first is not None and first.suffix.lower() in (".h5", ".hdf5") and first.is_file():
        from .runlog import read_run

        name = read_run(first).attrs.get("robot")
        if name:
            try:
                return load_robot(str(name), first.resolve().parent)
            except SpecError:
                raise SpecError(f"{first} was recorded on robot {name!r}, which is not found here; "
                                "give --robot NAME|URDF", path="--robot") from None
    raise SpecError("give the robot: --robot NAME|URDF (CSV data does not name it)", path="--robot")


def regressor_stack(robot: Robot, samples: Samples) -> np.ndarray:
    """Y (M, n, p) at every sample (`robctl.robots.Regressor`, friction/armature columns)."""
    reg = robot.regressor()
    Y = np.empty((samples.m, robot.n, robot.n_params))
    for k in range(samples.m):
        Y[k] = reg(samples.q[k], samples.dq[k], samples.ddq[k])
    return Y


# -- structure and prior ------------------------------------------------------------

@dataclass(frozen=True)
class Structure:
    """Directions that may vary, and the prior that bounds them.

    ``θ = theta0 + G·δ``; the identified coefficient box ``c ± r`` must lie
    in ``[lower, upper]`` (k,), the disturbance box in ``[d_lower, d_upper]``
    (n,) N·m; infinite entries mean unbounded.
    """

    theta0: np.ndarray
    G: np.ndarray
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    d_lower: np.ndarray
    d_upper: np.ndarray
    payload_mid_kg: float | None = None
    description: str = ""
    motors: Any = None

    @property
    def k(self) -> int:
        """Number of generators."""
        return self.G.shape[1]


def box_structure(robot: Robot) -> Structure:
    """One unit generator per parameter, centred on the URDF values.

    Prior: masses, armatures and friction coefficients stay non-negative;
    everything else (and the disturbance) is unbounded.
    """
    p, n = robot.n_params, robot.n
    theta0 = robot.theta_urdf.copy()
    lower = np.full(p, -np.inf)
    for i, name in enumerate(robot.param_names):
        if name.endswith(SIGN_CONSTRAINED):
            lower[i] = -theta0[i]
    return Structure(theta0, np.eye(p), tuple(robot.param_names), lower, np.full(p, np.inf),
                     np.full(n, -np.inf), np.full(n, np.inf), None,
                     f"box over all {p} parameters (masses, armature, friction ≥ 0)")


def structure_from_set(uset: UncertaintySet, bounded_disturbance: bool, description: str) -> Structure:
    """The generators of ``uset`` with the set itself as the prior."""
    Z, n = uset.parameters, uset.disturbance.center.size
    box = uset.disturbance
    d_lo = box.center - box.radius if bounded_disturbance else np.full(n, -np.inf)
    d_hi = box.center + box.radius if bounded_disturbance else np.full(n, np.inf)
    return Structure(Z.center.copy(), Z.generators.copy(), Z.names, -np.ones(Z.k), np.ones(Z.k),
                     d_lo, d_hi, Z.payload_mid_kg, description, uset.motors)


def structure_from_spec(spec: UncertaintySpec, robot: Robot, base_dir: Path | None,
                        description: str = "uncertainty spec") -> Structure:
    """The set an uncertainty spec describes as structure and prior (disturbance bounded if given)."""
    uset = build_uncertainty(spec, robot, base_dir)
    bounded = spec.disturbance is not None or spec.from_file is not None
    return structure_from_set(uset, bounded, description)


def load_structure(ref: str | None, robot: Robot) -> Structure:
    """Structure from ``box`` (default), an uncertainty file, a spec or an uncertainty section (YAML)."""
    if ref is None or ref == "box":
        return box_structure(robot)
    from .specio import load_yaml, validation_error_to_spec_error

    path = Path(ref)
    if not path.is_file():
        raise SpecError(f"structure file not found: {path} (or give 'box')", path="structure")
    data, marks = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError("a structure is an uncertainty file, a spec or an uncertainty section", file=str(path))
    if "parameters" in data:
        if data.get("robot") not in (None, robot.name):
            raise SpecError(f"uncertainty file is for robot {data.get('robot')!r}, not {robot.name!r}",
                            file=str(path))
        uset = uncertainty_from_dict(data, robot, str(path))
        return structure_from_set(uset, True, f"set of {path.name}")
    nested = "robot" in data or "uncertainty" in data
    section = (data.get("uncertainty") or {}) if nested else data
    if nested:
        marks = {key[1:]: line for key, line in marks.items() if key[:1] == ("uncertainty",)}
    try:
        spec = UncertaintySpec.model_validate(section)
    except ValidationError as err:
        raise validation_error_to_spec_error(err, marks, str(path), model=UncertaintySpec) from None
    return structure_from_spec(spec, robot, path.resolve().parent, f"uncertainty of {path.name}")


# -- the conformance problem -----------------------------------------------------------

@dataclass
class ConformanceProblem:
    """Eq. (36) on data: rows ``|b − Z c + d_c| ≤ |Z| r + d_r`` per sample and joint.

    Attributes
    ----------
    Z : ndarray, shape (M, n, k)
        ``Y G`` at every sample, N·m per unit coefficient.
    b : ndarray, shape (M, n)
        ``τ − Y θ0``, N·m.
    lower, upper : ndarray, shape (k,)
        Prior on the coefficient box (may be infinite).
    d_lower, d_upper : ndarray, shape (n,)
        Prior on the disturbance box, N·m.
    """

    Z: np.ndarray
    b: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    d_lower: np.ndarray
    d_upper: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        """(M samples, n joints, k generators)."""
        return self.Z.shape  # type: ignore[return-value]

    def head(self, count: int) -> "ConformanceProblem":
        """The problem on the first ``count`` samples."""
        return ConformanceProblem(self.Z[:count], self.b[:count], self.lower, self.upper,
                                  self.d_lower, self.d_upper)


def build_problem(Y: np.ndarray, tau: np.ndarray, structure: Structure) -> ConformanceProblem:
    """The conformance problem of regressors Y (M, n, p) and torques τ (M, n) N·m."""
    Z = Y @ structure.G
    b = tau - Y @ structure.theta0
    return ConformanceProblem(Z, b, structure.lower, structure.upper, structure.d_lower, structure.d_upper)


@dataclass
class ConformanceSolution:
    """Optimal ``(c, r, d_c, d_r)`` and how it was found.

    ``objective`` is the paper's cost on the problem's samples: Σ widths
    (N·m, norm 1) or Σ widths² (N²·m², norm 2), without the safety factor.
    """

    c: np.ndarray
    r: np.ndarray
    d_c: np.ndarray
    d_r: np.ndarray
    objective: float
    status: str
    norm: int
    method: str
    rounds: int
    rows: int
    total_rows: int
    solve_time_s: float
    excited: np.ndarray
    identifiable: int = 0
    adjustment: np.ndarray = field(default_factory=lambda: np.zeros(0))


class _Scaled:
    """The problem in normalised units (module docstring, "Numerics").

    Torques are divided by ``s_b = rms(b)``; coefficient j by its column RMS
    ``σ_j``; the centre coefficients are whitened, ``ĉ = T c̃`` with
    ``T = V Λ^{-1/2}`` from the eigen-decomposition of the Gram matrix of
    the normalised columns (identifiable directions get unit RMS, the null
    space keeps unit scale), so that the LP/QP is well conditioned.
    Variables ``x = [c̃ (k), r̂ (k), d̂_c (n), d̂_r (n)]``.
    """

    def __init__(self, prob: ConformanceProblem, excited: np.ndarray) -> None:
        Z = prob.Z[:, :, excited]
        M, n, k = Z.shape
        self.M, self.n, self.k = M, n, k
        self.s_b = float(np.sqrt(np.mean(prob.b ** 2))) or 1.0
        self.sigma = np.sqrt(np.mean(Z ** 2, axis=(0, 1)))
        self.Zn = Z / self.sigma
        self.absZ = np.abs(self.Zn)
        self.b = prob.b / self.s_b
        flat = self.Zn.reshape(M * n, k)
        gram = flat.T @ flat / (M * n)
        lam, V = np.linalg.eigh(gram)
        good = lam > 1e-12 * max(float(lam.max(initial=0.0)), 1e-300)
        scale = np.where(good, 1.0 / np.sqrt(np.where(good, lam, 1.0)), 1.0)
        self.T = V * scale
        self.rank = int(good.sum())
        self.W = self.Zn @ self.T
        self.lower = prob.lower[excited] * self.sigma / self.s_b
        self.upper = prob.upper[excited] * self.sigma / self.s_b
        self.d_lower, self.d_upper = prob.d_lower / self.s_b, prob.d_upper / self.s_b
        self.nvar = 2 * k + 2 * n

    def lp_cost(self) -> np.ndarray:
        """Mean width (normalised) as a linear cost on x."""
        k, n = self.k, self.n
        cost = np.zeros(self.nvar)
        cost[k:2 * k] = 2.0 * self.absZ.mean(axis=(0, 1))
        cost[2 * k + n:] = 2.0 / n
        return cost

    @property
    def width_index(self) -> np.ndarray:
        """Indices of the width variables w = (r̂, d̂_r) in x."""
        k, n = self.k, self.n
        return np.r_[np.arange(k, 2 * k), np.arange(2 * k + n, 2 * k + 2 * n)]

    def width_metric(self) -> np.ndarray:
        """H (k+n, k+n) with wᵀHw = mean squared width (normalised): 4/R · AᵀA, A rows [|Ẑ_ki|, e_i]."""
        k, n, R = self.k, self.n, self.M * self.n
        A = self.absZ
        flat = A.reshape(self.M * n, k)
        H = np.zeros((k + n, k + n))
        H[:k, :k] = flat.T @ flat
        H[:k, k:] = A.sum(axis=0).T
        H[k:, :k] = H[:k, k:].T
        H[k:, k:] = self.M * np.eye(n)
        return H * (4.0 / R)

    def violations(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(|e| − w, sign(e)) per (sample, joint), flattened; e = b − Zc + d_c, w = |Z| r + d_r."""
        k, n = self.k, self.n
        e = self.b - self.W @ x[:k] + x[2 * k:2 * k + n]
        w = self.absZ @ x[k:2 * k] + x[2 * k + n:]
        return (np.abs(e) - w).ravel(), np.where(e >= 0, 1.0, -1.0).ravel()

    def rows(self, flat: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, ...]:
        """CSR data of eq.-(36) rows (lower bounds, starts, indices, values) for (sample·n + joint, ±1)."""
        k, n = self.k, self.n
        sample, joint = np.divmod(flat, n)
        width = 2 * k + 2
        values = np.empty((flat.size, width))
        values[:, :k] = side[:, None] * self.W[sample, joint]
        values[:, k:2 * k] = self.absZ[sample, joint]
        values[:, 2 * k] = -side
        values[:, 2 * k + 1] = 1.0
        index = np.empty((flat.size, width), dtype=np.int32)
        index[:, :2 * k] = np.arange(2 * k)
        index[:, 2 * k] = 2 * k + joint
        index[:, 2 * k + 1] = 2 * k + n + joint
        starts = np.arange(0, values.size, width, dtype=np.int32)
        return side * self.b[sample, joint], starts, index.ravel(), values.ravel()

    def prior_rows(self) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
        """Rows (lo, hi, indices, values) of the prior: lower ≤ ĉ ∓ r̂ ≤ upper, same for d."""
        k, n = self.k, self.n
        out = []
        for j in range(k):
            cols = np.r_[np.arange(k), k + j].astype(np.int32)
            if np.isfinite(self.lower[j]):
                out.append((self.lower[j], np.inf, cols, np.r_[self.T[j], -1.0]))
            if np.isfinite(self.upper[j]):
                out.append((-np.inf, self.upper[j], cols, np.r_[self.T[j], 1.0]))
        for i in range(n):
            cols = np.array([2 * k + i, 2 * k + n + i], dtype=np.int32)
            if np.isfinite(self.d_lower[i]):
                out.append((self.d_lower[i], np.inf, cols, np.array([1.0, -1.0])))
            if np.isfinite(self.d_upper[i]):
                out.append((-np.inf, self.d_upper[i], cols, np.array([1.0, 1.0])))
        return out

    def unscale(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(c, r, d_c, d_r) in SI units from normalised x."""
        k, n = self.k, self.n
        c = self.T @ x[:k] * self.s_b / self.sigma
        r = x[k:2 * k] * self.s_b / self.sigma
        return c, r, x[2 * k:2 * k + n] * self.s_b, x[2 * k + n:] * self.s_b


class _Highs:
    """The HiGHS LP of the working set: variables x, prior rows, eq.-(36) rows added in rounds."""

    def __init__(self, scaled: _Scaled, cost: np.ndarray, time_limit_s: float | None) -> None:
        import highspy

        self.highspy = highspy
        self.nvar = scaled.nvar
        h = _new_highs()
        for option in ("primal_feasibility_tolerance", "dual_feasibility_tolerance"):
            h.setOptionValue(option, FEASIBILITY_TOL)
        if time_limit_s is not None:
            h.setOptionValue("time_limit", float(time_limit_s))
        inf = highspy.kHighsInf
        k, n = scaled.k, scaled.n
        lower = np.r_[np.full(k, -inf), np.zeros(k), np.full(n, -inf), np.zeros(n)]
        h.addVars(scaled.nvar, lower, np.full(scaled.nvar, inf))
        h.setOptionValue("presolve", "off")  # re-solves start from the previous basis
        self.h = h
        self.set_cost(cost)
        for lo, hi, cols, vals in scaled.prior_rows():
            h.addRow(_inf(lo, inf), _inf(hi, inf), cols.size, cols, vals)
        self.n_prior = h.getNumRow()

    def add(self, lower: np.ndarray, starts: np.ndarray, index: np.ndarray, values: np.ndarray) -> None:
        """Add rows ``lower ≤ a·x``."""
        inf = self.highspy.kHighsInf
        self.h.addRows(lower.size, lower, np.full(lower.size, inf), values.size, starts, index, values)

    def set_cost(self, cost: np.ndarray) -> None:
        """Replace the linear cost (n_var,)."""
        self.h.changeColsCost(self.nvar, np.arange(self.nvar, dtype=np.int32), np.asarray(cost, dtype=float))

    def solve(self, primal: bool = False) -> tuple[str, np.ndarray]:
        """Run HiGHS from the current basis: dual simplex after adding rows, primal after a cost change."""
        h = self.h
        h.setOptionValue("simplex_strategy", 4 if primal else 1)
        h.run()
        return h.modelStatusToString(h.getModelStatus()), np.array(h.getSolution().col_value)

    @property
    def n_rows(self) -> int:
        """Rows of eq. (36) in the model."""
        return self.h.getNumRow() - self.n_prior


def _new_highs() -> Any:
    """A silent ``highspy.Highs``; its one-time banner (C-level stdout) goes to /dev/null."""
    import os
    import sys

    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    return h


def _highs_version() -> str:
    import highspy

    return f"{highspy.HIGHS_VERSION_MAJOR}.{highspy.HIGHS_VERSION_MINOR}.{highspy.HIGHS_VERSION_PATCH}"


def _inf(value: float, inf: float) -> float:
    """``value``, or HiGHS's ±infinity for an infinite one."""
    return float(value) if np.isfinite(value) else float(np.copysign(inf, value))


def solve_conformance(prob: ConformanceProblem, norm: int = 1, method: str = "generation",
                      batch: int | None = None, max_rounds: int = 500, tol: float = 1e-7,
                      time_limit_s: float | None = None, initial: np.ndarray | None = None) -> ConformanceSolution:
    """Minimum-width reachset-conformant set (seed 001 eq. (36), cost after it, Remark 5).

    Parameters
    ----------
    prob : ConformanceProblem
    norm : {1, 2}
        1: minimise the summed interval width (LP); 2: the summed squared
        width (the paper's cost; QP, by `_min_norm_point` on each working set).
    method : {"generation", "full"}
        ``generation``: constraint generation (start on a stride subset of
        samples, add up to ``batch`` most violated rows per round until none
        exceeds ``tol``); ``full``: every row at once (for checking).
    batch : int, optional
        Rows added per round; default ``max(200, 2·nvar)``.
    tol : float
        Violation tolerance in units of rms(τ − Yθ0).
    time_limit_s : float, optional
        HiGHS time limit per solve.
    initial : ndarray of int, optional
        Flat row ids (sample·n + joint) to start from (warm start of nested fits).

    Returns
    -------
    ConformanceSolution
        In SI units, before the containment adjustment (see `identify`).

    Raises
    ------
    SpecError
        The prior admits no conformant set (infeasible).
    """
    t0 = _time.perf_counter()
    M, n, k_all = prob.shape
    rms = np.sqrt(np.mean(prob.Z ** 2, axis=(0, 1))) if k_all else np.zeros(0)
    excited = rms > EXCITED_RTOL * max(float(rms.max(initial=0.0)), 1e-300)
    scaled = _Scaled(prob, excited)
    lp = _Highs(scaled, scaled.lp_cost(), time_limit_s)
    H = scaled.width_metric() if norm == 2 else None
    flat = np.arange(M * n) if method == "full" else _initial_rows(scaled, initial)
    lp.add(*scaled.rows(np.r_[flat, flat], np.r_[np.ones(flat.size), -np.ones(flat.size)]))
    batch = batch or max(200, 2 * scaled.nvar)
    rounds, x = 0, None
    while True:  # constraint generation (one pass for method="full")
        rounds += 1
        if H is None:
            status, x = lp.solve()
        else:
            status, x = _min_norm_point(lp, scaled, H, x)
        limited = not _check_status(status)
        v, sign = scaled.violations(x)
        bad = np.flatnonzero(v > tol)
        if method == "full" or limited or bad.size == 0 or rounds >= max_rounds:
            break
        if bad.size > batch:
            bad = bad[np.argpartition(-v[bad], batch)[:batch]]
        lp.add(*scaled.rows(bad, sign[bad]))
    if bad.size and method != "full" and not limited:
        status = f"{status} (round limit {max_rounds}: {bad.size} rows still violated)"
    return _solution(prob, scaled, x, excited, status, norm, method, rounds, lp.n_rows,
                     _time.perf_counter() - t0)


def _min_norm_point(lp: _Highs, scaled: _Scaled, H: np.ndarray,
                    x_prev: np.ndarray | None) -> tuple[str, np.ndarray]:
    """Minimise wᵀHw (mean squared width) over the working set: Wolfe's algorithm, HiGHS as oracle.

    P. Wolfe, "Finding the nearest point in a polytope", Math. Programming
    11 (1976) 128–149, in the metric H: keep a corral S of LP vertices and
    the H-nearest point x of its convex hull; the oracle ``min (Hx_w)ᵀw``
    over the working set (an LP, warm-started) either certifies optimality
    (gap ``x_wᵀHx_w − q_wᵀHx_w`` below `WOLFE_RTOL` × objective: first-order
    optimality of the convex QP) or returns a vertex q to add; minor cycles
    move x to the affine minimiser of S, dropping vertices. The centre part
    (c, d_c) of x is the same convex combination of the vertices', hence
    feasible. Start: the LP optimum (first round) or the oracle at the
    previous round's point.
    """
    wi = scaled.width_index
    cost = np.zeros(scaled.nvar)
    if x_prev is None:
        lp.set_cost(scaled.lp_cost())
        status, q = lp.solve()
    else:
        cost[wi] = H @ x_prev[wi]
        lp.set_cost(cost)
        status, q = lp.solve(primal=True)
    if status != "Optimal":
        return status, q
    corral, lam = q[None, :], np.ones(1)
    x, best, stalled = q, np.inf, 0
    for _ in range(WOLFE_MAX_MAJOR):
        g = H @ x[wi]
        cost[wi] = g
        lp.set_cost(cost)
        status, q = lp.solve(primal=True)
        if status != "Optimal":
            return status, x
        objective = float(x[wi] @ g)
        gap = objective - float(q[wi] @ g)
        if gap <= WOLFE_RTOL * max(objective, 1e-300):
            return "Optimal", x
        stalled = stalled + 1 if objective >= best else 0
        if stalled >= 3:  # no progress at the solver's precision
            return ("Optimal" if gap <= 1e-6 * objective else "Iteration limit reached"), x
        best = min(best, objective)
        corral, lam = np.vstack([corral, q]), np.r_[lam, 0.0]
        corral, lam = _wolfe_minor(corral, lam, H, wi)
        x = lam @ corral
    return "Iteration limit reached", x


def _wolfe_minor(corral: np.ndarray, lam: np.ndarray, H: np.ndarray,
                 wi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wolfe's minor cycles: move the weights λ to the affine H-minimiser of the corral, dropping points."""
    while True:
        P = corral[:, wi]
        m = P.shape[0]
        system = np.zeros((m + 1, m + 1))
        system[:m, :m] = P @ H @ P.T
        system[:m, m] = system[m, :m] = 1.0
        alpha = np.linalg.lstsq(system, np.r_[np.zeros(m), 1.0], rcond=None)[0][:m]
        if np.all(alpha > 1e-14):
            return corral, alpha
        neg = alpha <= 1e-14
        theta = float(np.min(lam[neg] / (lam[neg] - alpha[neg])))
        lam = theta * alpha + (1.0 - theta) * lam
        keep = lam > 1e-14
        corral, lam = corral[keep], lam[keep] / lam[keep].sum()


def _initial_rows(scaled: _Scaled, initial: np.ndarray | None) -> np.ndarray:
    """Flat row ids of the first working set: every joint of a stride subset, plus ``initial``."""
    M, n = scaled.M, scaled.n
    stride = max(1, M // max(1, (4 * scaled.nvar) // n + 1))
    flat = (np.arange(0, M, stride)[:, None] * n + np.arange(n)).ravel()
    return flat if initial is None else np.union1d(flat, initial[initial < M * n])


def _solution(prob: ConformanceProblem, scaled: _Scaled, x: np.ndarray, excited: np.ndarray, status: str,
              norm: int, method: str, rounds: int, rows: int, elapsed: float) -> ConformanceSolution:
    """SI solution for all k generators and the paper's objective.

    Generators the data do not excite keep their prior: centre 0 and the
    largest radius inside the prior box (0 when the prior is unbounded).
    """
    n = scaled.n
    c, r, d_c, d_r = scaled.unscale(x)
    c_all = np.zeros(excited.size)
    r_all = np.minimum(-prob.lower, prob.upper)
    r_all[~np.isfinite(r_all)] = 0.0
    c_all[excited], r_all[excited] = c, r
    sol = ConformanceSolution(c_all, r_all, d_c, d_r, 0.0, status, norm, method, rounds, rows,
                              2 * prob.shape[0] * n, elapsed, excited, identifiable=scaled.rank)
    sol.objective = conformance_objective(prob, sol, norm)
    return sol


def _check_status(status: str) -> bool:
    """True when optimal, False at a time or iteration limit; raises otherwise (infeasible: a user error)."""
    if "nfeasible" in status:
        raise SpecError("infeasible prior: no parameter set inside the prior bounds (and disturbance bound) "
                        "contains every measured torque; widen the prior or allow a disturbance",
                        path="structure")
    if status in ("Time limit reached", "Iteration limit reached"):
        return False
    if status != "Optimal":
        raise RuntimeError(f"HiGHS did not solve the identification problem (status: {status})")
    return True


def conformance_objective(prob: ConformanceProblem, sol: ConformanceSolution, norm: int) -> float:
    """The paper's cost of ``sol`` on ``prob``: Σ widths (norm 1) or Σ widths² (norm 2), SI."""
    width = 2.0 * (np.abs(prob.Z) @ sol.r + sol.d_r)
    return float(width.sum() if norm == 1 else (width ** 2).sum())


def enforce_containment(prob: ConformanceProblem, sol: ConformanceSolution) -> None:
    """Widen ``d_r`` per joint by any residual excess (solver tolerance), so every sample is inside."""
    e = prob.b - prob.Z @ sol.c + sol.d_c
    excess = np.max(np.abs(e) - (np.abs(prob.Z) @ sol.r + sol.d_r), axis=0)
    sol.adjustment = np.maximum(excess, 0.0) * (1 + 1e-9)
    sol.d_r = sol.d_r + sol.adjustment


# -- the identified set and its checks ----------------------------------------------------

def identified_set(structure: Structure, sol: ConformanceSolution, beta: float,
                   provenance: dict[str, Any]) -> UncertaintySet:
    """``θ_c = θ0 + G c``, generators ``β·G_j·r_j`` (zero ones dropped), disturbance ``d_c ± β d_r``."""
    center = structure.theta0 + structure.G @ sol.c
    keep = np.flatnonzero(sol.r > 0)
    G = structure.G[:, keep] * (beta * sol.r[keep])
    names = tuple(structure.names[j] for j in keep)
    payload = None
    if PAYLOAD_GENERATOR in names and structure.payload_mid_kg is not None:
        j = structure.names.index(PAYLOAD_GENERATOR)
        payload = structure.payload_mid_kg + _payload_half(structure, j) * sol.c[j]
    zonotope = ParameterZonotope(center, G, names, payload)
    return UncertaintySet(zonotope, DisturbanceBox(sol.d_c.copy(), beta * sol.d_r), provenance, structure.motors)


def _payload_half(structure: Structure, j: int) -> float:
    """kg per unit coefficient of the payload generator (its mass entry)."""
    column = structure.G[:, j]
    return float(column[np.flatnonzero(column)[0]])


def predicted_interval(uset: UncertaintySet, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torque interval (lower, upper), each (M, n) N·m, of the set at regressors Y (M, n, p).

    ``Y θ_c − d_c ∓ (|Y G|·1 + d_r)`` (sign convention τ = Yθ − d, DESIGN.md).
    """
    Z = uset.parameters
    mid = Y @ Z.center - uset.disturbance.center
    rad = np.abs(Y @ Z.generators).sum(axis=2) + uset.disturbance.radius
    return mid - rad, mid + rad


def containment(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, Any]:
    """Fraction of (sample, joint) pairs inside, samples outside and the largest excess per joint."""
    scale = max(1.0, float(np.max(np.abs(tau), initial=0.0)))
    excess = np.maximum(lower - tau, tau - upper)
    outside = excess > 1e-9 * scale
    return {"samples": int(tau.shape[0]),
            "contained_fraction": float(1.0 - outside.mean()) if outside.size else 1.0,
            "samples_all_joints_inside": float(1.0 - outside.any(axis=1).mean()) if outside.size else 1.0,
            "outside": outside.sum(axis=0).astype(int).tolist(),
            "max_excess": np.maximum(excess.max(axis=0, initial=-np.inf), 0.0).tolist()}


# -- the whole fit ------------------------------------------------------------------------

@dataclass
class IdentificationResult:
    """What `identify` returns: the set, the solution, the report (JSON-ready), the plot data."""

    uset: UncertaintySet
    solution: ConformanceSolution
    report: dict[str, Any]
    structure: Structure
    training: Samples
    training_interval: tuple[np.ndarray, np.ndarray]


def identify(robot: Robot, train: Samples, structure: Structure, options: FitOptions,
             validation: Samples | None = None, method: str = "generation",
             time_limit_s: float | None = None) -> IdentificationResult:
    """Fit the tightest reachset-conformant set to ``train`` (seed 001 §III-C).

    Steps: regressors, problem, LP/QP (`solve_conformance`), containment
    adjustment (`enforce_containment`), set with safety factor β, then
    checks *on the set* (independent of the solver's variables): training
    and validation containment, mean predicted width per joint, and the
    optional test-end table.
    """
    Y = regressor_stack(robot, train)
    prob = build_problem(Y, train.tau, structure)
    sol = solve_conformance(prob, options.norm, method, time_limit_s=time_limit_s)
    enforce_containment(prob, sol)
    beta = options.safety_factor
    provenance = _provenance(train, validation, structure, options, sol)
    uset = identified_set(structure, sol, beta, provenance)
    lower, upper = predicted_interval(uset, Y)
    report = _report(robot, structure, sol, uset, options, train.tau, lower, upper)
    if validation is not None:
        Yv = regressor_stack(robot, validation)
        lo_v, hi_v = predicted_interval(uset, Yv)
        report["validation"] = containment(validation.tau, lo_v, hi_v)
        report["validation"]["mean_width"] = (hi_v - lo_v).mean(axis=0).tolist()
    if options.test_end_levels:
        report["test_end"] = end_of_testing_table(prob, options.norm, options.test_end_levels, sol)
    provenance.update(training_containment=report["training"]["contained_fraction"],
                      validation_containment=(report.get("validation") or {}).get("contained_fraction"))
    return IdentificationResult(uset, sol, report, structure, train, (lower, upper))


def identify_files(paths: list[Path], robot: Robot, structure: Structure, options: FitOptions,
                   validate: list[Path] | None = None, method: str = "generation") -> IdentificationResult:
    """`identify` on data files (run files or CSV)."""
    train = prepare_samples(paths, robot, options.filter, options.stride)
    validation = prepare_samples(validate, robot, options.filter, options.stride) if validate else None
    return identify(robot, train, structure, options, validation, method)


def end_of_testing_table(prob: ConformanceProblem, norm: int, levels: int,
                         final: ConformanceSolution) -> list[dict[str, Any]]:
    """Seed 001 §IV test-end criterion: fit on the first L samples, L = M/2^(levels−1) … M.

    Per L: mean predicted width per joint over *all* M samples, summed
    disturbance radius, and the fraction of all samples the L-fit contains
    (before the safety factor); the bounds have stopped growing when more
    data no longer changes them ("a sufficient number of tests L has been
    conducted if the identification results are the same for all the
    additional tests", §III-C). Nested fits warm-start from the previous
    fit's tight rows.
    """
    M = prob.shape[0]
    counts = sorted({max(2, int(round(M / 2 ** i))) for i in range(levels)})
    rows, warm = [], None
    for L in counts:
        sol = final if L == M else solve_conformance(prob.head(L), norm, initial=warm)
        if L != M:
            enforce_containment(prob.head(L), sol)
        width = 2.0 * (np.abs(prob.Z) @ sol.r + sol.d_r)
        e = prob.b - prob.Z @ sol.c + sol.d_c
        inside = np.abs(e) <= 0.5 * width + 1e-9 * max(1.0, float(np.abs(prob.b).max()))
        tight = np.abs(np.abs(e) - 0.5 * width) <= 1e-6 * max(1.0, float(np.abs(prob.b).max()))
        warm = np.flatnonzero(tight[:L].ravel())
        rows.append({"samples": L, "mean_width": width.mean(axis=0).tolist(),
                     "total_width_mean": float(width.sum(axis=1).mean()),
                     "disturbance_radius_sum": float(sol.d_r.sum()),
                     "contained_fraction_all": float(inside.mean())})
    return rows


def _provenance(train: Samples, validation: Samples | None, structure: Structure, options: FitOptions,
                sol: ConformanceSolution) -> dict[str, Any]:
    return {
        "method": "robctl identify: reachset conformance, seeds/001_061f90cfaac33ab3.txt §III-C eq. (36)",
        "robctl_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "data": train.files,
        "validation_data": validation.files if validation is not None else [],
        "samples": int(train.m),
        "structure": structure.description,
        "norm": int(options.norm),
        "safety_factor": float(options.safety_factor),
        "objective": float(sol.objective),
        "objective_unit": "N*m (sum of widths)" if options.norm == 1 else "(N*m)^2 (sum of squared widths)",
        "filter": options.filter.model_dump(),
        "stride": int(options.stride),
        "solver": {"name": f"HiGHS {_highs_version()}", "status": sol.status,
                   "method": sol.method, "rounds": int(sol.rounds), "rows": int(sol.rows),
                   "total_rows": int(sol.total_rows), "time_s": float(sol.solve_time_s),
                   "tolerance_adjustment": [float(a) for a in sol.adjustment]},
    }


def _report(robot: Robot, structure: Structure, sol: ConformanceSolution, uset: UncertaintySet,
            options: FitOptions, tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, Any]:
    beta = options.safety_factor
    generators = [_generator_row(robot, structure, j, sol, beta) for j in range(structure.k)]
    d_lo, d_hi = uset.disturbance.center - uset.disturbance.radius, uset.disturbance.center + uset.disturbance.radius
    disturbance = [{"joint": name, "lower": float(d_lo[i]), "upper": float(d_hi[i]),
                    "prior_lower": _num(structure.d_lower[i]), "prior_upper": _num(structure.d_upper[i])}
                   for i, name in enumerate(robot.joint_names)]
    warnings = []
    body_mass = uset.parameters.center[: robot.n_body_params].reshape(-1, 10)[:, 0]
    if np.any(body_mass <= 0):
        warnings.append("a body mass of the identified centre is not positive: give a prior (--structure)")
    if sol.identifiable < int(sol.excited.sum()):
        warnings.append(f"the data determine {sol.identifiable} combinations of the {int(sol.excited.sum())} "
                        "excited generators (base parameters): values along the others are the solver's choice")
    if not sol.excited.all():
        warnings.append(f"{int((~sol.excited).sum())} generator(s) not excited by the data: kept at the prior "
                        "(zero radius where the prior is unbounded)")
    return {
        "robot": robot.name, "joints": robot.joint_names, "samples": int(tau.shape[0]),
        "structure": structure.description, "norm": options.norm, "safety_factor": beta,
        "objective": sol.objective, "solver": uset.provenance["solver"],
        "generators": generators, "disturbance": disturbance,
        "training": containment(tau, lower, upper),
        "mean_width": (upper - lower).mean(axis=0).tolist(),
        "validation": None, "test_end": [], "warnings": warnings,
    }


def _num(value: float) -> float | None:
    """JSON-friendly bound: None for an infinite one."""
    return float(value) if np.isfinite(value) else None


def _generator_row(robot: Robot, structure: Structure, j: int, sol: ConformanceSolution,
                   beta: float) -> dict[str, Any]:
    """Identified and prior interval of generator j, in SI units where it has one."""
    lo, hi = sol.c[j] - beta * sol.r[j], sol.c[j] + beta * sol.r[j]
    plo, phi = structure.lower[j], structure.upper[j]
    column = structure.G[:, j]
    nonzero = np.flatnonzero(column)
    name = structure.names[j]
    if name == PAYLOAD_GENERATOR and structure.payload_mid_kg is not None:
        offset, scale, unit, parameter = structure.payload_mid_kg, _payload_half(structure, j), "kg", "payload mass"
    elif nonzero.size == 1:
        i = int(nonzero[0])
        offset, scale = structure.theta0[i], column[i]
        parameter, unit = robot.param_names[i], _unit(robot.param_names[i])
    else:
        offset, scale, unit, parameter = 0.0, 1.0, "coefficient", name
    values = sorted((offset + scale * lo, offset + scale * hi))
    prior = sorted((offset + scale * plo if np.isfinite(plo) else -np.sign(scale) * np.inf,
                    offset + scale * phi if np.isfinite(phi) else np.sign(scale) * np.inf))
    return {"name": name, "parameter": parameter, "unit": unit, "lower": values[0], "upper": values[1],
            "prior_lower": _num(prior[0]), "prior_upper": _num(prior[1]),
            "excited": bool(sol.excited[j])}


def _unit(param: str) -> str:
    """SI unit of a parameter by its name (robctl.robots layout)."""
    suffix = param.rsplit(".", 1)[-1]
    if suffix == "m":
        return "kg"
    if suffix in ("mx", "my", "mz"):
        return "kg*m"
    return {"armature": "kg*m^2", "viscous": "N*m*s/rad", "coulomb": "N*m"}.get(suffix, "kg*m^2")


# -- conformance check of a given set -------------------------------------------------------

def check_conformance(uset: UncertaintySet, robot: Robot, samples: Samples, worst: int = 20) -> dict[str, Any]:
    """Which samples fall outside the set's predicted interval, and by how much (``--check``)."""
    Y = regressor_stack(robot, samples)
    lower, upper = predicted_interval(uset, Y)
    report = containment(samples.tau, lower, upper)
    excess = np.maximum(lower - samples.tau, samples.tau - upper)
    flat = np.argsort(-excess, axis=None)[:worst]
    rows = []
    for f in flat:
        k, i = np.unravel_index(f, excess.shape)
        if excess[k, i] <= 1e-9 * max(1.0, float(np.abs(samples.tau).max())):
            break
        rows.append({"file": samples.files[samples.segment[k]]["file"], "t": float(samples.t[k]),
                     "joint": robot.joint_names[i], "tau": float(samples.tau[k, i]),
                     "lower": float(lower[k, i]), "upper": float(upper[k, i]), "excess": float(excess[k, i])})
    report.update(robot=robot.name, joints=robot.joint_names, files=samples.files, worst=rows,
                  mean_width=(upper - lower).mean(axis=0).tolist())
    return report


# -- identification as a spec step ------------------------------------------------------------

def identify_experiment(exp: "Experiment", out_dir: Path, progress: Progress | None = None) -> "Experiment":
    """The ``identification:`` step of a spec: collect, fit, and hand back the experiment to run.

    Data are collected on each plant of the plan (`collect_data`, one run
    file each, in ``out_dir``), the bounds fitted (`identify`), the set
    written to ``<out_dir>/<name>-identified-<stamp>.yaml``, and the
    experiment returned with the identified set as its uncertainty and
    ``nominal:`` re-chosen from it. The true plant is untouched.
    """
    from .experiment import STREAM_PLANT, rng_for
    from .robots import Dynamics
    from .uncertainty import choose_parameters

    loaded, ident, out_dir = exp.loaded, exp.spec.identification, Path(out_dir)
    structure = _plan_structure(exp, ident.fit)
    train = collect_data(exp, ident.plants, "train", out_dir, progress)
    held = collect_data(exp, ident.validation_plants, "validation", out_dir, progress) \
        if ident.validation_plants else []
    try:
        result = identify_files(train, exp.robot, structure, ident.fit, held or None)
    except SpecError as err:
        raise loaded.locate(SpecError(err.message, path=_fit_path(err.path))) from None
    uset = result.uset
    uset.provenance["report"] = {key: result.report[key] for key in
                                 ("training", "validation", "mean_width", "disturbance", "warnings")}
    _write_set(uset, exp.robot, out_dir, exp.spec.name)
    try:
        nominal = choose_parameters(exp.spec.nominal, uset, exp.robot, rng_for(exp.spec.seed, STREAM_PLANT),
                                    exp.plant.theta, "nominal")
    except SpecError as err:
        raise loaded.locate(err) from None
    return replace(exp, uncertainty=uset, nominal=Dynamics(exp.robot, nominal),
                   plant_in_set=bool(uset.parameters.contains(exp.plant.theta)))


def _fit_path(path: str | None) -> str:
    return "identification.fit" + (f".{path}" if path else "")


def _plan_structure(exp: "Experiment", fit: FitOptions) -> Structure:
    if fit.structure == "box":
        return box_structure(exp.robot)
    if fit.structure == "uncertainty":
        spec = exp.spec.uncertainty
        bounded = spec is not None and (spec.disturbance is not None or spec.from_file is not None)
        return structure_from_set(exp.uncertainty, bounded, "the spec's uncertainty set")
    try:
        return structure_from_spec(fit.structure, exp.robot, exp.loaded.base_dir,
                                   "identification.fit.structure")
    except SpecError as err:
        raise exp.loaded.locate(SpecError(err.message, path=f"identification.fit.structure.{err.path}"
                                          if err.path else "identification.fit.structure")) from None


def collect_data(exp: "Experiment", plants: list[Any] | int | None, role: str, out_dir: Path,
                 progress: Progress | None = None) -> list[Path]:
    """Run the driving controller on the excitation for each plant; the run files' paths.

    Each plant gets its own spec (the original with ``trajectory`` = the
    excitation repeated ``repeats`` times, ``controller`` = the driving
    controller, ``plant`` = the variation, a seed derived from the spec's
    seed, plant index and role, ``sensors`` of the plan) so that every run
    file records exactly how its data were made.
    """
    from .runner import default_output_path, run_loaded
    from .spec import spec_from_data

    loaded = exp.loaded
    raw = loaded.data["identification"]
    choices = _plant_choices(plants, raw.get("plants" if role == "train" else "validation_plants"),
                             loaded.data.get("plant", "center"))
    paths = []
    for i, choice in enumerate(choices):
        data = _collection_data(loaded.data, raw, choice, _collection_seed(exp.spec.seed, role, i))
        where = f"identification ({role} plant {i + 1}/{len(choices)})"
        sub = spec_from_data(data, None, f"{loaded.filename}: {where}", loaded.base_dir)
        label = f"identify-{role}{i + 1}"
        cb = (lambda _l, k, total, _w=label: progress(_w, k, total)) if progress else None
        try:
            (result,) = run_loaded(sub, out_paths=[default_output_path(out_dir, exp.spec.name, label)],
                                   progress=cb)
        except SpecError as err:
            raise loaded.locate(SpecError(f"{where}: {err.message}",
                                          path=_collection_path(err.path, role, i))) from None
        if result.status != "ok":
            raise loaded.locate(SpecError(
                f"data collection on {role} plant {i + 1} ended {result.status}"
                f"{': ' + result.reason if result.reason else ''} (driving controller too weak, or excitation "
                "too aggressive?)", path="identification.controller"))
        paths.append(result.path)
    return paths


def _collection_path(path: str | None, role: str, index: int) -> str:
    """Where in the spec an error of a collection run's spec comes from."""
    head, _, rest = (path or "").partition(".")
    plants = f"identification.{'plants' if role == 'train' else 'validation_plants'}[{index}]"
    where = {"trajectory": "identification.excitation", "controller": "identification.controller",
             "sensors": "identification.sensors", "plant": plants}.get(head)
    if where is None:
        return path or "identification"
    return f"{where}.{rest}" if rest else where


def _plant_choices(plants: list[Any] | int | None, raw: Any, default: Any) -> list[Any]:
    if plants is None:
        return [default]
    if isinstance(plants, int):
        return ["random"] * plants
    return list(raw)


def _collection_seed(seed: int, role: str, index: int) -> int:
    stream = 1000 + index if role == "train" else 2000 + index
    return int(np.random.SeedSequence([seed, stream]).generate_state(1)[0])


def _collection_data(spec_data: dict[str, Any], raw: dict[str, Any], plant: Any, seed: int) -> dict[str, Any]:
    import copy

    data = {key: copy.deepcopy(value) for key, value in spec_data.items()
            if key not in ("identification", "controllers", "controller", "initial")}
    excitation = copy.deepcopy(raw["excitation"])
    excitation["repeat"] = int(excitation.get("repeat", 1)) * int(raw.get("repeats", 1))
    data.update(trajectory=excitation, controller=copy.deepcopy(raw["controller"]), plant=plant, seed=seed)
    data["name"] = f"{spec_data['name']}-identify"
    if raw.get("sensors") is not None:
        data["sensors"] = copy.deepcopy(raw["sensors"])
    if isinstance(data.get("simulation"), dict):
        data["simulation"] = {k: v for k, v in data["simulation"].items() if k != "duration"}
    return data


def _write_set(uset: UncertaintySet, robot: Robot, out_dir: Path, name: str) -> Path:
    from .runlog import unique_path

    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    path = unique_path(out_dir / f"{name}-identified-{stamp}.yaml")
    write_uncertainty_yaml(uset, robot, path)
    uset.provenance["file"] = str(path)
    return path


def write_uncertainty_yaml(uset: UncertaintySet, robot: Robot, path: Path) -> None:
    """Write the set as an uncertainty file (`robctl.uncertainty.uncertainty_to_dict`, with provenance)."""
    import yaml

    from .plain import to_plain
    from .uncertainty import uncertainty_to_dict

    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(to_plain(uncertainty_to_dict(uset, robot)), sort_keys=False, allow_unicode=True)
    header = "# Identified by robctl identify (reachset conformance, seed 001 §III-C); provenance below.\n"
    path.write_text(header + text)
