"""Mutation testing of the laws, the bounds and the identification core (mutmut), one module at a time.

On demand, never in CI: each module is mutated in a scratch copy of the
repository (robctl/, tests/, robots/, experiments/, pyproject.toml) with its
own ``[tool.mutmut]`` section — ``only_mutate`` that module and
``pytest_add_cli_args_test_selection`` the tests that pin it (`MODULES`) — so
the checkout is never touched and modules do not share state. mutmut runs
under ``nice -n 19`` with ``--max-children`` workers. Printed per module:
mutants, killed (timeouts count as killed), survived, without tests, and the
score killed / (mutants − skipped); the survivors' names and diffs go to
``<scratch>/<module>-survivors.txt`` (with ``--keep``, also
``<scratch>/<module>/survivors.txt``: inspect one with ``mutmut show NAME``
in that folder). docs/testing.md says how to read them.

    python benchmarks/mutation.py [--module robctl/controllers/ia_id.py ...] [--children 1]
        [--scratch /tmp/robctl-mutation] [--keep]

The compiled kernels (robctl/kernels/compiled.py) run uncompiled here
(``NUMBA_DISABLE_JIT=1``), as the Python functions that mutmut rewrites.
Hypothesis tests run without shrinking here (profile ``mutation``, set in
tests/conftest.py through ``HYPOTHESIS_PROFILE``): a kill needs one failing
example, not the smallest one.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAW_TESTS = [
    "tests/controllers/test_printed_laws.py",
    "tests/controllers/test_defaults_pinned.py",
    "tests/test_contract.py",
]
CONTROLLER_TESTS = LAW_TESTS + [
    "tests/controllers/test_controller_inputs.py",
    "tests/cli/test_bad_input.py",
    "tests/controllers/test_hyperstable_law_details.py",
    "tests/controllers/test_base.py",
    "tests/controllers/test_law_details.py",
]  # fast: not the closed-loop suites
BOUND_TESTS = [
    "tests/test_bounds.py",
    "tests/test_bound_methods.py",
    "tests/test_properties.py",
    "tests/controllers/test_printed_laws.py",
]
# controllers/test_benchmark_controllers.py's offline-constant tests, not its closed-loop runs (half of its 8 s)
OFFLINE_BOUND_TESTS = [
    "tests/test_offline_bounds.py",
    "tests/controllers/test_constant_honesty.py",
    "tests/controllers/test_printed_laws.py",
] + [
    f"tests/controllers/test_benchmark_controllers.py::{name}"
    for name in (
        "test_sampled_terms_match_pinocchio_on_ur5_with_friction",
        "test_offline_constants_are_deterministic_and_bound_every_sample",
        "test_scalar_nominal_inertia_of_footnote_5_gives_alpha_below_one",
        "test_r_alpha_bounds_reproduce_seed_002_section_6_in_its_coordinates",
        "test_state_box_from_reference_and_its_errors",
    )
]
IDENTIFY_CORE_TESTS = [
    "tests/identification/test_conformance.py",
    "tests/identification/test_report.py",
    "tests/identification/test_containment.py",
    "tests/identification/test_identify.py",
]  # fast: small problems
IDENTIFY_TESTS = IDENTIFY_CORE_TESTS + [
    "tests/identification/test_bad_input.py",
    "tests/identification/test_bags.py",
    "tests/cli/test_show_debug_and_options.py",
]

MODULES: dict[str, list[str]] = {
    **{
        f"robctl/controllers/{name}.py": CONTROLLER_TESTS
        for name in (
            "ia_id",
            "ia_pb",
            "classical_robust",
            "r_alpha",
            "adaptive_sliding_mode",
            "spong_robust",
            "you_hall",
            "hyperstable",
            "slotine_li",
            "pd",
            "computed_torque",
            "rled_passivity_observer",
            "current_loop",
            "base",
        )
    },
    "robctl/controllers/__init__.py": [
        "tests/controllers/test_plugins.py",
        "tests/test_spec.py",
        "tests/cli/test_commands.py",
        "-k",
        "not two_worker and not external_scheduler",
    ],
    "robctl/controllers/plugins.py": [
        "tests/controllers/test_plugins.py",
        "tests/test_spec.py",
        "tests/test_contract.py",
        "-k",
        "not two_worker and not external_scheduler",
    ],  # no Dask cluster here
    "robctl/bounds.py": BOUND_TESTS,
    **{
        f"robctl/kernels/{name}.py": BOUND_TESTS + ["tests/kernels/test_kernels.py"]
        for name in ("zonotope_hull", "passivity_regressor", "tracking_errors")
    },
    "robctl/controllers/rled_adaptive_backstepping.py": CONTROLLER_TESTS
    + ["tests/controllers/test_rled_adaptive_backstepping.py"],
    "robctl/offline_bounds.py": OFFLINE_BOUND_TESTS,
    "robctl/identification/conformance.py": IDENTIFY_CORE_TESTS,
    "robctl/identification/report.py": IDENTIFY_CORE_TESTS,
    "robctl/identification/fit.py": IDENTIFY_TESTS,
}
COPIED = ["robctl", "tests", "robots", "experiments", "examples", "README.md"]  # examples/: the plugin tests
TIMEOUT_MULTIPLIER = 3.0
"""A mutant is a timeout (killed) after 2 × 3 × (its tests' time + 1 s) of CPU (mutmut's default 15 makes each
mutant that loops forever, e.g. in constraint generation, cost minutes)."""


def scratch_copy(folder: Path, module: str, tests: list[str], children: int) -> None:
    """A copy of the repository in ``folder`` whose pyproject mutates ``module`` against ``tests``."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, folder / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif source.exists():
            shutil.copy2(source, folder / name)
    text = (ROOT / "pyproject.toml").read_text()
    text = re.sub(r"\[tool\.mutmut\].*?(?=\n\[|\Z)", "", text, flags=re.DOTALL)
    selection = ", ".join(json.dumps(t) for t in tests)
    text += (
        f'\n[tool.mutmut]\nsource_paths = ["robctl/"]\nonly_mutate = [{json.dumps(module)}]\n'
        f'also_copy = ["robots/", "experiments/", "examples/", "README.md"]\n'
        f'pytest_add_cli_args = ["-q", "-x"]\npytest_add_cli_args_test_selection = [{selection}]\n'
        f"timeout_multiplier = {TIMEOUT_MULTIPLIER}\n"
    )
    (folder / "pyproject.toml").write_text(text)


def run_module(folder: Path, children: int) -> dict[str, int]:
    """mutmut run (niced) in ``folder``; the counts of ``mutmut export-cicd-stats``."""
    env = {
        **os.environ,
        "HYPOTHESIS_PROFILE": "mutation",
        "MPLBACKEND": "Agg",
        "PYTHONPATH": "",
        "NUMBA_DISABLE_JIT": "1",
    }  # the compiled kernels run as the Python that mutmut mutates
    mutmut = str(Path(sys.executable).with_name("mutmut"))
    subprocess.run(
        ["nice", "-n", "19", mutmut, "run", "--max-children", str(children)],
        cwd=folder,
        env=env,
        check=False,
        stdout=subprocess.DEVNULL,
    )
    subprocess.run([mutmut, "export-cicd-stats"], cwd=folder, env=env, check=True, stdout=subprocess.DEVNULL)
    stats = json.loads((folder / "mutants" / "mutmut-cicd-stats.json").read_text())
    results = subprocess.run(
        [mutmut, "results"], cwd=folder, env=env, check=True, capture_output=True, text=True
    ).stdout
    diffs = []
    for line in results.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if status == "survived":
            shown = subprocess.run(
                [mutmut, "show", name], cwd=folder, env=env, capture_output=True, text=True, check=False
            )
            diffs.append(
                f"## {name}\n"
                + "\n".join(
                    row for row in shown.stdout.splitlines() if row[:1] in "+-" and row[:3] not in ("+++", "---")
                )
            )
    (folder / "survivors.txt").write_text("\n\n".join(diffs) + "\n")
    return stats


def score(stats: dict[str, int]) -> float:
    """killed (timeouts included) / (mutants − skipped)."""
    total = stats.get("total", 0) - stats.get("skipped", 0)
    killed = stats.get("killed", 0) + stats.get("timeout", 0)
    return killed / total if total else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--module", action="append", help="module path (default: all of MODULES)")
    parser.add_argument("--children", type=int, default=1, help="mutmut workers (the machine is shared)")
    parser.add_argument("--scratch", type=Path, default=Path("/tmp/robctl-mutation"))
    parser.add_argument("--keep", action="store_true", help="keep the scratch copies")
    args = parser.parse_args()
    if not Path(sys.executable).with_name("mutmut").exists():
        sys.exit("mutmut is not installed in this environment: .venv/bin/pip install 'mutmut>=3.10,<4'")
    modules = args.module or list(MODULES)
    print(f"{'module':45s} {'mutants':>8s} {'killed':>7s} {'survived':>8s} {'no tests':>8s} {'score':>7s}")
    for module in modules:
        tests = MODULES.get(module, [])
        folder = args.scratch / module.replace("/", "_")
        scratch_copy(folder, module, tests or ["tests/"], args.children)
        stats = run_module(folder, args.children)
        killed = stats.get("killed", 0) + stats.get("timeout", 0)
        print(
            f"{module:45s} {stats.get('total', 0):8d} {killed:7d} {stats.get('survived', 0):8d} "
            f"{stats.get('no_tests', 0):8d} {score(stats):7.1%}",
            flush=True,
        )
        if not args.keep:
            shutil.copy2(folder / "survivors.txt", args.scratch / f"{module.replace('/', '_')}-survivors.txt")
            shutil.rmtree(folder)


if __name__ == "__main__":
    main()
