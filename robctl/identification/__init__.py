"""Reachset-conformant identification of guaranteed parameter and disturbance bounds.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C
(eq. (36) and the cost after it, Remark 5) and §IV (test end, zero-phase
filtering, safety factor β of §IV-D).

Modules, in the order the data flow through them:

- `robctl.identification.spec`: the ``identification:`` spec section and the fit
  options (schema only; `robctl.spec` imports it);
- `robctl.identification.readers`: run files, CSV and bags read by joint name
  (`Log`);
- `robctl.identification.ingest`: one rule for every reader: window, finiteness,
  duplicated stamps, segments split at gaps, resampling of jittered stamps;
- `robctl.identification.data`: torque-timing alignment, zero-phase filtering per
  segment, derivatives (`Samples`);
- `robctl.identification.structure`: generators and prior (`Structure`);
- `robctl.identification.stream`: a long recording's problem by chunks
  (`ChunkedProblem`) and the passes over them (scaling sums, violations,
  objective);
- `robctl.identification.highs`: the HiGHS model of the working set, its status
  and version;
- `robctl.identification.conformance`: the LP/QP of eq. (36), by constraint
  generation with HiGHS;
- `robctl.identification.report`: the identified set, containment checks on the
  set itself, the report, the test-end table, the YAML file;
- `robctl.identification.fit`: `identify` and `identify_files`, the whole fit;
- `robctl.identification.space`: the test space of active identification (`Space`);
- `robctl.identification.active`: active identification (seed 001 §IV): the
  falsification objective, the Gaussian process, the loop that chooses the
  next test and stops on a probability of failure;
- `robctl.identification.api`: `identify_data`, ``robctl identify`` as a function
  (``robctl.identify(paths, ...)`` of `robctl.api` calls it).

The names below are imported on first use (PEP 562), so importing the
package (which ``import robctl`` does, see `robctl`) stays light:
``from robctl.identification import prepare_samples`` imports `robctl.identification.data`.
The spec's ``identification:`` step (collect data, fit, run) is
`robctl.pipeline.run_spec`, above the runner.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "api": ("identify_data",),
    "conformance": (
        "ConformanceProblem",
        "ConformanceSolution",
        "build_problem",
        "conformance_objective",
        "enforce_containment",
        "solve_conformance",
    ),
    "active": ("SelectionResult", "ViolationModel", "choose_tests", "next_tests", "select_tests", "violation"),
    "space": ("Space", "build_space", "space_limit_violations"),
    "data": (
        "IngestedFile",
        "Log",
        "RawData",
        "Samples",
        "attach_ingest",
        "concatenate_samples",
        "estimate_derivatives",
        "load_data",
        "load_segments",
        "prepare_samples",
        "read_log",
        "regressor_stack",
        "resample_segment",
        "resolve_data_robot",
    ),
    "fit": ("IdentificationResult", "identify", "identify_files"),
    "report": (
        "check_conformance",
        "containment",
        "end_of_testing_table",
        "identified_set",
        "predicted_interval",
        "write_uncertainty_yaml",
    ),
    "spec": ("DataOptions", "DerivativeFilter", "FitOptions", "IdentificationSpec", "SelectOptions", "TestSpace"),
    "structure": ("Structure", "box_structure", "load_structure", "structure_from_set", "structure_from_spec"),
}
"""Submodule → the names the package re-exports from it."""
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    """Import a re-exported name (or one of the submodules) on first use (PEP 562)."""
    if name in _EXPORTS:
        return importlib.import_module(f"{__name__}.{name}")  # the import binds it here
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
