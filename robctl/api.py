"""The Python API: the functions the CLI calls, for notebooks and scripts (docs/api.md).

>>> import robctl
>>> [result] = robctl.run("experiments/quickstart.yaml", out="runs")
>>> ds = robctl.open_run(result.path)            # an xarray.Dataset
>>> ds.q.sel(joint="joint1").plot()

`load_spec`, `run`, `open_run` live here; ``robctl.compare(...)`` is
`robctl.compare.compare` and ``robctl.identify(...)`` is
`robctl.identify.identify_data` (re-exported below). Errors in the input
raise `robctl.errors.SpecError` with the same one-line messages the CLI prints.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import xarray as xr

from .compare import compare
from .identify import identify_data as identify
from .runlog import JOINT_DIM, TIME_DIM, RunData, read_run
from .pipeline import run_spec
from .runner import RunResult
from .spec import LoadedSpec
from .spec import load_spec as _load_spec


def load_spec(path: Path | str, overrides: Sequence[str] = ()) -> LoadedSpec:
    """Read and validate a spec (``robctl validate``); ``overrides`` as ``--set``: ``["controller.kp=50"]``.

    Returns
    -------
    LoadedSpec
        ``.spec`` (the validated `ExperimentSpec`), ``.resolved_yaml``, ``.path``.
    """
    return _load_spec(Path(path), list(overrides))


def run(spec_or_path: LoadedSpec | Path | str, out: Path | str = "runs", overrides: Sequence[str] = (),
        progress: Callable[[str, int, int], None] | None = None) -> list[RunResult]:
    """Run a spec (``robctl run`` without campaign options): its ``identification:`` step, then every controller.

    Parameters
    ----------
    spec_or_path : LoadedSpec or path
        A spec from `load_spec`, or a spec file.
    out : path
        Directory of the run files.
    overrides : sequence of str
        ``--set`` overrides (with a path only).
    progress : callable, optional
        ``progress(controller_label, samples_done, samples_total)``.

    Returns
    -------
    list of RunResult
        Per controller: ``path`` (the run file), ``status`` (``ok`` /
        ``diverged`` / ...), ``summary`` (the metrics), ``constants``. The
        identification step's outcome (collection runs, the fitted set) is in
        `robctl.pipeline.run_spec`'s result, which this returns the runs of.
    """
    if isinstance(spec_or_path, LoadedSpec):
        if overrides:
            raise ValueError("overrides apply to a spec file; pass them to load_spec instead")
        loaded = spec_or_path
    else:
        loaded = load_spec(spec_or_path, overrides)
    return run_spec(loaded, out_dir=Path(out), progress=progress).runs


def open_run(path: Path | str, group: str | None = None) -> xr.Dataset:
    """A run file as an `xarray.Dataset` (loaded into memory, the file closed).

    Dimensions ``time`` (s) and ``joint`` (coordinate: the joint names); the
    root attributes as ``attrs``, ``units`` on every variable. ``group``
    opens ``controller`` or ``perturbation`` (with the root's ``time`` and
    ``joint`` coordinates). Files written before robctl 0.2, which have no
    dimension scales, are labelled the same way from their layout.
    """
    path = Path(path)
    run = read_run(path, series=[TIME_DIM])
    if not run.labelled:
        return _dataset_from_layout(read_run(path, series=True), group)
    with xr.open_dataset(path, engine="h5netcdf", group=group) as ds:
        ds = ds.load()
    coords = {TIME_DIM: xr.Variable(TIME_DIM, run.series[TIME_DIM], {"units": run.units.get(TIME_DIM, "s")}),
              JOINT_DIM: list(run.attrs.get("joint_names") or [])}
    return ds.assign_coords({k: v for k, v in coords.items() if k in ds.dims and k not in ds.coords})


def _dataset_from_layout(run: RunData, group: str | None) -> xr.Dataset:
    """An old run file's series labelled by the robctl layout (time first, then joint where of length n)."""
    joints = list(run.attrs.get("joint_names") or [])
    prefix = f"{group}/" if group else ""
    variables = {}
    for name, values in run.series.items():
        local = name[len(prefix):]
        if name == TIME_DIM or not name.startswith(prefix) or "/" in local:
            continue
        dims = [TIME_DIM] + [JOINT_DIM if axis == 1 and size == len(joints) else f"{local}_dim{axis}"
                             for axis, size in enumerate(values.shape[1:], start=1)]
        variables[local] = xr.Variable(dims, values, {"units": run.units.get(name, "")})
    time = xr.Variable(TIME_DIM, run.series[TIME_DIM], {"units": run.units.get(TIME_DIM, "s")})
    attrs = dict(run.groups.get(group, {})) if group else {k: v for k, v in run.attrs.items()}
    return xr.Dataset(variables, coords={TIME_DIM: time, JOINT_DIM: joints}, attrs=attrs)


__all__ = ["compare", "identify", "load_spec", "open_run", "run"]
