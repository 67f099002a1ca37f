"""Cost of active identification's model per round: fit the Gaussian process, assess the space, choose tests.

What one round of `robctl.identification.active.choose_tests` costs on this machine,
without running any test: the Gaussian process fitted by maximum likelihood
(scikit-learn, Matérn 5/2 with a length scale per dimension, 4 seeded
restarts) to k tests of a d-dimensional space, the space assessed (the
largest P(violation) by 1024 Sobol candidates and L-BFGS-B from the best 4,
the mean over 1024 Sobol points), and ``batch`` tests chosen (the constant
liar refits with the hyperparameters kept). The objectives are synthetic
(a smooth function of the point, the set's boundary crossed in one corner),
so the numbers are the model's cost, not a loop's result. A robctl test run
and a fit of the set come on top (see experiments/README.md, the active
identification block, for a whole loop on ur5).

Run: ``.venv/bin/python benchmarks/active_selection.py [--tests 10 50 200 1000] [--dims 1 2 6] [--batch 1 4]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from robctl.identification.active import choose_tests
from robctl.identification.space import build_space
from robctl.identification.spec import SelectOptions


def options(d: int, batch: int) -> SelectOptions:
    """A sinusoid space of d per-joint amplitudes (a d-joint robot), batch ``batch``."""
    return SelectOptions.model_validate(
        {
            "budget": 5000,
            "initial": 4,
            "batch": batch,
            "space": {
                "trajectory": {"kind": "sinusoid", "omega": 1.0, "duration": 2.0},
                "bounds": {"amplitude": [[0.05, 1.0]] * d},
            },
        }
    )


def objective(u: np.ndarray) -> np.ndarray:
    """Synthetic signed objectives on the unit cube: inside (< 0) except near the all-ones corner."""
    return -0.1 + 0.15 * np.exp(-4.0 * np.sum((1.0 - u) ** 2, axis=1)) + 0.005 * np.sin(7.0 * u.sum(axis=1))


def round_cost(k: int, d: int, batch: int, repeats: int) -> tuple[float, float]:
    """Median and best wall time of one round (s) with k tests in d dimensions."""
    opts = options(d, batch)
    space = build_space(opts.space, d)
    X = space.sobol(k, seed=1)
    y = objective(space.to_unit(X))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        choose_tests(space, opts, X, y, batch)
        times.append(time.perf_counter() - start)
    return float(np.median(times)), float(np.min(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--tests", type=int, nargs="+", default=[10, 50, 200, 1000])
    parser.add_argument("--dims", type=int, nargs="+", default=[1, 2, 6])
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"one round of choose_tests (GP fit + assessment + choice), load {os.getloadavg()[0]:.2f}")
    print(f"{'tests':>6} {'dims':>5} {'batch':>6} {'median s':>9} {'best s':>8}")
    for d in args.dims:
        for k in args.tests:
            for batch in args.batch:
                median, best = round_cost(k, d, batch, args.repeats)
                print(f"{k:>6} {d:>5} {batch:>6} {median:>9.3f} {best:>8.3f}", flush=True)


if __name__ == "__main__":
    main()
