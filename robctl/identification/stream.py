"""Eq. (36) of a long recording, chunk by chunk: the regressor stack is never held whole.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C, eq. (36).
The rows of the conformance problem at samples ``s … e`` need only the
regressors ``Y_k`` of those samples (`robctl.identification.data.regressor_stack`),
so every quantity the fit needs from *all* rows is a sum or a per-row value
computed one chunk of `CHUNK_SAMPLES` samples at a time: the scaling sums of
`robctl.identification.conformance._StreamScaled` (`problem_sums`), the violations
of a constraint-generation round (`_chunk_violation`), the objective and the
containment adjustment (`_si_pass`), the predicted interval, the test-end
table (`robctl.identification.report`). Memory is the chunk's (≈ 8 arrays
of chunk × n × p float64) plus per-row scalars (M × n), independent of
M × n × p.

A `ChunkedProblem` computes a chunk's regressors where it is asked for:

- in this process (default); with ``cache_dir``, each chunk's regressors are
  computed once and kept in a file there (``np.save``, read back whole per
  chunk, so resident memory stays one chunk), since the Pinocchio regressor
  (≈ 6–10 µs per sample from Python) costs more than the rest of a pass;
- on a Dask cluster (``client``): the samples are scattered to the workers
  once, chunk by chunk, and each pass sends one task per chunk that computes
  the chunk's regressors there and returns only the chunk's result (per-row
  scalars or sums).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .structure import Structure

CHUNK_SAMPLES = 8192
"""Samples per chunk: ≈ 30 MB per chunk × n × p array for a 6-DoF arm (p = 78)."""
IN_MEMORY_SAMPLES = 32768
"""Up to this many samples the problem is built whole (`robctl.identification.conformance.build_problem`), as before."""


@dataclass(frozen=True)
class SampleRows:
    """Joint samples (q, dq, ddq: (m, n) rad, rad/s, rad/s²) of one chunk, what `regressor_stack` reads."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    @property
    def m(self) -> int:
        """Number of samples."""
        return self.q.shape[0]


def chunk_regressors(robot: Any, rows: SampleRows) -> np.ndarray:
    """Y (m, n, p) of one chunk (`robctl.identification.data.regressor_stack`)."""
    from .data import regressor_stack

    return regressor_stack(robot, rows)


def chunk_block(
    robot: Any, rows: SampleRows, tau: np.ndarray, G: np.ndarray, theta0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Y (m, n, p), Z = Y G (m, n, k), b = τ − Y θ0 (m, n)) of one chunk, as `build_problem` computes them."""
    Y = chunk_regressors(robot, rows)
    return Y, times_generators(Y, G), tau - Y @ theta0


def times_generators(Y: np.ndarray, G: np.ndarray) -> np.ndarray:
    """``Y G`` (m, n, k); Y itself when G is the identity (the box structure: the product is Y, up to −0)."""
    if G.shape[0] == G.shape[1] and np.array_equal(G, np.eye(G.shape[0])):
        return Y
    return Y @ G


def _remote(
    func: Callable[..., Any],
    robot: Any,
    rows: SampleRows,
    tau: np.ndarray,
    G: np.ndarray,
    theta0: np.ndarray,
    args: tuple[Any, ...],
) -> Any:
    """A Dask task: the chunk's regressors on the worker, then ``func(Y, Z, b, *args)``."""
    return func(*chunk_block(robot, rows, tau, G, theta0), *args)


@dataclass
class ChunkedProblem:
    """The conformance problem of `robctl.identification.conformance.ConformanceProblem`, rows computed by chunk.

    Attributes
    ----------
    robot : robctl.robots.Robot
        Gives the regressor (`Robot.regressor`).
    q, dq, ddq : ndarray, shape (M, n)
        Samples, rad, rad/s, rad/s².
    tau : ndarray, shape (M, n)
        Measured torque, N·m.
    structure : Structure
        ``θ = θ0 + G δ`` and the prior.
    chunk : int
        Samples per chunk.
    cache_dir : Path, optional
        Keep each chunk's regressors in a file here (computed once).
    client : dask.distributed.Client, optional
        Run each pass's chunk tasks on this cluster.
    """

    robot: Any
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    structure: Structure
    chunk: int = CHUNK_SAMPLES
    cache_dir: Path | None = None
    client: Any = None
    scattered: list[Any] = field(default_factory=list, init=False, repr=False, compare=False)
    """The robot's and the chunks' futures on the cluster (scattered at the first pass)."""

    @property
    def shape(self) -> tuple[int, int, int]:
        """(M samples, n joints, k generators)."""
        return self.tau.shape[0], self.tau.shape[1], self.structure.G.shape[1]

    @property
    def lower(self) -> np.ndarray:
        """Prior lower bound of the coefficients (k,)."""
        return self.structure.lower

    @property
    def upper(self) -> np.ndarray:
        """Prior upper bound of the coefficients (k,)."""
        return self.structure.upper

    @property
    def d_lower(self) -> np.ndarray:
        """Prior lower bound of the disturbance (n,), N·m."""
        return self.structure.d_lower

    @property
    def d_upper(self) -> np.ndarray:
        """Prior upper bound of the disturbance (n,), N·m."""
        return self.structure.d_upper

    def head(self, count: int) -> ChunkedProblem:
        """The problem on the first ``count`` samples (same chunk boundaries, so a cache is shared)."""
        return replace(self, q=self.q[:count], dq=self.dq[:count], ddq=self.ddq[:count], tau=self.tau[:count])

    def ranges(self) -> list[tuple[int, int]]:
        """(start, stop) sample ranges of the chunks."""
        M = self.shape[0]
        return [(s, min(s + self.chunk, M)) for s in range(0, M, self.chunk)]

    def _rows(self, index: slice | np.ndarray) -> SampleRows:
        return SampleRows(self.q[index], self.dq[index], self.ddq[index])

    def regressors(self, start: int, stop: int) -> np.ndarray:
        """Y (stop − start, n, p) of samples start … stop − 1 (from the cache where kept)."""
        if self.cache_dir is None:
            return chunk_regressors(self.robot, self._rows(slice(start, stop)))
        path = Path(self.cache_dir) / f"Y-{start}-{stop}.npy"
        if path.exists():
            return np.load(path)
        Y = chunk_regressors(self.robot, self._rows(slice(start, stop)))
        np.save(path, Y)
        return Y

    def block(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Y, Z, b) of samples start … stop − 1 (b kept in the cache beside Y)."""
        Y = self.regressors(start, stop)
        path = None if self.cache_dir is None else Path(self.cache_dir) / f"b-{start}-{stop}.npy"
        if path is not None and path.exists():
            b = np.load(path)
        else:
            b = self.tau[start:stop] - Y @ self.structure.theta0
            if path is not None:
                np.save(path, b)
        return Y, times_generators(Y, self.structure.G), b

    def gather(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Z, b) at the given sample indices (their regressors computed afresh, at most a chunk at a time)."""
        parts = [
            chunk_block(self.robot, self._rows(part), self.tau[part], self.structure.G, self.structure.theta0)
            for part in np.array_split(samples, max(1, -(-samples.size // self.chunk)))
        ]
        if len(parts) == 1:
            return parts[0][1], parts[0][2]
        return np.concatenate([part[1] for part in parts]), np.concatenate([part[2] for part in parts])

    def map(self, func: Callable[..., Any], *args: Any) -> Iterator[Any]:
        """``func(Y, Z, b, *args)`` per chunk, in chunk order (on the cluster when ``client`` is set).

        Locally an iterator: one chunk's arrays at a time.
        """
        if self.client is None:
            return (func(*self.block(s, e), *args) for s, e in self.ranges())
        return iter(_on_cluster(self, func, args))


def _on_cluster(prob: ChunkedProblem, func: Callable[..., Any], args: tuple[Any, ...]) -> list[Any]:
    """Run ``func`` over the chunks as Dask tasks (samples scattered once per problem, kept by the workers)."""
    client = prob.client
    if not prob.scattered:
        prob.scattered.append(client.scatter(prob.robot, broadcast=True))
        prob.scattered.extend(
            (client.scatter(prob._rows(slice(s, e))), client.scatter(prob.tau[s:e])) for s, e in prob.ranges()
        )
    robot, chunks = prob.scattered[0], prob.scattered[1:]
    G, theta0 = prob.structure.G, prob.structure.theta0
    futures = [client.submit(_remote, func, robot, rows, tau, G, theta0, args, pure=False) for rows, tau in chunks]
    return client.gather(futures)


def _chunk_sums(Y: np.ndarray, Z: np.ndarray, b: np.ndarray, second: bool) -> tuple[Any, ...]:
    """One chunk's sums for `robctl.identification.conformance._StreamScaled`.

    Σb², max|b|, ΣZ² (k, diagonal of ZᵀZ), ZᵀZ, Σ|Z| (k,), |Z|ᵀ|Z|, Σ_samples |Z| (n, k).

    |Z|ᵀ|Z| (the QP's width metric) only when ``second`` (else None). The
    Gram matrices are summed joint by joint over the columns that joint's
    rows use (a serial chain's regressor is zero for the bodies before the
    joint), which is the same sum without the zero products.
    """
    n, k = Z.shape[1:]
    Ajoint = np.empty((n, k))
    ZtZ = np.zeros((k, k))
    AtA = np.zeros((k, k)) if second else None
    for i in range(n):
        Ajoint[i] = np.abs(Z[:, i]).sum(axis=0)
        used = np.flatnonzero(Ajoint[i] > 0)
        Zi = Z[:, i, used]
        ZtZ[np.ix_(used, used)] += Zi.T @ Zi
        if AtA is not None:
            Ai = np.abs(Zi)
            AtA[np.ix_(used, used)] += Ai.T @ Ai
    return (
        float(np.sum(b * b)),
        float(np.max(np.abs(b), initial=0.0)),
        np.diag(ZtZ).copy(),
        ZtZ,
        Ajoint.sum(axis=0),
        AtA,
        Ajoint,
    )


def problem_sums(prob: ChunkedProblem, second: bool = False) -> tuple[Any, ...]:
    """`_chunk_sums` over every chunk (one pass), kept on the problem for the later passes."""
    held = getattr(prob, "_sums", None)
    if held is None or (second and held[5] is None):
        total = None
        for part in prob.map(_chunk_sums, second):
            total = (
                list(part)
                if total is None
                else [
                    None if t is None else (max(t, p) if i == 1 else t + p) for i, (t, p) in enumerate(zip(total, part))
                ]
            )
        held = tuple(total)
        object.__setattr__(prob, "_sums", held)
    return held


def _chunk_violation(
    Y: np.ndarray,
    Z: np.ndarray,
    b: np.ndarray,
    excited: np.ndarray | None,
    a: np.ndarray,
    rr: np.ndarray,
    d_c: np.ndarray,
    d_r: np.ndarray,
    s_b: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(|e| − w as float32, ±1 as int8) of one chunk's rows, flattened (`conformance._Scaled.violations`, SI-scaled).

    float32 halves the (M·n) array a long recording keeps per pass; the violations only choose rows (the
    test against the tolerance, the most violated), the last pass still finds none above it.
    """
    Ze = Z if excited is None else Z[:, :, excited]
    e = b / s_b - Ze @ a + d_c
    w = np.abs(Ze) @ rr + d_r
    return (np.abs(e) - w).astype(np.float32).ravel(), np.where(e >= 0, 1, -1).astype(np.int8).ravel()


def _chunk_si(
    Y: np.ndarray, Z: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray, d_c: np.ndarray, d_r: np.ndarray
) -> tuple[float, float, np.ndarray]:
    """One chunk's Σ widths, Σ widths² (SI) and largest excess per joint (n,) of the solution (c, r, d_c, d_r)."""
    w = np.abs(Z) @ r + d_r
    width = 2.0 * w
    excess = np.max(np.abs(b - Z @ c + d_c) - w, axis=0, initial=-np.inf)
    return float(width.sum()), float((width**2).sum()), excess


def _si_pass(prob: ChunkedProblem, sol: Any) -> tuple[float, float, np.ndarray]:
    """`_chunk_si` over every chunk: (Σ widths, Σ widths², largest excess per joint); kept for the same sol.

    ``sol`` is a `robctl.identification.conformance.ConformanceSolution` (its c, r, d_c, d_r are read).
    """
    key = b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in (sol.c, sol.r, sol.d_c, sol.d_r))
    held = getattr(prob, "_si", None)
    if held is not None and held[0] == key:
        return held[1]
    parts = list(prob.map(_chunk_si, sol.c, sol.r, sol.d_c, sol.d_r))
    out = (sum(part[0] for part in parts), sum(part[1] for part in parts), np.max([part[2] for part in parts], axis=0))
    object.__setattr__(prob, "_si", (key, out))
    return out
