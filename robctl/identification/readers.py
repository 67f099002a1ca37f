"""Readers of identification data: run files, CSV and ROS 2 bags, columns matched to the robot's joints by name.

Each returns a `robctl.identification.ingest.Log` (t, q, τ in the robot's joint
order, and how to name a sample and a column in messages); the common
ingest (`robctl.identification.ingest.ingest`) does the rest. A CSV is parsed by
numpy's C parser (`numpy.loadtxt`) in chunks of `CSV_CHUNK_ROWS` rows, never
through Python lists.
"""

from __future__ import annotations

import csv
import hashlib
import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..paths import INPUT_LIMITS, MAX_CSV_ROWS_ENV, check_input, max_csv_rows
from ..robots import Robot
from ..runlog import read_run
from ..status import RunStatus
from .bags import DEFAULT_TOPIC, bag_sha256, is_bag, read_bag
from .ingest import Log
from .spec import DataOptions

RUN_SUFFIXES = (".h5", ".hdf5")
"""File name suffixes read as robctl run files (anything else is read as CSV)."""
CSV_CHUNK_ROWS = 1 << 16
"""Rows parsed per call of numpy's C parser (`numpy.loadtxt`): memory is the data plus one chunk."""
MAX_HEADER_CHARS = 1 << 20
"""Longest CSV header line read (a header of 1000 joints is about 20 kB)."""
_NAMED_COLUMN = re.compile(r"^(q|dq|tau|i|current)_(.+)$", re.IGNORECASE)
_DEFAULT_DATA = DataOptions()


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


def check_data_path(path: Path) -> None:
    """Refuse a missing file, a directory that is not a bag, an unfinished run file (``.h5.partial``),
    and anything that is not a regular file (a FIFO, ``/dev/zero``: `robctl.paths.check_input`)."""
    if path.is_dir() and not is_bag(path):
        raise SpecError(f"{path}: a directory, but not a ROS 2 bag (no metadata.yaml)")
    if not path.exists():
        raise SpecError(f"data file not found: {path}")
    if path.suffix.lower() == ".partial" and Path(path.stem).suffix.lower() in RUN_SUFFIXES:
        raise SpecError(
            f"{path}: an unfinished run file (.partial: its run is still being written, or was "
            "interrupted or killed); identify from complete run files (.h5)"
        )
    if not path.is_dir():
        check_input(path, "run" if path.suffix.lower() in RUN_SUFFIXES else "csv")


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
    (`robctl.identification.bags`). Rows and messages are synchronous.
    """
    data = data or _DEFAULT_DATA
    check_data_path(path)
    gains = effort_gains(robot, data)
    if is_bag(path):
        bag = read_bag(path, robot, topic)
        effort = bag.effort if gains is None else bag.effort * gains
        kind = "effort" if gains is None else "effort (current)"
        return Log(
            path,
            bag_sha256(path),
            bag.t,
            bag.q,
            effort,
            lambda k: f"message {bag.message[k]}",
            [f"position of joint {j}" for j in robot.joint_names],
            [f"{kind} of joint {j}" for j in robot.joint_names],
            warnings=list(bag.warnings),
            skipped_messages=bag.skipped,
            notes=[
                (f"{path.name}: {bag.skipped} message(s) on {topic} without all joints of robot {robot.name} skipped")
            ]
            if bag.skipped
            else [],
        )
    if path.suffix.lower() in RUN_SUFFIXES:
        return _read_run_file(path, robot, data)
    return _read_csv(path, robot, data, gains)


def effort_gains(robot: Robot, data: DataOptions) -> np.ndarray | None:
    """Per-joint torque per amp (n,), N·m/A, for ``effort="current"`` (options, else the sidecar); None for torque."""
    if data.effort == "torque":
        if data.torque_per_amp:
            raise SpecError(
                "torque_per_amp given, but the effort is torque: add --effort current", path="--torque-per-amp"
            )
        return None
    given = dict(data.torque_per_amp or {})
    unknown = [name for name in given if name not in robot.joint_names]
    if unknown:
        raise SpecError(
            f"torque_per_amp of joint {unknown[0]}, which robot {robot.name} does not have "
            f"(joints: {', '.join(robot.joint_names)})",
            path="--torque-per-amp",
        )
    gains = []
    for name in robot.joint_names:
        gain = given.get(name, robot.sidecar.joints.get(name) and robot.sidecar.joints[name].torque_per_amp)
        if gain is None:
            raise SpecError(
                f"--effort current needs the torque per amp of joint {name} (N·m/A, signed): "
                f"--torque-per-amp {name}=GAIN or joints.{name}.torque_per_amp in the robot's sidecar",
                path="--torque-per-amp",
            )
        if gain == 0 or not np.isfinite(gain):
            raise SpecError(
                f"torque_per_amp of joint {name} is {gain}: a finite, non-zero N·m/A", path="--torque-per-amp"
            )
        gains.append(float(gain))
    return np.array(gains)


def _check_finite(
    path: Path, t: np.ndarray, named: dict[str, np.ndarray], joints: list[str] | None, where: Callable[[int], str]
) -> None:
    """Refuse non-finite samples, naming the first one: its series, sample (``where``) and joint."""
    for name, values in {"time": t[:, None], **named}.items():
        bad = ~np.isfinite(values)
        if bad.any():
            k, j = (int(i) for i in np.argwhere(bad)[0])
            joint = "" if name == "time" or joints is None else f", joint {joints[j]}"
            at = f" (t = {t[k]:g} s)" if np.isfinite(t[k]) else ""
            raise SpecError(
                f"{path}: non-finite value {values[k, j]} in {name} at {where(k)}{at}{joint}; "
                "identification needs finite data (or --drop-nonfinite: such samples leave a gap)"
            )


def _file_joints(run: Any) -> list[str] | None:
    """The joint names a run file records (root attribute ``joint_names``), if any."""
    names = run.attrs.get("joint_names")
    if names is None:
        return None
    return [n.decode() if isinstance(n, bytes) else str(n) for n in np.atleast_1d(names)]


def _read_run_file(path: Path, robot: Robot, data: DataOptions) -> Log:
    if data.effort != "torque":
        raise SpecError(
            f"{path}: a run file records joint torque (/tau_meas); --effort current is for CSV files and bags",
            path="--effort",
        )
    run = read_run(path, series=["time", "q_meas", "tau_meas"])
    n_file = run.attrs.get("n_joints")
    if n_file is not None and int(n_file) != robot.n:
        raise SpecError(
            f"{path}: run of a {int(n_file)}-joint robot ({run.attrs.get('robot', '?')}), "
            f"but robot {robot.name} has {robot.n} joints"
        )
    joints = _file_joints(run)
    if joints is not None and sorted(joints) != sorted(robot.joint_names):
        missing = [name for name in robot.joint_names if name not in joints]
        raise SpecError(
            f"{path}: run of robot {run.attrs.get('robot', '?')} with joints {', '.join(joints)}; "
            f"robot {robot.name} has joint {', '.join(missing)}, which the file does not record "
            "(give the run's own robot with --robot)"
        )
    if run.attrs.get("status", RunStatus.OK) != RunStatus.OK:
        raise SpecError(
            f"{path}: run did not complete (status {run.attrs.get('status')}); identify from complete runs only"
        )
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
    return Log(
        path,
        file_sha256(path),
        t,
        q,
        tau,
        lambda k: f"sample {k + 1}",
        [f"/q_meas, joint {j}" for j in robot.joint_names],
        [f"/tau_meas, joint {j}" for j in robot.joint_names],
        checked_finite=not data.drop_nonfinite,
    )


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
        what = (
            "no torque columns (tau_<joint>, N·m): identification needs measured torque"
            if effort == "torque"
            else "no current columns (i_<joint> or current_<joint>, A) for --effort current"
        )
        other = [names[i] for (k, _), i in named.items() if k in (("i", "current") if effort == "torque" else ("tau",))]
        hint = (
            (
                "; it has current columns: add --effort current"
                if effort == "torque"
                else "; it has torque columns: drop --effort current"
            )
            if other
            else ""
        )
        raise SpecError(f"{path}:1: {what}{hint}")
    if missing:
        absent = [j for j, q_col, e_col in zip(robot.joint_names, q_cols, e_cols) if q_col is None or e_col is None]
        raise SpecError(
            f"{path}:1: no column {', '.join(missing)} for joint {', '.join(absent)} of robot "
            f"{robot.name} (columns: {', '.join(names)})"
        )
    used = {0, *q_cols, *e_cols}
    unused_dq = [names[named[("dq", j)]] for j in robot.joint_names if ("dq", j) in named]
    extra = [name for i, name in enumerate(names) if i not in used and name not in unused_dq]
    notes = []
    if extra:
        notes.append(
            f"{path.name}: {len(extra)} column(s) not of robot {robot.name}'s joints ignored: "
            f"{', '.join(extra[:10])}{', …' if len(extra) > 10 else ''}"
        )
    if unused_dq:
        notes.append(f"{path.name}: dq_<joint> columns not used (q̇ comes from the zero-phase filter of q)")
    return q_cols, e_cols, notes


def _positional_columns(
    path: Path, names: list[str], robot: Robot, effort: str
) -> tuple[list[int], list[int], list[str]]:
    """Today's positional header ``t, q1…qn, tau1…taun``, accepted only when it is exactly that."""
    lower = [name.lower() for name in names[1:]]
    tau_cols = [i + 1 for i, name in enumerate(lower) if name.startswith("tau")]
    q_cols = [i + 1 for i, name in enumerate(lower) if not name.startswith("tau")]
    if not tau_cols:
        raise SpecError(f"{path}:1: no torque columns (tau_<joint>, N·m): identification needs measured torque")
    if len(q_cols) != robot.n or len(tau_cols) != robot.n:
        raise SpecError(
            f"{path}:1: {len(q_cols)} position and {len(tau_cols)} torque columns, "
            f"robot {robot.name} has {robot.n} joints"
        )
    forms = [[f"q{k + base}" for k in range(robot.n)] + [f"tau{k + base}" for k in range(robot.n)] for base in (1, 0)]
    if lower not in forms or effort != "torque":
        example = ", ".join(["t", *(f"q_{j}" for j in robot.joint_names), *(f"tau_{j}" for j in robot.joint_names)])
        raise SpecError(
            f"{path}:1: the header names no joint of robot {robot.name} and is not the positional "
            f"form t, q1…q{robot.n}, tau1…tau{robot.n}: name the columns by joint, e.g. {example}"
            + ("" if effort == "torque" else " (with i_<joint> for current)")
        )
    note = (
        f"{path.name}: columns read by position (t, q1…q{robot.n}, tau1…tau{robot.n}) as joints "
        f"{', '.join(robot.joint_names)}"
    )
    return q_cols, tau_cols, [note]


def _read_csv(path: Path, robot: Robot, data: DataOptions, gains: np.ndarray | None) -> Log:
    check_input(path, "csv")
    cap = max_csv_rows()
    sha, newlines = _sha256_and_lines(path)
    if newlines > cap + 1:  # header + one line per row: refused before anything is parsed
        raise _too_many_rows(path, f"{newlines} lines", cap)
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:  # -sig: a byte-order mark is dropped
            first = stream.readline(MAX_HEADER_CHARS)
            if len(first) >= MAX_HEADER_CHARS and not first.endswith("\n"):
                raise SpecError(f"{path}:1: header longer than {MAX_HEADER_CHARS} characters (not a CSV header)")
            header = next(csv.reader([first]), [])
            names = [name.strip() for name in header]
            if not names or names[0].lower() != "t":
                raise SpecError(
                    f"{path}:1: the first row must be a header starting with the column t"
                    + (f" (it starts with {names[0][:40]!r})" if names and names[0] else "")
                )
            q_cols, e_cols, notes = _csv_columns(path, names, robot, data.effort)
            columns = [0, *q_cols, *e_cols]
            table, rows = np.empty((max(newlines, 1), len(columns))), 0
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data" at the end
                while True:
                    try:
                        block = np.loadtxt(stream, delimiter=",", usecols=columns, ndmin=2, max_rows=CSV_CHUNK_ROWS)
                    except ValueError as err:
                        raise _bad_rows(path, names, columns, rows, err) from None
                    if not block.shape[0]:
                        break
                    if rows + block.shape[0] > cap:  # the file grew while it was read
                        raise _too_many_rows(path, f"more than {rows + block.shape[0] - 1} rows", cap)
                    if rows + block.shape[0] > table.shape[0]:  # lines not ended by \n (\r only)
                        table = np.resize(table, (max(2 * table.shape[0], rows + block.shape[0]), len(columns)))
                    table[rows : rows + block.shape[0]] = block
                    rows += block.shape[0]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SpecError(f"{path}: cannot read the data file ({err})") from None
    table = table[:rows]
    n = robot.n
    exact_lines = newlines in (rows, rows + 1)  # header + one line per row: line numbers are exact
    where = (lambda k: f"line {k + 2}") if exact_lines else (lambda k: f"data row {k + 1}")
    q = np.ascontiguousarray(table[:, 1 : 1 + n])
    effort = np.ascontiguousarray(table[:, 1 + n :]) if gains is None else table[:, 1 + n :] * gains
    return Log(
        path,
        sha,
        table[:, 0].copy(),
        q,
        effort,
        where,
        [f"column {names[c]} (joint {j})" for c, j in zip(q_cols, robot.joint_names)],
        [f"column {names[c]} (joint {j})" for c, j in zip(e_cols, robot.joint_names)],
        notes=notes,
    )


def _too_many_rows(path: Path, found: str, cap: int) -> SpecError:
    """The row cap's refusal, naming the cap and how to raise it."""
    return SpecError(
        f"{path}: {found}, more than the {cap:,} rows a {INPUT_LIMITS['csv'].what} may have "
        f"(raise the cap with the environment variable {MAX_CSV_ROWS_ENV}=N, or split the file)"
    )


def _bad_rows(path: Path, names: list[str], columns: list[int], before: int, err: ValueError) -> SpecError:
    """What numpy's parser refused in the rows after data row `before`: the line, row and column, found again.

    The chunk is scanned once more with the `csv` module (error path only, at
    most `CSV_CHUNK_ROWS` rows): the first row with fewer columns than the
    header, or a used column that is not a number.
    """
    used = set(columns)
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.reader(stream)
            next(reader, None)
            k = 0
            for row in reader:
                if not row or not any(cell.strip() for cell in row):
                    continue
                k += 1
                if k <= before:
                    continue
                if k > before + CSV_CHUNK_ROWS + 1:
                    break
                if len(row) < len(names):
                    return SpecError(
                        f"{path}:{reader.line_num}: row {k} has {len(row)} columns, the header has {len(names)}"
                    )
                for c in sorted(used):
                    try:
                        float(row[c])
                    except ValueError:
                        return SpecError(
                            f"{path}:{reader.line_num}: row {k}, column {names[c]}: {row[c][:40]!r} is not a number"
                        )
    except (OSError, UnicodeDecodeError, csv.Error):
        pass
    return SpecError(f"{path}: cannot parse the rows after data row {before} ({err})")
