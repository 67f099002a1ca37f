"""Shared fixtures (specs written to tmp folders, a CLI runner) and the hypothesis profile.

Helpers that tests import (``small_spec``, ``ROOT``, ...) are in `tests.helpers`.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml
from hypothesis import Phase, settings
from typer.testing import CliRunner

# benchmarks/mutation.py: a kill needs one failing example, not the smallest (no shrinking)
settings.register_profile("mutation", phases=[Phase.explicit, Phase.reuse, Phase.generate], database=None)
if os.environ.get("HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["HYPOTHESIS_PROFILE"])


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
