"""Tests of robctl.paths (input files, safe names, --out) and robctl.limits (run-size caps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.limits import RunLimits, check_run_size, estimate_run_bytes, parse_count, parse_size
from robctl.paths import check_output_dir, safe_filename
from robctl.runner import series_layout
from robctl.schema import SpecModel, strict_numbers
from robctl.spec import load_spec
from tests.helpers import ROOT


@pytest.mark.parametrize(
    ("text", "name"),
    [
        ("pd", "pd"),
        ("/../../x", "x"),
        ("..", "unnamed"),
        ("a b/c", "a_b_c"),
        ("kp=100,kd=10", "kp=100,kd=10"),
        (".hidden", "hidden"),
        ("ü", "unnamed"),
        ("x" * 300, "x" * 100),
    ],
)
def test_safe_filename(text: str, name: str) -> None:
    assert safe_filename(text) == name


def test_check_output_dir_creates_and_refuses(tmp_path: Path) -> None:
    assert check_output_dir(tmp_path / "a" / "b").is_dir()
    (tmp_path / "file").write_text("x")
    with pytest.raises(SpecError, match="not a directory"):
        check_output_dir(tmp_path / "file")
    with pytest.raises(SpecError) as info:
        check_output_dir(tmp_path / "file" / "sub")
    assert info.value.path == "--out"
    assert list((tmp_path / "a" / "b").iterdir()) == []  # the write probe leaves nothing


@pytest.mark.parametrize(
    ("text", "value"),
    [("512M", 512 * 2**20), ("8G", 8 * 2**30), ("2GiB", 2 * 2**30), ("1.5e9", 1_500_000_000), ("1t", 2**40)],
)
def test_parse_size(text: str, value: int) -> None:
    assert parse_size(text) == value


@pytest.mark.parametrize("text", ["", "lots", "0", "-1G", "3 parsecs"])
def test_parse_size_refuses(text: str) -> None:
    with pytest.raises(SpecError, match="positive size"):
        parse_size(text)


def test_parse_count() -> None:
    assert parse_count("1e9") == 10**9 and parse_count("1_000") == 1000
    for text in ("0", "-3", "many", "inf", "nan"):
        with pytest.raises(SpecError):
            parse_count(text)


def test_run_size_estimate_and_caps() -> None:
    assert estimate_run_bytes(1000, 2) == 8 * 1000 * (3 + 8 + 27 * 2)
    assert estimate_run_bytes(1000, 2, n_params=26) - estimate_run_bytes(1000, 2) == 8 * 1000 * 26
    check_run_size(1e4, 4, 6, RunLimits())  # a bundled experiment's size
    with pytest.raises(SpecError, match="--max-memory") as info:
        check_run_size(1e12, 1, 2, RunLimits(), path="sensors.dt")
    assert info.value.path == "sensors.dt"
    with pytest.raises(SpecError, match="--max-steps"):
        check_run_size(1e3, 1e9, 2, RunLimits())
    check_run_size(1e3, 1e9, 2, RunLimits(max_steps=10**13))


def test_strict_numbers_cover_nested_containers_not_other_types() -> None:
    class Inner(SpecModel):
        flag: bool = False
        x: float = 0.0

    class Outer(SpecModel):
        pairs: list[tuple[float, float]] | None = None
        inner: Inner = Inner()
        maybe: int | None = None

    assert Outer.model_validate({"inner": {"flag": True}}).inner.flag is True
    for bad in ({"pairs": [[1.0, True]]}, {"maybe": False}, {"inner": {"x": True}}):
        with pytest.raises(ValueError, match="not a boolean|valid number .*input_type=bool"):
            Outer.model_validate(bad)
    assert Outer.model_validate({"pairs": [[1, 2]], "maybe": 3.0}).pairs == [(1.0, 2.0)]  # lax int→float, float→int
    assert strict_numbers(str) is str and strict_numbers(bool) is bool and strict_numbers(Inner) is Inner


@pytest.mark.parametrize("name", ["quickstart", "trusca_rled_adaptive", "you_adaptive_bounds_vs_pd"])
def test_estimate_bounds_the_arrays_a_run_allocates(name: str) -> None:
    """The time-grid arrays of every controller's run (reference plus logged series) fit the estimate."""
    loaded = load_spec(ROOT / "experiments" / f"{name}.yaml", ["simulation.duration=0.05"])
    exp = build_experiment(loaded)
    estimate = estimate_run_bytes(
        exp.n_samples, exp.robot.n, exp.robot.n_params, exp.plant_motors is not None, len(loaded.spec.disturbance_list)
    )
    reference = sum(
        a.nbytes for a in (exp.time, exp.reference.q, exp.reference.dq, exp.reference.ddq, exp.reference.dddq)
    )
    for i in range(len(loaded.spec.controller_list)):
        layout = series_layout(exp, exp.make_controller(i))
        logged = 8 * exp.n_samples * sum(int(np.prod(s.shape)) for s in layout.values())
        assert reference + logged <= estimate
