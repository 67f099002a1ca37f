"""The tracking errors and what the IA laws build from them, each in one compiled pass.

With e = q_d − q and ė = q̇_d − q̇ (rad, rad/s) and diagonal gains:

- `passivity_reference` (IA-PB, Λ = Kr, 1/s): the reference velocity
  q̇_a = q̇_d + Λ e, its derivative q̈_a = q̈_d + Λ ė and the sliding variable
  r = ė + Λ e (seed 001_061f90cfaac33ab3.txt eq. (20), (22));
- `outer_loop_acceleration` (IA-ID): y = q̈_d + K_D ė + K_P e (seed 001 eq. (4));
- `robust_command`: both laws' command τ = τ0 + s·g, the nominal torque plus
  the robust term along s (IA-PB: s = r, g = κ‖ρ‖ + φ, eq. (29)/(30);
  IA-ID: s = P21 e + P22 ė, g = κP ‖ρ‖², eq. (4), (17)).

One compiled call replaces five or six numpy calls (robctl.kernels.compiled);
each element is computed with the same floating-point operations as those
numpy calls, in their order, and the norms are sequential sums of squares.
"""

from __future__ import annotations

import math

import numpy as np

REFERENCE_SIGNATURE = (
    "UniTuple(float64, 2)(float64[:], float64[:], float64[:], float64[:], float64[:], float64[:], float64[:, :])"
)

OUTER_LOOP_SIGNATURE = (
    "void(float64[:], float64[:], float64[:], float64[:], float64[:], float64[:], float64[:], float64[:, :])"
)

ROBUST_COMMAND_SIGNATURE = "void(float64[:], float64[:], float64, float64[:])"

E, DE, R, DQ_A, DDQ_A = range(5)  # rows of passivity_reference's output
Y = 2  # row of outer_loop_acceleration's output after E, DE


def passivity_reference(
    q: np.ndarray,
    dq: np.ndarray,
    q_d: np.ndarray,
    dq_d: np.ndarray,
    ddq_d: np.ndarray,
    gain: np.ndarray,
    out: np.ndarray,
) -> tuple[float, float]:
    """Fill ``out`` (5, n) with e, ė, r, q̇_a, q̈_a (module docstring); return (‖e‖ rad, ‖r‖ rad/s).

    q, q_d in rad, dq, dq_d in rad/s, ddq_d in rad/s², ``gain`` the diagonal of Λ (1/s), each (n,).
    """
    e_squared = r_squared = 0.0
    for i in range(q.shape[0]):
        e = q_d[i] - q[i]
        de = dq_d[i] - dq[i]
        gain_e = gain[i] * e
        r = gain_e + de
        out[E, i], out[DE, i], out[R, i] = e, de, r
        out[DQ_A, i] = dq_d[i] + gain_e
        out[DDQ_A, i] = gain[i] * de + ddq_d[i]
        e_squared += e * e
        r_squared += r * r
    return math.sqrt(e_squared), math.sqrt(r_squared)


def outer_loop_acceleration(
    q: np.ndarray,
    dq: np.ndarray,
    q_d: np.ndarray,
    dq_d: np.ndarray,
    ddq_d: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (3, n) with e (rad), ė (rad/s) and y = (K_P e + K_D ė) + q̈_d (rad/s²) (module docstring).

    ``kp`` (1/s²) and ``kd`` (1/s) are the diagonals of K_P and K_D, each (n,).
    """
    for i in range(q.shape[0]):
        e = q_d[i] - q[i]
        de = dq_d[i] - dq[i]
        out[E, i], out[DE, i] = e, de
        out[Y, i] = (kp[i] * e + kd[i] * de) + ddq_d[i]


def robust_command(nominal: np.ndarray, direction: np.ndarray, gain: float, out: np.ndarray) -> None:
    """``out`` (n,) ← nominal + direction · gain (N·m): the nominal torque plus the robust term (module docstring)."""
    for i in range(out.shape[0]):
        out[i] = nominal[i] + direction[i] * gain
