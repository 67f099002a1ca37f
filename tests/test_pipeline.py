"""robctl.pipeline: a spec's identification step runs above the runner, then the controllers."""

from __future__ import annotations

import pytest
import yaml

from robctl.errors import SpecError
from robctl.pipeline import IdentificationOutcome, run_spec
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.spec import load_spec
from robctl.uncertainty import load_uncertainty_file
from tests.helpers import identification_spec, small_spec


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


def _collection_inputs(tmp_path, **identification):
    """An identification spec (planar2, one short lap) written to a file and loaded."""
    spec = identification_spec()
    spec["identification"].update({"plants": [{"payload": 1.0}], "validation_plants": 0, **identification})
    spec["identification"]["excitation"]["base_frequency"] = 2.0  # one 0.5 s lap
    path = tmp_path / "ident.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return load_spec(path)


def test_a_collection_spec_is_derived_from_the_validated_spec(tmp_path):
    """collection_spec: the excitation repeated, the driving controller and the plan's sensors and plant,
    and a ``resolved_yaml`` that reads back to the same spec."""
    from robctl.pipeline import collection_spec
    from robctl.spec import spec_from_data

    loaded = _collection_inputs(tmp_path, repeats=3, sensors={"dt": 0.002, "torque_noise": 0.01})
    spec, ident = loaded.spec, loaded.spec.identification
    sub = collection_spec(loaded, ident.plants[0], 12345, "<collection>")
    assert sub.spec.trajectory.repeat == 3 and sub.spec.trajectory.base_frequency == 2.0
    assert sub.spec.controller == ident.controller and sub.spec.controllers is None
    assert sub.spec.sensors == ident.sensors and sub.spec.plant == ident.plants[0]
    assert (sub.spec.seed, sub.spec.name, sub.spec.identification) == (12345, "ident-identify", None)
    assert sub.spec.initial == type(spec.initial)() and sub.spec.simulation.duration is None
    assert sub.spec.uncertainty == spec.uncertainty and sub.spec.robot == spec.robot
    again = spec_from_data(yaml.safe_load(sub.resolved_yaml), None, "<again>", loaded.base_dir)
    assert again.spec == sub.spec
    assert "identification" not in sub.data and "controllers" not in sub.data
    assert spec.trajectory.kind == "sinusoid" and spec.identification.repeats == 3  # the spec is untouched


def test_the_identification_step_reads_the_validated_spec_not_the_yaml(tmp_path):
    """The step works from the spec models alone: a LoadedSpec without raw data collects the same data."""
    from robctl.experiment import build_experiment
    from robctl.pipeline import collect_data

    loaded = _collection_inputs(tmp_path, plants=[{"payload": 1.0}, "random"])
    bare = loaded.model_copy(update={"data": {}})
    (first, second), (bare_first, bare_second) = (
        collect_data(build_experiment(spec), spec.spec.identification.plants, "train", tmp_path / name)
        for spec, name in ((loaded, "yaml"), (bare, "bare"))
    )
    for a, b in ((first, bare_first), (second, bare_second)):
        ra, rb = read_run(a, series=True), read_run(b, series=True)
        for name in ("q", "tau_meas", "q_meas"):
            assert ra.series[name].tolist() == rb.series[name].tolist()
    recorded = read_run(second).attrs["spec_yaml"]
    assert "plant: random" in recorded and "repeat" in recorded


@pytest.mark.parametrize(("own_sensors", "path"), [(True, "identification.sensors.dt"), (False, "sensors.dt")])
def test_a_collection_error_names_the_key_it_comes_from(tmp_path, own_sensors, path):
    """A sample time longer than the excitation: the plan's sensors when it has them, else the spec's."""
    if own_sensors:
        loaded = _collection_inputs(tmp_path, sensors={"dt": 5.0})
    else:
        spec = identification_spec()
        spec["sensors"]["dt"] = 10.0  # the excitation lap is 4 s
        spec["trajectory"]["duration"] = 40.0
        spec["identification"].update(plants=[{"payload": 1.0}], validation_plants=0)
        file = tmp_path / "ident.yaml"
        file.write_text(yaml.safe_dump(spec, sort_keys=False))
        loaded = load_spec(file)
    with pytest.raises(SpecError, match="shorter than one sample") as err:
        run_spec(loaded, out_dir=tmp_path / "runs")
    assert err.value.path == path and err.value.line is not None
    assert "identification (train plant 1/1)" in err.value.message
