"""robctl.pipeline: a spec's identification step runs above the runner, then the controllers."""

from __future__ import annotations

import yaml
from conftest import small_spec
from test_identify import identification_spec

from robctl.pipeline import IdentificationOutcome, run_spec
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.spec import load_spec
from robctl.uncertainty import load_uncertainty_file


def test_run_spec_collects_fits_and_runs_with_the_identified_set(tmp_path):
    spec = identification_spec()
    spec["identification"]["plants"] = [{"payload": 1.0}, {"payload": 3.0}]
    spec["identification"]["validation_plants"] = 1
    path = tmp_path / "ident.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    result = run_spec(load_spec(path), out_dir=tmp_path / "runs")
    outcome = result.identification
    assert isinstance(outcome, IdentificationOutcome)
    assert [p.name.split("-20")[0] for p in outcome.train_files] == ["ident-identify-train1", "ident-identify-train2"]
    assert [p.name.split("-20")[0] for p in outcome.validation_files] == ["ident-identify-validation1"]
    assert all(p.is_file() for p in (*outcome.train_files, *outcome.validation_files, outcome.set_path))
    assert outcome.training_containment == outcome.report["training"]["contained_fraction"] == 1.0
    assert outcome.validation_containment == outcome.report["validation"]["contained_fraction"]
    # the controllers ran with the written set: the run file logs it as its uncertainty
    (run,) = result.runs
    assert run.status == "ok"
    logged = read_run(run.path).groups["uncertainty"]
    written = load_uncertainty_file(outcome.set_path, load_robot("planar2"))
    assert logged["theta_center"].tolist() == written.parameters.center.tolist()


def test_a_spec_without_identification_has_no_outcome(tmp_path, write_spec):
    result = run_spec(load_spec(write_spec(small_spec())), out_dir=tmp_path / "runs")
    assert result.identification is None and [r.status for r in result.runs] == ["ok"]


def test_a_campaign_of_an_identification_spec_is_refused(tmp_path, write_spec, cli):
    result = cli("run", write_spec(identification_spec()), "--samples", "2", "--out", tmp_path / "c")
    assert result.exit_code == 2
    assert "identification" in result.stderr and "Traceback" not in result.stderr
