"""Simulation speed: simulated seconds per CPU second, robctl vs. a bare Pinocchio loop.

Rows (1 kHz control, RK4 with one substep per sample, ``--seconds`` of
simulated time each):

- planar2, puma560, ur5 with computed torque;
- ur5 with IA-PB and exact bounds (the headline case of docs/architecture.md: the
  ``ia_pb`` controller and uncertainty set of
  experiments/giusti_ia_pb_vs_benchmarks.yaml at 1 kHz instead of 4 ms,
  with its friction, quantised encoder, moving-average velocity and
  disturbance; the simulator also logs the true perturbation).

Columns: ``loop`` is the closed loop alone (`robctl.sim.simulate` into
in-memory buffers: sensors, reference, controller, actuators, logging rows,
bound logging, RK4, divergence check); ``run`` the whole `run_loaded`
(build, controller construction, loop, HDF5 file with its gzip-compressed
series, summary); ``floor`` a bare Python loop making, per sample, exactly
the Pinocchio calls the run made (counted during one short run: 4 ABA per
RK4 step plus the controller's and the bound logging's calls). The ratios
floor/loop and floor/run are the overhead factors; the target is
loop within 3× of the floor. ``step`` is the median controller step (µs,
as logged in ``/controller/step_time_s``).

Every figure is the best of ``--repeats`` repetitions, timed with
``time.process_time`` (the CPU time of this process, so that other
processes sharing the cores disturb it less); loop, run and floor are
measured in turn within each repetition, so that a change of load
affects them alike. The load average is printed.

    python benchmarks/sim_speed.py [--seconds 5] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from robctl.experiment import build_experiment
from robctl.runner import run_loaded, series_layout
from robctl.sim import simulate
from robctl.spec import LoadedSpec, load_spec

ROOT = Path(__file__).resolve().parents[1]
IA_PB_SPEC = ROOT / "experiments" / "giusti_ia_pb_vs_benchmarks.yaml"
#: Pinocchio functions a run may call, with the arguments a floor loop passes them.
FLOOR_CALLS = {
    "aba": lambda m, d, q, v: (m, d, q, v, v),
    "rnea": lambda m, d, q, v: (m, d, q, v, v),
    "computeJointTorqueRegressor": lambda m, d, q, v: (m, d, q, v, v),
    "computeGeneralizedGravity": lambda m, d, q, v: (m, d, q),
    "nonLinearEffects": lambda m, d, q, v: (m, d, q, v),
    "crba": lambda m, d, q, v: (m, d, q),
    "computeCoriolisMatrix": lambda m, d, q, v: (m, d, q, v),
}


def computed_torque_spec(robot: str, seconds: float, tmp: Path) -> LoadedSpec:
    """Computed torque on ``robot`` at 1 kHz, ±10 % parameters, plant at the upper corner."""
    spec = {
        "name": f"bench-{robot}",
        "robot": robot,
        "uncertainty": {"scale": 0.1},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": seconds},
        "sensors": {"dt": 0.001},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }
    path = tmp / f"{robot}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_spec(path)


def ia_pb_spec(seconds: float) -> LoadedSpec:
    """The IA-PB controller of seed 001's §IV-C experiment (exact bounds) on ur5, at 1 kHz."""
    data = yaml.safe_load(IA_PB_SPEC.read_text())
    [ia_pb] = [c for c in data["controllers"] if c["kind"] == "ia_pb"]
    return load_spec(
        IA_PB_SPEC,
        [
            "sensors.dt=0.001",
            f"simulation.duration={seconds}",
            f"controllers=[{yaml.safe_dump(ia_pb, default_flow_style=True).strip()}]",
        ],
    )


def cpu_time(run) -> float:
    """Process time (s) of one call of ``run()``."""
    t0 = time.process_time()
    run()
    return time.process_time() - t0


def loop_runner(loaded: LoadedSpec):
    """(closed loop alone as a function, samples, list receiving each run's step times) of a one-controller spec.

    The function runs `robctl.sim.simulate` into fresh in-memory buffers.
    """
    exp = build_experiment(loaded)
    controller = exp.make_controller(0)
    layout = series_layout(exp, controller)
    step_times: list[np.ndarray] = []

    def run() -> None:
        buffers = {name: np.zeros((exp.n_samples, *s.shape)) for name, s in layout.items()}
        result = simulate(exp, controller, buffers)
        assert result.status == "ok", result
        step_times.append(buffers["controller/step_time_s"])

    return run, exp.n_samples, step_times


@contextmanager
def counting_pinocchio_calls() -> Iterator[Counter]:
    """Count calls of the `FLOOR_CALLS` functions of the ``pinocchio`` module while active."""
    counts: Counter = Counter()
    originals = {name: getattr(pin, name) for name in FLOOR_CALLS}

    def counted(name: str, fn):
        def wrapper(*args, **kwargs):
            counts[name] += 1
            return fn(*args, **kwargs)

        return wrapper

    for name, fn in originals.items():
        setattr(pin, name, counted(name, fn))
    try:
        yield counts
    finally:
        for name, fn in originals.items():
            setattr(pin, name, fn)


def calls_per_sample(loaded: LoadedSpec) -> dict[str, int]:
    """Pinocchio calls per sample of the closed loop of a one-controller spec (counted over 50 samples)."""
    exp = build_experiment(
        loaded.model_copy(
            update={
                "spec": loaded.spec.model_copy(
                    update={"simulation": loaded.spec.simulation.model_copy(update={"duration": 0.05})}
                )
            }
        )
    )
    controller = exp.make_controller(0)
    buffers = {name: np.zeros((exp.n_samples, *s.shape)) for name, s in series_layout(exp, controller).items()}
    with counting_pinocchio_calls() as counts:
        simulate(exp, controller, buffers)
    per_sample = {name: count / exp.n_samples for name, count in counts.items()}
    assert all(c == int(c) for c in per_sample.values()), per_sample
    return {name: int(c) for name, c in per_sample.items() if c}


def floor_runner(robot_model: pin.Model, calls: dict[str, int], samples: int):
    """A bare loop making ``calls`` (per sample) Pinocchio calls ``samples`` times, as a function."""
    data = robot_model.createData()
    q, v = pin.neutral(robot_model), np.zeros(robot_model.nv)
    plan = [
        (getattr(pin, name), FLOOR_CALLS[name](robot_model, data, q, v))
        for name, count in calls.items()
        for _ in range(count)
    ]

    def run() -> None:
        for _ in range(samples):
            for fn, args in plan:
                fn(*args)

    return run


def measure(loaded: LoadedSpec, repeats: int, tmp: Path) -> tuple[float, float, float, float, int, dict[str, int]]:
    """Best CPU s of (loop, whole run, floor), median controller step s, samples, floor calls per sample.

    The three are measured in turn (loop, run, floor, loop, ...) so that a
    change of machine load affects them alike.
    """
    calls = calls_per_sample(loaded)
    loop, samples, step_times = loop_runner(loaded)
    floor = floor_runner(build_experiment(loaded).robot.model, calls, samples)
    best = [float("inf")] * 3
    for _ in range(repeats):
        for i, run in enumerate((loop, lambda: run_loaded(loaded, out_dir=tmp), floor)):
            best[i] = min(best[i], cpu_time(run))
    return (*best, float(np.median(np.concatenate(step_times))), samples, calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time per row, s")
    parser.add_argument("--repeats", type=int, default=5, help="repetitions per figure (best is kept)")
    args = parser.parse_args()
    load0 = os.getloadavg()
    print(
        f"1 kHz control, RK4 with 1 substep, {args.seconds:g} s simulated per row, best of {args.repeats}, "
        f"CPU time; load average at start {load0[0]:.2f} (1 min), {os.cpu_count()} cores\n"
    )
    print(
        f"{'case':22s} {'loop ×RT':>9s} {'run ×RT':>9s} {'floor ×RT':>10s} {'floor/loop':>11s} "
        f"{'floor/run':>10s} {'step µs':>8s}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        cases = [
            (f"{r} computed_torque", computed_torque_spec(r, args.seconds, Path(tmp)))
            for r in ("planar2", "puma560", "ur5")
        ]
        cases.append(("ur5 ia_pb (exact)", ia_pb_spec(args.seconds)))
        mixes = {}
        for label, loaded in cases:
            loop_s, run_s, floor_s, step_s, samples, mixes[label] = measure(loaded, args.repeats, Path(tmp))
            simulated = samples * loaded.spec.sensors.dt
            print(
                f"{label:22s} {simulated / loop_s:9.1f} {simulated / run_s:9.1f} {simulated / floor_s:10.1f} "
                f"{loop_s / floor_s:10.2f}× {run_s / floor_s:9.2f}× {step_s * 1e6:8.1f}"
            )
    print("\n×RT = simulated seconds per CPU second; target: floor/loop ≤ 3 (computed torque)")
    print("Pinocchio calls per sample (the floor):")
    for label, calls in mixes.items():
        print(f"  {label:22s} " + ", ".join(f"{count} {name}" for name, count in calls.items()))
    print(f"load average at end {os.getloadavg()[0]:.2f} (1 min)")


if __name__ == "__main__":
    main()
