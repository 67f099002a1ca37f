"""The interval hull of ``Y (θ − θ0) − d`` over a parameter zonotope and a disturbance box, compiled.

Over ``θ = θ_c + G δ``, ``δ ∈ [−1, 1]^k``, and ``d ∈ d_c ± d_r`` the hull is
centre ``c = Y (θ_c − θ0) − d_c`` and radius ``r = |Y G| 1 + d_r``, so
``[lower, upper] = c ∓ r`` and ``ρ = max(|lower|, |upper|) = |c| + r``
(seed 001_061f90cfaac33ab3.txt eq. (8), (24), (25); docs/architecture.md).
The same pass gives the nominal torque ``Y θ0``.

θ0, θ_c − θ0 and the k generators are the columns of one matrix
``H = [θ0 | θ_c − θ0 | G]`` (p, k + 2), so each row of ``Y H`` is one
accumulation over the parameters, skipping the zero entries of Y (about
half of them: a joint's torque does not depend on the bodies before it).
The accumulation runs along the contiguous rows of H, which the compiler
vectorises, so a dense G costs little more than a box (benchmarks/bounds.py).
One compiled call replaces a dozen numpy calls on six-element arrays
(robctl.kernels.compiled). Skipping a zero of Y changes no sum (x + 0·h = x
for finite h); the order of the terms is the parameters' order.
"""

from __future__ import annotations

import math

import numpy as np

HULL_SIGNATURE = "float64(float64[:, :], float64[:, ::1], float64[:, :], float64[::1], float64[:, :])"

NOMINAL, CENTER, RADIUS, LOWER, UPPER, RHO = range(6)  # rows of the hull's output


def hull_columns(theta0: np.ndarray, dtheta: np.ndarray, G: np.ndarray) -> np.ndarray:
    """``H = [θ0 | θ_c − θ0 | G]`` (p, k + 2), C-contiguous, from float arrays: the hull's parameter matrix."""
    return np.ascontiguousarray(np.column_stack([theta0, dtheta, G]))


def zonotope_hull(Y: np.ndarray, H: np.ndarray, disturbance: np.ndarray, products: np.ndarray,
                  out: np.ndarray) -> float:
    """Fill ``out`` (6, n) with Y θ0, c, r, c − r, c + r, ρ (N·m) (module docstring); return ‖ρ‖ (N·m).

    Parameters
    ----------
    Y : ndarray, shape (n, p)
        The regressor at the bounded point.
    H : ndarray, shape (p, k + 2)
        `hull_columns`.
    disturbance : ndarray, shape (2, n)
        d_c and d_r, N·m.
    products : ndarray, shape (k + 2,)
        Scratch for one row of Y H.
    out : ndarray, shape (6, n)
        Rows `NOMINAL`, `CENTER`, `RADIUS`, `LOWER`, `UPPER`, `RHO`.
    """
    rho_squared = 0.0
    n, p = Y.shape
    columns = H.shape[1]
    for i in range(n):
        products[:] = 0.0
        for j in range(p):
            y = Y[i, j]
            if y != 0.0:
                for column in range(columns):
                    products[column] += y * H[j, column]
        radius = 0.0
        for column in range(2, columns):
            radius += abs(products[column])
        center = products[1] - disturbance[0, i]
        radius += disturbance[1, i]
        rho = abs(center) + radius
        out[NOMINAL, i], out[CENTER, i], out[RADIUS, i] = products[0], center, radius
        out[LOWER, i], out[UPPER, i], out[RHO, i] = center - radius, center + radius, rho
        rho_squared += rho * rho
    return math.sqrt(rho_squared)
