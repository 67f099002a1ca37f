"""Measured data for identification: reading, ingest, torque-timing alignment, filtering, derivatives.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV: "the
acceleration … is obtained through zero-phase-shift digital filtering". The
measured torque goes through the same filter (standard practice in
identification, Swevers et al. 1997, so that torque and acceleration see the
same frequency response).

Ingest runs in one place for run files, CSV and ROS 2 bags (DESIGN.md, "Real
logs"; options: `robctl.identification.spec.DataOptions`), `load_segments`:

1. name-matched columns (`robctl.identification.readers.read_log`: CSV ``q_<joint>``, ``tau_<joint>``;
   run files by their joint names; bags by the message's names), motor
   current times ``torque_per_amp`` where the effort is a current;
2. (`robctl.identification.ingest.ingest`) the ``window`` crop, then finiteness: a NaN or Inf is refused naming the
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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot, load_robot, load_run_robot
from ..runlog import read_run
from .bags import DEFAULT_TOPIC
from .ingest import UNIFORM_RTOL, IngestedFile, Log, RawData, ingest, resample_segment
from .readers import RUN_SUFFIXES, check_data_path, effort_gains, file_sha256, read_log

__all__ = [  # the readers' and the ingest's names are also this module's (callers import them from here)
    "MIN_SAMPLES",
    "RUN_SUFFIXES",
    "SAVGOL_ORDER",
    "UNIFORM_RTOL",
    "IngestedFile",
    "Log",
    "RawData",
    "Samples",
    "attach_ingest",
    "check_data_path",
    "effort_gains",
    "estimate_derivatives",
    "file_sha256",
    "ingest",
    "load_data",
    "load_segments",
    "prepare_samples",
    "read_log",
    "regressor_stack",
    "resample_segment",
    "resolve_data_robot",
]
from .spec import DataOptions, DerivativeFilter

MIN_SAMPLES = 20
"""Fewest samples a data file must keep after the filter's edge trimming."""
SAVGOL_ORDER = 5
"""Polynomial order of the Savitzky–Golay filter."""
_DEFAULT_DATA = DataOptions()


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
        return Samples(
            self.t[:count],
            self.q[:count],
            self.dq[:count],
            self.ddq[:count],
            self.tau[:count],
            self.segment[:count],
            self.files,
            self.segments,
        )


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
        raise SpecError(
            f"{path}: {len(ingested.segments)} segments split at gaps ({starts}); read it with load_segments"
        )
    return ingested.segments[0]


def load_segments(
    path: Path, robot: Robot, topic: str = DEFAULT_TOPIC, data: DataOptions | None = None
) -> IngestedFile:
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
        raise SpecError(
            f"{raw.path}: filter cut-off {filt.cutoff_hz:g} Hz is not below the Nyquist "
            f"frequency {nyquist:g} Hz of the data",
            path="filter.cutoff_hz",
        )
    trim = _trim_count(filt, dt)
    if raw.t.size < 2 * trim + MIN_SAMPLES:
        raise SpecError(
            f"{raw.path}: too few samples: {raw.t.size}, need at least {2 * trim + MIN_SAMPLES} "
            f"({MIN_SAMPLES} after dropping {trim} samples at each end for the filter); "
            "record longer data or raise the cut-off"
        )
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
        raise SpecError(f"Savitzky–Golay window {window} longer than the data ({size} samples)", path="filter.window")
    return window


def _filterable(raw: RawData, filt: DerivativeFilter) -> bool:
    """Whether a segment is long enough for the filter's edge trimming (`estimate_derivatives`)."""
    dt = raw.dt
    return raw.t.size >= 2 * _trim_count(filt, dt) + MIN_SAMPLES and filt.cutoff_hz < 0.5 / dt


def prepare_samples(
    paths: list[Path],
    robot: Robot,
    filt: DerivativeFilter,
    stride: int = 1,
    topic: str = DEFAULT_TOPIC,
    data: DataOptions | None = None,
) -> Samples:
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
            rows.append(
                {
                    "start_s": row["start_s"],
                    "end_s": row["end_s"],
                    "samples": int(t.size),
                    "resampled": row["resampled"],
                }
            )
            count, before = count + t.size, before + filtered[0].size
        if count < MIN_SAMPLES:
            raise SpecError(
                f"{path}: {count} samples left after stride {stride} (of {before} after "
                f"the filter's edge trimming), need at least {MIN_SAMPLES}: lower the stride or "
                "record longer data",
                path="stride",
            )
        warns = list(info["warnings"])
        if len(usable) < len(ingested.segments):
            short = len(ingested.segments) - len(usable)
            need = 2 * _trim_count(filt, ingested.segments[0].dt) + MIN_SAMPLES
            warns.append(
                f"{Path(path).name}: {short} of {len(ingested.segments)} segments shorter than the {need} "
                "samples the filter's edge trimming needs: skipped (raise --cutoff to keep shorter ones)"
            )
        files.append(
            {
                "file": str(path),
                "sha256": ingested.sha256,
                "samples": int(count),
                "segments": rows,
                "stamps": {**info["stamps"], "resampled_segments": sum(row["resampled"] for row in rows)},
                "duplicates": info["duplicates"],
                "dropped_nonfinite": info["dropped_nonfinite"],
                "skipped_messages": info["skipped_messages"],
                "skipped_segments": len(ingested.segments) - len(usable),
                "window_s": info["window_s"],
                "notes": info["notes"],
                "warnings": warns,
            }
        )
        segments += [{"file": str(path), **row} for row in rows]
    arrays = [np.concatenate(column) for column in zip(*parts)]
    return Samples(*arrays[:5], arrays[5].astype(int), files, segments)


def concatenate_samples(parts: list[Samples]) -> Samples:
    """Several `Samples` as one, in the given order (``segment`` renumbered into the joined ``files``)."""
    if len(parts) == 1:
        return parts[0]
    offsets = np.cumsum([0] + [len(part.files) for part in parts[:-1]])
    return Samples(
        *(np.concatenate([getattr(part, name) for part in parts]) for name in ("t", "q", "dq", "ddq", "tau")),
        np.concatenate([part.segment + offset for part, offset in zip(parts, offsets)]),
        [row for part in parts for row in part.files],
        [row for part in parts for row in part.segments],
    )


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
        attrs = read_run(first).attrs
        name = attrs.get("robot")
        if name:
            try:
                return load_run_robot(attrs, first.resolve().parent)
            except SpecError:
                raise SpecError(
                    f"{first} was recorded on robot {name!r}, which is not found here; give --robot NAME|URDF",
                    path="--robot",
                ) from None
    raise SpecError("give the robot: --robot NAME|URDF (CSV data and bags do not name it)", path="--robot")


def regressor_stack(robot: Robot, samples: Samples) -> np.ndarray:
    """Y (M, n, p) at every sample (`robctl.robots.Regressor`, friction/armature columns).

    ``samples`` is anything with ``q``, ``dq``, ``ddq`` arrays (M, n): a `Samples`
    or one chunk of them (`robctl.identification.stream`).
    """
    reg = robot.regressor()
    Y = np.empty((samples.q.shape[0], robot.n, robot.n_params))
    for out, q, dq, ddq in zip(Y, samples.q, samples.dq, samples.ddq):
        out[...] = reg(q, dq, ddq)
    return Y
