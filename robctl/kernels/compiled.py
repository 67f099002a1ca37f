"""Compile a kernel's plain-Python loop function with numba, once per process and cached on disk.

The hot kernels (robctl.kernels.passivity_regressor, robctl.kernels.zonotope_hull,
robctl.kernels.tracking_errors) are written as plain Python loops over numpy arrays: readable, testable
and mutable as Python (``NUMBA_DISABLE_JIT=1`` runs them uncompiled, as
benchmarks/mutation.py does), and compiled by `compile_kernel` for the
control step. numba is imported on first use (about 0.4 s), so commands
that never build a bound do not pay for it. ``cache=True`` stores the
machine code next to the module (or in the user's cache directory when
that is read-only), so a new process loads it in milliseconds instead of
compiling again; where neither is writable, each process compiles (about a
second per kernel). The signatures are given, so the compilation happens
when the kernel is built, never inside a timed control step.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any


@functools.cache
def compile_kernel(function: Callable[..., Any], signature: str) -> Callable[..., Any]:
    """``function`` compiled by ``numba.njit(signature, cache=True)``; one dispatcher per process."""
    import numba  # heavy (≈ 0.4 s): only when a compiled kernel is first needed

    try:
        return numba.njit(signature, cache=True, nogil=True)(function)
    except RuntimeError:  # numba: "cannot cache function …: no locator available" (no writable directory)
        return numba.njit(signature, cache=False, nogil=True)(function)
