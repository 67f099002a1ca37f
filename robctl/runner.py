"""Run an experiment: build, simulate each controller, log to HDF5, compute the summary.

`run_loaded` is the library entry point behind ``robctl run``; it never
prints. Each controller of a spec runs on the identical plant, reference,
disturbance and noise realisation (same seeds) and writes its own file.
SIGINT or SIGTERM ends the current controller's run as ``interrupted`` and
starts no further controller; so does a failed write (status ``error``, the
partial file removed: `robctl.runlog`).
"""

from __future__ import annotations

import datetime as _dt
import glob
import hashlib
import json
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .cf import udunits_parseable
from .controllers import BoundingController, Controller
from .errors import RunWriteError
from .experiment import Experiment, build_experiment
from .interrupts import StopRequest, stop_on_signals
from .metrics import (
    bound_metrics,
    effort_metrics,
    electrical_metrics,
    timing_metrics,
    tracking_metrics,
    ultimate_metrics,
)
from .motors import motor_param_names
from .paths import safe_filename
from .runlog import FLAG_DTYPE, SATURATED_MEANINGS, RunData, RunWriter, Series, finished_run
from .sim import SimResult, simulate
from .spec import LoadedSpec
from .status import RunStatus
from .units import PRISMATIC_UNITS, joint_unit

Progress = Callable[[str, int, int], None]


@dataclass
class RunResult:
    """One finished run: where it is, how it ended, its metrics.

    A run whose file could not be written has status ``error``, the reason
    in `reason`, no metrics, and no file at `path`.
    """

    path: Path
    controller: str
    kind: str
    status: str
    summary: dict[str, Any]
    constants: dict[str, Any] = field(default_factory=dict)
    reason: str = ""
    constant_units: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    """The experiment's warnings (a reference outside the URDF limits: `Experiment.limit_warnings`)."""
    joint_names: tuple[str, ...] = ()
    """The robot's joints, in the order of every per-joint value (labels of the summary's sub-rows)."""


def default_output_path(out_dir: Path, name: str, label: str | None = None) -> Path:
    """``<out_dir>/<name>[-<label>]-<UTC timestamp>.h5``, inside `out_dir` whatever the strings.

    `name` and `label` pass through `robctl.paths.safe_filename`, so a label
    like ``/../../x`` cannot leave `out_dir`.
    """
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    middle = f"-{safe_filename(label)}" if label else ""
    return out_dir / f"{safe_filename(name)}{middle}-{stamp}.h5"


def finished_output(out_dir: Path, name: str, label: str, sha256: str) -> RunData | None:
    """A finished run of the run spec whose sha256 is ``sha256`` among ``out_dir``'s ``<name>-<label>-*.h5``, or None.

    What a resume reuses (`robctl.runlog.finished_run`: same resolved spec,
    ``ok`` and complete, or ``diverged``) among the files `default_output_path`
    names for ``name`` and ``label``; the oldest name first. Interrupted runs,
    runs of another spec and foreign files are left where they are.
    """
    pattern = f"{glob.escape(safe_filename(name))}-{glob.escape(safe_filename(label))}-*.h5"
    for path in sorted(out_dir.glob(pattern)):
        run = finished_run(path, sha256)
        if run is not None:
            return run
    return None


def spec_sha256(loaded: LoadedSpec) -> str:
    """The sha256 of a spec's resolved YAML: the ``spec_sha256`` its run files carry."""
    return hashlib.sha256(loaded.resolved_yaml.encode()).hexdigest()


def series_layout(exp: Experiment, controller: Controller) -> dict[str, Series]:
    """The time series a run of ``controller`` logs (docs/architecture.md, "The run file").

    A per-joint series has each joint's unit (`robctl.robots.joint_unit`: m, m/s, N at a prismatic joint);
    a rotational robot's are the revolute units throughout.
    """
    n = exp.robot.n
    js = (n,)
    types = tuple(exp.robot.joint_types)

    def per_joint(unit: str, dtype: str = "f8") -> Series:
        units = tuple(joint_unit(unit, t) for t in types)
        return Series(js, unit, dtype, units if any(u != unit for u in units) else ())

    layout = {
        "time": Series((), "s"),
        "q": per_joint("rad"),
        "dq": per_joint("rad/s"),
        "q_des": per_joint("rad"),
        "dq_des": per_joint("rad/s"),
        "ddq_des": per_joint("rad/s^2"),
        "tau": per_joint("N*m"),
        "tau_command": per_joint("N*m"),
        "saturated": Series(js, "1", FLAG_DTYPE, flag_meanings=SATURATED_MEANINGS),
        "disturbance": per_joint("N*m"),
        "q_meas": per_joint("rad"),
        "dq_meas": per_joint("rad/s"),
        "tau_meas": per_joint("N*m"),
        "controller/step_time_s": Series((), "s"),
    }
    bounding = isinstance(controller, BoundingController)
    for name, value in controller.signals.items():
        if bounding and name in controller.BOUND_SIGNALS:  # logged under /perturbation
            continue
        unit = controller.signal_units[name]
        layout[f"controller/{name}"] = (
            per_joint(unit) if value.shape == js and unit in PRISMATIC_UNITS else Series(value.shape, unit)
        )
    if bounding:
        for part in ("true", "lower", "upper"):
            layout[f"perturbation/{part}"] = per_joint("N*m")
    if exp.plant_motors is not None:  # motor-driven: /tau is N K_T I, /saturated the voltage's
        layout.update(
            {
                "current": Series(js, "A"),
                "current_meas": Series(js, "A"),
                "voltage": Series(js, "V"),
                "voltage_command": Series(js, "V"),
                "voltage_disturbance": Series(js, "V"),
            }
        )
    return layout


def run_loaded(
    loaded: LoadedSpec,
    out_dir: Path | None = None,
    out_paths: list[Path] | None = None,
    progress: Progress | None = None,
    plant_theta: np.ndarray | None = None,
) -> list[RunResult]:
    """Run every controller of a loaded spec; one run file each.

    A spec's ``identification:`` step is not run here: `robctl.pipeline.run_spec` runs it first,
    and a spec that has one is refused rather than run with its prior set.
    """
    if loaded.spec.identification is not None:
        raise ValueError("run_loaded does not run a spec's identification step; use robctl.pipeline.run_spec")
    return run_experiment(build_experiment(loaded, plant_theta), out_dir, out_paths, progress)


def run_experiment(
    exp: Experiment, out_dir: Path | None = None, out_paths: list[Path] | None = None, progress: Progress | None = None
) -> list[RunResult]:
    """Run every controller of a built experiment; one run file each (``out_paths`` or in ``out_dir``).

    Stops after a run that was interrupted (SIGINT, SIGTERM) or could not
    be written: the returned list then holds the runs made, the last of
    them the interrupted or failed one; later controllers are not started.
    """
    spec = exp.spec
    controllers = [exp.make_controller(i) for i in range(len(spec.controller_list))]
    results: list[RunResult] = []
    multi = len(controllers) > 1
    with stop_on_signals() as stop:
        for i, controller in enumerate(controllers):
            if results and (stop.is_set() or results[-1].status == RunStatus.ERROR):
                break
            label = controller.params.display_name
            if out_paths is not None:
                path = out_paths[i]
            else:
                path = default_output_path(out_dir or Path("runs"), spec.name, label if multi else None)
            cb = (lambda k, total, _l=label: progress(_l, k, total)) if progress else None
            results.append(run_controller(exp, controller, path, cb, stop))
    return results


def run_controller(
    exp: Experiment,
    controller: Controller,
    path: Path,
    progress: Callable[[int, int], None] | None = None,
    stop: StopRequest | None = None,
) -> RunResult:
    """Simulate one controller on ``exp`` and write its run file.

    ``stop`` is checked once per sample (`robctl.sim.simulate`; without one,
    SIGINT and SIGTERM are caught during the simulation). A write failure
    gives a result with status ``error`` and no file (`RunResult`).
    """
    try:
        writer = RunWriter(
            path,
            exp.n_samples,
            series_layout(exp, controller),
            _root_attrs(exp, controller),
            _groups(exp, controller),
            list(exp.robot.joint_names),
        )
    except RunWriteError as err:
        return _unwritten(controller, path, err)
    buffers = writer.buffers
    _fill_reference(exp, buffers)
    wall0 = _time.perf_counter()
    try:
        result = simulate(exp, controller, buffers, writer.flush, progress, stop)
    except RunWriteError as err:
        return _unwritten(controller, writer.path, err)
    except BaseException as err:  # an error inside a controller: keep what was logged
        rows = int(np.count_nonzero(buffers["controller/step_time_s"]))
        try:
            writer.abort(
                RunStatus.ERROR,
                rows,
                {"error": f"{type(err).__name__}: {err}", "wall_time_s": _time.perf_counter() - wall0},
            )
        except RunWriteError:
            pass  # the partial file is removed; the controller's error is the one to report
        raise
    summary = compute_summary(exp, controller, buffers, result)
    attrs = {"wall_time_s": _time.perf_counter() - wall0, "n_samples": result.n_rows}
    if result.diverged_at_s is not None:
        attrs["diverged_at_s"] = result.diverged_at_s
    if result.reason:
        attrs["reason"] = result.reason
    try:
        final = writer.finish(result.status, result.n_rows, attrs, summary)
    except RunWriteError as err:
        return _unwritten(controller, writer.path, err)
    return RunResult(
        final,
        controller.params.display_name,
        controller.params.kind,
        result.status,
        summary,
        controller.constants(),
        result.reason,
        dict(controller.tags.logging.constant_units),
        exp.limit_warnings + unit_warnings(controller),
        tuple(exp.robot.joint_names),
    )


def unit_warnings(controller: Controller) -> tuple[str, ...]:
    """A plugin controller's signal units that UDUNITS cannot parse, as warnings (`robctl.cf`).

    The run file keeps such a unit as text in ``long_name`` (no ``units``),
    so NetCDF tools see no wrong unit; the built-in controllers' free-text
    units (mixed-unit norms) are deliberate and not warned about.
    """
    if type(controller).__module__.startswith("robctl."):
        return ()
    free = [
        f"{name} ({unit!r})"
        for name, unit in controller.signal_units.items()
        if unit not in ("", "1") and not udunits_parseable(unit)
    ]
    if not free:
        return ()
    return (
        f"controller {controller.params.display_name}: unit(s) UDUNITS cannot parse, written as text in "
        f"long_name (no CF units): {', '.join(free)}; declare units such as 'N*m', 'rad/s^2', 'A/(N*m)'",
    )


def _unwritten(controller: Controller, path: Path, err: RunWriteError) -> RunResult:
    """The result of a run whose file could not be written (status ``error``, no metrics)."""
    name = controller.params.display_name
    return RunResult(
        path,
        name,
        controller.params.kind,
        RunStatus.ERROR,
        {"status": str(RunStatus.ERROR), "controller": name},
        reason=str(err),
    )


def _fill_reference(exp: Experiment, buffers: dict[str, np.ndarray]) -> None:
    buffers["time"][:] = exp.time
    buffers["q_des"][:] = exp.reference.q
    buffers["dq_des"][:] = exp.reference.dq
    buffers["ddq_des"][:] = exp.reference.ddq


def compute_summary(
    exp: Experiment, controller: Controller, buffers: dict[str, np.ndarray], result: SimResult
) -> dict[str, Any]:
    """The ``/summary`` metrics of a (possibly partial) run."""
    rows = result.n_rows
    sim_spec = exp.spec.simulation
    time = buffers["time"][:rows]
    e = buffers["q_des"][:rows] - buffers["q"][:rows]
    summary: dict[str, Any] = {
        "status": str(result.status),
        "controller": controller.params.display_name,
        "plant_in_set": bool(exp.plant_in_set),
    }
    if "prismatic" in exp.robot.joint_types:  # the tables' units per joint (robctl.metrics.metric_unit)
        summary["joint_types"] = list(exp.robot.joint_types)
    summary.update(tracking_metrics(time, e, sim_spec.settle_time, sim_spec.epsilon))
    summary.update(
        effort_metrics(time, buffers["tau"][:rows], buffers["tau_command"][:rows], buffers["saturated"][:rows] > 0)
    )
    if exp.plant_motors is not None:
        summary.update(
            electrical_metrics(
                time, buffers["voltage"][:rows], buffers["voltage_command"][:rows], buffers["current"][:rows]
            )
        )
    summary.update(timing_metrics(buffers["controller/step_time_s"][:rows], rows * exp.dt, result.wall_time_s))
    theory = controller.tags.theory
    if isinstance(controller, BoundingController) and rows:
        summary.update(
            bound_metrics(
                buffers["perturbation/true"][:rows],
                buffers["perturbation/lower"][:rows],
                buffers["perturbation/upper"][:rows],
            )
        )
        summary["bound_method"] = theory.bound_method
        summary["bound_guaranteed"] = summary["bound_method"] != "sampling"
    ultimate = theory.ultimate_signal
    if ultimate and rows:
        summary.update(
            ultimate_metrics(
                ultimate,
                time,
                buffers[f"controller/{ultimate}"][:rows],
                sim_spec.settle_time,
                theory.ultimate_bound,
                controller.signal_units.get(ultimate, ""),
            )
        )
    box = controller.state_box()
    if box is not None and rows:  # the offline constants hold only inside their state box
        ddq = buffers["ddq_des"][:rows] if theory.state_box_covers_ddq else None
        summary["state_box_inside"] = float(np.mean(box.contains(buffers["q"][:rows], buffers["dq"][:rows], ddq)))
    if result.diverged_at_s is not None:
        summary["diverged_at_s"] = result.diverged_at_s
    for key, value in controller.constants().items():
        summary[f"const.{key}"] = value
    return summary


def _root_attrs(exp: Experiment, controller: Controller) -> dict[str, Any]:
    loaded = exp.loaded
    return {
        "robctl_version": __version__,
        "spec_yaml": loaded.resolved_yaml,
        "spec_sha256": spec_sha256(loaded),
        "spec_name": exp.spec.name,
        "spec_file": str(loaded.path) if loaded.path else "",
        "seed": exp.spec.seed,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "robot": exp.robot.name,
        "controller": controller.params.display_name,
        "controller_kind": controller.params.kind,
        "command_kind": controller.tags.capability.command_kind,
        "dt": exp.dt,
        "substeps": exp.substeps,
        "n_joints": exp.robot.n,
        "joint_names": exp.robot.joint_names,
        **({"joint_types": list(exp.robot.joint_types)} if "prismatic" in exp.robot.joint_types else {}),
        "plant_sha256": _plant_sha256(exp),
        "reference_sha256": hashlib.sha256(np.ascontiguousarray(exp.reference.q).tobytes()).hexdigest(),
    }


def _plant_sha256(exp: Experiment) -> str:
    """Hash of the true plant: theta, then (motor-driven robots) the motor parameters phi,
    then (a plant with unmodelled dynamics, robctl.plant) the ``unmodelled:`` section as JSON."""
    digest = hashlib.sha256(np.ascontiguousarray(exp.plant.theta).tobytes())
    if exp.plant_motors is not None:
        digest.update(np.ascontiguousarray(exp.plant_motors.vector()).tobytes())
    if exp.unmodelled is not None:
        digest.update(exp.spec.unmodelled.model_dump_json().encode())
    return digest.hexdigest()


def _groups(exp: Experiment, controller: Controller) -> dict[str, dict[str, Any]]:
    uset = exp.uncertainty
    groups = {
        "plant": {
            "theta": exp.plant.theta,
            "gravity": exp.robot.model.gravity.linear.copy(),
            "in_set": bool(exp.plant_in_set),
            "param_names": exp.robot.param_names,
        },
        "nominal": {"theta": exp.nominal.theta},
        "uncertainty": {
            "theta_center": uset.parameters.center,
            "generators": uset.parameters.generators,
            "generator_names": list(uset.parameters.names) or ["none"],
            "disturbance_center": uset.disturbance.center,
            "disturbance_radius": uset.disturbance.radius,
            **({"provenance": uset.provenance} if uset.provenance else {}),
        },
        "controller": {
            "params_json": controller.params.model_dump_json(),
            "constant_units_json": json.dumps(dict(controller.tags.logging.constant_units), ensure_ascii=False),
            **{f"const.{k}": v for k, v in controller.constants().items()},
        },
    }
    if exp.unmodelled is not None:  # what the controllers do not know (robctl.plant)
        groups["plant"]["unmodelled_json"] = exp.spec.unmodelled.model_dump_json()
    if exp.plant_motors is not None:  # motor parameters phi = [R, L, K_B, K_T] (robctl.motors)
        groups["plant"].update(
            {
                "motors": exp.plant_motors.vector(),
                "gear_ratio": exp.plant_motors.gear,
                "motor_param_names": motor_param_names(exp.robot.joint_names),
                "voltage_limit": exp.plant_motors.voltage_limit,
                "current_limit": exp.current_limit,
            }
        )
        groups["nominal"]["motors"] = exp.nominal_motors.vector()
        if uset.motors is not None:
            groups["uncertainty"].update({"motors_center": uset.motors.center, "motors_radius": uset.motors.radius})
    return groups
