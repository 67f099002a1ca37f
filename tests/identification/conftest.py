"""Fixtures of the identification tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from robctl.runner import run_loaded
from robctl.spec import spec_from_data
from tests.helpers import small_spec


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    """A 1.5 s planar2 run with measured torque at 4 ms (enough samples to identify from)."""
    folder = tmp_path_factory.mktemp("runs")
    data = small_spec(
        sensors={"dt": 0.004, "torque_noise": 0.05},
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 1.5},
    )
    (result,) = run_loaded(spec_from_data(data, None, "<input>", None), out_dir=folder)
    assert result.status == "ok"
    return result.path
