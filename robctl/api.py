"""The Python API: the functions the CLI calls, for notebooks and scripts (docs/api.md).

>>> import robctl
>>> [result] = robctl.run("experiments/quickstart.yaml", out="runs")
>>> ds = robctl.open_run(result.path)            # an xarray.Dataset
>>> ds.q.sel(joint="joint1").plot()

`load_spec`, `run`, `open_run`, `compare` and `identify` are the top level
of `robctl` (``robctl.compare(...)`` is `robctl.comparison.compare` and
``robctl.identify(...)`` is `robctl.identification.api.identify_data`, both
re-exported here with their own signatures). Every error they raise for bad
input or a failed operation is a `robctl.errors.RobctlError` with the
message the CLI prints (`robctl.errors.SpecError` for bad input, naming the
key and, in a file, its line).
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import xarray as xr

from .comparison import compare
from .errors import RunFileError, SpecError
from .identification.api import identify_data as identify
from .pipeline import run_spec
from .runlog import FLAGS_ATTR, JOINT_DIM, TIME_DIM, RunData, read_run
from .runner import RunResult
from .spec import LoadedSpec, spec_from_data
from .spec import load_spec as _load_spec
from .specio import Overrides, override_list
from .yamlio import dump_yaml, load_yaml_text

"""``--set`` overrides: one (``"seed=3"``) or several (``["seed=3", "controller.kp=50"]``)."""

DICT_SPEC_NAME = "<spec dict>"
"""The name a spec given as a dict has in messages (it has no file)."""


def load_spec(path: Path | str, overrides: Overrides = ()) -> LoadedSpec:
    """Read and validate a spec file, as ``robctl validate`` does.

    Parameters
    ----------
    path : path
        The spec (YAML).
    overrides : str or sequence of str
        ``--set`` overrides, one (``"controller.kp=50"``) or several; values
        are parsed as YAML, unknown keys refused.

    Returns
    -------
    LoadedSpec
        ``.spec`` (the validated `ExperimentSpec`), ``.resolved_yaml``, ``.path``.

    Raises
    ------
    SpecError
        The file is missing or no spec, or a key is unknown or invalid (the
        message names the key and its line).
    """
    return _load_spec(Path(path), override_list(overrides))


def run(
    spec_or_path: LoadedSpec | Mapping[str, Any] | Path | str,
    out: Path | str = "runs",
    overrides: Overrides = (),
    progress: Callable[[str, int, int], None] | None = None,
    resume: bool = False,
) -> list[RunResult]:
    """Run a spec (``robctl run`` without campaign options): its ``identification:`` step, then every controller.

    Parameters
    ----------
    spec_or_path : LoadedSpec, dict or path
        A spec from `load_spec`; a spec as data (the mapping a spec file
        holds, validated as that file would be, relative paths in it taken
        from the working directory); or a spec file.
    out : path
        Directory of the run files.
    overrides : str or sequence of str
        ``--set`` overrides, with a dict or a path (a `LoadedSpec` has its
        overrides from `load_spec`).
    progress : callable, optional
        ``progress(controller_label, samples_done, samples_total)``.
    resume : bool
        ``robctl run --resume out``: the identification step takes the
        finished collection runs and tests already in ``out`` (same resolved
        run spec) instead of running them again (`robctl.pipeline.run_spec`'s
        ``reuse``).

    Returns
    -------
    list of RunResult
        Per controller: ``path`` (the run file), ``status`` (``ok`` /
        ``diverged`` / ...), ``summary`` (the metrics), ``constants``. A run
        whose file could not be written has status ``error``, the reason in
        ``reason``, and is the last. The identification step's outcome
        (collection runs, the fitted set) is in `robctl.pipeline.run_spec`'s
        result, which this returns the runs of.

    Raises
    ------
    SpecError
        A bad spec (naming the key), a bad ``out`` or ``overrides``.
    """
    overrides_given = override_list(overrides)
    if isinstance(spec_or_path, LoadedSpec):
        if overrides_given:
            raise SpecError(
                "overrides apply to a spec file or dict; pass them to load_spec for a LoadedSpec", path="overrides"
            )
        loaded = spec_or_path
    elif isinstance(spec_or_path, Mapping):
        loaded = spec_from_dict(spec_or_path, overrides_given)
    elif isinstance(spec_or_path, (str, Path)):
        loaded = load_spec(spec_or_path, overrides_given)
    else:
        raise SpecError(
            f"expected a spec file, a LoadedSpec or a dict, not {type(spec_or_path).__name__}", path="spec_or_path"
        )
    return run_spec(loaded, out_dir=Path(out), progress=progress, reuse=resume).runs


def open_run(path: Path | str, group: str | None = None) -> xr.Dataset:
    """A run file as an `xarray.Dataset` (loaded into memory, the file closed).

    Parameters
    ----------
    path : path
        A run file (``.h5``).
    group : str, optional
        A group of the file: ``controller`` (the controller's signals),
        ``perturbation`` (the true perturbation and its bounds), or an
        attribute-only group (``summary``, ``plant``...); default the root.

    Returns
    -------
    xarray.Dataset
        Dimensions ``time`` (s) and ``joint`` (coordinate: the joint names;
        with a prismatic joint also ``joint_type``, and a per-joint series'
        units in its ``joint_units`` attribute: rad / m, N*m / N); the root's
        (or the group's) attributes as ``attrs`` (flags such as ``complete``
        as bool), ``units`` on every variable whose unit UDUNITS reads (free
        text in ``long_name``, `robctl.runlog` layout 3). A group gets the root's ``time`` and ``joint``
        coordinates. Files of layout 1 (robctl 0.1, no dimension scales) are
        labelled the same way from their layout (`robctl.runlog`).

    Raises
    ------
    RunFileError
        The file is no robctl run file (the message says what it is), or has
        no such group (the message lists those it has).
    SpecError
        The file is missing or no regular file.
    """
    path = Path(path)
    run = read_run(path, series=[TIME_DIM])
    if group is not None:
        group = group.strip("/")
        if group not in run_groups(run):
            have = ", ".join(run_groups(run)) or "none"
            raise RunFileError(
                f"no group {group!r} in this run file (its groups: {have})", path="group", file=str(path)
            )
    if run.layout == 1:
        return _dataset_from_layout(read_run(path, series=True), group)
    with xr.open_dataset(path, engine="h5netcdf", group=group) as ds:
        ds = ds.load()
    ds.attrs = {k: v for k, v in ds.attrs.items() if k != FLAGS_ATTR}
    flags = run.attrs if group is None else run.groups.get(group, {})
    ds.attrs.update({k: v for k, v in flags.items() if isinstance(v, bool) and k in ds.attrs})  # 0/1 → bool
    coords = {
        TIME_DIM: xr.Variable(TIME_DIM, run.series[TIME_DIM], {"units": run.units.get(TIME_DIM, "s")}),
        JOINT_DIM: list(run.attrs.get("joint_names") or []),
    }
    ds = ds.assign_coords({k: v for k, v in coords.items() if k in ds.dims and k not in ds.coords})
    if JOINT_DIM in ds.dims and "joint_types" in run.attrs:  # a robot with a prismatic joint
        ds = ds.assign_coords(joint_type=(JOINT_DIM, run.joint_types))
    return ds


def spec_from_dict(data: Mapping[str, Any], overrides: Sequence[str] = ()) -> LoadedSpec:
    """Validate a spec given as data exactly as the same spec in a file (through its YAML text).

    Parameters
    ----------
    data : mapping
        What a spec file holds: str keys; str, int, float, bool, None, dates,
        lists (or tuples) and mappings as values (and paths, as str).
    overrides : sequence of str
        ``--set`` overrides.

    Returns
    -------
    LoadedSpec
        Named `DICT_SPEC_NAME` in messages, without a path; relative paths in
        it are taken from the working directory.

    Raises
    ------
    SpecError
        A value YAML cannot hold (naming its key), or the spec's own errors (naming theirs).
    """
    where = _not_yaml(data, "")
    if where is not None:
        key, value = where
        raise SpecError(
            f"a {type(value).__module__}.{type(value).__qualname__}, not YAML data (str, int, float, "
            "bool, None, a list or a mapping): convert it (float(x), array.tolist())",
            path=key or None,
            file=DICT_SPEC_NAME,
        )
    parsed, marks = load_yaml_text(dump_yaml(_as_dict(data)), DICT_SPEC_NAME)
    # The key paths tell the errors' keys from union tags; the lines are the generated text's: none shown.
    keys_without_lines = {key: None for key in marks}
    return spec_from_data(parsed, keys_without_lines, DICT_SPEC_NAME, Path.cwd(), list(overrides))


def run_groups(run: RunData) -> list[str]:
    """The groups `open_run` can open: those holding series or attributes.

    Parameters
    ----------
    run : RunData
        A file read by `robctl.runlog.read_run` (its series need not be loaded).

    Returns
    -------
    list of str
        Sorted group paths (``controller``, ``perturbation``, ``plant``, ``summary``...).
    """
    return sorted({name.rsplit("/", 1)[0] for name in run.units if "/" in name} | set(run.groups))


_YAML_SCALARS = (str, int, float, bool, type(None), _dt.date)


def _not_yaml(value: Any, key: str) -> tuple[str, Any] | None:
    """The first (key path, value) in ``value`` that a YAML file cannot hold, or None."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            if not isinstance(k, str):
                return key, k
            found = _not_yaml(v, f"{key}.{k}" if key else k)
            if found is not None:
                return found
        return None
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _not_yaml(v, f"{key}[{i}]")
            if found is not None:
                return found
        return None
    return None if type(value) in _YAML_SCALARS or isinstance(value, (_dt.date, os.PathLike)) else (key, value)


def _as_dict(value: Any) -> Any:
    """``value`` with every mapping a plain dict (key order kept) and paths as str, for the YAML dumper."""
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, Mapping):
        return {k: _as_dict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_dict(v) for v in value]
    return value


def _dataset_from_layout(run: RunData, group: str | None) -> xr.Dataset:
    """A layout-1 run file's series labelled by the robctl layout (time first, then joint where of length n)."""
    joints = list(run.attrs.get("joint_names") or [])
    prefix = f"{group}/" if group else ""
    variables = {}
    for name, values in run.series.items():
        local = name[len(prefix) :]
        if name == TIME_DIM or not name.startswith(prefix) or "/" in local:
            continue
        dims = [TIME_DIM] + [
            JOINT_DIM if axis == 1 and size == len(joints) else f"{local}_dim{axis}"
            for axis, size in enumerate(values.shape[1:], start=1)
        ]
        variables[local] = xr.Variable(dims, values, {"units": run.units.get(name, "")})
    time = xr.Variable(TIME_DIM, run.series[TIME_DIM], {"units": run.units.get(TIME_DIM, "s")})
    attrs = dict(run.groups.get(group, {})) if group else {k: v for k, v in run.attrs.items()}
    return xr.Dataset(variables, coords={TIME_DIM: time, JOINT_DIM: joints}, attrs=attrs)


__all__ = ["compare", "identify", "load_spec", "open_run", "run"]
