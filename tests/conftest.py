"""Shared fixtures: small specs written to tmp folders, a CLI runner."""

from __future__ import annotations

import os
import shutil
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


def motor_planar2(tmp_path: Path) -> Path:
    """planar2 with a geared brushed DC motor per joint (a two-joint RLED robot)."""
    urdf = tmp_path / "motor2.urdf"
    shutil.copy(ROOT / "robots" / "planar2.urdf", urdf)
    side = yaml.safe_load((ROOT / "robots" / "planar2.yaml").read_text())
    side["joints"] = {"joint1": {"viscous": 0.5, "coulomb": 0.2, "armature": 0.05},
                      "joint2": {"viscous": 0.3, "coulomb": 0.1, "armature": 0.02}}
    side["motors"] = {"joint1": {"R": 2.0, "L": 0.02, "K_B": 0.1, "K_T": 0.1, "gear_ratio": 50.0},
                      "joint2": {"R": 3.0, "L": 0.03, "K_B": 0.08, "K_T": 0.09, "gear_ratio": 30.0}}
    side["uncertainty"] = {"payload": {"link": "tool", "mass": [0.0, 2.0]}, "scale": 0.05,
                           "motors": {"scale": 0.1}}
    urdf.with_suffix(".yaml").write_text(yaml.safe_dump(side))
    return urdf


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
