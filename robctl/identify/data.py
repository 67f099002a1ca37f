"""Measured data for identification: loading, torque-timing alignment, filtering, derivatives.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV: "the
acceleration … is obtained through zero-phase-shift digital filtering". The
measured torque goes through the same filter (standard practice in
identification, Swevers et al. 1997, so that torque and acceleration see the
same frequency response).
"""

from __future__ import annotations

import csv
import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot, load_robot
from ..runlog import read_run
from .bags import DEFAULT_TOPIC, bag_sha256, is_bag, read_bag
from .spec import DerivativeFilter

MIN_SAMPLES = 20
"""Fewest samples a data file must keep after the filter's edge trimming."""
SAVGOL_ORDER = 5
"""Polynomial order of the Savitzky–Golay filter."""
RUN_SUFFIXES = (".h5", ".hdf5")
"""File name suffixes read as robctl run files (anything else is read as CSV)."""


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

    def head(self, count: int) -> Samples:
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


def load_data(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC) -> RawData:
    """Read a robctl run file (``.h5``), a ROS 2 bag directory or a CSV of t, q…, τ… columns.

    Run files give ``/time``, ``/q_meas`` and ``/tau_meas``. robctl's
    ``/tau_meas[k]`` is the torque applied over the previous interval
    [t_{k-1}, t_k] (zero-order hold, `robctl.sensors`), so the torque at
    t_k is taken as the mean of the intervals before and after it,
    ``(tau_meas[k] + tau_meas[k+1]) / 2``, for k = 1…N−2 (on a motor-driven
    robot ``/tau_meas`` is N K_T I sampled at t_k and is used as is). CSV rows are
    taken as synchronous: header ``t, <n position columns>, <n columns whose
    names start with tau>``. A ROS 2 bag gives the JointState messages on
    ``topic`` (`robctl.identify.bags`), also taken as synchronous.

    Raises
    ------
    SpecError
        No torque, joint count different from the robot's, unreadable,
        non-finite or non-uniformly sampled data, an incomplete run (status
        not ok, or an unfinished ``.h5.partial`` file).
    """
    path = Path(path)
    check_data_path(path)
    if is_bag(path):
        t, q, tau = read_bag(path, robot, topic)
        _check_uniform(t, path)
        return RawData(path, bag_sha256(path), t, q, tau)
    is_run = path.suffix.lower() in RUN_SUFFIXES
    t, q, tau = _read_run_file(path, robot) if is_run else _read_csv(path, robot)
    _check_uniform(t, path)
    return RawData(path, file_sha256(path), t, q, tau)


def check_data_path(path: Path) -> None:
    """Refuse a missing file, a directory that is not a bag and an unfinished run file (``.h5.partial``)."""
    if path.is_dir() and not is_bag(path):
        raise SpecError(f"{path}: a directory, but not a ROS 2 bag (no metadata.yaml)")
    if not path.exists():
        raise SpecError(f"data file not found: {path}")
    if path.suffix.lower() == ".partial" and Path(path.stem).suffix.lower() in RUN_SUFFIXES:
        raise SpecError(f"{path}: an unfinished run file (.partial: its run is still being written, or was "
                        "interrupted or killed); identify from complete run files (.h5)")


def _check_finite(path: Path, t: np.ndarray, named: dict[str, np.ndarray], joints: list[str] | None,
                  where: Callable[[int], str]) -> None:
    """Refuse non-finite samples, naming the first one: its series, sample (``where``) and joint."""
    for name, values in {"time": t[:, None], **named}.items():
        bad = ~np.isfinite(values)
        if bad.any():
            k, j = (int(i) for i in np.argwhere(bad)[0])
            joint = "" if name == "time" or joints is None else f", joint {joints[j]}"
            at = f" (t = {t[k]:g} s)" if np.isfinite(t[k]) else ""
            raise SpecError(f"{path}: non-finite value {values[k, j]} in {name} at {where(k)}{at}{joint}; "
                            "identification needs finite data")


def _read_run_file(path: Path, robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    if np.all(np.isnan(tau)):
        raise SpecError(f"{path}: measured torque has NaN values (not measured by this run's sensors)")
    _check_finite(path, t, {"/q_meas": q, "/tau_meas": tau}, robot.joint_names, lambda k: f"sample {k}")
    if run.attrs.get("command_kind") == "voltage":  # motor-driven: N K_T I sampled at t_k
        return t[1:-1], q[1:-1], tau[1:-1]
    tau_sync = 0.5 * (tau[1:-1] + tau[2:])
    return t[1:-1], q[1:-1], tau_sync


def _read_csv(path: Path, robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        with path.open(newline="") as stream:
            reader = csv.reader(stream)
            numbered = [(reader.line_num, row) for row in reader if row]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SpecError(f"{path}: cannot read the data file ({err})") from None
    rows = [row for _, row in numbered]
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
    line = [number for number, _ in numbered[1:]]
    header = rows[0]
    _check_finite(path, data[:, 0], {header[c].strip(): data[:, [c]] for c in q_cols + tau_cols}, None,
                  lambda k: f"line {line[k]}")
    return data[:, 0], data[:, q_cols], data[:, tau_cols]


def _check_uniform(t: np.ndarray, path: Path) -> None:
    if t.size < 3:
        raise SpecError(f"{path}: too few samples ({t.size})")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt + 1e-12:
        raise SpecError(f"{path}: samples must be uniformly spaced in time (zero-phase filtering); largest "
                        f"deviation from the median step {dt:g} s: {np.max(np.abs(steps - dt)):g} s")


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
    from scipy import signal  # heavy (it imports scipy.stats, ≈ 0.5 s): only when data are filtered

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


def prepare_samples(paths: list[Path], robot: Robot, filt: DerivativeFilter, stride: int = 1,
                    topic: str = DEFAULT_TOPIC) -> Samples:
    """Load, filter, differentiate and concatenate data files (in the given order; bags: ``topic``)."""
    if not paths:
        raise SpecError("no data files given")
    parts, files, seen = [], [], {}
    for index, path in enumerate(paths):
        raw = load_data(path, robot, topic)
        same = seen.get(Path(path).resolve()) or seen.get(raw.sha256)
        if same is not None:
            raise SpecError(f"{path}: the same data as {same} (a file given twice would count twice)")
        seen[Path(path).resolve()] = seen[raw.sha256] = path
        filtered = estimate_derivatives(raw, filt)
        t, q, dq, ddq, tau = (a[::stride] for a in filtered)
        if t.size < MIN_SAMPLES:
            raise SpecError(f"{path}: {t.size} samples left after stride {stride} (of {filtered[0].size} after "
                            f"the filter's edge trimming), need at least {MIN_SAMPLES}: lower the stride or "
                            "record longer data", path="stride")
        parts.append((t, q, dq, ddq, tau, np.full(t.size, index)))
        files.append({"file": str(path), "sha256": raw.sha256, "samples": int(t.size)})
    arrays = [np.concatenate(column) for column in zip(*parts)]
    return Samples(*arrays[:5], arrays[5].astype(int), files)


def resolve_data_robot(paths: list[Path], ref: str | None) -> Robot:
    """The robot ``ref`` (name or URDF), or the one named in the first run file."""
    if ref is not None:
        return load_robot(ref, Path.cwd())
    first = Path(paths[0]) if paths else None
    if first is not None:
        check_data_path(first)
    if first is not None and first.suffix.lower() in RUN_SUFFIXES:
        name = read_run(first).attrs.get("robot")
        if name:
            try:
                return load_robot(str(name), first.resolve().parent)
            except SpecError:
                raise SpecError(f"{first} was recorded on robot {name!r}, which is not found here; "
                                "give --robot NAME|URDF", path="--robot") from None
    raise SpecError("give the robot: --robot NAME|URDF (CSV data and bags do not name it)", path="--robot")


def regressor_stack(robot: Robot, samples: Samples) -> np.ndarray:
    """Y (M, n, p) at every sample (`robctl.robots.Regressor`, friction/armature columns).

    ``samples`` is anything with ``q``, ``dq``, ``ddq`` arrays (M, n): a `Samples`
    or one chunk of them (`robctl.identify.stream`).
    """
    reg = robot.regressor()
    Y = np.empty((samples.q.shape[0], robot.n, robot.n_params))
    for out, q, dq, ddq in zip(Y, samples.q, samples.dq, samples.ddq):
        out[...] = reg(q, dq, ddq)
    return Y
