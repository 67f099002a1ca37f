"""Hostile and mistaken identification input: exit 2, one clear line, no traceback."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
import yaml

from robctl.identification import containment
from tests.helpers import PRIOR, refused, synthetic_csv


def test_nan_in_a_csv_is_refused_naming_the_line_and_column(cli, tmp_path):
    path = synthetic_csv(tmp_path / "d.csv", 1.0)
    lines = path.read_text().splitlines()
    cells = lines[9].split(",")
    cells[2] = "nan"  # line 10 of the file, column q2
    lines[9] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    message = refused(cli, path, "--robot", "planar2")
    assert "d.csv" in message and "line 10" in message and "q2" in message and "non-finite" in message


def test_inf_in_a_run_file_is_refused_naming_the_sample_and_joint(cli, run_file, tmp_path):
    bad = tmp_path / "bad.h5"
    shutil.copy(run_file, bad)
    with h5py.File(bad, "r+") as f:
        f["q_meas"][57, 1] = np.inf
    message = refused(cli, bad)
    assert "bad.h5" in message and "/q_meas" in message and "sample 57" in message and "joint2" in message


def test_nan_counts_as_outside_in_every_containment_figure():
    tau = np.zeros((4, 2))
    lower, upper = -np.ones((4, 2)), np.ones((4, 2))
    assert containment(tau, lower, upper)["contained_fraction"] == 1.0
    tau[1, 0] = np.nan
    upper[2, 1] = np.nan  # a NaN bound is not a bound either
    report = containment(tau, lower, upper)
    assert report["contained_fraction"] == 6 / 8
    assert report["samples_all_joints_inside"] == 2 / 4
    assert report["outside"] == [1, 1]
    assert report["max_excess"] == [np.inf, np.inf]


def test_a_structure_for_another_robot_is_refused(cli, tmp_path):
    data = synthetic_csv(tmp_path / "d.csv", 1.0)
    other = tmp_path / "ur5-spec.yaml"
    other.write_text(yaml.safe_dump({"robot": "ur5", "uncertainty": PRIOR}))
    message = refused(cli, data, "--robot", "planar2", "--structure", other)
    assert "ur5" in message and "planar2" in message


def test_the_same_file_twice_is_refused(cli, tmp_path):
    data = synthetic_csv(tmp_path / "d.csv", 1.0)
    assert "the same data as" in refused(cli, data, data, "--robot", "planar2")
    copy = tmp_path / "copy.csv"
    shutil.copy(data, copy)
    assert "the same data as" in refused(cli, data, copy, "--robot", "planar2")
    assert "held out" in refused(cli, data, "--validate", copy, "--robot", "planar2")


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_the_minimum_sample_count_is_checked_after_the_stride(cli, tmp_path):
    data = synthetic_csv(tmp_path / "d.csv", 1.0, rows=400)  # 200 samples after trimming 100 per end
    message = refused(cli, data, "--robot", "planar2", "--stride", "20")
    assert "10 samples left after stride 20" in message and "at least 20" in message
    assert cli("identify", data, "--robot", "planar2", "--stride", "5", "--test-end", "0").exit_code == 0


def test_an_unfinished_run_file_is_not_called_a_csv(cli, run_file, tmp_path):
    partial = tmp_path / "run.h5.partial"
    shutil.copy(run_file, partial)
    for args in ([partial], [partial, "--robot", "planar2"]):
        message = refused(cli, *args)
        assert "unfinished run file" in message and "CSV" not in message
