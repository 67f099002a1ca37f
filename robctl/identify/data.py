"""Measured data for identification: reading, ingest, torque-timing alignment, filtering, derivatives.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV: "the
acceleration … is obtained through zero-phase-shift digital filtering". The
measured torque goes through the same filter (standard practice in
identification, Swevers et al. 1997, so that torque and acceleration see the
same frequency response).

Ingest runs in one place for run files, CSV and ROS 2 bags (DESIGN.md, "Real
logs"; options: `robctl.identify.spec.DataOptions`), `load_segments`:

1. name-matched columns (`read_log`: CSV ``q_<joint>``, ``tau_<joint>``;
   run files by their joint names; bags by the message's names), motor
   current times ``torque_per_amp`` where the effort is a current;
2. the ``window`` crop, then finiteness: a NaN or Inf is refused naming the
   file, sample and joint, or (``drop_nonfinite``) dropped, leaving a gap;
3. time order: duplicated stamps keep the first sample (counted), time going
   backwards is refused naming the sample;
4. segments, split at gaps longer than ``max_gap_s`` (default `GAP_STEPS`
   nominal steps) and at dropped samples: a gap is never interpolated across;
5. per segment, resampling onto a uniform grid (`resample_segment`) where the
   stamps are not uniform to rounding (`UNIFORM_RTOL`); uniform segments are
   used as read, bit for bit;
6. per segment, the zero-phase filter with its edge trimming
   (`estimate_derivatives`), then concatenation (`prepare_samples`).
"""

from __future__ import annotations

import csv
import hashlib
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot, load_robot
from ..runlog import read_run
from .bags import DEFAULT_TOPIC, bag_sha256, is_bag, read_bag
from .spec import GAP_STEPS, DataOptions, DerivativeFilter

MIN_SAMPLES = 20
"""Fewest samples a data file must keep after the filter's edge trimming."""
SAVGOL_ORDER = 5
"""Polynomial order of the Savitzky–Golay filter."""
RUN_SUFFIXES = (".h5", ".hdf5")
"""File name suffixes read as robctl run files (anything else is read as CSV)."""
UNIFORM_RTOL = 1e-6
"""Stamps whose steps all lie within ``UNIFORM_RTOL·dt + 1e-12`` s of dt are uniform (used as read)."""
CSV_CHUNK_ROWS = 1 << 16
"""Rows parsed per call of numpy's C parser (`numpy.loadtxt`): memory is the data plus one chunk."""
_NAMED_COLUMN = re.compile(r"^(q|dq|tau|i|current)_(.+)$", re.IGNORECASE)
_DEFAULT_DATA = DataOptions()


@dataclass(frozen=True)


class RawData:
    """One uniformly sampled stretch of data: t (N,) s, q (N, n) rad, τ (N, n) N·m.

    ``step`` is the grid step (s) of a resampled segment; None for stamps
    used as read, whose step is ``t[1] - t[0]``.
    """

    path: Path
    sha256: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    step: float | None = None

    @property
    def dt(self) -> float:
        """Sampling time, s."""
        return float(self.t[1] - self.t[0]) if self.step is None else self.step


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
        ``{"file", "sha256", "samples"}`` per source file, with what ingest
        did to it: ``segments``, ``stamps`` (median, p99 and max step),
        ``duplicates``, ``dropped_nonfinite``, ``skipped_messages``,
        ``notes`` and ``warnings``.
    segments : list of dict
        ``{"file", "start_s", "end_s", "samples"}`` per contiguous segment
        (split at gaps), in sample order.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    segment: np.ndarray
    files: list[dict[str, Any]]
    segments: list[dict[str, Any]] = field(default_factory=list)

    @property
    def m(self) -> int:
        """Number of samples."""
        return self.t.size

    def head(self, count: int) -> Samples:
        """The first ``count`` samples."""
        return Samples(self.t[:count], self.q[:count], self.dq[:count], self.ddq[:count],
                       self.tau[:count], self.segment[:count], self.files, self.segments)


@dataclass(frozen=True)


class Log:
    """One data file as read, columns matched to the robot's joints by name, before ingest.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Stamps, s (the file's own time axis).
    q, tau : ndarray, shape (N, n)
        Position (rad) and torque (N·m), in the robot's joint order.
    where : callable
        Sample index → where it is in the file (``line 12``, ``sample 57``, ``message 3``).
    q_names, tau_names : list of str
        Per joint, how the file names its position and torque (for messages).
    notes, warnings : list of str
        What the reader did (ignored columns; receive-time stamps).
    skipped_messages : int
        Bag messages without all the robot's joints.
    checked_finite : bool
        The reader already refused non-finite values (run files, naming the file's own sample).
    """

    path: Path
    sha256: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    where: Callable[[int], str]
    q_names: list[str]
    tau_names: list[str]
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    skipped_messages: int = 0
    checked_finite: bool = False


@dataclass(frozen=True)


class IngestedFile:
    """A file after ingest: uniform segments (`RawData`) and what was done (``info``, JSON-ready)."""

    path: Path
    sha256: str
    segments: list[RawData]
    info: dict[str, Any]


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    return _sha256_and_lines(path)[0]


def _sha256_and_lines(path: Path) -> tuple[str, int]:
    """SHA-256 (hex) of a file's bytes and its number of newline characters, in one pass."""
    digest, lines = hashlib.sha256(), 0
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
            lines += block.count(b"\n")
    return digest.hexdigest(), lines


def load_data(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC, data: DataOptions | None = None) -> RawData:
    """One data file as a single uniform `RawData` (`load_segments`; refused if it has gaps).

    Run files give ``/time``, ``/q_meas`` and ``/tau_meas``. robctl's
    ``/tau_meas[k]`` is the torque applied over the previous interval
    [t_{k-1}, t_k] (zero-order hold, `robctl.sensors`), so the torque at
    t_k is taken as the mean of the intervals before and after it,
    ``(tau_meas[k] + tau_meas[k+1]) / 2``, for k = 1…N−2 (on a motor-driven
    robot ``/tau_meas`` is N K_T I sampled at t_k and is used as is). CSV rows
    and bag messages are taken as synchronous (`read_log`).

    Raises
    ------
    SpecError
        As `load_segments`, and data split by gaps into several segments.
    """
    ingested = load_segments(path, robot, topic, data)
    if len(ingested.segments) != 1:
        starts = ", ".join(f"{s['start_s']:g}–{s['end_s']:g} s" for s in ingested.info["segments"])
        raise SpecError(f"{path}: {len(ingested.segments)} segments split at gaps ({starts}); "
                        "read it with load_segments")
    return ingested.segments[0]


def load_segments(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC,
                  data: DataOptions | None = None) -> IngestedFile:
    """Read a data file (`read_log`) and ingest it into uniform segments (module docstring, steps 1–5).

    Raises
    ------
    SpecError
        Unreadable data, columns that do not name the robot's joints,
        non-finite values (without ``drop_nonfinite``), time going
        backwards, too few samples.
    """
    data = data or _DEFAULT_DATA
    return ingest(read_log(Path(path), robot, topic, data), data)


def check_data_path(path: Path) -> None:
    """Refuse a missing file, a directory that is not a bag and an unfinished run file (``.h5.partial``)."""
    if path.is_dir() and not is_bag(path):
        raise SpecError(f"{path}: a directory, but not a ROS 2 bag (no metadata.yaml)")
    if not path.exists():
        raise SpecError(f"data file not found: {path}")
    if path.suffix.lower() == ".partial" and Path(path.stem).suffix.lower() in RUN_SUFFIXES:
        raise SpecError(f"{path}: an unfinished run file (.partial: its run is still being written, or was "
                        "interrupted or killed); identify from complete run files (.h5)")


def read_log(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC, data: DataOptions | None = None) -> Log:
    """Read a robctl run file (``.h5``), a ROS 2 bag directory or a CSV, columns matched by joint name.

    CSV: a header row, first column ``t`` (s), then per robot joint
    ``q_<joint>`` (rad) and ``tau_<joint>`` (N·m; ``i_<joint>`` or
    ``current_<joint>`` in A with ``effort="current"``), in any order;
    ``dq_<joint>`` is allowed and not used (q̇ comes from the zero-phase
    differentiation); other columns are ignored with a note. A header that
    names no joint is read by position only in the unambiguous form
    ``t, q1…qn, tau1…taun``. Run files must list the robot's joints
    (``joint_names``); bags are matched by the message's names
    (`robctl.identify.bags`). Rows and messages are synchronous.
    """
    data = data or _DEFAULT_DATA
    check_data_path(path)
    gains = effort_gains(robot, data)
    if is_bag(path):
        bag = read_bag(path, robot, topic)
        effort = bag.effort if gains is None else bag.effort * gains
        kind = "effort" if gains is None else "effort (current)"
        return Log(path, bag_sha256(path), bag.t, bag.q, effort, lambda k: f"message {bag.message[k]}",
                   [f"position of joint {j}" for j in robot.joint_names],
                   [f"{kind} of joint {j}" for j in robot.joint_names],
                   warnings=list(bag.warnings), skipped_messages=bag.skipped,
                   notes=[f"{bag.skipped} message(s) on {topic} without all joints of robot {robot.name} "
                          "skipped"] if bag.skipped else [])
    if path.suffix.lower() in RUN_SUFFIXES:
        return _read_run_file(path, robot, data)
    return _read_csv(path, robot, data, gains)


def effort_gains(robot: Robot, data: DataOptions) -> np.ndarray | None:
    """Per-joint torque per amp (n,), N·m/A, for ``effort="current"`` (options, else the sidecar); None for torque."""
    if data.effort == "torque":
        if data.torque_per_amp:
            raise SpecError("torque_per_amp given, but the effort is torque: add --effort current",
                            path="--torque-per-amp")
        return None
    given = dict(data.torque_per_amp or {})
    unknown = [name for name in given if name not in robot.joint_names]
    if unknown:
        raise SpecError(f"torque_per_amp of joint {unknown[0]}, which robot {robot.name} does not have "
                        f"(joints: {', '.join(robot.joint_names)})", path="--torque-per-amp")
    gains = []
    for name in robot.joint_names:
        gain = given.get(name, robot.sidecar.joints.get(name) and robot.sidecar.joints[name].torque_per_amp)
        if gain is None:
            raise SpecError(f"--effort current needs the torque per amp of joint {name} (N·m/A, signed): "
                            f"--torque-per-amp {name}=GAIN or joints.{name}.torque_per_amp in the robot's sidecar",
                            path="--torque-per-amp")
        if gain == 0 or not np.isfinite(gain):
            raise SpecError(f"torque_per_amp of joint {name} is {gain}: a finite, non-zero N·m/A",
                            path="--torque-per-amp")
        gains.append(float(gain))
    return np.array(gains)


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
                            "identification needs finite data (or --drop-nonfinite: such samples leave a gap)")


def _file_joints(run: Any) -> list[str] | None:
    """The joint names a run file records (root attribute ``joint_names``), if any."""
    names = run.attrs.get("joint_names")
    if names is None:
        return None
    return [n.decode() if isinstance(n, bytes) else str(n) for n in np.atleast_1d(names)]


def _read_run_file(path: Path, robot: Robot, data: DataOptions) -> Log:
    if data.effort != "torque":
        raise SpecError(f"{path}: a run file records joint torque (/tau_meas); --effort current is for CSV "
                        "files and bags", path="--effort")
    run = read_run(path, series=["time", "q_meas", "tau_meas"])
    n_file = run.attrs.get("n_joints")
    if n_file is not None and int(n_file) != robot.n:
        raise SpecError(f"{path}: run of a {int(n_file)}-joint robot ({run.attrs.get('robot', '?')}), "
                        f"but robot {robot.name} has {robot.n} joints")
    joints = _file_joints(run)
    if joints is not None and sorted(joints) != sorted(robot.joint_names):
        missing = [name for name in robot.joint_names if name not in joints]
        raise SpecError(f"{path}: run of robot {run.attrs.get('robot', '?')} with joints {', '.join(joints)}; "
                        f"robot {robot.name} has joint {', '.join(missing)}, which the file does not record "
                        "(give the run's own robot with --robot)")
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
    if joints is not None and joints != robot.joint_names:  # the same joints in another order: by name
        order = [joints.index(name) for name in robot.joint_names]
        q, tau = q[:, order], tau[:, order]
    if not data.drop_nonfinite:
        _check_finite(path, t, {"/q_meas": q, "/tau_meas": tau}, robot.joint_names, lambda k: f"sample {k}")
    if run.attrs.get("command_kind") == "voltage":  # motor-driven: N K_T I sampled at t_k
        t, q, tau = t[1:-1], q[1:-1], tau[1:-1]
    else:
        t, q, tau = t[1:-1], q[1:-1], 0.5 * (tau[1:-1] + tau[2:])
    return Log(path, file_sha256(path), t, q, tau, lambda k: f"sample {k + 1}",
               [f"/q_meas, joint {j}" for j in robot.joint_names],
               [f"/tau_meas, joint {j}" for j in robot.joint_names], checked_finite=not data.drop_nonfinite)


def _csv_columns(path: Path, names: list[str], robot: Robot, effort: str) -> tuple[list[int], list[int], list[str]]:
    """Column indices of q and of the effort per robot joint, and notes on the other columns."""
    named = {}
    for i, name in enumerate(names[1:], start=1):
        match = _NAMED_COLUMN.match(name)
        if match:
            key = (match.group(1).lower(), match.group(2))
            if key in named:
                raise SpecError(f"{path}:1: column {name} appears twice (columns {named[key] + 1} and {i + 1})")
            named[key] = i
    if not named:
        return _positional_columns(path, names, robot, effort)
    kinds = ("tau",) if effort == "torque" else ("i", "current")
    q_cols, e_cols, missing = [], [], []
    for joint in robot.joint_names:
        q_col = named.get(("q", joint))
        e_col = next((named[(k, joint)] for k in kinds if (k, joint) in named), None)
        missing += ([f"q_{joint}"] if q_col is None else []) + ([f"{kinds[0]}_{joint}"] if e_col is None else [])
        q_cols.append(q_col)
        e_cols.append(e_col)
    if not any(k in kinds for k, _ in named):
        what = ("no torque columns (tau_<joint>, N·m): identification needs measured torque" if effort == "torque"
                else "no current columns (i_<joint> or current_<joint>, A) for --effort current")
        other = [names[i] for (k, _), i in named.items() if k in (("i", "current") if effort == "torque" else ("tau",))]
        hint = ("; it has current columns: add --effort current" if effort == "torque" else
                "; it has torque columns: drop --effort current") if other else ""
        raise SpecError(f"{path}:1: {what}{hint}")
    if missing:
        absent = [j for j, q_col, e_col in zip(robot.joint_names, q_cols, e_cols) if q_col is None or e_col is None]
        raise SpecError(f"{path}:1: no column {', '.join(missing)} for joint {', '.join(absent)} of robot "
                        f"{robot.name} (columns: {', '.join(names)})")
    used = {0, *q_cols, *e_cols}
    unused_dq = [names[named[("dq", j)]] for j in robot.joint_names if ("dq", j) in named]
    extra = [name for i, name in enumerate(names) if i not in used and name not in unused_dq]
    notes = []
    if extra:
        notes.append(f"{path.name}: {len(extra)} column(s) not of robot {robot.name}'s joints ignored: "
                     f"{', '.join(extra[:10])}{', …' if len(extra) > 10 else ''}")
    if unused_dq:
        notes.append(f"{path.name}: dq_<joint> columns not used (q̇ comes from the zero-phase filter of q)")
    return q_cols, e_cols, notes


def _positional_columns(path: Path, names: list[str], robot: Robot, effort: str) -> tuple[list[int], list[int], list[str]]:
    """Today's positional header ``t, q1…qn, tau1…taun``, accepted only when it is exactly that."""
    lower = [name.lower() for name in names[1:]]
    tau_cols = [i + 1 for i, name in enumerate(lower) if name.startswith("tau")]
    q_cols = [i + 1 for i, name in enumerate(lower) if not name.startswith("tau")]
    if not tau_cols:
        raise SpecError(f"{path}:1: no torque columns (tau_<joint>, N·m): identification needs measured torque")
    if len(q_cols) != robot.n or len(tau_cols) != robot.n:
        raise SpecError(f"{path}:1: {len(q_cols)} position and {len(tau_cols)} torque columns, "
                        f"robot {robot.name} has {robot.n} joints")
    forms = [[f"q{k + base}" for k in range(robot.n)] + [f"tau{k + base}" for k in range(robot.n)] for base in (1, 0)]
    if lower not in forms or effort != "torque":
        example = ", ".join(["t", *(f"q_{j}" for j in robot.joint_names), *(f"tau_{j}" for j in robot.joint_names)])
        raise SpecError(f"{path}:1: the header names no joint of robot {robot.name} and is not the positional "
                        f"form t, q1…q{robot.n}, tau1…tau{robot.n}: name the columns by joint, e.g. {example}"
                        + ("" if effort == "torque" else " (with i_<joint> for current)"))
    return q_cols, tau_cols, [f"{path.name}: columns read by position (t, q1…q{robot.n}, tau1…tau{robot.n}) "
                              f"as joints {', '.join(robot.joint_names)}"]


def _read_csv(path: Path, robot: Robot, data: DataOptions, gains: np.ndarray | None) -> Log:
    sha, newlines = _sha256_and_lines(path)
    try:
        with path.open(newline="") as stream:
            header = next(csv.reader([stream.readline()]), [])
            names = [name.strip() for name in header]
            if not names or names[0].lower() != "t":
                raise SpecError(f"{path}:1: the first row must be a header starting with the column t")
            q_cols, e_cols, notes = _csv_columns(path, names, robot, data.effort)
            columns = [0, *q_cols, *e_cols]
            chunks, rows = [], 0
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data" at the end
                while True:
                    try:
                        block = np.loadtxt(stream, delimiter=",", usecols=columns, ndmin=2, max_rows=CSV_CHUNK_ROWS)
                    except ValueError as err:
                        kind = "not a number" if "convert" in str(err) else "every row needs the header's columns"
                        raise SpecError(f"{path}: {kind} (in the rows after line {rows + 1}: {err})") from None
                    if not block.shape[0]:
                        break
                    chunks.append(block)
                    rows += block.shape[0]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SpecError(f"{path}: cannot read the data file ({err})") from None
    table = np.concatenate(chunks) if chunks else np.empty((0, len(columns)))
    n = robot.n
    exact_lines = newlines in (rows, rows + 1)  # header + one line per row: line numbers are exact
    where = (lambda k: f"line {k + 2}") if exact_lines else (lambda k: f"data row {k + 1}")
    q = np.ascontiguousarray(table[:, 1:1 + n])
    effort = np.ascontiguousarray(table[:, 1 + n:]) if gains is None else table[:, 1 + n:] * gains
    return Log(path, sha, table[:, 0].copy(), q, effort, where,
               [f"column {names[c]} (joint {j})" for c, j in zip(q_cols, robot.joint_names)],
               [f"column {names[c]} (joint {j})" for c, j in zip(e_cols, robot.joint_names)], notes=notes)


def _nonfinite_error(log: Log, k: int) -> SpecError:
    """The error naming sample ``k``'s first non-finite value: file, sample, column or joint."""
    if not np.isfinite(log.t[k]):
        label, value = "time", log.t[k]
    else:
        bad_q, bad_tau = ~np.isfinite(log.q[k]), ~np.isfinite(log.tau[k])
        j = int(np.flatnonzero(bad_q)[0] if bad_q.any() else np.flatnonzero(bad_tau)[0])
        label, value = (log.q_names[j], log.q[k, j]) if bad_q.any() else (log.tau_names[j], log.tau[k, j])
    at = f" (t = {log.t[k]:g} s)" if np.isfinite(log.t[k]) else ""
    return SpecError(f"{log.path}: non-finite value {value} in {label} at {log.where(k)}{at}; identification "
                     "needs finite data (or --drop-nonfinite: such samples are dropped, leaving a gap)")


def ingest(log: Log, data: DataOptions | None = None) -> IngestedFile:
    """Window, finiteness, time order, segments at gaps, resampling (module docstring, steps 2–5).

    Returns
    -------
    IngestedFile
        Uniform segments and ``info``: ``stamps`` (``median_step_s``,
        ``p99_step_s``, ``max_step_s``, ``nominal_rate_hz``,
        ``resampled_segments``), ``segments`` (``start_s``, ``end_s``,
        ``raw_samples``), ``duplicates``, ``dropped_nonfinite``,
        ``window_s``, ``skipped_messages``, ``notes``, ``warnings``.

    Raises
    ------
    SpecError
        A non-finite value (without ``drop_nonfinite``), time going
        backwards, fewer than 3 samples left.
    """
    data = data or _DEFAULT_DATA
    t, path = log.t, log.path
    finite_t = np.isfinite(t)
    ok = finite_t.copy()
    if data.window is not None:
        ok &= (t >= data.window[0]) & (t <= data.window[1])
    bad = ~finite_t | (ok & ~(np.isfinite(log.q).all(axis=1) & np.isfinite(log.tau).all(axis=1)))
    if bad.any() and not data.drop_nonfinite:
        raise _nonfinite_error(log, int(np.flatnonzero(bad)[0]))
    ok &= ~bad
    idx = np.flatnonzero(ok)
    if idx.size and data.window is None and not bad.any():
        idx = None  # every sample kept, in file order
    kept = t if idx is None else t[idx]
    if kept.size < 3:
        raise SpecError(f"{path}: too few samples ({kept.size})"
                        + (f" in the window {data.window[0]:g}:{data.window[1]:g} s" if data.window else ""))
    steps = np.diff(kept)
    back = np.flatnonzero(steps < 0)
    if back.size:
        k = int(back[0] + 1) if idx is None else int(idx[back[0] + 1])
        before = int(back[0]) if idx is None else int(idx[back[0]])
        raise SpecError(f"{path}: time goes backwards at {log.where(k)}: t = {t[k]:.9g} s after "
                        f"{t[before]:.9g} s ({log.where(before)}); sort the log or crop it with --window")
    dup = np.flatnonzero(steps == 0) + 1
    if dup.size:
        idx = np.delete(np.arange(t.size) if idx is None else idx, dup)
        kept = t[idx]
        steps = np.diff(kept)
    dropped = np.cumsum(bad)
    cut = np.zeros(steps.size, dtype=bool) if idx is None else dropped[idx[1:]] != dropped[idx[:-1]]
    inner = steps[~cut] if (~cut).any() else steps
    dt = 1.0 / data.rate_hz if data.rate_hz is not None else float(np.median(inner))
    max_gap = data.max_gap_s if data.max_gap_s is not None else GAP_STEPS * dt
    cut |= steps > max_gap
    bounds = np.r_[0, np.flatnonzero(cut) + 1, kept.size]
    segments, rows = [], []
    for a, b in zip(bounds[:-1], bounds[1:]):
        take = slice(a, b) if idx is None else idx[a:b]
        whole = idx is None and a == 0 and b == kept.size
        ts = kept[a:b]
        q, tau = (log.q, log.tau) if whole else (log.q[take], log.tau[take])
        seg_steps = np.diff(ts)
        uniform = bool(np.all(np.abs(seg_steps - dt) <= UNIFORM_RTOL * dt + 1e-12))
        if ts.size >= 4 and not uniform:
            ts, q, tau, step = *resample_segment(ts, q, tau, dt), dt
        else:
            step = None
        rows.append({"start_s": float(kept[a]), "end_s": float(kept[b - 1]), "raw_samples": int(b - a),
                     "resampled": step is not None})
        segments.append(RawData(path, log.sha256, ts, q, tau, step))
    all_steps = np.diff(kept)
    info = {
        "stamps": {"median_step_s": float(np.median(all_steps)), "p99_step_s": float(np.percentile(all_steps, 99)),
                   "max_step_s": float(all_steps.max()), "min_step_s": float(all_steps.min()),
                   "nominal_rate_hz": 1.0 / dt, "max_gap_s": float(max_gap),
                   "resampled_segments": sum(row["resampled"] for row in rows)},
        "segments": rows, "duplicates": int(dup.size), "dropped_nonfinite": int(bad.sum()),
        "window_s": list(data.window) if data.window is not None else None,
        "skipped_messages": int(log.skipped_messages), "notes": list(log.notes), "warnings": list(log.warnings),
    }
    if dup.size:
        info["notes"].append(f"{path.name}: {dup.size} duplicated stamp(s): the first sample of each kept")
    if bad.any():
        info["notes"].append(f"{path.name}: {int(bad.sum())} sample(s) with non-finite values dropped (gaps)")
    return IngestedFile(path, log.sha256, segments, info)


def resample_segment(t: np.ndarray, q: np.ndarray, tau: np.ndarray,
                     dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A segment with jittered stamps on the uniform grid ``t[0] + k·dt`` up to ``t[-1]``.

    Position: interpolating cubic spline (``scipy.interpolate.make_interp_spline``,
    k = 3, not-a-knot ends): twice continuously differentiable, so the
    resampling adds no kinks to the q̇ and q̈ that the zero-phase filter
    differentiates, and its error is O(h⁴) for a smooth motion. Torque:
    piecewise linear (the same function, k = 1): every resampled torque lies
    between two measured ones, so the set never has to contain a torque the
    spline invented by overshooting noise. Called per segment: a gap is
    never interpolated across.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Increasing stamps, s (N ≥ 4).
    q, tau : ndarray, shape (N, n)
        rad, N·m.
    dt : float
        Grid step, s.

    Returns
    -------
    t, q, tau : ndarray
        The grid (s) and the values on it (rad, N·m).
    """
    from scipy.interpolate import make_interp_spline

    count = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + np.arange(count) * dt
    return grid, make_interp_spline(t, q, k=3, axis=0)(grid), make_interp_spline(t, tau, k=1, axis=0)(grid)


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


def _filterable(raw: RawData, filt: DerivativeFilter) -> bool:
    """Whether a segment is long enough for the filter's edge trimming (`estimate_derivatives`)."""
    dt = raw.dt
    return raw.t.size >= 2 * _trim_count(filt, dt) + MIN_SAMPLES and filt.cutoff_hz < 0.5 / dt


def prepare_samples(paths: list[Path], robot: Robot, filt: DerivativeFilter, stride: int = 1,
                    topic: str = DEFAULT_TOPIC, data: DataOptions | None = None) -> Samples:
    """Ingest (`load_segments`), filter and differentiate each segment, and concatenate (in the given order).

    A segment too short for the filter's edge trimming is skipped with a
    warning when its file has longer ones; a file whose only segment is too
    short is refused (`estimate_derivatives`).
    """
    if not paths:
        raise SpecError("no data files given")
    parts, files, seen, segments = [], [], {}, []
    for index, path in enumerate(paths):
        ingested = load_segments(path, robot, topic, data)
        same = seen.get(Path(path).resolve()) or seen.get(ingested.sha256)
        if same is not None:
            raise SpecError(f"{path}: the same data as {same} (a file given twice would count twice)")
        seen[Path(path).resolve()] = seen[ingested.sha256] = path
        info = ingested.info
        usable = [k for k, raw in enumerate(ingested.segments) if _filterable(raw, filt)]
        if not usable:  # the first segment's own message (cut-off, too few samples)
            longest = max(ingested.segments, key=lambda raw: raw.t.size)
            estimate_derivatives(longest, filt)
        count, before, rows = 0, 0, []
        for k in usable:
            filtered = estimate_derivatives(ingested.segments[k], filt)
            t, q, dq, ddq, tau = (a[::stride] for a in filtered)
            parts.append((t, q, dq, ddq, tau, np.full(t.size, index)))
            row = info["segments"][k]
            rows.append({"start_s": row["start_s"], "end_s": row["end_s"], "samples": int(t.size),
                         "resampled": row["resampled"]})
            count, before = count + t.size, before + filtered[0].size
        if count < MIN_SAMPLES:
            raise SpecError(f"{path}: {count} samples left after stride {stride} (of {before} after "
                            f"the filter's edge trimming), need at least {MIN_SAMPLES}: lower the stride or "
                            "record longer data", path="stride")
        warns = list(info["warnings"])
        if len(usable) < len(ingested.segments):
            short = len(ingested.segments) - len(usable)
            warns.append(f"{Path(path).name}: {short} of {len(ingested.segments)} segments too short for the "
                         f"filter's edge trimming ({2 * _trim_count(filt, ingested.segments[0].dt) + MIN_SAMPLES} "
                         "samples): skipped")
        files.append({"file": str(path), "sha256": ingested.sha256, "samples": int(count), "segments": rows,
                      "stamps": info["stamps"], "duplicates": info["duplicates"],
                      "dropped_nonfinite": info["dropped_nonfinite"], "skipped_messages": info["skipped_messages"],
                      "skipped_segments": len(ingested.segments) - len(usable), "window_s": info["window_s"],
                      "notes": info["notes"], "warnings": warns})
        segments += [{"file": str(path), **row} for row in rows]
    arrays = [np.concatenate(column) for column in zip(*parts)]
    return Samples(*arrays[:5], arrays[5].astype(int), files, segments)


def attach_ingest(report: dict[str, Any], train: Samples, validation: Samples | None = None) -> dict[str, Any]:
    """Add what ingest did to a fit report: ``data`` (per training file), ``validation_data``, warnings, notes."""
    report["data"] = train.files
    report["validation_data"] = validation.files if validation is not None else []
    every = train.files + (validation.files if validation is not None else [])
    report["warnings"] = list(report.get("warnings", [])) + [w for row in every for w in row.get("warnings", [])]
    report["notes"] = [note for row in every for note in row.get("notes", [])]
    return report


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
    """Y (M, n, p) at every sample (`robctl.robots.Regressor`, friction/armature columns)."""
    reg = robot.regressor()
    Y = np.empty((samples.m, robot.n, robot.n_params))
    for k in range(samples.m):
        Y[k] = reg(samples.q[k], samples.dq[k], samples.ddq[k])
    return Y
