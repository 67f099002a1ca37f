"""Run files readable by every NetCDF tool: int8 flags with CF flag_values, Conventions, UDUNITS units.

``ncdump -h`` (netcdf-bin) used to hide the HDF5 booleans ``/saturated``,
the root ``complete`` and ``/plant`` ``in_set``; layout 3 stores them as
int8 and `read_run` still gives ``bool``. Every ``units`` parses with
UDUNITS (checked against the ``udunits2`` program where installed); free
text goes to ``long_name``. Boolean-era files (layout 2) and the layout-1
file of tests/data still read, show, compare and identify.
"""

from __future__ import annotations

import gzip
import importlib
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

import robctl
from robctl.cf import cf_unit_attrs, udunits_parseable
from robctl.robots import load_robot
from robctl.runlog import LAYOUT_VERSION, read_run

ROOT = Path(__file__).resolve().parents[1]
OLD_FILE = ROOT / "tests" / "data" / "run_main-9de4467.h5.gz"

SPEC = {
    "name": "flags",
    "seed": 1,
    "robot": "planar2",
    "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
    "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.05},
    "sensors": {"dt": 0.001},
    "actuators": {"torque_limit": 20.0},
    "controllers": [{"kind": "computed_torque"}, {"kind": "ia_pb"}],
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("flags")
    spec = directory / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC, sort_keys=False))
    ct, ia = robctl.run(spec, out=directory / "runs")
    return {"ct": ct.path, "ia_pb": ia.path}


def boolean_era_copy(path: Path, dest: Path) -> Path:
    """``path`` rewritten as layout 2 wrote it: HDF5 booleans for the flags, no Conventions or robctl_flags."""
    shutil.copy(path, dest)
    with h5py.File(dest, "r+") as f:
        f.attrs["layout_version"] = 2
        for obj in (f, f["plant"], f["summary"]):
            for key in [k.decode() if isinstance(k, bytes) else k for k in obj.attrs.get("robctl_flags", [])]:
                obj.attrs[key] = np.bool_(obj.attrs[key])
            obj.attrs.pop("robctl_flags", None)
        del f.attrs["Conventions"]
        sat = f["saturated"][()] != 0
        dims = [f["saturated"].dims[i][0] for i in range(2)]
        del f["saturated"]
        ds = f.create_dataset("saturated", data=sat, maxshape=(None, sat.shape[1]), chunks=True)
        ds.attrs["units"] = "1"
        for i, scale in enumerate(dims):
            ds.dims[i].attach_scale(scale)
    return dest


def test_flags_are_int8_with_cf_flag_values_and_the_root_says_cf(runs):
    with h5py.File(runs["ct"]) as f:
        assert f.attrs["layout_version"] == LAYOUT_VERSION == 3 and f.attrs["Conventions"] == "CF-1.10"
        sat = f["saturated"]
        assert sat.dtype == np.int8 and list(sat.attrs["flag_values"]) == [0, 1]
        assert sat.attrs["flag_meanings"] == "not_saturated saturated" and sat[()].any()  # 20 N·m clips
        assert f.attrs["complete"].dtype == np.int8 and f.attrs["complete"] == 1
        assert f["plant"].attrs["in_set"].dtype == np.int8
        assert "complete" in list(f.attrs["robctl_flags"]) and "in_set" in list(f["plant"].attrs["robctl_flags"])
        for name in ("q", "tau", "time"):
            assert f[name].dtype == np.float64  # data untouched: only flags changed storage


def test_readers_give_the_flags_as_bool(runs):
    run = read_run(runs["ct"], series=True)
    assert run.attrs["complete"] is True and run.groups["plant"]["in_set"] is True
    assert run.summary["plant_in_set"] is True and "robctl_flags" not in run.attrs
    assert run.series["saturated"].dtype == bool and run.series["saturated"].any()
    ds = robctl.open_run(runs["ct"])
    assert ds.attrs["complete"] is True and "robctl_flags" not in ds.attrs
    assert ds.saturated.dtype == np.int8 and ds.saturated.attrs["flag_meanings"] == "not_saturated saturated"
    assert robctl.open_run(runs["ct"], group="plant").attrs["in_set"] is True


@pytest.mark.skipif(shutil.which("ncdump") is None, reason="ncdump not installed (Debian: apt-get install netcdf-bin)")
def test_ncdump_lists_saturated_complete_and_in_set(runs):
    out = subprocess.run(["ncdump", "-h", str(runs["ct"])], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "byte saturated(time, joint)" in text and 'saturated:flag_meanings = "not_saturated saturated"' in text
    assert ":complete = 1b" in text and ":in_set = 1b" in text and ':Conventions = "CF-1.10"' in text


@pytest.mark.skipif(shutil.which("ncdump") is None, reason="ncdump not installed (Debian: apt-get install netcdf-bin)")
def test_ncdump_hid_the_boolean_era_flags(runs, tmp_path):
    """What the change fixes: netCDF-C drops the HDF5 booleans of a layout-2 file."""
    old = boolean_era_copy(runs["ct"], tmp_path / "bool.h5")
    text = subprocess.run(["ncdump", "-h", str(old)], capture_output=True, text=True, timeout=60).stdout
    assert "saturated(" not in text and ":complete" not in text


def every_units(path: Path) -> dict[str, str]:
    found: dict[str, str] = {}
    with h5py.File(path) as f:
        f.visititems(
            lambda name, obj: (
                found.__setitem__(name, obj.attrs["units"])
                if isinstance(obj, h5py.Dataset) and "units" in obj.attrs
                else None
            )
        )
    return {k: v.decode() if isinstance(v, bytes) else str(v) for k, v in found.items()}


def test_every_units_attribute_parses_and_free_text_is_in_long_name(runs):
    for path in runs.values():
        for name, unit in every_units(path).items():
            assert unit in ("", "1") or udunits_parseable(unit), (name, unit)
    with h5py.File(runs["ia_pb"]) as f:
        kappa = f["controller/kappa"]
        assert "units" not in kappa.attrs and kappa.attrs["long_name"] == "kappa [s/rad per N*m]"
        assert kappa.attrs["robctl_units"] == "s/rad per N*m"
        assert f["controller/phi"].attrs["units"] == "N*m*s/rad"
    assert read_run(runs["ia_pb"]).units["controller/kappa"] == "s/rad per N*m"  # the text still reads back


UNITS = [
    "rad",
    "rad/s",
    "rad/s^2",
    "N*m",
    "N*m*s/rad",
    "kg*m^2",
    "A/(N*m)",
    "N*s/m",
    "m/s^2",
    "1/s",
    "V",
    "A",
    "us",
    "s",
    "kg",
    "kg*m",
    "N*m*rad/s",
    "1",
]
FREE_TEXT = [
    "s/rad per N*m",
    "‖Yᵀσ‖ (mixed units)",
    "N*m, N*m per ‖ξ‖",
    "B^T P e (e mixes rad, rad/s)",
    "[ohm]*n, [V*s/rad]*n, [H]*n",
    "fraction",
    "rad/",
    "(N*m",
    "N*m per ‖z̄‖^i",
]


def test_udunits_subset():
    assert all(udunits_parseable(u) for u in UNITS)
    assert not any(udunits_parseable(u) for u in FREE_TEXT)
    assert cf_unit_attrs("controller/x", "N*m") == {"units": "N*m"}
    assert cf_unit_attrs("controller/x", "‖x‖") == {"long_name": "x [‖x‖]", "robctl_units": "‖x‖"}


@pytest.mark.skipif(shutil.which("udunits2") is None, reason="udunits2 not installed (Debian: udunits-bin)")
def test_udunits2_parses_every_unit_the_check_accepts(runs):
    for unit in set(UNITS) | set(every_units(runs["ia_pb"]).values()) | set(every_units(runs["ct"]).values()):
        # "1 <unit>": the program reads a leading number as a value ("1/s" alone would be 1 of "/s")
        out = subprocess.run(["udunits2", "-H", f"1 {unit}", "-W", ""], capture_output=True, text=True, timeout=30)
        assert out.returncode == 0 and "Don't recognize" not in out.stderr + out.stdout, (unit, out.stderr)


def test_boolean_era_files_still_read_show_and_compare(runs, tmp_path, cli):
    old = boolean_era_copy(runs["ct"], tmp_path / "bool.h5")
    run = read_run(old, series=True)
    assert run.layout == 2 and run.attrs["complete"] is True and run.groups["plant"]["in_set"] is True
    assert run.series["saturated"].dtype == bool
    np.testing.assert_array_equal(run.series["saturated"], read_run(runs["ct"], series=True).series["saturated"])
    assert robctl.open_run(old).attrs["complete"]
    assert cli("show", old).exit_code == 0
    assert cli("compare", old, runs["ct"]).exit_code == 0
    ident = importlib.import_module("robctl.identification")
    robot = load_robot("planar2")
    np.testing.assert_array_equal(ident.load_data(old, robot).tau, ident.load_data(runs["ct"], robot).tau)


def test_the_layout_1_file_still_reads_and_identifies(tmp_path, cli):
    old = tmp_path / "old.h5"
    old.write_bytes(gzip.decompress(OLD_FILE.read_bytes()))
    run = read_run(old, series=True)
    assert run.layout == 1 and run.attrs["complete"] is True and run.series["saturated"].shape[1] == 2
    assert cli("show", old).exit_code == 0
    data = importlib.import_module("robctl.identification").load_data(old, load_robot("planar2"))  # identification data
    assert data.q.shape == (18, 2) and np.isfinite(data.tau).all()


PLUGIN = '''
from robctl.controllers.pd import PD, PDParams


class ProsePD(PD):
    """PD logging a signal whose unit is prose (seeds/001 Sec. II-B sign convention)."""

    Params = PDParams

    def __init__(self, params, ctx):
        super().__init__(params, ctx)
        self.add_signal("e_norm", unit="‖e‖ (mixed units)")
'''


def test_a_plugin_unit_udunits_cannot_parse_is_written_as_long_name_with_a_warning(tmp_path, monkeypatch, cli):
    (tmp_path / "prose_pd.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        yaml.safe_dump(
            {**{k: v for k, v in SPEC.items() if k != "controllers"}, "controller": {"kind": "prose_pd:ProsePD"}},
            sort_keys=False,
        )
    )
    result = cli("run", spec, "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.output
    assert "warning:" in result.stderr and "e_norm ('‖e‖ (mixed units)')" in result.stderr
    [path] = (tmp_path / "runs").glob("*.h5")
    with h5py.File(path) as f:
        assert "units" not in f["controller/e_norm"].attrs
        assert f["controller/e_norm"].attrs["long_name"] == "e_norm [‖e‖ (mixed units)]"
    sys.modules.pop("prose_pd", None)
