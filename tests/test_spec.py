"""robctl.spec: composing and loading a spec, controller lists, --set overrides, error locations."""

from __future__ import annotations

import copy

import pytest
import yaml

from robctl.errors import SpecError
from robctl.spec import ExperimentSpec, load_spec, path_to_loc, spec_from_data
from tests.helpers import small_spec

# Line numbers below are those of this text.
TEXT = """\
name: lines
seed: 3
robot: planar2
trajectory:
  kind: sinusoid
  amplitude: [0.5, 0.4]
  omega: [2.0, 3.0]
  duration: 0.5
controller:
  kind: computed_torque
  kp: 400
  kd: 40
"""


def _load(write_spec, text: str = TEXT, overrides=None):
    return load_spec(write_spec(text), overrides)


def _error(write_spec, spec, overrides=None) -> SpecError:
    with pytest.raises(SpecError) as err:
        load_spec(write_spec(spec), overrides)
    return err.value


def test_load_spec_validates_and_remembers_where_it_came_from(write_spec, tmp_path):
    loaded = _load(write_spec)
    assert loaded.spec.name == "lines" and loaded.spec.seed == 3
    assert loaded.spec.controller.kind == "computed_torque" and loaded.spec.controller.kp == 400
    assert loaded.path == tmp_path / "spec.yaml" and loaded.base_dir == tmp_path.resolve()
    assert loaded.filename == str(tmp_path / "spec.yaml")
    assert loaded.data == yaml.safe_load(TEXT)
    # defaults fill the sections the file leaves out
    assert loaded.spec.sensors.dt == 0.001 and loaded.spec.simulation.epsilon == 0.01
    assert loaded.spec.nominal == "center" and loaded.spec.initial.q == "reference"


def test_exactly_one_of_controller_and_controllers(write_spec):
    both = small_spec(controllers=[{"kind": "pd"}])
    neither = small_spec(controller=None)
    for spec in (both, neither):
        assert "give exactly one of `controller:` or `controllers:`" in str(_error(write_spec, spec))
    with pytest.raises(SpecError, match="controllers"):
        load_spec(write_spec(small_spec(controller=None, controllers=[])))


def test_controller_list_in_order_with_display_names(write_spec):
    one = load_spec(write_spec(small_spec()))
    assert [c.display_name for c in one.spec.controller_list] == ["computed_torque"]
    many = load_spec(
        write_spec(
            small_spec(
                controller=None,
                controllers=[
                    {"kind": "pd", "kp": 10, "kd": 1, "label": "soft"},
                    {"kind": "pd", "kp": 100, "kd": 10},
                    {"kind": "computed_torque"},
                ],
            )
        )
    )
    assert [c.display_name for c in many.spec.controller_list] == ["soft", "pd", "computed_torque"]
    assert [c.kp for c in many.spec.controller_list[:2]] == [10, 100]


def test_a_kind_twice_needs_distinct_labels(write_spec):
    twice = [{"kind": "pd", "kp": 10}, {"kind": "pd", "kp": 20}]
    assert "distinct `label`s" in str(_error(write_spec, small_spec(controller=None, controllers=twice)))
    same = [{"kind": "pd", "kp": 10, "label": "a"}, {"kind": "pd", "kp": 20, "label": "a"}]
    assert "distinct `label`s" in str(_error(write_spec, small_spec(controller=None, controllers=same)))
    labelled = [{"kind": "pd", "kp": 10, "label": "a"}, {"kind": "pd", "kp": 20}]
    spec = load_spec(write_spec(small_spec(controller=None, controllers=labelled))).spec
    assert [c.display_name for c in spec.controller_list] == ["a", "pd"]


def test_disturbance_lists():
    base = small_spec()
    assert ExperimentSpec.model_validate(base).disturbance_list == []
    one = {"kind": "sinusoid", "amplitude": 0.5, "omega": 3.0}
    assert len(ExperimentSpec.model_validate({**base, "disturbance": one}).disturbance_list) == 1
    assert len(ExperimentSpec.model_validate({**base, "disturbance": [one, one]}).disturbance_list) == 2
    assert ExperimentSpec.model_validate({**base, "voltage_disturbance": one}).voltage_disturbance_list[0].omega == 3.0


@pytest.mark.parametrize(
    ("path", "loc"),
    [
        ("seed", ("seed",)),
        ("controller.kp", ("controller", "kp")),
        ("controllers[1].kp", ("controllers", 1, "kp")),
        ("trajectory.waypoints[2][0]", ("trajectory", "waypoints", 2, 0)),
        ("uncertainty.payload.mass.1", ("uncertainty", "payload", "mass", 1)),
    ],
)
def test_path_to_loc(path, loc):
    assert path_to_loc(path) == loc


def test_resolved_yaml_round_trips_to_the_same_spec(write_spec):
    loaded = _load(write_spec, overrides=["controller.kp=100", "sensors.dt=0.002"])
    data = yaml.safe_load(loaded.resolved_yaml)
    assert data == loaded.data
    again = spec_from_data(data, None, "<resolved>", loaded.base_dir)
    assert again.spec == loaded.spec
    assert again.resolved_yaml == loaded.resolved_yaml


def test_set_overrides_are_applied_and_the_file_is_not(write_spec, tmp_path):
    loaded = _load(write_spec, overrides=["controller.kp=100", "sensors.dt=0.002", "seed=9", "trajectory.omega[1]=4.5"])
    spec = loaded.spec
    assert (spec.controller.kp, spec.controller.kd, spec.sensors.dt, spec.seed) == (100, 40, 0.002, 9)
    assert spec.trajectory.omega == [2.0, 4.5]
    assert loaded.data["sensors"] == {"dt": 0.002}  # a default section created by --set
    assert "kp: 100" in loaded.resolved_yaml
    assert (tmp_path / "spec.yaml").read_text() == TEXT
    assert _load(write_spec).spec.controller.kp == 400  # later loads start from the file again


def test_spec_from_data_leaves_its_input_alone():
    data = small_spec()
    before = copy.deepcopy(data)
    loaded = spec_from_data(data, None, "<data>", None, ["controller.kp=7"])
    assert data == before and loaded.spec.controller.kp == 7


def test_a_bad_value_in_the_file_names_its_line(write_spec, tmp_path):
    err = _error(write_spec, TEXT.replace("seed: 3", "seed: -1"))
    assert (err.path, err.line, err.file) == ("seed", 2, str(tmp_path / "spec.yaml"))
    assert str(err).startswith(f"{tmp_path / 'spec.yaml'}:2: seed: ")
    err = _error(write_spec, TEXT.replace("  kp: 400\n", "  kp: 400\n  kpp: 1\n"))
    assert (err.path, err.line) == ("controller.kpp", 12)
    assert "did you mean 'kp'" in str(err)


def test_a_bad_value_from_set_is_marked_and_has_no_line(write_spec):
    err = _error(write_spec, TEXT, ["seed=-1"])
    assert err.path == "seed" and err.line is None
    assert str(err).endswith("(from --set)")
    err = _error(write_spec, TEXT, ["sensors.dt=0"])
    assert err.path == "sensors.dt" and str(err).endswith("(from --set)")


def test_locate_gives_file_lines_and_marks_set_values(write_spec, tmp_path):
    loaded = _load(write_spec, overrides=["controller.kp=100"])
    file = str(tmp_path / "spec.yaml")
    kd = loaded.locate(SpecError("too small", path="controller.kd"))
    assert (kd.file, kd.line, str(kd)) == (file, 12, f"{file}:12: controller.kd: too small")
    omega = loaded.locate(SpecError("bad", path="trajectory.omega[1]"))
    assert omega.line == 7
    kp = loaded.locate(SpecError("too small", path="controller.kp"))
    assert kp.line is None and str(kp) == f"{file}: controller.kp: too small (from --set)"
    located = SpecError("elsewhere", path="x", file="other.yaml", line=3)
    assert loaded.locate(located) is located  # an error that knows its place keeps it


def test_a_spec_must_be_a_mapping(write_spec):
    err = _error(write_spec, "- just\n- a list\n")
    assert err.line == 1 and "must be a YAML mapping" in err.message
    with pytest.raises(SpecError, match="must be a YAML mapping"):
        spec_from_data(["a"], None, "<data>", None)


def test_section_validators(write_spec):
    err = _error(write_spec, small_spec(actuators={"torque_limit": [10.0, -1.0]}))
    assert err.path == "actuators.torque_limit" and "positive" in err.message
    err = _error(write_spec, small_spec(name="no spaces"))
    assert err.path == "name"


def test_data_without_line_marks_gets_a_spec_error_not_a_crash():
    """`spec_from_data(data, None, ...)` (a notebook's dict): a schema error is a SpecError."""
    with pytest.raises(SpecError, match="give exactly one of"):
        spec_from_data(small_spec(controller=None), None, "<dict>", None)
    with pytest.raises(SpecError, match="did you mean 'kp'"):
        spec_from_data(small_spec(controller={"kind": "pd", "kpp": 1.0}), None, "<dict>", None)


def _spec_models() -> list[type]:
    """Every `SpecModel` subclass robctl defines (the spec, its sections, the controllers' parameters)."""
    import robctl.controllers  # the controllers' parameter models
    import robctl.identification.spec  # noqa: F401
    from robctl.schema import SpecModel

    found: list[type] = []
    todo = [SpecModel]
    while todo:
        for sub in todo.pop().__subclasses__():
            found.append(sub)
            todo.append(sub)
    return found


def test_every_spec_models_numbers_are_strict():
    """No field of any spec model keeps a lax ``float`` or ``int`` (which would read ``true`` as 1)."""
    from robctl.schema import strict_numbers

    models = _spec_models()
    assert len(models) > 30
    lax = [
        f"{cls.__qualname__}.{name}"
        for cls in models
        for name, field in cls.model_fields.items()
        if strict_numbers(field.annotation) is not field.annotation
    ]
    assert not lax


def test_a_plugins_parameters_refuse_a_boolean_for_a_number(write_spec):
    """A third-party `ControllerParams` subclass gets strict numbers without doing anything."""
    from typing import Literal

    from robctl.controllers.base import ControllerParams

    class GainParams(ControllerParams):
        kind: Literal["byo_gain"] = "byo_gain"
        gain: float = 1.0
        gains: list[float] | None = None
        steps: int = 1

    assert GainParams(gain=400, steps=3.0).gain == 400.0  # an int for a float, an integral float for an int
    for bad in ({"gain": True}, {"gains": [1.0, False]}, {"steps": True}, {"gain": "1.0"}):
        with pytest.raises(ValueError):
            GainParams.model_validate(bad)
    err = _error(write_spec, small_spec(controller={"kind": "pd", "kp": True, "kd": [1, False]}))
    assert (err.path, err.message) == ("controller.kp", "expected a number, not a boolean (got true)")
    assert any("controller.kd[1]: expected a number, not a boolean (got false)" in line for line in err.errors)
