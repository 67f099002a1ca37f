"""Prismatic joints in their units: m, m/s, N, N·s/m, kg everywhere a per-joint quantity appears.

A planar2-like arm whose second joint slides (``prism2``, written here):
the run file's per-joint units (``joint_units``, ``joint_types``, xarray's
``joint_type``), the summary table's unit column, the plots' joint axes and
the identification report's parameter units. Rotational robots keep their
units strings, attributes and data.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

import robctl
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.units import JointUnits, joint_unit, joint_units_text
from tests.helpers import prism2_spec, write_prism2


@pytest.fixture(scope="module")
def prism_run(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("prism2")
    [result] = robctl.run(write_prism2(directory, prism2_spec(duration=1.5)), out=directory / "runs")
    assert result.status == "ok"
    return result.path


@pytest.fixture(scope="module")
def planar2_run(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("planar2")
    spec = directory / "spec.yaml"
    spec.write_text(
        yaml.safe_dump(
            {
                "name": "rot",
                "seed": 1,
                "robot": "planar2",
                "uncertainty": {"payload": {"link": "tool", "mass": [0, 5]}},
                "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.05},
                "sensors": {"dt": 0.001},
                "controller": {"kind": "computed_torque"},
            }
        )
    )
    [result] = robctl.run(spec, out=directory / "runs")
    return result.path


def test_joint_unit_maps_every_rotational_unit_of_a_prismatic_joint():
    assert [
        joint_unit(u, "prismatic")
        for u in ("rad", "rad/s", "rad/s^2", "N*m", "N·m", "N*m*s/rad", "N·m·s/rad", "kg*m^2", "N·m/s", "s", "A")
    ] == ["m", "m/s", "m/s^2", "N", "N", "N*s/m", "N·s/m", "kg", "N/s", "s", "A"]
    for kind in ("revolute", "continuous"):
        assert joint_unit("N*m*s/rad", kind) == "N*m*s/rad" and joint_unit("rad", kind) == "rad"
    assert JointUnits.of("prismatic") == JointUnits("m", "m/s", "m/s^2", "N", "N*s/m", "N/m", "kg")
    assert JointUnits.of("revolute") == JointUnits("rad", "rad/s", "rad/s^2", "N*m", "N*m*s/rad", "N*m/rad", "kg*m^2")
    assert joint_units_text("rad", ["revolute", "prismatic"]) == "rad, m"
    assert joint_units_text("rad", ["prismatic"]) == "m" and joint_units_text("N·m", ["revolute"] * 3) == "N·m"


def test_robot_gives_each_joint_its_type_units_and_limits(tmp_path):
    write_prism2(tmp_path)
    robot = load_robot(str(tmp_path / "prism2.urdf"))
    assert robot.joint_types == ["revolute", "prismatic"]
    assert [u.position for u in robot.joint_units] == ["rad", "m"]
    assert [u.effort for u in robot.joint_units] == ["N*m", "N"]
    assert [u.armature for u in robot.joint_units] == ["kg*m^2", "kg"]  # the reflected mass
    np.testing.assert_array_equal(robot.position_limit[0], [-3.0, -0.5])
    np.testing.assert_array_equal(robot.position_limit[1], [3.0, 0.5])
    planar2 = load_robot("planar2")
    assert planar2.joint_types == ["revolute", "revolute"] and planar2.joint_units[0].velocity == "rad/s"


def test_run_file_stores_per_joint_units_and_xarray_shows_them(prism_run):
    run = read_run(prism_run)
    assert run.attrs["joint_types"] == ["revolute", "prismatic"]
    for name, units in (
        ("q", ["rad", "m"]),
        ("dq", ["rad/s", "m/s"]),
        ("ddq_des", ["rad/s^2", "m/s^2"]),
        ("tau", ["N*m", "N"]),
        ("tau_meas", ["N*m", "N"]),
        ("controller/e", ["rad", "m"]),
    ):
        assert run.joint_units[name] == units, name
        assert run.units[name] == ", ".join(units), name
    assert run.units["time"] == "s" and "time" not in run.joint_units
    ds = robctl.open_run(prism_run)
    assert list(ds.q.attrs["joint_units"]) == ["rad", "m"] and "units" not in ds.q.attrs  # no one unit: CF-honest
    assert list(ds.joint_type.values) == ["revolute", "prismatic"] and ds.joint_type.dims == ("joint",)
    assert list(robctl.open_run(prism_run, group="controller").e.attrs["joint_units"]) == ["rad", "m"]


def test_summary_table_shows_m_and_n_for_the_prismatic_joint(prism_run, cli):
    result = cli("show", prism_run)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()

    def row(label: str) -> str:
        return next(line for line in lines if line.strip().startswith(label))

    assert row("RMS |e_i| per joint").split()[-2:] == ["rad,", "m"]
    assert row("shoulder").split()[1] == "rad" and row("slide").split()[1] == "m"
    torque_rows = [line.split() for line in lines if line.strip().startswith(("slide", "shoulder"))]
    assert ["slide", "N"] in [r[:2] for r in torque_rows] and ["shoulder", "N·m"] in [r[:2] for r in torque_rows]
    assert row("RMS ‖e‖").split()[2:4] == ["rad,", "m"]
    summary = json.loads(cli("show", prism_run, "--json").stdout)
    assert summary["summary"]["joint_types"] == ["revolute", "prismatic"]


def test_plot_axes_of_a_prismatic_joint_are_in_m_and_n(prism_run):
    from robctl.plots import joint_figure, torque_figure, tracking_error_figure

    run = read_run(prism_run, series=True)
    labels = [ax.get_ylabel() for ax in joint_figure([run], ["ct"]).axes]
    assert any(label.endswith("slide [m]") for label in labels) and any("shoulder [rad]" in x for x in labels)
    labels = [ax.get_ylabel() for ax in torque_figure([run], ["ct"]).axes]
    assert any(label.endswith("slide [N]") for label in labels) and any("shoulder [N·m]" in x for x in labels)
    labels = [ax.get_ylabel() for ax in tracking_error_figure([run], ["ct"]).axes]
    assert labels[0] == "‖e‖ [rad, m]" and any(label.endswith("slide [m]") for label in labels)


@pytest.fixture(scope="module")
def prism_identified(prism_run):
    return robctl.identify(prism_run, robot=str(prism_run.parent.parent / "prism2.urdf"), cutoff_hz=20.0)


def test_identification_reports_prismatic_parameters_in_kg_n_s_per_m_and_n(prism_identified):
    result = prism_identified
    units = {row["parameter"]: row["unit"] for row in result.report["generators"]}
    assert units["slide.armature"] == "kg" and units["slide.viscous"] == "N*s/m" and units["slide.coulomb"] == "N"
    assert units["shoulder.armature"] == "kg*m^2" and units["shoulder.viscous"] == "N*m*s/rad"
    assert units["shoulder.coulomb"] == "N*m"
    assert result.report["effort_units"] == ["N*m", "N"]


def test_identify_tables_name_n_for_the_prismatic_joint(prism_identified):
    from rich.console import Console

    from robctl.cli.identify import _joint_table

    console = Console(width=200, record=True)
    console.print(_joint_table(prism_identified.report))
    text = console.export_text()
    assert "slide [N]" in text and "shoulder [N·m]" in text and "disturbance d, N·m, N" in text


def test_rotational_robots_keep_their_units_and_attributes(planar2_run, cli):
    run = read_run(planar2_run, series=True)
    assert run.units["q"] == "rad" and run.units["tau"] == "N*m" and run.units["dq_des"] == "rad/s"
    assert run.units["controller/e"] == "rad" and not run.joint_units
    assert "joint_types" not in run.attrs and "joint_types" not in run.summary
    with h5py.File(planar2_run) as f:
        assert f["q"].attrs["units"] == "rad" and "joint_units" not in f["q"].attrs
        assert f["q"].dtype == np.float64
    ds = robctl.open_run(planar2_run)
    assert "joint_type" not in ds.coords
    out = cli("show", planar2_run).stdout
    assert " m " not in out and "N·m" in out
