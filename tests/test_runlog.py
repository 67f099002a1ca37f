"""robctl.runlog: the partial file, row flushes, the atomic finish, unique names, read-back of values and units."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from robctl.errors import RunFileError
from robctl.runlog import REQUIRED_SERIES, RunWriter, Series, read_run, unique_path

N_JOINTS, ROWS = 2, 10
UNITS = {"time": "s", "q": "rad", "dq": "rad/s", "ddq_des": "rad/s^2", "tau": "N*m"}


def _layout() -> dict[str, Series]:
    """Every required series plus a matrix-valued controller signal."""
    layout = {name: Series(() if name == "time" else (N_JOINTS,), UNITS.get(name, "rad")) for name in REQUIRED_SERIES}
    layout["controller/P"] = Series((N_JOINTS, N_JOINTS), "1")
    return layout


def _writer(path, rows: int = ROWS, seed: int = 0) -> RunWriter:
    """A writer whose buffers hold distinct random rows (time: 0, 0.1 … s)."""
    writer = RunWriter(
        path,
        rows,
        _layout(),
        {"controller": "pd", "n_joints": N_JOINTS, "seed": seed},
        {"plant": {"theta": np.arange(3.0)}},
    )
    rng = np.random.default_rng(seed)
    for buf in writer.buffers.values():
        buf[:] = rng.normal(size=buf.shape)
    writer.buffers["time"][:] = np.arange(rows) * 0.1
    return writer


def _units(path) -> dict[str, str]:
    """The unit attribute of every dataset (``units``, the CF name, or ``unit``)."""
    units = {}
    with h5py.File(path, "r") as f:
        f.visititems(
            lambda name, obj: (
                units.__setitem__(name, obj.attrs.get("units", obj.attrs.get("unit")))
                if isinstance(obj, h5py.Dataset) and ("units" in obj.attrs or "unit" in obj.attrs)
                else None
            )
        )
    return {k: v.decode() if isinstance(v, bytes) else str(v) for k, v in units.items()}


def test_a_run_is_written_as_partial_and_renamed_when_it_finishes(tmp_path):
    writer = _writer(tmp_path / "run.h5")
    assert writer.partial == tmp_path / "run.h5.partial" and writer.partial.exists()
    assert not (tmp_path / "run.h5").exists()
    with pytest.raises(RunFileError, match="still being written"):
        read_run(writer.partial)
    final = writer.finish("ok", ROWS, {"wall_time_s": 0.5}, {"rms_error_rad": 0.25})
    assert final == tmp_path / "run.h5" == writer.path
    assert final.exists() and not writer.partial.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]


def test_flush_writes_the_buffered_rows_once(tmp_path):
    writer = _writer(tmp_path / "run.h5")
    writer.flush(3)
    for name, buf in writer.buffers.items():
        np.testing.assert_array_equal(writer.file[name][()], buf[:3])
    writer.flush(2)  # nothing new to write
    assert writer.file["q"].shape == (3, N_JOINTS) and writer.flushed == 3
    kept = writer.buffers["q"][:3].copy()
    writer.buffers["q"][:3] = -1.0  # rows already flushed are not written again
    writer.flush(7)
    np.testing.assert_array_equal(writer.file["q"][:3], kept)
    np.testing.assert_array_equal(writer.file["q"][3:7], writer.buffers["q"][3:7])
    writer.finish("ok", 7, {}, {})


def test_finish_keeps_the_rows_run_and_marks_the_file_complete(tmp_path):
    writer = _writer(tmp_path / "run.h5")
    buffers = {name: buf.copy() for name, buf in writer.buffers.items()}
    path = writer.finish(
        "ok",
        6,
        {"wall_time_s": 1.5, "n_samples": 6},
        {"rms_error_rad": 0.25, "max_torque_Nm": np.array([1.0, 2.0]), "plant_in_set": True, "controller": "pd"},
    )
    data = read_run(path, series=True)
    assert set(data.series) == set(_layout())
    for name, values in data.series.items():
        np.testing.assert_array_equal(values, buffers[name][:6], err_msg=name)
    assert data.attrs["complete"] is True and data.attrs["status"] == "ok"
    assert data.attrs["wall_time_s"] == 1.5 and data.attrs["n_samples"] == 6
    assert data.summary["rms_error_rad"] == 0.25 and data.summary["plant_in_set"] is True
    np.testing.assert_array_equal(data.summary["max_torque_Nm"], [1.0, 2.0])
    np.testing.assert_array_equal(data.groups["plant"]["theta"], [0.0, 1.0, 2.0])


@pytest.mark.parametrize("status", ["diverged", "interrupted"])
def test_a_run_that_did_not_end_ok_is_renamed_but_not_complete(tmp_path, status):
    path = _writer(tmp_path / "run.h5").finish(status, 4, {}, {"status": status})
    data = read_run(path, series=["time"])
    assert path.name == "run.h5"
    assert data.attrs["status"] == status and data.attrs["complete"] is False
    np.testing.assert_allclose(data.series["time"], [0.0, 0.1, 0.2, 0.3])


def test_abort_leaves_a_readable_incomplete_file(tmp_path):
    writer = _writer(tmp_path / "run.h5")
    q = writer.buffers["q"][:5].copy()
    path = writer.abort("error", 5, {"error": "ValueError: boom"})
    data = read_run(path, series=["q"])
    assert path == tmp_path / "run.h5" and not writer.partial.exists()
    assert data.attrs["complete"] is False and data.attrs["status"] == "error"
    assert data.attrs["error"] == "ValueError: boom"
    np.testing.assert_array_equal(data.series["q"], q)
    assert "summary" not in data.groups


def test_unique_path_counts_up_past_files_and_partials(tmp_path):
    path = tmp_path / "run.h5"
    assert unique_path(path) == path
    path.write_bytes(b"")
    assert unique_path(path) == tmp_path / "run-1.h5"
    (tmp_path / "run-1.h5.partial").write_bytes(b"")  # another run is writing run-1.h5
    assert unique_path(path) == tmp_path / "run-2.h5"
    assert unique_path(path, reserved=tmp_path / "run-1.h5.partial") == tmp_path / "run-1.h5"


def test_an_existing_run_file_is_never_overwritten(tmp_path):
    (tmp_path / "run.h5").write_bytes(b"an earlier run")
    writer = _writer(tmp_path / "run.h5")
    assert writer.path == tmp_path / "run-1.h5"
    assert writer.finish("ok", ROWS, {}, {}) == tmp_path / "run-1.h5"
    assert (tmp_path / "run.h5").read_bytes() == b"an earlier run"


def test_a_file_taking_the_name_during_the_run_is_kept(tmp_path):
    writer = _writer(tmp_path / "run.h5")
    (tmp_path / "run.h5").write_bytes(b"appeared meanwhile")
    path = writer.finish("ok", ROWS, {}, {})
    assert path == tmp_path / "run-1.h5" == writer.path
    assert (tmp_path / "run.h5").read_bytes() == b"appeared meanwhile"
    assert read_run(path).attrs["complete"] is True


def test_two_writers_of_one_name_get_two_files(tmp_path):
    first, second = _writer(tmp_path / "run.h5", seed=1), _writer(tmp_path / "run.h5", seed=2)
    assert (first.path.name, second.path.name) == ("run.h5", "run-1.h5")
    a, b = second.finish("ok", ROWS, {}, {}), first.finish("ok", ROWS, {}, {})
    assert (read_run(b).attrs["seed"], read_run(a).attrs["seed"]) == (1, 2)


def test_attributes_round_trip_as_python_values(tmp_path):
    attrs = {
        "controller": "pd",
        "n_joints": N_JOINTS,
        "seed": 7,
        "dt": 0.001,
        "flag": False,
        "nothing": None,
        "joint_names": ["joint1", "joint2"],
        "limits": [1.5, 2.5],
        "spec_yaml": "name: x\nseed: 7\n",
    }
    writer = RunWriter(
        tmp_path / "run.h5",
        2,
        _layout(),
        attrs,
        {
            "uncertainty": {
                "generators": np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 4.0]]),
                "generator_names": ["payload.mass", "link2.m"],
            }
        },
    )
    data = read_run(writer.finish("ok", 2, {}, {}))
    for key in ("controller", "n_joints", "seed", "dt", "flag", "spec_yaml"):
        assert data.attrs[key] == attrs[key] and type(data.attrs[key]) is type(attrs[key]), key
    assert data.attrs["nothing"] == "none"
    assert data.attrs["joint_names"] == ["joint1", "joint2"]
    np.testing.assert_array_equal(data.attrs["limits"], [1.5, 2.5])
    np.testing.assert_array_equal(data.groups["uncertainty"]["generators"], [[1, 0], [0, 2], [3, 4]])
    assert data.groups["uncertainty"]["generator_names"] == ["payload.mass", "link2.m"]
    assert data.attrs["robctl_version"]


def test_every_series_keeps_its_unit(tmp_path):
    path = _writer(tmp_path / "run.h5").finish("ok", ROWS, {}, {})
    units = _units(path)
    for name, series in _layout().items():
        assert units[name] == series.unit, name


def test_read_run_loads_the_series_asked_for(tmp_path):
    path = _writer(tmp_path / "run.h5").finish("ok", ROWS, {}, {})
    assert read_run(path).series == {}
    data = read_run(path, series=["q", "controller/P"])
    assert set(data.series) == {"q", "controller/P"}
    assert data.series["controller/P"].shape == (ROWS, N_JOINTS, N_JOINTS)


def test_a_series_shorter_than_time_is_refused(tmp_path):
    path = _writer(tmp_path / "run.h5").finish("ok", ROWS, {}, {})
    with h5py.File(path, "r+") as f:
        f["q"].resize(ROWS - 1, axis=0)
    with pytest.raises(RunFileError, match=r"/q has 9 rows, /time 10"):
        read_run(path, series=True)
