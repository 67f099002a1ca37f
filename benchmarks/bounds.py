"""Speed and tightness of the perturbation bounds inside an IA-PB control step (ur5, panda).

The ``ia_pb`` controller of experiments/giusti_ia_pb_vs_benchmarks.yaml
(ur5, ±10 % body parameters, payload, armature and friction boxes: k
generators) is stepped along the spec's reference with a noisy measurement,
once per bound method. The panda case is the same spec on the 7-joint
``example-robot-data:panda`` (fingers locked; `PANDA`: the payload in the
hand, a 7-joint viscous box, a Fourier reference about the "ready" pose
inside the URDF limits); it is skipped with a message where Pinocchio's
robot collection (``robctl[robots]``) is not installed. Printed per method: median and p99 µs of a whole
control step (bound + law, as the simulator times it) and the floor, a bare
loop of the same Pinocchio calls (exact: 2 joint-torque regressors, gravity carried in both; the
nominal law is Y θ0 from the same regressor); then the median width ratio interval_rnea / exact (and
sampling / exact, < 1: not a guarantee) over steps and joints; finally
where the time of an exact step goes: the median µs of each part of the step,
timed alone at the same points (the two Pinocchio regressor calls, the
compiled assembly of Y around them, the compiled hull with the interval, ρ
and Y θ0, and the rest: the law's arithmetic and signal writes, the step's
Python overhead).
Targets: ur5 exact median < 25 µs and p99 < 60 µs (as logged by a
run in ``/controller/step_time_s``; this loop has no simulator around it);
panda: exact median < 30 µs. The machine's load average is printed.

    python benchmarks/bounds.py [--steps 5000] [--robot ur5|panda|all]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from robctl.controllers import Measurement, ReferenceSample
from robctl.experiment import build_experiment
from robctl.spec import load_spec

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "giusti_ia_pb_vs_benchmarks.yaml"
METHODS = ("exact", "interval_rnea", "sampling")
PANDA = [
    "robot=example-robot-data:panda",
    "uncertainty.payload.link=panda_hand",
    "uncertainty.friction.viscous=[[1.8,2.2],[1.8,2.2],[1.8,2.2],[1.8,2.2],[0.9,1.1],[0.9,1.1],[0.9,1.1]]",
    "trajectory.offset=[0.0,-0.785,0.0,-2.356,0.0,1.571,0.785]",
    "trajectory.amplitude=[0.9,0.5,0.7,0.6,0.8,1.0,0.8]",
    "controllers[2].Lambda=[25,40,25,25,25,25,25]",
    "controllers[2].Q=[25,40,25,25,25,25,25]",
]
"""Overrides that move the spec onto the panda (the ASM's gains get a 7th joint so that the spec validates)."""
CASES = {"ur5": ([], "exact median < 25 µs, p99 < 60 µs (in a run)"), "panda": (PANDA, "exact median < 30 µs")}
"""Robot → (overrides of SPEC, target)."""


def case_available(robot: str) -> str | None:
    """None if the case can run, else why not (the panda needs example-robot-data)."""
    if robot == "panda":
        from robctl.robot_collection import collection_dir

        if collection_dir() is None:
            return "example-robot-data is not installed (pip install 'robctl[robots]')"
    return None


def step_times(method: str, steps: int, overrides: list[str]) -> tuple[np.ndarray, np.ndarray, int]:
    """Step times (steps,) s and bound widths (steps, n) N·m of ia_pb with ``method``; k generators."""
    loaded = load_spec(SPEC, [*overrides, f"controllers[0].bounds={method}"])
    exp = build_experiment(loaded)
    controller = exp.make_controller(0)
    controller.reset()
    rng = np.random.default_rng(0)
    ref, n = exp.reference, exp.robot.n
    index = np.linspace(0, exp.n_samples - 1, steps).astype(int)
    meas = Measurement(np.zeros(n), np.zeros(n), np.zeros(n))
    times, widths = np.zeros(steps), np.zeros((steps, n))
    for i, k in enumerate(index):
        meas.q[:] = ref.q[k] + rng.normal(0.0, 0.01, n)
        meas.dq[:] = ref.dq[k] + rng.normal(0.0, 0.05, n)
        sample = ReferenceSample(ref.q[k], ref.dq[k], ref.ddq[k], ref.dddq[k])
        t0 = time.perf_counter()
        out = controller.step(float(exp.time[k]), meas, sample)
        times[i] = time.perf_counter() - t0
        widths[i] = out.signals["perturbation_upper"] - out.signals["perturbation_lower"]
    return times, widths, exp.uncertainty.parameters.k


def step_breakdown(steps: int, overrides: list[str]) -> dict[str, float]:
    """Median µs of each part of the exact ia_pb step (module docstring), timed alone at the same points."""
    exp = build_experiment(load_spec(SPEC, overrides))
    controller = exp.make_controller(0)
    controller.reset()
    bound, reg = controller.bound, controller.bound.regressor
    (m_plus, d_plus), (m_minus, d_minus) = reg.gravity_models
    rng = np.random.default_rng(0)
    ref, n = exp.reference, exp.robot.n
    meas = Measurement(np.zeros(n), np.zeros(n), np.zeros(n))
    parts: dict[str, list[float]] = {"step": [], "bound": [], "regressor": [], "pinocchio": [], "hull": []}
    clock = time.perf_counter
    for k in np.linspace(0, exp.n_samples - 1, steps).astype(int):
        meas.q[:] = ref.q[k] + rng.normal(0.0, 0.01, n)
        meas.dq[:] = ref.dq[k] + rng.normal(0.0, 0.05, n)
        sample = ReferenceSample(ref.q[k], ref.dq[k], ref.ddq[k], ref.dddq[k])
        t0 = clock()
        controller.step(float(exp.time[k]), meas, sample)
        t1 = clock()
        q, v, v_a, a_a = controller.perturbation_point()
        bound.passivity(q, v, v_a, a_a)
        t2 = clock()
        Y = reg(q, v, v_a, a_a)
        t3 = clock()
        pin.computeJointTorqueRegressor(m_plus, d_plus, q, v, a_a)
        pin.computeJointTorqueRegressor(m_minus, d_minus, q, v, a_a)
        t4 = clock()
        bound.from_regressor(Y)
        t5 = clock()
        for name, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            parts[name].append(dt * 1e6)
    med = {name: float(np.median(times)) for name, times in parts.items()}
    return {
        "2 Pinocchio regressor calls": med["pinocchio"],
        "Y assembly (compiled, around them)": med["regressor"] - med["pinocchio"],
        "hull, interval, ρ, Y θ0 (compiled)": med["hull"],
        "bound's Python overhead": med["bound"] - med["regressor"] - med["hull"],
        "law, signals, step overhead": med["step"] - med["bound"],
        "whole step": med["step"],
    }


def floor_times(steps: int, overrides: list[str]) -> np.ndarray:
    """Per-step times of a bare loop with the exact ia_pb step's Pinocchio calls."""
    exp = build_experiment(load_spec(SPEC, overrides))
    model = exp.robot.model.copy()
    data = model.createData()
    n = model.nv
    q, v, a = np.full(n, 0.3), np.full(n, 0.2), np.full(n, 0.1)
    times = np.zeros(steps)
    for i in range(steps):
        t0 = time.perf_counter()
        for _ in range(2):
            pin.computeJointTorqueRegressor(model, data, q, v, a)
        times[i] = time.perf_counter() - t0
    return times


def report(robot: str, steps: int) -> None:
    """Print the tables of one robot (module docstring)."""
    overrides, target = CASES[robot]
    floor = floor_times(steps, overrides) * 1e6
    widths = {}
    print(f"ia_pb control step on {robot} ({steps} steps; µs)")
    print(f"{'method':<15}{'median':>9}{'p99':>9}{'× floor':>9}")
    for method in METHODS:
        times, widths[method], k = step_times(method, steps, overrides)
        us = times * 1e6
        print(f"{method:<15}{np.median(us):9.1f}{np.percentile(us, 99):9.1f}{np.median(us) / np.median(floor):9.2f}")
    print(f"{'floor':<15}{np.median(floor):9.1f}{np.percentile(floor, 99):9.1f}    (bare Pinocchio calls of exact)")
    print(f"generators k = {k}; target: {target}")
    exact = widths["exact"]
    for method in ("interval_rnea", "sampling"):
        ratio = widths[method] / exact
        print(
            f"width ratio {method}/exact: median {np.median(ratio):.3f}, "
            f"per joint {np.array2string(np.median(ratio, axis=0), precision=3)}, "
            f"min {ratio.min():.3f}, max {ratio.max():.3f}"
        )
    breakdown = step_breakdown(steps, overrides)
    whole = breakdown["whole step"]
    print("where an exact step's time goes (median µs of each part, timed alone):")
    for name, us in breakdown.items():
        print(f"  {name:<36}{us:7.2f}{100 * us / whole:6.0f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="control steps per method")
    parser.add_argument("--robot", choices=[*CASES, "all"], default="all", help="which case (default: all)")
    args = parser.parse_args()
    for robot in CASES if args.robot == "all" else [args.robot]:
        why_not = case_available(robot)
        if why_not is not None:
            print(f"{robot}: skipped: {why_not}")
            continue
        report(robot, args.steps)
        print()
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
