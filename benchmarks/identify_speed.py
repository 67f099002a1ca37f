"""Speed of `robctl identify` at the size of seed 001 §IV: L = 22254 samples × 6 joints.

Data: robctl simulations of ``ur5`` (computed torque tracking a random
Fourier excitation, 4 ms sampling, 1e-5 rad encoder, 0.05 N·m torque noise,
a 0.3 N·m sinusoidal disturbance, friction and armature in the plant) with
five payloads 0…3 kg, processed as `robctl identify` does (zero-phase
Butterworth at 10 Hz) and cut to the first 22254 samples. Structure: a box
over all 78 parameters of the robot (the default of `robctl identify`).

Printed: data preparation time, the LP (norm 1) and QP (norm 2) by
constraint generation, and the full LP (all 2·L·n rows at once) — capped by
``--full-cap`` seconds, with the full-LP times of smaller problems for the
trend. Run: ``.venv/bin/python benchmarks/identify_speed.py``.
"""

from __future__ import annotations

import argparse
import importlib
import tempfile
import time
from pathlib import Path

import numpy as np

from robctl.robots import load_robot
from robctl.runner import run_loaded
from robctl.spec import spec_from_data

ident = importlib.import_module("robctl.identify")  # the package (robctl.identify is the API function)

L_PAPER = 22254
PAYLOADS_KG = (0.0, 0.75, 1.5, 2.25, 3.0)


def collect(out_dir: Path) -> list[Path]:
    """One 20 s lap per payload; the run files."""
    paths = []
    for i, payload in enumerate(PAYLOADS_KG):
        data = {
            "name": f"identify-bench-{i}", "seed": 10 + i, "robot": "ur5",
            "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 3.0]},
                            "friction": {"armature": [0.27, 0.33],
                                         "viscous": [[1.8, 2.2]] * 3 + [[0.9, 1.1]] * 3}},
            "plant": {"payload": payload},
            "disturbance": {"kind": "sinusoid", "amplitude": 0.3, "omega": 2.0},
            "trajectory": {"kind": "fourier", "base_frequency": 0.05, "harmonics": 4, "seed": 7,
                           "amplitude": [0.9, 0.5, 0.7, 0.8, 0.8, 1.0],
                           "offset": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]},
            "sensors": {"dt": 0.004, "quantization": 1e-5, "torque_noise": 0.05},
            "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
        }
        loaded = spec_from_data(data, None, "<bench>", None)
        (result,) = run_loaded(loaded, out_dir=out_dir)
        paths.append(result.path)
    return paths


def timed(label: str, func, *args, **kwargs):
    t0 = time.perf_counter()
    out = func(*args, **kwargs)
    elapsed = time.perf_counter() - t0
    print(f"{label:<44s} {elapsed:8.2f} s")
    return out, elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full-cap", type=float, default=120.0, help="time limit of the full LP, s")
    parser.add_argument("--skip-full", action="store_true", help="skip the full-LP comparison")
    args = parser.parse_args()
    robot = load_robot("ur5")
    structure = ident.box_structure(robot)
    with tempfile.TemporaryDirectory() as tmp:
        paths, t_sim = timed("simulate 5 payloads × 20 s (data, not timed)", collect, Path(tmp))
        filt = ident.DerivativeFilter(cutoff_hz=10.0)
        samples, t_filter = timed("load + zero-phase filter", ident.prepare_samples, paths, robot, filt)
    samples = samples.head(L_PAPER)
    Y, t_reg = timed(f"regressor at {samples.m} samples", ident.regressor_stack, robot, samples)
    prob, t_build = timed("problem (Y G, τ − Y θ0)", ident.build_problem, Y, samples.tau, structure)
    M, n, k = prob.shape
    print(f"problem: {M} samples × {n} joints, {k} generators, {2 * M * n} two-sided rows, "
          f"{2 * k + 2 * n} variables")
    lp, t_lp = timed("LP (norm 1), constraint generation", ident.solve_conformance, prob, 1)
    print(f"    {lp.status}, {lp.rounds} rounds, {lp.rows} rows used, objective {lp.objective:.6e} N·m, "
          f"{int(lp.excited.sum())} excited generators, {lp.identifiable} identifiable directions")
    qp, t_qp = timed("QP (norm 2), constraint generation", ident.solve_conformance, prob, 2)
    print(f"    {qp.status}, {qp.rounds} rounds, {qp.rows} rows used, objective {qp.objective:.6e} (N·m)²")
    prep = t_filter + t_reg + t_build
    print(f"identify total (prepare + LP): {prep + t_lp:.2f} s   (target < 30 s)")
    if args.skip_full:
        return
    for size in (1000, 2000, 4000):
        sub = prob.head(size)
        full, t_full = timed(f"full LP at {size} samples (for the trend)", ident.solve_conformance, sub, 1, "full")
        cg = ident.solve_conformance(sub, 1)
        print(f"    full {full.objective:.9e}, generation {cg.objective:.9e}, "
              f"relative difference {abs(full.objective - cg.objective) / full.objective:.1e}")
    full, t_full = timed(f"full LP at {M} samples (cap {args.full_cap:g} s)", ident.solve_conformance, prob, 1,
                         "full", time_limit_s=args.full_cap)
    if full.status == "Optimal":
        print(f"    Optimal, objective {full.objective:.9e}; relative difference to generation "
              f"{abs(full.objective - lp.objective) / full.objective:.1e}; speed-up {t_full / t_lp:.0f}×")
    else:
        print(f"    stopped: {full.status} after {t_full:.0f} s (the full LP takes longer than the cap; "
              f"constraint generation solved it in {t_lp:.2f} s)")


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
