"""The RK4 stage table of the simulator's integrators and its in-place final combination.

RK4 needs, per stage i = 1…4, the stage state ``x_i`` and its derivative
``k_i``. Row i of one preallocated table holds the blocks of both, laid out
so that ``x_i = row[:m]`` and ``k_i = row[-m:]`` are contiguous views that
overlap (robctl.integrators: ``[q_i, q̇_i, q̈_i]``, the velocity stored once;
robctl.motors: ``[q_i, I_i, q̇_i, İ_i, q̈_i]``). Row 0 is the integrated state
itself. The step sizes are stored as arrays (an array-by-array multiply is
cheaper than an array-by-Python-float one).

`StageTable.combine` performs ``x += h/6 ((k1 + k4) + 2 (k2 + k3))`` with
the textbook's floating-point operations in the textbook's order (bitwise
equal, tests/test_sim_equivalence.py), in place, with no arguments: a bound
method whose buffers are bound at construction, so sharing it costs the
integrators one Python call per step and nothing else (benchmarks/sim_speed.py).
One numpy call on the (2, m) views ``(k1, k2) + (k4, k3)`` instead of two was
tried and is not faster: numpy is slower on strided 2-D operands.
"""

from __future__ import annotations

import numpy as np


class StageTable:
    """The four-row stage table of an RK4 step whose derivative overlaps its state (module docstring).

    Row i holds ``blocks`` blocks of n numbers; the stage state is the first
    ``state_blocks`` blocks, its derivative the last ``state_blocks`` (the
    overlap is stored once).

    Parameters
    ----------
    n : int
        Block size (number of joints).
    blocks : int
        Blocks per row.
    state_blocks : int
        Blocks of the state (and of its derivative).
    h : float
        Step, s.

    Attributes
    ----------
    parts : tuple of 4 tuples of ndarray, shape (n,)
        Each row's blocks (views).
    x, k : tuple of 4 ndarray, shape (state_blocks·n,)
        Stage states x_i and derivatives k_i (views); ``x[0]`` is the integrated state.
    c : tuple of 3 ndarray
        Stage step sizes h/2, h/2, h for x_{i+1} = x + c_{i+1} k_i, as arrays.
    """

    def __init__(self, n: int, blocks: int, state_blocks: int, h: float) -> None:
        m, start = state_blocks * n, (blocks - state_blocks) * n
        rows = np.zeros((4, blocks * n))
        self.parts = tuple(tuple(row[j * n : (j + 1) * n] for j in range(blocks)) for row in rows)
        self.x = tuple(row[:m] for row in rows)
        self.k = tuple(row[start:] for row in rows)
        self.c = (np.full(m, 0.5 * h), np.full(m, 0.5 * h), np.full(m, h))
        self._k1, self._k2, self._k3, self._k4 = self.k
        self._state = self.x[0]
        self._h6, self._two = np.full(m, h / 6.0), np.full(m, 2.0)
        self._total, self._pair = np.zeros(m), np.zeros(m)

    def combine(self) -> None:
        """x ← x + h/6 ((k1 + k4) + 2 (k2 + k3)), in place on the integrated state ``x[0]``."""
        total, pair = self._total, self._pair
        np.add(self._k2, self._k3, out=pair)
        pair *= self._two
        np.add(self._k1, self._k4, out=total)
        total += pair
        total *= self._h6
        self._state += total
