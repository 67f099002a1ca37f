"""robctl's regressor Y (n, p) around Pinocchio's joint-torque regressor calls, as compiled loops.

robctl's parameter vector is the body parameters, then armature, viscous
and Coulomb friction per joint, so its regressor is
``Y = [B | diag(a) | diag(v) | diag(tanh(v/v_s))]``. For the ordinary
inverse dynamics ``B`` is Pinocchio's regressor ``R(q, v, a)``; for the
passivity form Y(q, v, v_a, a_a) of seed 001_061f90cfaac33ab3.txt eq. (23) it is
``B = (R₊ − R₋)/4`` with ``R₊ = R(q, v + v_a, 2 a_a; 2g)`` and
``R₋ = R(q, v − v_a, −2 a_a; −2g)`` (the polarisation identity of
robctl/bounds.py's docstring). The two functions here are what happens
around the Pinocchio calls: `polarised_inputs` before, `fill_regressor`
after; each replaces four or more numpy calls on (n,)-sized arrays by one
compiled call (robctl.kernels.compiled; benchmarks/bounds.py shows the
split). Their floating-point operations are the ones numpy did, element by element.
"""

from __future__ import annotations

import math

import numpy as np

POLARISED_INPUTS_SIGNATURE = "void(float64[:], float64[:], float64[:], float64[:, :])"
FILL_SIGNATURE = (
    "void(float64[:, :], float64[:, :], float64, float64[:], float64[:], float64, boolean[:], float64[:, :])"
)


def polarised_inputs(v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray, out: np.ndarray) -> None:
    """Rows of ``out`` (4, n) ← v + v_a, v − v_a (rad/s), 2 a_a, −2 a_a (rad/s²): the inputs of R₊ and R₋."""
    for i in range(v.shape[0]):
        out[0, i] = v[i] + v_a[i]
        out[1, i] = v[i] - v_a[i]
        out[2, i] = a_a[i] * 2.0
        out[3, i] = a_a[i] * -2.0


def fill_regressor(
    first: np.ndarray,
    second: np.ndarray,
    scale: float,
    v: np.ndarray,
    a: np.ndarray,
    coulomb_scale: float,
    fill: np.ndarray,
    Y: np.ndarray,
) -> None:
    """Y (n, p) ← [(first − second) · scale | diag(a) | diag(v) | diag(tanh(v/v_s))] (module docstring).

    Parameters
    ----------
    first, second : ndarray, shape (n, 10 · bodies)
        Pinocchio regressors: R₊ and R₋ with ``scale`` 0.25 (passivity form),
        or R and zeros with ``scale`` 1 (inverse dynamics; exact: x − 0 = x, x · 1 = x).
    v : ndarray, shape (n,)
        Joint velocity, rad/s: the viscous and Coulomb columns.
    a : ndarray, shape (n,)
        The acceleration of the armature column, rad/s².
    coulomb_scale : float
        v_s of tanh(v/v_s), rad/s.
    fill : ndarray of bool, shape (3,)
        Which of the armature, viscous and Coulomb diagonals to write; the
        other entries of Y are left as they are (zero).
    """
    n, nb = first.shape
    for i in range(n):
        for j in range(nb):
            Y[i, j] = (first[i, j] - second[i, j]) * scale
        if fill[0]:
            Y[i, nb + i] = a[i]
        if fill[1]:
            Y[i, nb + n + i] = v[i]
        if fill[2]:
            Y[i, nb + 2 * n + i] = math.tanh(v[i] / coulomb_scale)
