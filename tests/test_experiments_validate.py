"""Every shipped experiment spec passes ``robctl validate`` (schema, files, robot, set, controller constants)."""

from __future__ import annotations

import pytest

from tests.helpers import ROOT

SPECS = sorted((ROOT / "experiments").glob("*.yaml"))


def test_there_are_experiments():
    assert len(SPECS) >= 2 and ROOT / "experiments" / "quickstart.yaml" in SPECS


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_experiment_validates(spec, cli):
    result = cli("validate", spec)
    assert result.exit_code == 0, result.stderr
    assert result.stderr.startswith("ok:") and spec.name in result.stderr
    assert result.stdout == ""  # stdout is for data (--json) only
