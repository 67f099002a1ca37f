"""The interval hull of ``Y (θ − θ0) − d`` over a parameter zonotope and a disturbance box, compiled.

Over ``θ = θ_c + G δ``, ``δ ∈ [−1, 1]^k``, and ``d ∈ d_c ± d_r`` the hull is
centre ``c = Y (θ_c − θ0) − d_c`` and radius ``r = |Y G| 1 + d_r``, so
``[lower, upper] = c ∓ r`` and ``ρ = max(|lower|, |upper|) = |c| + r``
(seed 001_061f90cfaac33ab3.txt eq. (8), (24), (25); docs/architecture.md).
The same pass gives the nominal torque ``Y θ0``.

The generators are of two kinds. A box's side (one uncertain parameter j,
most of a typical set: 52 of the 53 generators of the seed 001 §IV-C set)
has a single nonzero entry g, so its term of the radius is ``|Y_ij g|``,
one product. The others (a payload's mass moving its first and second
moments together, an identified zonotope) are dense columns: θ0, θ_c − θ0
and the dense generators are the columns of one matrix
``D = [θ0 | θ_c − θ0 | G_dense]`` (p, 2 + k_dense), and each row of ``Y D``
is one accumulation over the parameters that skips the zero entries of Y
(about half of them: a joint's torque does not depend on the bodies before
it). The radius then sums the k terms in the generators' own order, so
the result is bitwise the one of the full product ``|Y G| 1`` (a box
column's entry of Y G is ``0 + … + Y_ij g + … + 0 = Y_ij g`` exactly), at
a tenth of the work and with a 2 KB instead of a 34 KB matrix to stream
through the cache each step (benchmarks/bounds.py). One compiled call
replaces a dozen numpy calls on six-element arrays
(robctl.kernels.compiled). Skipping a zero of Y changes no sum
(x + 0·h = x for finite h); the order of the terms is the parameters' order.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

HULL_SIGNATURE = (
    "float64(float64[:, :], float64[:, ::1], int64[::1], float64[::1], int64[::1], float64[:, :], "
    "float64[::1], float64[:, :])"
)

NOMINAL, CENTER, RADIUS, LOWER, UPPER, RHO = range(6)  # rows of the hull's output


class HullParameters(NamedTuple):
    """The parameter side of the hull, from θ0, θ_c − θ0 and G (module docstring); `hull_parameters`.

    Attributes
    ----------
    dense : ndarray, shape (p, 2 + k_dense), C-contiguous
        ``[θ0 | θ_c − θ0 | G_dense]``.
    box_row : ndarray of int64, shape (k,)
        For each generator with one nonzero entry, the parameter it moves;
        −1 for a dense generator.
    box_value : ndarray, shape (k,)
        That entry (0 for a dense generator).
    dense_column : ndarray of int64, shape (k,)
        For each dense generator, its column in ``dense``; −1 for a box side.
    """

    dense: np.ndarray
    box_row: np.ndarray
    box_value: np.ndarray
    dense_column: np.ndarray


def hull_parameters(theta0: np.ndarray, dtheta: np.ndarray, G: np.ndarray) -> HullParameters:
    """Split the generators G (p, k) into box sides and dense columns (`HullParameters`)."""
    G = np.asarray(G, dtype=float)
    k = G.shape[1]
    nonzero = G != 0.0
    box = nonzero.sum(axis=0) == 1
    box_row = np.where(box, np.argmax(nonzero, axis=0), -1).astype(np.int64)
    box_value = np.where(box, G[np.maximum(box_row, 0), np.arange(k)], 0.0)
    dense_column = np.where(box, -1, 1 + np.cumsum(~box)).astype(np.int64)
    dense = np.ascontiguousarray(np.column_stack([theta0, dtheta, G[:, ~box]]))  # float64, as G is
    return HullParameters(dense, box_row, np.ascontiguousarray(box_value), dense_column)


def zonotope_hull(
    Y: np.ndarray,
    dense: np.ndarray,
    box_row: np.ndarray,
    box_value: np.ndarray,
    dense_column: np.ndarray,
    disturbance: np.ndarray,
    products: np.ndarray,
    out: np.ndarray,
) -> float:
    """Fill ``out`` (6, n) with Y θ0, c, r, c − r, c + r, ρ (N·m) (module docstring); return ‖ρ‖ (N·m).

    Parameters
    ----------
    Y : ndarray, shape (n, p)
        The regressor at the bounded point.
    dense, box_row, box_value, dense_column
        `hull_parameters` (`HullParameters`).
    disturbance : ndarray, shape (2, n)
        d_c and d_r, N·m.
    products : ndarray, shape (2 + k_dense,)
        Scratch for one row of Y D.
    out : ndarray, shape (6, n)
        Rows `NOMINAL`, `CENTER`, `RADIUS`, `LOWER`, `UPPER`, `RHO`.
    """
    rho_squared = 0.0
    n, p = Y.shape
    columns = dense.shape[1]
    for i in range(n):
        products[:] = 0.0
        for j in range(p):
            y = Y[i, j]
            if y != 0.0:
                for column in range(columns):
                    products[column] += y * dense[j, column]
        radius = 0.0
        for generator in range(box_row.shape[0]):
            row = box_row[generator]
            if row >= 0:
                radius += abs(Y[i, row] * box_value[generator])
            else:
                radius += abs(products[dense_column[generator]])
        center = products[1] - disturbance[0, i]
        radius += disturbance[1, i]
        rho = abs(center) + radius
        out[NOMINAL, i], out[CENTER, i], out[RADIUS, i] = products[0], center, radius
        out[LOWER, i], out[UPPER, i], out[RHO, i] = center - radius, center + radius, rho
        rho_squared += rho * rho
    return math.sqrt(rho_squared)
