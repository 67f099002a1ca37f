"""``robctl identify`` as a Python function: `identify_data` (``robctl.identify(...)``).

It composes the package's public steps exactly as the CLI does: the robot
(`robctl.identification.data.resolve_data_robot`), the structure
(`robctl.identification.structure.load_structure`), the fit
(`robctl.identification.fit.identify_files`, seed 001 §III-C) and the set file
(`robctl.identification.report.write_uncertainty_yaml`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import ValidationError

from ..atomic import refuse_non_regular
from ..errors import SpecError
from .data import resolve_data_robot
from .fit import IdentificationResult, identify_files
from .report import write_uncertainty_yaml
from .spec import DataOptions, DerivativeFilter, FitOptions
from .structure import load_structure


def identify_data(
    data: Path | str | list[Path | str],
    robot: str | None = None,
    structure: str | None = None,
    *,
    norm: int = 1,
    safety_factor: float = 1.0,
    cutoff_hz: float = 10.0,
    filter: Literal["butterworth", "savgol"] = "butterworth",
    stride: int = 1,
    test_end: int = 0,
    validate: list[Path | str] | None = None,
    topic: str = "/joint_states",
    out: Path | str | None = None,
    force: bool = False,
    rate_hz: float | None = None,
    max_gap_s: float | None = None,
    window: tuple[float, float] | None = None,
    drop_nonfinite: bool = False,
    effort: Literal["torque", "current"] = "torque",
    torque_per_amp: dict[str, float] | None = None,
) -> IdentificationResult:
    """``robctl identify`` as a function: fit the tightest set containing every measured torque.

    Parameters
    ----------
    data : path or list of paths
        Run files (``/q_meas``, ``/tau_meas``), ROS 2 bag directories or CSV files.
    robot : str, optional
        Robot name or URDF path (default: the robot the first run file names).
    structure : str, optional
        ``"box"`` (default), an uncertainty YAML, a spec or an uncertainty section.
    norm : int
        1 (LP, sum of the radii) or 2 (QP), ``--norm``.
    safety_factor : float
        Factor β ≥ 1 on the fitted radii (seed 001 §IV-D), ``--safety-factor``.
    cutoff_hz : float
        Cut-off frequency of the zero-phase derivative filter, Hz (``--cutoff``).
    filter : {"butterworth", "savgol"}
        The derivative filter (``--filter``).
    stride : int
        Use every ``stride``-th sample (``--stride``).
    test_end : int
        Rows of the test-end table (``--test-end``; 0: none).
    validate : list of paths, optional
        Held-out data, only checked.
    topic : str
        The ``sensor_msgs/msg/JointState`` topic of ROS 2 bags (``--topic``).
    out : path, optional
        Write the set as an uncertainty YAML here (refused if it exists, unless ``force``).
    force : bool
        Overwrite ``out`` if it exists.
    rate_hz : float, optional
        Resampling rate of jittered stamps, Hz (``--rate``; default the median step's).
    max_gap_s : float, optional
        Longer gaps split the data into segments, s (``--max-gap``; default three nominal steps).
    window : (float, float), optional
        Crop each file to [start, end], s (``--window START:END``).
    drop_nonfinite : bool
        Drop non-finite samples (a gap, counted) instead of refusing them (``--drop-nonfinite``).
    effort : {"torque", "current"}
        What the logged effort is (``--effort``); current is scaled by ``torque_per_amp``.
    torque_per_amp : dict of str to float, optional
        Signed gain per joint, N·m/A (``--torque-per-amp JOINT=GAIN``; default the sidecar's).

    Returns
    -------
    IdentificationResult
        ``uset`` (the fitted `UncertaintySet`), ``report`` (what ``--json`` prints), ``solution``.
    """
    paths = [Path(data)] if isinstance(data, (str, Path)) else [Path(p) for p in data]
    try:
        options = FitOptions(
            structure="box",
            norm=norm,
            safety_factor=safety_factor,
            stride=stride,
            test_end_levels=test_end,
            filter=DerivativeFilter(method=filter, cutoff_hz=cutoff_hz),
        )
        ingest = DataOptions(
            rate_hz=rate_hz,
            max_gap_s=max_gap_s,
            window=window,
            drop_nonfinite=drop_nonfinite,
            effort=effort,
            torque_per_amp=torque_per_amp,
        )
    except ValidationError as err:
        first = err.errors()[0]
        raise SpecError(first["msg"], path=str(first["loc"][-1]) if first["loc"] else "window") from None
    rob = resolve_data_robot(paths, robot)
    if out is not None and refuse_non_regular(Path(out), "out") and not force:  # a FIFO: even with force
        raise SpecError(f"{out} exists (pass force=True to overwrite)", path="out")
    result = identify_files(
        paths,
        rob,
        load_structure(structure, rob),
        options,
        [Path(p) for p in validate] if validate else None,
        topic=topic,
        data=ingest,
    )
    if out is not None:
        refuse_nonfinite_set(result)
        write_uncertainty_yaml(result.uset, rob, Path(out))
        result.report["file"] = str(out)
    return result


def refuse_nonfinite_set(result: IdentificationResult) -> None:
    """Refuse to write a set with a non-finite centre, generator or disturbance (never a YAML of nulls).

    Ingest (`robctl.identification.ingest`) hands the fit finite data only; this is the last line of defence.
    """
    uset = result.uset
    parts = {
        "parameter centre": uset.parameters.center,
        "generators": uset.parameters.generators,
        "disturbance centre": uset.disturbance.center,
        "disturbance radius": uset.disturbance.radius,
    }
    bad = [name for name, values in parts.items() if not np.all(np.isfinite(values))]
    if bad:
        raise SpecError(
            f"the identified set has non-finite values ({', '.join(bad)}; solver status "
            f"{result.solution.status}): not written"
        )
