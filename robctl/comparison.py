"""Side-by-side comparison of runs: same plant and trajectory checks, metric table, spec runs.

`compare_runs` reads run files and checks that they can be compared (the
root attributes ``plant_sha256`` and ``reference_sha256`` agree), then builds a
`Comparison`: one row per metric with its unit, the value of every run and
the index of the best one (the registry `robctl.metrics.METRICS` says which
entries are compared and whether lower is better). `compare_spec` runs several controllers of one spec on the
identical plant, trajectory, disturbance and noise realisation
(`robctl.pipeline.run_spec` shares the seeds) and compares the results.
Nothing here prints; the CLI renders. `compare` is the Python API
(``robctl.compare(...)``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RobctlError, RunWriteError, SpecError
from .metrics import METRICS, compared_names, is_compared, metric_unit
from .plain import to_plain
from .runlog import RunData, read_run
from .spec import LoadedSpec, load_spec, spec_from_data
from .specio import Overrides, did_you_mean, override_list
from .status import RunStatus

IDENTITY_ATTRS = {"plant_sha256": "plants", "reference_sha256": "trajectories"}
"""Root attributes that must agree for a fair comparison, and what they identify."""

SPEC_SUFFIXES = (".yaml", ".yml")
"""An input with one of these suffixes is a spec, else a run file."""

PLOT_IDENTITY_ATTRS = {"robot": "robots", "reference_sha256": "trajectories"}
"""Root attributes that must agree for runs overlaid in one plot (joint by joint, on one time axis)."""


class IncomparableRunsError(RobctlError):
    """Runs whose plant or trajectory differ (exit code 2 unless ``--allow-different``)."""


@dataclass
class MetricRow:
    """One metric across runs.

    Attributes
    ----------
    name : str
        Summary key (``rms_error_rad``).
    label, unit : str
        From `METRICS` (the key itself and ``""`` when unknown).
    values : list
        One value per run (float, per-joint ndarray, or None where missing).
    best : int or None
        Index of the best run (None when not rankable: unknown direction,
        fewer than two finite values among the runs that may be best, or all equal).
    best_all : list of int
        Every run tied with the best one (`tied_best`): the terminal, the
        HTML report and JSON (``best_all``) mark all of them.
    """

    name: str
    label: str
    unit: str
    values: list[Any]
    best: int | None
    best_all: list[int] = field(default_factory=list)


@dataclass
class Comparison:
    """Runs side by side: names (column headers), files, statuses, metric rows."""

    names: list[str]
    files: list[str]
    statuses: list[str]
    rows: list[MetricRow]
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``: the same numbers as the table."""
        return {
            "runs": [{"name": n, "file": f, "status": s} for n, f, s in zip(self.names, self.files, self.statuses)],
            "metrics": {
                r.name: {
                    "label": r.label,
                    "unit": r.unit,
                    "values": r.values,
                    "best": None if r.best is None else self.names[r.best],
                    "best_all": [self.names[i] for i in r.best_all],
                }
                for r in self.rows
            },
            "best_rule": BEST_RULE,
            "warnings": self.warnings,
        }


def scalar_score(value: Any) -> float:
    """The number a value is ranked by: itself, or the largest |component| of a per-joint array.

    Non-numeric or missing values score NaN (never best).
    """
    if value is None or isinstance(value, (bool, str)):
        return math.nan
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 0:
        return math.nan
    return float(arr[0]) if arr.size == 1 else float(np.max(np.abs(arr)))


def best_index(values: Sequence[Any], lower_is_better: bool) -> int | None:
    """Index of the best value (see `scalar_score`), or None when there is no contest.

    Parameters
    ----------
    values : sequence
        One value per run.
    lower_is_better : bool
        Direction of the metric.

    Returns
    -------
    int or None
        None when fewer than two values are finite or all finite values tie.
    """
    scores = np.array([scalar_score(v) for v in values], dtype=float)
    finite = np.isfinite(scores)
    if finite.sum() < 2 or np.ptp(scores[finite]) == 0:
        return None
    masked = np.where(finite, scores if lower_is_better else -scores, np.inf)
    return int(np.argmin(masked))


TRACKING_FACTOR = 10.0
"""A completed run "did not track" when its RMS ‖e‖ (after settling, else over the run) exceeds this many times
the smallest among the completed runs (`may_be_best`)."""

BEST_RULE = (
    "best: the lowest value (highest where higher is better; a per-joint value by its largest joint) "
    "among the runs that completed and tracked — a run that diverged, did not finish, or whose RMS ‖e‖ "
    f"(after settling) is over {TRACKING_FACTOR:g}× the smallest is never best; ties are all marked"
)
"""The documented rule of "best", printed with every comparison (terminal legend, HTML, JSON ``best_rule``)."""


def may_be_best(summaries: Sequence[dict[str, Any]]) -> list[bool]:
    """Which runs may be marked best: they completed (``status`` ok) and tracked (`TRACKING_FACTOR`)."""

    def error(s: dict[str, Any]) -> float:
        settled = scalar_score(s.get("rms_error_settled_rad"))
        return settled if math.isfinite(settled) else scalar_score(s.get("rms_error_rad"))

    ok = [str(s.get("status", RunStatus.OK)) == RunStatus.OK for s in summaries]
    errors = [error(s) for s in summaries]
    finite = [e for e, k in zip(errors, ok) if k and math.isfinite(e)]
    if not finite:
        return ok
    floor = min(finite)
    return [k and (not math.isfinite(e) or e <= TRACKING_FACTOR * max(floor, 1e-12)) for k, e in zip(ok, errors)]


def tied_best(values: Sequence[Any], best: int | None) -> list[int]:
    """Every index whose value scores as the best one's (`scalar_score`), in order; empty when ``best`` is None."""
    if best is None:
        return []
    top = scalar_score(values[best])
    return [i for i, v in enumerate(values) if scalar_score(v) == top]


def metric_names(summaries: Sequence[dict[str, Any]]) -> list[str]:
    """Metric keys of the summaries (descriptions left out, `is_compared`): `METRICS` order, then the others,
    constants last."""
    keys: list[str] = []
    for s in summaries:
        keys += [k for k in s if k not in keys and is_compared(k)]
    order = {k: i for i, k in enumerate(METRICS)}
    return sorted(keys, key=lambda k: (order.get(k, len(order)), k.startswith("const."), keys.index(k)))


def build_comparison(
    summaries: Sequence[dict[str, Any]],
    names: Sequence[str],
    files: Sequence[str] = (),
    metrics: Sequence[str] | None = None,
) -> Comparison:
    """Tabulate summaries side by side.

    Parameters
    ----------
    summaries : sequence of dict
        One run summary (``/summary`` attributes) each.
    names : sequence of str
        Column headers (controller names), same length.
    files : sequence of str, optional
        Run file of each summary.
    metrics : sequence of str, optional
        Only these metrics, in this order; an unknown name raises `SpecError`.

    Returns
    -------
    Comparison
    """
    available = metric_names(summaries)
    if metrics:
        for name in metrics:
            if name not in available:
                raise SpecError(f"unknown metric '{name}'" + did_you_mean(name, available), path="--metric")
        keys = list(metrics)
    else:
        keys = available
    rows = []
    eligible = may_be_best(summaries)
    for key in keys:
        info = METRICS.get(key)
        values = [plain_value(s.get(key)) for s in summaries]
        contest = [v if eligible[i] else None for i, v in enumerate(values)]
        best = best_index(contest, info.lower_is_better) if info and info.ranked else None
        rows.append(
            MetricRow(
                key, info.label if info else key, metric_unit(key, summaries), values, best, tied_best(contest, best)
            )
        )
    statuses = [str(s.get("status", "?")) for s in summaries]
    return Comparison(list(names), list(files) or [""] * len(names), statuses, rows)


def check_comparable(runs: Sequence[RunData], identity: dict[str, str] = IDENTITY_ATTRS) -> list[str]:
    """Why the runs are not a fair comparison (empty list: they are).

    Runs must share every root attribute of ``identity``: by default the
    true plant (``plant_sha256``) and the reference trajectory
    (``reference_sha256``); plots ask for `PLOT_IDENTITY_ATTRS`.
    """
    problems = []
    for attr, what in identity.items():
        groups: dict[str, list[str]] = {}
        for run in runs:
            groups.setdefault(str(run.attrs.get(attr, "missing")), []).append(run.path.name)
        if len(groups) > 1:
            parts = "; ".join(f"{', '.join(files)} ({h[:12]})" for h, files in groups.items())
            problems.append(f"the runs have different {what}: {parts}")
    if problems:
        differ = spec_differences(runs, controllers=False)
        if differ:
            shown = "; ".join(
                f"{key}: " + ", ".join(_value_text(v) for v in values) for key, values in list(differ.items())[:6]
            )
            more = f" and {len(differ) - 6} more" if len(differ) > 6 else ""
            problems.append(f"their specs differ in {shown}{more}")
    return problems


UNIT_OF_KEY = {
    "mass": "kg",
    "duration": "s",
    "settle_time": "s",
    "epsilon": "rad",
    "dt": "s",
    "omega": "rad/s",
    "amplitude": "rad",
    "offset": "rad",
}
"""Units printed after a differing spec value, by the key's last part (`spec_differences`)."""


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: data}


def _run_settings(run: RunData) -> dict[str, Any]:
    """A run's resolved spec as dotted keys, its controller's parameters under ``controller.<name>``.

    The spec's controller list is left out (every run of a spec lists them
    all); the run's controller parameters (``/controller`` ``params_json``)
    stand for it.
    """
    import json

    import yaml

    try:
        spec = yaml.safe_load(str(run.attrs.get("spec_yaml", ""))) or {}
    except yaml.YAMLError:
        spec = {}
    if not isinstance(spec, dict):
        spec = {}
    spec = {k: v for k, v in spec.items() if k not in ("controller", "controllers", "name", "description")}
    flat = _flatten(spec)
    try:
        params = json.loads((getattr(run, "groups", None) or {}).get("controller", {}).get("params_json", "{}"))
    except ValueError:
        params = {}
    flat.update({f"controller.{k}": v for k, v in _flatten(params).items() if k not in ("kind", "label")})
    return flat


def spec_differences(runs: Sequence[RunData], controllers: bool = True) -> dict[str, list[Any]]:
    """The settings whose value differs among the runs: dotted key → one value per run (None where absent).

    Parameters
    ----------
    runs : sequence of RunData
        With their ``spec_yaml`` (resolved spec) and controller ``params_json``.
    controllers : bool
        Include the controllers' parameters (False: the spec's other sections only).
    """
    settings = [_run_settings(run) for run in runs]
    if not controllers:
        settings = [{k: v for k, v in s.items() if not k.startswith("controller.")} for s in settings]
    keys = list(dict.fromkeys(k for s in settings for k in s))
    return {k: [s.get(k) for s in settings] for k in keys if len({repr(s.get(k)) for s in settings}) > 1}


def setting_text(key: str, value: Any) -> str:
    """``payload.mass=2.5 kg``-style text of one setting: the key's last two parts, the value, a known unit."""
    parts = key.split(".")
    short = ".".join(parts[-2:]) if len(parts) > 1 and parts[-1] in UNIT_OF_KEY else parts[-1]
    text = value if isinstance(value, str) else _value_text(value)
    unit = UNIT_OF_KEY.get(parts[-1], "")
    return f"{short}={text}" + (f" {unit}" if unit and not isinstance(value, str) else "")


def _value_text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    return str(value)


def column_names(runs: Sequence[RunData]) -> list[str]:
    """Column headers: the controller names, told apart by the settings that differ where a name repeats.

    Runs of one controller name are labelled by how their resolved specs and
    controller parameters differ (``ia_pb (k_r=15)``, ``pd (payload.mass=2.5 kg)``;
    `spec_differences`), at most three settings; the file stem when nothing differs.
    """
    names = [str(r.attrs.get("controller", r.path.stem)) for r in runs]
    out = list(names)
    for name in dict.fromkeys(names):
        members = [i for i, n in enumerate(names) if n == name]
        if len(members) < 2:
            continue
        differ = spec_differences([runs[i] for i in members])
        for k, i in enumerate(members):
            parts = [setting_text(key, values[k]) for key, values in list(differ.items())[:3]]
            out[i] = f"{name} ({', '.join(parts)})" if parts else f"{name} ({runs[i].path.stem})"
    if len(set(out)) < len(out):  # the settings do not tell them apart: the file stems do
        out = [f"{n} ({r.path.stem})" if out.count(n) > 1 else n for n, r in zip(out, runs)]
    return out


def compare_runs(
    paths: Sequence[Path], metrics: Sequence[str] | None = None, allow_different: bool = False
) -> tuple[Comparison, list[RunData]]:
    """Read run files and compare them.

    Raises
    ------
    IncomparableRunsError
        Plants or trajectories differ and ``allow_different`` is False.
    SpecError
        Fewer than two files, a file given twice, or an unknown metric.
    """
    if len(paths) < 2:
        raise SpecError("give at least two run files (or one spec)", path="RUN.h5")
    _refuse_repeats(paths)
    runs = [read_run(Path(p)) for p in paths]
    problems = check_comparable(runs)
    if problems and not allow_different:
        raise IncomparableRunsError(
            "; ".join(problems) + " — not a like-for-like comparison (pass --allow-different to compare anyway)"
        )
    missing = [r.path.name for r in runs if "summary" not in r.groups]
    comparison = build_comparison([r.summary for r in runs], column_names(runs), [str(r.path) for r in runs], metrics)
    comparison.warnings += problems
    comparison.warnings += [f"{name}: no summary (the run did not finish)" for name in missing]
    return comparison, runs


def _refuse_repeats(paths: Sequence[Path]) -> None:
    """`SpecError` if a run file is given twice (also as another path to the same file).

    Refused rather than de-duplicated: a repeat is a typo or an overlapping
    glob, and dropping a column silently would change what was asked.
    """
    seen: dict[Path, Path] = {}
    for path in paths:
        resolved = Path(path).resolve()
        if resolved in seen:
            same = "" if str(seen[resolved]) == str(path) else f" (also as {seen[resolved]})"
            raise SpecError(f"{path} is given twice{same}: give each run file once", path="RUN.h5")
        seen[resolved] = Path(path)


def with_controllers(loaded: LoadedSpec, kinds: Sequence[str]) -> LoadedSpec:
    """The spec with its controllers replaced by ``kinds``.

    A kind the spec already lists (under ``controller:`` or ``controllers:``)
    keeps the spec's first entry of that kind, with its parameters; any other
    kind runs with default parameters.
    """
    data = copy.deepcopy(loaded.data)
    entries = [data.pop("controller", None)] + list(data.pop("controllers", None) or [])
    by_kind: dict[str, Any] = {}
    for entry in entries:
        if isinstance(entry, dict) and isinstance(entry.get("kind"), str):
            by_kind.setdefault(entry["kind"], entry)
    data["controllers"] = [copy.deepcopy(by_kind.get(kind, {"kind": kind})) for kind in kinds]
    marks = dict(loaded.marks or {})
    for key in [k for k in marks if k and k[0] in ("controller", "controllers")]:
        del marks[key]
    return spec_from_data(data, marks, loaded.filename, loaded.base_dir, None, loaded.path, loaded.limits)


def check_metric_names(metrics: Sequence[str] | None) -> None:
    """`SpecError` for a ``--metric`` name that no run can have, before anything runs.

    Names are checked against the registry's compared metrics (`compared_names`); controller constants
    (``const.<name>``) depend on the controller and are checked against the
    runs' summaries by `build_comparison`.
    """
    known = compared_names()
    for name in metrics or ():
        if name not in known and not name.startswith("const."):
            raise SpecError(f"unknown metric '{name}'" + _suggest(name, known), path="--metric")


def _suggest(name: str, known: Sequence[str]) -> str:
    """A close name if there is one, else the whole list of names (never cut) and where to read them."""
    close = did_you_mean(name, known)
    if close and "did you mean" in close:
        return close + " — `robctl list metrics` lists them all"
    return f" (one of: {', '.join(known)}; `robctl list metrics` gives their labels and units)"


def compare_spec(
    loaded: LoadedSpec,
    out_dir: Path,
    kinds: Sequence[str] = (),
    metrics: Sequence[str] | None = None,
    progress: Any = None,
) -> tuple[Comparison, list[RunData]]:
    """Run every controller of a spec (or ``kinds``) on the identical plant and compare.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec; its ``controllers:`` list is used unless ``kinds`` is given.
    out_dir : Path
        Where the run files go.
    kinds : sequence of str, optional
        Controller kinds to run instead (`with_controllers`: the spec's entry
        of a kind when it has one, default parameters otherwise).
    metrics : sequence of str, optional
        Metrics to tabulate.
    progress : callable, optional
        ``progress(label, done, total)`` as for `robctl.pipeline.run_spec`.

    Raises `RunWriteError` if a run file could not be written, and
    KeyboardInterrupt if a signal stopped the runs before the second
    controller (the controllers that ran are compared otherwise).
    """
    from .pipeline import run_spec

    check_metric_names(metrics)
    if kinds:
        loaded = with_controllers(loaded, kinds)
    if len(loaded.spec.controller_list) < 2:
        raise SpecError(
            "the spec has one controller: list several under `controllers:` or pass --controller KIND more than once",
            path="controllers",
        )
    results = run_spec(loaded, out_dir=out_dir, progress=progress).runs
    if results[-1].status == RunStatus.ERROR and not results[-1].path.exists():
        raise RunWriteError(results[-1].reason)
    if len(results) < 2:  # a signal stopped the run before the second controller
        raise KeyboardInterrupt
    return compare_runs([r.path for r in results], metrics)


def plain_value(value: Any) -> Any:
    """A summary value as plain data (`robctl.plain.to_plain`): number, list, str, bool, None (NaN becomes None)."""
    return to_plain(value)


def compare(
    inputs: Path | str | Sequence[Path | str],
    *,
    metrics: Sequence[str] | None = None,
    allow_different: bool = False,
    controllers: Sequence[str] = (),
    overrides: Overrides = (),
    out: Path | str = "runs",
) -> Comparison:
    """Compare run files, or run one spec's controllers on the identical plant and compare (``robctl compare``).

    Parameters
    ----------
    inputs : path or sequence of paths
        Two or more run files, or one spec (``.yaml``/``.yml``).
    metrics : sequence of str, optional
        Only these metrics.
    allow_different : bool
        Compare run files even if their plant or trajectory differ.
    controllers : sequence of str, optional
        With a spec: run these kinds (default parameters) instead of its controllers.
    overrides : str or sequence of str
        With a spec: ``--set`` overrides, ``"controllers[0].kp=50"``.
    out : path
        With a spec: directory of the run files.

    Returns
    -------
    Comparison
        ``names``, ``files``, ``statuses``, ``rows`` (one `MetricRow` per
        metric, ``best`` its best column), ``warnings``; ``to_dict()`` is the
        ``--json`` output.
    """
    paths = [Path(inputs)] if isinstance(inputs, (str, Path)) else [Path(p) for p in inputs]
    if len(paths) == 1 and paths[0].suffix.lower() in SPEC_SUFFIXES:
        comparison, _ = compare_spec(load_spec(paths[0], override_list(overrides)), Path(out), controllers, metrics)
        return comparison
    if controllers or overrides:
        raise SpecError("controllers and overrides need a spec, not run files", path="controllers")
    return compare_runs(paths, metrics, allow_different)[0]
