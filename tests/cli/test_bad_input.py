"""Bad input to every command: exit code 2, one short screen naming the field or file, never a traceback.

(Broken spec sections are in tests/cli/test_commands.py, mismatched plants
and trajectories in tests/test_compare.py; this file covers the rest: wrong files
for each command, bad controller values per controller kind, campaign
options, and the ``--set`` paths into sections a spec leaves at defaults.)
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import pytest
import yaml
from typer.testing import CliRunner

from robctl.controllers import REGISTRY
from tests.helpers import small_spec

MAX_LINES = 20

GAINS = {  # the gains of each controller kind that must be positive (non-negative for pd), per joint
    "adaptive_sliding_mode": ["Lambda", "Q"],
    "classical_robust": ["kp", "kd"],
    "computed_torque": ["kp", "kd"],
    "hyperstable": ["kp", "kd"],
    "ia_id": ["kp", "kd"],
    "ia_pb": ["k_r"],
    "pd": ["kp", "kd"],
    "r_alpha": ["Lambda", "Q"],
    "rled_adaptive_backstepping": ["p", "k0", "k1", "k2"],
    "rled_passivity_observer": ["p", "k0", "kd", "k2"],
    "slotine_li": ["Lambda", "K"],
    "spong_robust": ["Lambda", "K"],
    "you_hall": ["K", "epsilon"],
}
FAST = {"classical_robust": {"samples": 500}, "r_alpha": {"samples": 500}, "hyperstable": {"bound_samples": 20}}
BAD_VALUES = {"negative": lambda n: "-1", "NaN": lambda n: ".nan", "per-joint length": lambda n: str([1.0] * (n + 1))}


def flat(text: str) -> str:
    """Text without whitespace and box drawing (click's error panel wraps long paths)."""
    return re.sub(r"[\s│╭╮╰╯─]+", "", text)


def assert_bad_input(result, *names: str) -> None:
    """Exit 2, a short stderr naming each of ``names``, nothing on stdout, no traceback."""
    err = result.stderr
    assert result.exit_code == 2, (result.exit_code, err, result.stdout)
    assert "Traceback" not in err + result.stdout and result.stdout == ""
    assert 0 < len(err.splitlines()) <= MAX_LINES, err
    for name in names:
        assert flat(name) in flat(err), (name, err)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A finished run file, a spec, and files that are neither (module-scoped: one short run)."""
    tmp = tmp_path_factory.mktemp("bad_input")
    spec = small_spec(trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.05})
    spec_path = tmp / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(spec, sort_keys=False))
    from robctl.cli import app

    result = CliRunner().invoke(app, ["run", str(spec_path), "--out", str(tmp / "runs"), "--json"])
    assert result.exit_code == 0, result.stderr
    run = Path(json.loads(result.stdout)["runs"][0]["file"])
    (tmp / "notes.txt").write_text("robot: [planar2\n")
    (tmp / "binary.yaml").write_bytes(b"\x00\x01\x02binary")
    (tmp / "garbage.h5").write_text("not hdf5 at all\n")
    (tmp / "truncated.h5").write_bytes(run.read_bytes()[:4000])
    with h5py.File(tmp / "foreign.h5", "w") as f:  # valid HDF5, not a robctl run
        f["x"] = [1.0, 2.0]
        f.attrs["status"] = "ok"
    (tmp / "emptydir").mkdir()
    return {
        "run": run,
        "spec": spec_path,
        "notes": tmp / "notes.txt",
        "binary": tmp / "binary.yaml",
        "garbage": tmp / "garbage.h5",
        "truncated": tmp / "truncated.h5",
        "foreign": tmp / "foreign.h5",
        "dir": tmp / "emptydir",
        "missing": tmp / "missing.yaml",
        "missing_h5": tmp / "missing.h5",
    }


# -- files that are not what the command reads -------------------------------------------


@pytest.mark.parametrize(
    ("command", "which"),
    [
        ("run", "missing"),
        ("run", "dir"),
        ("run", "notes"),
        ("run", "binary"),
        ("run", "run"),
        ("compare", "dir"),
        ("validate", "missing"),
        ("validate", "run"),
        ("show", "spec"),
        ("show", "missing_h5"),
        ("show", "truncated"),
        ("show", "garbage"),
        ("show", "foreign"),
        ("show", "dir"),
        ("plot", "garbage"),
        ("plot", "foreign"),
        ("plot", "spec"),
        ("plot", "missing_h5"),
    ],
)
def test_wrong_file_names_the_file(command, which, files, cli):
    assert_bad_input(cli(command, files[which]), files[which].name)


@pytest.mark.parametrize("which", ["garbage", "foreign", "truncated", "notes"])
def test_compare_with_one_non_run_file(which, files, cli):
    assert_bad_input(cli("compare", files["run"], files[which]), files[which].name)


def test_run_on_a_run_file_says_so(files, cli):
    assert_bad_input(cli("run", files["run"]), "an HDF5 file", "robctl show")


def test_plot_with_one_non_run_file(files, cli):
    assert_bad_input(cli("plot", files["run"], files["foreign"]), "foreign.h5", "not a robctl run file")


def test_foreign_hdf5_is_called_what_it_is(files, cli):
    """Not 'different plants' (compare) or a KeyError (plot): the file is not a run file."""
    for args in (("show", files["foreign"]), ("compare", files["run"], files["foreign"], "--allow-different")):
        assert_bad_input(cli(*args), "foreign.h5: not a robctl run file")


# -- bad controller values, per kind -----------------------------------------------------


def test_gain_table_covers_the_registry():
    assert set(GAINS) == set(REGISTRY)
    for kind, names in GAINS.items():
        assert set(names) <= set(REGISTRY[kind].Params.model_fields), kind


def _controller_spec(kind: str, tmp_path: Path) -> tuple[Path, int]:
    """A short valid spec for ``kind`` on its natural robot, and the robot's joint count."""
    from robctl.contract import SPECS
    from tests.helpers import robot_for

    robot = robot_for(kind)
    spec = dict(SPECS[robot], controller={"kind": kind, **FAST.get(kind, {})})
    path = tmp_path / f"{kind}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path, 1 if robot == "rled1" else 2


@pytest.mark.parametrize("kind", sorted(GAINS))
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_controller_spec_is_valid_before_breaking_it(kind, cli, tmp_path):
    path, _ = _controller_spec(kind, tmp_path)
    result = cli("validate", path)
    assert result.exit_code == 0, result.stderr


@pytest.mark.parametrize("case", sorted(BAD_VALUES))
@pytest.mark.parametrize(("kind", "field"), [(k, f) for k in sorted(GAINS) for f in GAINS[k]])
def test_bad_controller_value_names_the_field(kind, field, case, cli, tmp_path):
    path, n = _controller_spec(kind, tmp_path)
    result = cli("validate", path, "--set", f"controller.{field}={BAD_VALUES[case](n)}")
    assert_bad_input(result, f"controller.{field}", "(from --set)")


def test_constructor_errors_say_where_the_value_came_from(cli, write_spec):
    """A value only the constructor rejects: the YAML line when it is in the file, ``(from --set)`` when not."""
    in_file = cli("validate", write_spec(small_spec(controller={"kind": "computed_torque", "kp": -1})))
    assert_bad_input(in_file, "controller.kp", "gains must be positive")
    assert re.search(r"spec\.yaml:\d+: controller\.kp", in_file.stderr) and "(from --set)" not in in_file.stderr
    overridden = cli("validate", write_spec(small_spec()), "--set", "controller.kp=-1")
    assert_bad_input(overridden, "controller.kp: gains must be positive (from --set)")


@pytest.mark.parametrize(
    ("controller", "field"),
    [
        ({"kind": "you_hall", "adaptive": True, "c": [1.0, 2.0, 3.0]}, "controller.c"),
        ({"kind": "you_hall", "adaptive": False, "c": [1.0, 2.0, 3.0], "P_s": [1.0, 1.0, 1.0]}, "controller.P_s"),
        ({"kind": "you_hall", "adaptive": False, "c": [1.0, 2.0, 3.0], "c_hat0": [0.0, 0.0, 0.0]}, "controller.c_hat0"),
    ],
)
def test_parameters_the_variant_ignores_are_refused(controller, field, cli, write_spec):
    """A value typed in but unused by the chosen variant is an error, not silently dropped."""
    assert_bad_input(cli("validate", write_spec(small_spec(controller=controller))), field, "only used")


# -- --set into sections the spec leaves at their defaults -------------------------------


def test_set_reaches_sections_the_spec_omits(cli, write_spec):
    data = small_spec()  # no sensors:, simulation:, actuators: sections
    del data["seed"]
    spec = write_spec(data)
    result = cli("validate", spec, "--set", "sensors.dt=0.002", "--set", "simulation.duration=0.1")
    assert result.exit_code == 0, result.stderr
    assert "50 samples at 0.002 s" in result.stderr
    assert_bad_input(cli("validate", spec, "--set", "sensorz.dt=0.002"), "sensorz", "did you mean 'sensors'")
    assert_bad_input(cli("validate", spec, "--set", "sensors.dtt=0.002"), "sensors.dtt", "(from --set)")
    assert_bad_input(cli("validate", spec, "--set", "actuators.torque_limit=-1"), "actuators.torque_limit")
    assert_bad_input(cli("validate", spec, "--set", "seed.x=1"), "'seed' is not in the spec", "--set seed=")
    # an omitted None section is not created empty: no uncertainty (the sidecar's set) ≠ an empty one
    del data["uncertainty"]
    bare = write_spec(data, "bare.yaml")
    assert_bad_input(cli("validate", bare, "--set", "uncertainty.disturbance.bound=0.1"), "--set uncertainty=")
    data["controllers"] = [data.pop("controller")]
    listed = write_spec(data, "listed.yaml")
    assert_bad_input(cli("validate", listed, "--set", "controller.kp=1"), "did you mean 'controllers'")


# -- campaign options ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--samples", "0"], ["--samples"]),
        (["--samples", "many"], ["--samples"]),
        (["--workers", "0"], ["--workers"]),
        (["--plants", "nonsense"], ["--plants", "nonsense"]),
        (["--sweep", "controller.kp"], ["--sweep", "KEY.PATH=V1,V2"]),
        (["--sweep", "controller.kp="], ["--sweep"]),
        (["--sweep", "controller.kp=1,,2"], ["--sweep", "empty value"]),
        (["--sweep", "controller.kp=[1,2"], ["--sweep controller.kp=[1,2", "invalid YAML"]),
        (["--sweep", "controller.kpp=1,2"], ["--sweep", "did you mean 'kp'"]),
        (["--sweep", "controller.kp=.nan,2"], ["--sweep", "controller.kp"]),
    ],
)
def test_bad_campaign_options(args, names, files, cli, tmp_path):
    result = cli("run", files["spec"], "--out", tmp_path, *args)
    assert_bad_input(result, *names)
    assert not list(tmp_path.rglob("*.h5")), "nothing runs on bad options"


def test_resume_needs_a_campaign_directory(files, cli, tmp_path):
    assert_bad_input(cli("run", files["spec"], "--resume", files["dir"]), "campaign.json")
    assert_bad_input(cli("run", files["spec"], "--resume", tmp_path / "nowhere"), "--resume", "nowhere")
    assert_bad_input(cli("run", files["spec"], "--resume", files["spec"]), "--resume")


@pytest.mark.parametrize("command", ["run", "compare", "plot"])
def test_output_directory_that_is_a_file(command, files, cli, tmp_path):
    inputs = [files["spec"]] if command == "run" else [files["run"]]
    if command == "compare":  # two distinct files of the same run (the same file twice is refused)
        inputs.append(tmp_path / "copy.h5")
        inputs[-1].write_bytes(files["run"].read_bytes())
    option = "--plot" if command == "compare" else "--out"
    assert_bad_input(cli(command, *inputs, option, files["notes"]), option, "is a file")
    under = cli(command, *inputs, option, files["notes"] / "sub")
    assert_bad_input(under, "Not a directory", "notes.txt")


# -- list ---------------------------------------------------------------------------------


def test_list_with_a_bad_word(cli):
    assert_bad_input(cli("list", "controlers"), "controlers", "controllers", "robots", "trajectories")
    assert_bad_input(cli("list"), "controllers")


# -- what a good file shows (found by hand, kept) --------------------------------------------


def test_show_repeats_the_run_summary_in_the_same_order(files, cli):
    shown = cli("show", files["run"]).stdout
    lines = shown.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("status"))
    heads = [line for line in lines[start:] if not line.startswith("   ")]  # per-joint sub-rows are indented
    rows = [re.split(r"\s{2,}", line.strip())[0] for line in heads[:6]]
    assert rows == [
        "status",
        "RMS ‖e‖",
        "RMS |e_i| per joint",
        "max ‖e‖",
        "max |e_i| per joint",
        "RMS ‖e‖ after settling",
    ], rows
