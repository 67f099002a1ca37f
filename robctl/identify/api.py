"""``robctl identify`` as a Python function: `identify_data` (``robctl.identify(...)``).

It composes the package's public steps exactly as the CLI does: the robot
(`robctl.identify.data.resolve_data_robot`), the structure
(`robctl.identify.structure.load_structure`), the fit
(`robctl.identify.fit.identify_files`, seed 001 §III-C) and the set file
(`robctl.identify.report.write_uncertainty_yaml`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import ValidationError

from ..atomic import refuse_non_regular
from ..errors import SpecError
from .data import resolve_data_robot
from .fit import IdentificationResult, identify_files
from .report import write_uncertainty_yaml
from .spec import DerivativeFilter, FitOptions
from .structure import load_structure


def identify_data(data: Path | str | list[Path | str], robot: str | None = None, structure: str | None = None, *,
                  norm: int = 1, safety_factor: float = 1.0, cutoff_hz: float = 10.0,
                  filter: Literal["butterworth", "savgol"] = "butterworth", stride: int = 1, test_end: int = 0,
                  validate: list[Path | str] | None = None, topic: str = "/joint_states",
                  out: Path | str | None = None, force: bool = False) -> IdentificationResult:
    """``robctl identify`` as a function: fit the tightest set containing every measured torque.

    Parameters
    ----------
    data : path or list of paths
        Run files (``/q_meas``, ``/tau_meas``), ROS 2 bag directories or CSV files.
    robot : str, optional
        Robot name or URDF path (default: the robot the first run file names).
    structure : str, optional
        ``"box"`` (default), an uncertainty YAML, a spec or an uncertainty section.
    norm, safety_factor, cutoff_hz, filter, stride, test_end
        As ``--norm``, ``--safety-factor``, ``--cutoff`` (Hz), ``--filter``,
        ``--stride``, ``--test-end``.
    validate : list of paths, optional
        Held-out data, only checked.
    topic : str
        The ``sensor_msgs/msg/JointState`` topic of ROS 2 bags (``--topic``).
    out : path, optional
        Write the set as an uncertainty YAML here (refused if it exists, unless ``force``).

    Returns
    -------
    IdentificationResult
        ``uset`` (the fitted `UncertaintySet`), ``report`` (what ``--json`` prints), ``solution``.
    """
    paths = [Path(data)] if isinstance(data, (str, Path)) else [Path(p) for p in data]
    try:
        options = FitOptions(structure="box", norm=norm, safety_factor=safety_factor, stride=stride,
                             test_end_levels=test_end, filter=DerivativeFilter(method=filter, cutoff_hz=cutoff_hz))
    except ValidationError as err:
        first = err.errors()[0]
        raise SpecError(first["msg"], path=str(first["loc"][-1])) from None
    rob = resolve_data_robot(paths, robot)
    if out is not None and refuse_non_regular(Path(out), "out") and not force:  # a FIFO: even with force
        raise SpecError(f"{out} exists (pass force=True to overwrite)", path="out")
    result = identify_files(paths, rob, load_structure(structure, rob), options,
                            [Path(p) for p in validate] if validate else None, topic=topic)
    if out is not None:
        write_uncertainty_yaml(result.uset, rob, Path(out))
        result.report["file"] = str(out)
    return result
