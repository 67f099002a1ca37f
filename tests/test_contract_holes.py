"""Mistakes a plugin author can make, each caught by the contract through the real CLI.

Broken and correct third-party controllers live in tests/data/contract_holes.py
(put on sys.path): NaN after step 100, an incomplete reset, an abstract class —
each caught by ``robctl check-controller`` naming the check — and a correct
controller citing a paper (not a seed) that passes the whole contract. Also:
an abstract or unbuildable plugin is exit 2 naming ``controller.kind`` in
``validate`` and ``run``; an entry point named like a built-in is ignored and
warned; messages print verbatim (no Rich markup, no emoji codes);
did-you-mean knows plugin names and ``module:Class``.
"""

from __future__ import annotations

import importlib
import json
import sys
import types
from pathlib import Path

import pytest

from robctl import contract
from robctl.controllers import REGISTRY
from tests.helpers import ROOT

DATA = ROOT / "tests" / "data"
MODULE = "contract_holes"

SPEC = """\
name: holes
robot: planar2
uncertainty: {payload: {link: tool, mass: [0.0, 2.0]}}
trajectory: {kind: sinusoid, amplitude: [0.5, 0.4], omega: [2.0, 3.0], duration: 0.05}
controller:
  kind: KIND
"""
MARKUP = "[bold]x[/] :x: [/] raises:X:"
"""Text Rich would eat: a style tag, an emoji code, a closing tag."""


@pytest.fixture
def holes(monkeypatch, cli):
    """The CLI in this process with tests/data importable."""
    monkeypatch.syspath_prepend(str(DATA))
    return cli


def write(tmp_path: Path, kind: str, text: str = SPEC) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text.replace("KIND", f'"{kind}"'))
    return path


def checks_of(holes, target: str) -> dict[str, dict]:
    result = holes("check-controller", target, "--json")
    checks = {c["name"]: c for c in json.loads(result.stdout)["checks"]}
    return {"exit_code": result.exit_code, **checks}


def failing(checks: dict) -> set[str]:
    return {name for name, c in checks.items() if name != "exit_code" and not c["passed"] and not c["skipped"]}


# -- check-controller catches each broken controller, naming the check ------------------------------------


@pytest.mark.slow
def test_a_correct_third_party_controller_citing_a_paper_passes(holes):
    checks = checks_of(holes, f"{MODULE}:PaperPD")
    assert checks["exit_code"] == 0 and not failing(checks), checks
    assert {"instantiable", "outputs", "reset_reproduces", "cites_source"} <= set(checks)


@pytest.mark.slow
@pytest.mark.parametrize(
    "target, check, says",
    [
        ("LateNaN", "outputs", "step 100: non-finite command"),
        ("ForgetfulReset", "reset_reproduces", "reset kept state"),
        ("Abstract", "instantiable", "abstract class: compute not implemented"),
    ],
)
def test_check_controller_catches_a_broken_controller_naming_the_check(holes, target, check, says):
    checks = checks_of(holes, f"{MODULE}:{target}")
    assert checks["exit_code"] == 1
    assert failing(checks) == {check}, checks
    assert says in checks[check]["message"]
    table = holes("check-controller", f"{MODULE}:{target}")
    assert table.exit_code == 1
    assert any(check in line and "FAIL" in line for line in table.stdout.splitlines()), table.stdout


@pytest.mark.slow
def test_an_abstract_class_skips_the_checks_that_build_it(holes):
    checks = checks_of(holes, f"{MODULE}:Abstract")
    skipped = {name for name, c in checks.items() if name != "exit_code" and c["skipped"]}
    assert skipped == set(contract.CHECKS) - contract.WITHOUT_INSTANCE
    assert all(not checks[name]["passed"] for name in skipped)
    assert checks["params"]["passed"] and checks["cites_source"]["passed"]


@pytest.fixture
def plugins(monkeypatch) -> types.ModuleType:
    """tests/data/contract_holes.py, imported."""
    monkeypatch.syspath_prepend(str(DATA))
    return importlib.import_module(MODULE)


def test_the_horizon_is_a_few_hundred_steps_and_late_nan_fails_outputs(plugins):
    s = contract.subject(plugins.LateNaN)
    assert contract.horizon(s.exp) >= 300 > plugins.NAN_FROM_STEP
    with pytest.raises(contract.ContractError, match=f"step {plugins.NAN_FROM_STEP}: non-finite command"):
        contract.check_outputs(s)


def test_a_reset_that_forgets_late_state_fails_reset_reproduces(plugins):
    s = contract.subject(plugins.ForgetfulReset)
    assert plugins.INTEGRATE_FROM_S / s.exp.dt > contract.STEPS  # state that only a long first run builds
    with pytest.raises(contract.ContractError, match="reset kept state"):
        contract.check_reset_reproduces(s)
    contract.check_reset_reproduces(contract.subject(plugins.PaperPD))


# -- cites_source: any reference ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "doc",
    [
        "PD law (seed 001_061f90cfaac33ab3.txt, eq. (12)).",
        "From seeds/003_9cfbf1fee71bece6.txt §3.",
        "See doi:10.1109/TRO.2020.1234567 for the law.",
        "The law of arXiv:2101.01234, Theorem 2.",
        "Documented at https://example.org/papers/pd.pdf.",
        "Slotine and Li (1987), On the adaptive control of robot manipulators.",
        "Spong, 1992: robust control.",
        "As in Kelly et al., the gravity term is nominal.",
        "Robust PD.\n\nReferences\n----------\n.. [1] A book on robot control.",
    ],
)
def test_cites_source_accepts_any_reference(doc):
    contract.check_cites_source(_subject_with_doc(doc))


@pytest.mark.parametrize(
    "doc, says",
    [
        ("", "cites a source"),
        ("A PD controller with gravity compensation.", "cites a source"),
        ("In 2020 we wrote this controller.", "cites a source"),
        ("The PD law of seed 001.", "no equation or section"),
    ],
)
def test_cites_source_refuses_no_reference_and_a_seed_without_its_place(doc, says):
    with pytest.raises(contract.ContractError, match=says):
        contract.check_cites_source(_subject_with_doc(doc))


def _subject_with_doc(doc: str) -> contract.Subject:
    """A subject whose class (in a module without docstring) has docstring ``doc``."""
    from robctl.controllers.pd import PD

    module = types.ModuleType("cited_module")
    cls = type("Cited", (PD,), {"__doc__": doc, "__module__": module.__name__})
    sys.modules[module.__name__] = module
    return contract.Subject(cls, contract.experiment("planar2"))


# -- an abstract or unbuildable plugin is bad input naming the key --------------------------------------------


@pytest.mark.parametrize("command", ["validate", "run"])
def test_an_abstract_plugin_is_exit_2_naming_controller_kind(holes, tmp_path, command):
    spec = write(tmp_path, f"{MODULE}:Abstract")
    extra = ["--out", str(tmp_path / "runs")] if command == "run" else []
    result = holes(command, spec, *extra)
    assert result.exit_code == 2, result.stderr
    assert f"{spec}:6: controller.kind: '{MODULE}:Abstract' is an abstract class" in result.stderr
    assert "compute" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_a_plugin_whose_constructor_raises_is_exit_2_naming_controller_kind(holes, tmp_path):
    module = tmp_path / "raising_plugin.py"
    module.write_text(
        '"""Raises (Smith (2020))."""\nfrom contract_holes import PaperPD\n\n\n'
        "class Raises(PaperPD):\n    def __init__(self, params, ctx):\n"
        f"        raise TypeError({MARKUP!r})\n"
    )
    sys.path.insert(0, str(tmp_path))
    try:
        spec = write(tmp_path, "raising_plugin:Raises")
        for command, extra in (("validate", []), ("run", ["--out", str(tmp_path / "runs")])):
            result = holes(command, spec, *extra)
            assert result.exit_code == 2, result.stderr
            assert (
                f"{spec}:6: controller.kind: 'raising_plugin:Raises' cannot be built: TypeError: {MARKUP}"
                in result.stderr
            )
        checks = checks_of(holes, "raising_plugin:Raises")
        assert checks["exit_code"] == 1 and failing(checks) == {"instantiable"}
        assert f"raised TypeError: {MARKUP}" in checks["instantiable"]["message"]
    finally:
        sys.path.remove(str(tmp_path))


# -- an entry point named like a built-in ------------------------------------------------------------------------


def _install_entry_points(root: Path, name: str, points: dict[str, str]) -> None:
    """A dist-info under ``root`` registering ``points`` in the group robctl.controllers."""
    info = root / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[robctl.controllers]\n" + "".join(f"{k} = {v}\n" for k, v in points.items())
    )


@pytest.mark.slow  # the whole contract battery (check-controller pd)
def test_an_entry_point_named_like_a_built_in_is_ignored_with_a_warning(holes, tmp_path, monkeypatch):
    from robctl.controllers import available_controllers

    _install_entry_points(tmp_path, "byoctl", {"pd": f"{MODULE}:PaperPD", "holes_pd": f"{MODULE}:PaperPD"})
    monkeypatch.syspath_prepend(str(tmp_path))
    found = available_controllers()
    assert found["pd"] == REGISTRY["pd"].tags.description  # the built-in's, which is what runs
    assert found["holes_pd"].endswith(f"(plugin {MODULE}:PaperPD)")
    listed = holes("list", "controllers")
    assert listed.exit_code == 0
    pd_rows = [line for line in listed.stdout.splitlines() if [c.strip() for c in line.split("│")[1:2]] == ["pd"]]
    assert len(pd_rows) == 1 and REGISTRY["pd"].tags.description.split()[0] in pd_rows[0], listed.stdout
    assert (
        f"warning: entry point 'pd' = '{MODULE}:PaperPD' of distribution 'byoctl' in group "
        "'robctl.controllers' is ignored: 'pd' is a built-in controller kind"
    ) in listed.stderr
    validated = holes("validate", write(tmp_path, "pd"))  # the built-in, with the warning
    assert validated.exit_code == 0 and "warning: entry point 'pd'" in validated.stderr
    assert "entry point" not in holes("validate", write(tmp_path, "computed_torque")).stderr
    checked = holes("check-controller", "pd", "--json")
    assert "entry point 'pd'" in checked.stderr and "is ignored" in checked.stderr


# -- messages print verbatim -----------------------------------------------------------------------------------


def test_markup_and_emoji_codes_print_verbatim_in_errors(holes, tmp_path):
    key = MARKUP.replace(" ", "_")
    result = holes("validate", write(tmp_path, "pd", SPEC + f'  "{key}": 1\n'))
    assert result.exit_code == 2
    assert f"controller.{key}: unknown key '{key}'" in result.stderr
    assert "❌" not in result.stderr
    missing = holes("validate", write(tmp_path, f"no_such_module_{key}:X"))
    assert missing.exit_code == 2 and f"of controller 'no_such_module_{key}:X'" in missing.stderr


def test_markup_prints_verbatim_in_tables(holes, tmp_path, monkeypatch):
    _install_entry_points(tmp_path, "marked", {"marked_pd": f"{MODULE}:Marked"})
    monkeypatch.syspath_prepend(str(tmp_path))
    listed = holes("list", "controllers")
    assert f"PD {MARKUP}" in listed.stdout and "❌" not in listed.stdout
    label = "run [b]1[/b] :x:"
    spec = write(tmp_path, "pd", SPEC + f'  label: "{label}"\n')
    ran = holes("run", spec, "--out", tmp_path / "runs")
    assert ran.exit_code == 0, ran.stderr
    assert label in ran.stdout and "❌" not in ran.stdout + ran.stderr


def test_tagged_and_styled_text_is_never_parsed():
    from rich.console import Console

    from robctl.cli.common import styled, tagged

    console = Console(width=200, highlight=False, markup=False, emoji=False)
    with console.capture() as captured:
        console.print(tagged("error:", MARKUP))
        console.print(styled(MARKUP, "green"))
    assert captured.get() == f"error: {MARKUP}\n{MARKUP}\n"


# -- did-you-mean --------------------------------------------------------------------------------------------------


def test_did_you_mean_knows_module_class_and_plugin_names(holes, tmp_path, monkeypatch):
    dotted = holes("validate", write(tmp_path, f"{MODULE}.PaperPD"))
    assert dotted.exit_code == 2
    assert f"controller.kind: unknown kind '{MODULE}.PaperPD' (did you mean '{MODULE}:PaperPD'?" in dotted.stderr
    _install_entry_points(tmp_path, "named", {"holes_paper_pd": f"{MODULE}:PaperPD"})
    monkeypatch.syspath_prepend(str(tmp_path))
    typo = holes("validate", write(tmp_path, "holes_paper_pdd"))
    assert typo.exit_code == 2
    assert (
        "spec.yaml:6: controller.kind: unknown kind 'holes_paper_pdd' (did you mean 'holes_paper_pd'?)" in typo.stderr
    )
    assert "(did you mean 'pd'?)" in holes("validate", write(tmp_path, "pdd")).stderr
    target = holes("check-controller", f"{MODULE}.PaperPD")
    assert target.exit_code == 2 and f"did you mean '{MODULE}:PaperPD'?" in target.stderr


def test_an_unknown_kind_from_set_says_so(holes, tmp_path):
    result = holes("validate", write(tmp_path, "pd"), "--set", "controller.kind=pdd")
    assert result.exit_code == 2
    assert "controller.kind: unknown kind 'pdd' (did you mean 'pd'?) (from --set)" in result.stderr


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_every_built_in_is_instantiable(kind):
    contract.check_instantiable(contract.subject(REGISTRY[kind]))


def test_check_controller_of_an_unknown_kind_suggests_a_built_in(holes):
    result = holes("check-controller", "computed_torqe")
    assert (
        result.exit_code == 2
        and "TARGET: unknown kind 'computed_torqe' (did you mean 'computed_torque'?)" in result.stderr
    )
