"""The whole fit: regressors, conformance problem, solve, containment, set, checks.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C
(eq. (36), Remark 5) and §IV-D (safety factor β).
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot
from ..uncertainty import UncertaintySet
from .bags import DEFAULT_TOPIC
from .conformance import ConformanceProblem, ConformanceSolution, build_problem, enforce_containment, solve_conformance
from .data import Samples, attach_ingest, prepare_samples, regressor_stack
from .report import (
    containment,
    end_of_testing_table,
    identification_report,
    identified_set,
    interval_of,
    predicted_interval,
    provenance_of,
)
from .spec import DataOptions, FitOptions
from .stream import CHUNK_SAMPLES, IN_MEMORY_SAMPLES, ChunkedProblem
from .structure import Structure


@dataclass
class IdentificationResult:
    """What `identify` returns: the set, the solution, the report (JSON-ready), the plot data."""

    uset: UncertaintySet
    solution: ConformanceSolution
    report: dict[str, Any]
    structure: Structure
    training: Samples
    training_interval: tuple[np.ndarray, np.ndarray]


@contextmanager
def _dask_client(scheduler: Any) -> Iterator[Any]:
    """A Dask client of the scheduler at ``scheduler`` (``tcp://host:port``), closed at the end; a client as is."""
    if not isinstance(scheduler, str):
        yield scheduler
        return
    from distributed import Client

    try:
        client = Client(scheduler)  # timeout: Dask's distributed.comm.timeouts.connect
    except (OSError, ValueError) as err:  # unreachable (TimeoutError is an OSError) or a bad address
        raise SpecError(f"cannot reach the Dask scheduler at {scheduler}: {err}", path="--scheduler") from None
    try:
        yield client
    finally:
        client.close()


def training_problem(
    robot: Robot,
    train: Samples,
    structure: Structure,
    chunk: int | None = None,
    cache_dir: Path | None = None,
    client: Any = None,
) -> tuple[ConformanceProblem | ChunkedProblem, np.ndarray | None]:
    """The conformance problem of ``train``: whole (and its regressor stack) up to `IN_MEMORY_SAMPLES` samples.

    Beyond that, or on a Dask ``client``, a `ChunkedProblem` of ``chunk``
    samples per chunk (default `CHUNK_SAMPLES`; regressor stack never held
    whole; ``cache_dir`` keeps its chunks' regressors) and None.
    """
    if train.m <= IN_MEMORY_SAMPLES and client is None:
        Y = regressor_stack(robot, train)
        return build_problem(Y, train.tau, structure), Y
    return ChunkedProblem(
        robot, train.q, train.dq, train.ddq, train.tau, structure, chunk or CHUNK_SAMPLES, cache_dir, client
    ), None


def identify(
    robot: Robot,
    train: Samples,
    structure: Structure,
    options: FitOptions,
    validation: Samples | None = None,
    method: str = "generation",
    time_limit_s: float | None = None,
    scheduler: Any = None,
    cache: bool = True,
) -> IdentificationResult:
    """Fit the tightest reachset-conformant set to ``train`` (seed 001 §III-C).

    Steps: regressors, problem, LP/QP (`solve_conformance`), containment
    adjustment (`enforce_containment`), set with safety factor β, then
    checks *on the set* (independent of the solver's variables): training
    and validation containment, mean predicted width per joint, and the
    optional test-end table.

    A recording longer than `robctl.identification.stream.IN_MEMORY_SAMPLES`
    samples is fitted chunk by chunk (`robctl.identification.stream`): memory
    stays bounded by a chunk and the working set. ``cache`` keeps each
    chunk's regressors in a temporary directory for the later passes
    (about M × n × p × 8 bytes on disk, e.g. 13.5 GB for an hour of a
    6-DoF arm at 1 kHz, under ``TMPDIR``; removed at the end); ``scheduler``
    (a Dask scheduler address, ``tcp://host:port``, or a
    ``distributed.Client``) runs the violation checks on that cluster, also
    for a short recording.
    """
    with ExitStack() as stack:
        client = None
        if scheduler is not None:
            client = stack.enter_context(_dask_client(scheduler))
        cache_dir = None
        if cache and client is None and train.m > IN_MEMORY_SAMPLES:
            cache_dir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="robctl-identify-")))
        prob, Y = training_problem(robot, train, structure, cache_dir=cache_dir, client=client)
        sol = solve_conformance(prob, options.norm, method, time_limit_s=time_limit_s)
        enforce_containment(prob, sol)
        beta = options.safety_factor
        provenance = provenance_of(train, validation, structure, options, sol)
        uset = identified_set(structure, sol, beta, provenance)
        if Y is not None:
            lower, upper = predicted_interval(uset, Y)
        else:
            lower, upper = interval_of(uset, robot, train, prob if isinstance(prob, ChunkedProblem) else None)
        del Y
        report = identification_report(robot, structure, sol, uset, options, train.tau, lower, upper)
        if validation is not None:
            lo_v, hi_v = interval_of(uset, robot, validation)
            report["validation"] = containment(validation.tau, lo_v, hi_v)
            report["validation"]["mean_width"] = (hi_v - lo_v).mean(axis=0).tolist()
        if options.test_end_levels:
            report["test_end"] = end_of_testing_table(prob, options.norm, options.test_end_levels, sol)
    provenance.update(
        training_containment=report["training"]["contained_fraction"],
        validation_containment=(report.get("validation") or {}).get("contained_fraction"),
    )
    return IdentificationResult(uset, sol, report, structure, train, (lower, upper))


def identify_files(
    paths: list[Path],
    robot: Robot,
    structure: Structure,
    options: FitOptions,
    validate: list[Path] | None = None,
    method: str = "generation",
    topic: str = DEFAULT_TOPIC,
    data: DataOptions | None = None,
    scheduler: str | None = None,
) -> IdentificationResult:
    """`identify` on data files (run files, CSV or ROS 2 bags, whose JointState messages are on ``topic``).

    ``data``: how the logs are ingested (`DataOptions`: resampling, gaps, window, non-finite, current).
    ``scheduler``: a Dask scheduler address for the violation checks of a long recording (`identify`).
    """
    train = prepare_samples(paths, robot, options.filter, options.stride, topic, data)
    validation = prepare_samples(validate, robot, options.filter, options.stride, topic, data) if validate else None
    if validation is not None:
        fitted = {row["sha256"]: row["file"] for row in train.files}
        for row in validation.files:
            if row["sha256"] in fitted:
                raise SpecError(
                    f"{row['file']}: the same data as training file {fitted[row['sha256']]}; "
                    "validation data must be held out"
                )
    result = identify(robot, train, structure, options, validation, method, scheduler=scheduler)
    attach_ingest(result.report, train, validation)  # what ingest did to each file (segments, stamps)
    return result
