"""robctl.status: a RunStatus is its plain string everywhere a status is stored or shown."""

from __future__ import annotations

import json

import h5py

from robctl.plain import to_plain
from robctl.runlog import _attr
from robctl.status import FAILED, PENDING, RunStatus, status_color


def test_a_status_equals_prints_and_serialises_as_its_string():
    assert RunStatus.OK == "ok" and "diverged" == RunStatus.DIVERGED and hash(RunStatus.ERROR) == hash("error")
    assert str(RunStatus.INTERRUPTED) == "interrupted" and f"{RunStatus.OK}" == "ok"
    assert json.dumps({"status": RunStatus.DIVERGED}) == '{"status": "diverged"}'
    assert type(to_plain(RunStatus.OK)) is str and to_plain({"s": RunStatus.OK}) == {"s": "ok"}
    assert RunStatus("error") is RunStatus.ERROR and "interrupted" in FAILED and PENDING not in set(RunStatus)


def test_colors():
    assert [status_color(s) for s in ("ok", "diverged", "interrupted", "error", "?")] == [
        "green",
        "red",
        "yellow",
        "red",
        "white",
    ]


def test_run_files_store_the_plain_string(tmp_path):
    """The HDF5 ``status`` attributes (root and summary) are plain strings, not enum members."""
    assert type(_attr(RunStatus.DIVERGED)) is str
    path = tmp_path / "r.h5"
    with h5py.File(path, "w") as f:
        f.attrs["status"] = _attr(RunStatus.DIVERGED)
    with h5py.File(path) as f:
        assert f.attrs["status"] == "diverged" and h5py.check_string_dtype(f.attrs.get_id("status").dtype)
