"""Shared fixtures: small specs written to tmp folders, a CLI runner."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml
from hypothesis import Phase, settings
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]

# benchmarks/mutation.py: a kill needs one failing example, not the smallest (no shrinking)
settings.register_profile("mutation", phases=[Phase.explicit, Phase.reuse, Phase.generate], database=None)
if os.environ.get("HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["HYPOTHESIS_PROFILE"])


def small_spec(**overrides) -> dict:
    """A short planar2 experiment (0.5 s at 1 kHz) as a dict; top-level keys overridable."""
    spec = {
        "name": "small",
        "seed": 3,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0],
                       "duration": 0.5},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }
    spec.update(overrides)
    return spec


@pytest.fixture
def write_spec(tmp_path: Path):
    """Write a spec dict (or raw text) to tmp_path/name.yaml and return its path."""

    def write(spec: dict | str, name: str = "spec.yaml") -> Path:
        path = tmp_path / name
        path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec, sort_keys=False))
        return path

    return write


@pytest.fixture
def cli():
    """Invoke the robctl CLI in-process; returns click's Result (stdout, stderr, exit_code)."""
    from robctl.cli import app

    runner = CliRunner()

    def invoke(*args: str):
        return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)

    return invoke
