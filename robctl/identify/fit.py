"""The whole fit: regressors, conformance problem, solve, containment, set, checks.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C
(eq. (36), Remark 5) and §IV-D (safety factor β).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot
from ..uncertainty import UncertaintySet
from .bags import DEFAULT_TOPIC
from .conformance import ConformanceSolution, build_problem, enforce_containment, solve_conformance
from .data import Samples, attach_ingest, prepare_samples, regressor_stack
from .report import (
    containment,
    end_of_testing_table,
    identification_report,
    identified_set,
    predicted_interval,
    provenance_of,
)
from .spec import DataOptions, FitOptions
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


def identify(robot: Robot, train: Samples, structure: Structure, options: FitOptions,
             validation: Samples | None = None, method: str = "generation",
             time_limit_s: float | None = None) -> IdentificationResult:
    """Fit the tightest reachset-conformant set to ``train`` (seed 001 §III-C).

    Steps: regressors, problem, LP/QP (`solve_conformance`), containment
    adjustment (`enforce_containment`), set with safety factor β, then
    checks *on the set* (independent of the solver's variables): training
    and validation containment, mean predicted width per joint, and the
    optional test-end table.
    """
    Y = regressor_stack(robot, train)
    prob = build_problem(Y, train.tau, structure)
    sol = solve_conformance(prob, options.norm, method, time_limit_s=time_limit_s)
    enforce_containment(prob, sol)
    beta = options.safety_factor
    provenance = provenance_of(train, validation, structure, options, sol)
    uset = identified_set(structure, sol, beta, provenance)
    lower, upper = predicted_interval(uset, Y)
    report = identification_report(robot, structure, sol, uset, options, train.tau, lower, upper)
    if validation is not None:
        Yv = regressor_stack(robot, validation)
        lo_v, hi_v = predicted_interval(uset, Yv)
        report["validation"] = containment(validation.tau, lo_v, hi_v)
        report["validation"]["mean_width"] = (hi_v - lo_v).mean(axis=0).tolist()
    if options.test_end_levels:
        report["test_end"] = end_of_testing_table(prob, options.norm, options.test_end_levels, sol)
    provenance.update(training_containment=report["training"]["contained_fraction"],
                      validation_containment=(report.get("validation") or {}).get("contained_fraction"))
    return IdentificationResult(uset, sol, report, structure, train, (lower, upper))


def identify_files(paths: list[Path], robot: Robot, structure: Structure, options: FitOptions,
                   validate: list[Path] | None = None, method: str = "generation",
                   topic: str = DEFAULT_TOPIC, data: DataOptions | None = None) -> IdentificationResult:
    """`identify` on data files (run files, CSV or ROS 2 bags, whose JointState messages are on ``topic``).

    ``data``: how the logs are ingested (`DataOptions`: resampling, gaps, window, non-finite, current).
    """
    train = prepare_samples(paths, robot, options.filter, options.stride, topic, data)
    validation = prepare_samples(validate, robot, options.filter, options.stride, topic, data) if validate else None
    if validation is not None:
        fitted = {row["sha256"]: row["file"] for row in train.files}
        for row in validation.files:
            if row["sha256"] in fitted:
                raise SpecError(f"{row['file']}: the same data as training file {fitted[row['sha256']]}; "
                                "validation data must be held out")
    result = identify(robot, train, structure, options, validation, method)
    attach_ingest(result.report, train, validation)  # what ingest did to each file (segments, stamps)
    return result
