"""Reachset-conformant identification of guaranteed parameter and disturbance bounds.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C
(eq. (36) and the cost after it, Remark 5) and §IV (test end, zero-phase
filtering, safety factor β of §IV-D).

Modules, in the order the data flow through them:

- `robctl.identify.spec`: the ``identification:`` spec section and the fit
  options (schema only; `robctl.spec` imports it);
- `robctl.identify.data`: run files, CSV and bags read by joint name, the
  ingest of real logs (finiteness, gaps, segments, resampling of jittered
  stamps), torque-timing alignment, zero-phase filtering per segment,
  derivatives (`Samples`);
- `robctl.identify.structure`: generators and prior (`Structure`);
- `robctl.identify.conformance`: the LP/QP of eq. (36), by constraint
  generation with HiGHS;
- `robctl.identify.report`: the identified set, containment checks on the
  set itself, the report, the test-end table, the YAML file;
- `robctl.identify.fit`: `identify` and `identify_files`, the whole fit;
- `robctl.identify.api`: `identify_data`, ``robctl identify`` as a function
  (the package itself is callable as it: ``robctl.identify(paths, ...)``).

The spec's ``identification:`` step (collect data, fit, run) is
`robctl.pipeline.run_spec`, above the runner.
"""

from ..callmodule import make_callable
from .api import identify_data
from .conformance import (
    ConformanceProblem,
    ConformanceSolution,
    build_problem,
    conformance_objective,
    enforce_containment,
    solve_conformance,
)
from .data import (
    IngestedFile,
    Log,
    RawData,
    Samples,
    attach_ingest,
    estimate_derivatives,
    ingest,
    load_data,
    load_segments,
    prepare_samples,
    read_log,
    regressor_stack,
    resample_segment,
    resolve_data_robot,
)
from .fit import IdentificationResult, identify, identify_files
from .report import (
    check_conformance,
    containment,
    end_of_testing_table,
    identified_set,
    predicted_interval,
    write_uncertainty_yaml,
)
from .spec import DataOptions, DerivativeFilter, FitOptions, IdentificationSpec
from .structure import Structure, box_structure, load_structure, structure_from_set, structure_from_spec

__all__ = [
    "ConformanceProblem", "ConformanceSolution", "DataOptions", "DerivativeFilter", "FitOptions",
    "IdentificationResult", "IdentificationSpec", "IngestedFile", "Log", "RawData", "Samples", "attach_ingest", "Structure", "box_structure", "build_problem",
    "check_conformance", "conformance_objective", "containment", "end_of_testing_table", "enforce_containment",
    "estimate_derivatives", "identified_set", "identify", "identify_data", "identify_files", "ingest", "load_data",
    "load_segments", "load_structure", "read_log", "resample_segment",
    "predicted_interval", "prepare_samples", "regressor_stack", "resolve_data_robot", "solve_conformance",
    "structure_from_set", "structure_from_spec", "write_uncertainty_yaml",
]

make_callable(__name__, identify_data)
