"""The PD error model ``ξ̇ = A ξ + B w`` and its Lyapunov matrix ``P``.

With diagonal gains K_P, K_D (n,) the tracking error ξ = (e, ė) of an
inverse-dynamics loop obeys ξ̇ = A ξ + B w with A = [[0, I], [−K_P, −K_D]],
B = [0; I] (seed 001_061f90cfaac33ab3.txt eq. (11), (12); the error model
(16), (22) of seeds/003_9cfbf1fee71bece6.txt), and P = Pᵀ > 0 solves
Aᵀ P + P A = −Q (seed 001 eq. (13), seed 003 eq. (27)). Used by IA-ID,
the classical robust controller and the hyperstable controller.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_lyapunov


def error_model(kp: np.ndarray, kd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A (2n, 2n) and B (2n, n) from the diagonal gains K_P (n,) 1/s² and K_D (n,) 1/s."""
    n = kp.size
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.diag(kp)
    A[n:, n:] = -np.diag(kd)
    B = np.vstack([np.zeros((n, n)), np.eye(n)])
    return A, B


def lyapunov_solution(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P = Pᵀ (2n, 2n) with P A + Aᵀ P = −Q, for Hurwitz A (symmetrised)."""
    P = solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


def lyapunov_matrix(kp: np.ndarray, kd: np.ndarray, q_diag: np.ndarray) -> np.ndarray:
    """P (2n, 2n) with Aᵀ P + P A = −Q, A = [[0, I], [−KP, −KD]] (seed 001 eq. (12), (13)).

    Parameters
    ----------
    kp : ndarray, shape (n,)
        KP diagonal, 1/s².
    kd : ndarray, shape (n,)
        KD diagonal, 1/s.
    q_diag : ndarray, shape (2n,)
        Diagonal of Q.
    """
    return lyapunov_solution(error_model(kp, kd)[0], np.diag(q_diag))
