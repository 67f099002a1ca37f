"""Offline constants of the benchmark controllers: seed 002's β table and the cost on ur5.

Usage::

    .venv/bin/python benchmarks/offline_bounds.py [--samples 100000]

1. planar2 with a 0-5 kg payload at the tool (seed 002 §6): β0…β3 of the
   r-α tracker as robctl computes them (relative q2, g = 9.81), the same in
   seed 002's coordinates (q2 measured absolutely: q_robctl = T q_seed), and
   the paper's printed values; plus the tight ‖C(q, q̇)‖/‖q̇‖ next to the
   Zenieh–Corless β2 formula.
2. ur5 with ±10 % on every body parameter and a 0-3 kg payload: wall time of
   the r-α bounds and of the classical-robust constants (scalar and model
   M0) with ``--samples`` samples, and the constants themselves.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from robctl.offline_bounds import StateBoxSpec, build_state_box, classical_robust_constants, r_alpha_bounds
from robctl.robots import load_robot
from robctl.uncertainty import UncertaintySpec, build_uncertainty

PAPER_BETAS = (0.83, 18.21, 10.61, 164.35)  # seed 002 §6
SEED002_JOINT_MAP = np.array([[1.0, 0.0], [-1.0, 1.0]])


def planar2_table(samples: int) -> None:
    robot = load_robot("planar2")
    uset = build_uncertainty(UncertaintySpec.model_validate({"payload": {"link": "tool", "mass": [0, 5]}}), robot)
    box = build_state_box(StateBoxSpec(q="full", dq=[[-1.0, 1.0]] * 2, ddq_norm=1.0), 2, None)
    own = r_alpha_bounds(robot, uset, box, samples, seed=0)
    seed = r_alpha_bounds(robot, uset, box, samples, seed=0, joint_map=SEED002_JOINT_MAP)
    print(f"planar2, payload 0-5 kg, {samples} samples, q over [-pi, pi]^2")
    print(f"{'':6} {'robctl (q2 relative)':>22} {'robctl (seed 002 coords)':>26} {'seed 002':>10}")
    for name, a, b, paper in zip(
        ("beta0", "beta1", "beta2", "beta3"),
        (own.beta0, own.beta1, own.beta2, own.beta3),
        (seed.beta0, seed.beta1, seed.beta2, seed.beta3),
        PAPER_BETAS,
    ):
        print(f"{name:6} {a:22.4f} {b:26.4f} {paper:10.2f}")
    print(f"beta3 at seed 002's g = 9.8: {seed.beta3 * 9.8 / 9.81:.2f}")
    m2l1lc2 = 10.0 * 1.0 * 0.75  # loaded link 2: sup ‖C(q, v)‖/‖v‖ in seed coordinates = m2 l1 lc2
    print(f"tight sup ‖C‖/‖q̇‖ in seed coordinates: {m2l1lc2:.2f} (β2 formula of seed 002 §4 gives √2 × that)\n")


def ur5_timing(samples: int) -> None:
    robot = load_robot("ur5")
    uset = build_uncertainty(
        UncertaintySpec.model_validate({"scale": 0.1, "payload": {"link": "tool", "mass": [0, 3]}}), robot
    )
    box = build_state_box(StateBoxSpec(q="full", dq=[[-1.5, 1.5]] * 6, ddq_norm=2.0), 6, None)
    print(f"ur5, ±10 % body parameters + 0-3 kg payload ({uset.parameters.k} generators), {samples} samples")
    t0 = time.perf_counter()
    beta = r_alpha_bounds(robot, uset, box, samples, seed=0)
    print(f"  r_alpha bounds      {time.perf_counter() - t0:6.2f} s   {beta}")
    for scalar in (True, False):
        t0 = time.perf_counter()
        c = classical_robust_constants(robot, uset, box, uset.parameters.center, samples, 0, scalar)
        label = "scalar M0" if scalar else "model M0 "
        print(
            f"  classical {label}   {time.perf_counter() - t0:6.2f} s   alpha_cr = {c.alpha:.6g}, "
            f"B_m = {c.B_m:.4g}, B_M = {c.B_M:.4g}, eta = {c.eta:.4g}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    args = parser.parse_args()
    planar2_table(args.samples)
    ur5_timing(args.samples)


if __name__ == "__main__":
    main()
