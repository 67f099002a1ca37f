"""Tests of robctl.trajectories: derivatives, periodicity, repeat, files, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from robctl.errors import SpecError
from robctl.trajectories import Reference, TrajectorySpec, available_trajectories, build_trajectory

SPEC = TypeAdapter(TrajectorySpec)
N = 3

KINDS = {
    "sinusoid": {
        "kind": "sinusoid",
        "offset": [0.1, -0.2, 0.3],
        "amplitude": [0.5, 1.0, 0.2],
        "omega": [1.0, 2.5, 4.0],
        "phase": 0.3,
        "duration": 5.0,
    },
    "critically_damped_step": {
        "kind": "critically_damped_step",
        "start": [0.0, 0.5, -0.5],
        "amplitude": 1.5707963267948966,
        "omega_n": [5.0, 3.0, 8.0],
        "duration": 3.0,
    },
    "quintic": {"kind": "quintic", "points": [0.0, [1.0, -1.0, 0.5], [0.2, 0.3, 0.4]], "times": [0.0, 1.0, 2.5]},
    "quintic_spline": {
        "kind": "quintic",
        "points": [0.0, [1.0, -1.0, 0.5], [0.2, 0.3, 0.4], 0.0],
        "times": [0.0, 1.0, 2.5, 3.0],
        "interpolation": "spline",
    },
    "fourier": {
        "kind": "fourier",
        "base_frequency": 0.2,
        "offset": [0.0, 0.3, -0.3],
        "a": [[0.2, 0.1], [0.0, 0.3], [0.1, -0.1]],
        "b": [[0.1, 0.0], [-0.2, 0.1], [0.0, 0.2]],
    },
    "fourier_random": {
        "kind": "fourier",
        "base_frequency": 0.1,
        "harmonics": 5,
        "amplitude": [0.5, 1.0, 0.25],
        "seed": 7,
    },
    "constant": {"kind": "constant", "position": [0.1, 0.2, 0.3], "duration": 1.0},
}


def build(data: dict, n: int = N, base_dir: Path | None = None):
    """Parse ``data`` as a trajectory spec and build it."""
    return build_trajectory(SPEC.validate_python(data), n, base_dir)


def write_csv(path: Path, header: str, rows: list[str]) -> Path:
    """Write a CSV file of ``header`` and ``rows``."""
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def sample_csv(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    """A smooth 3-joint trajectory written to a CSV: path, t (s), q (rad)."""
    t = np.linspace(0.0, 2.0, 201)
    q = np.column_stack([np.sin(t), 0.5 * np.cos(2 * t), t**2 / 4])
    rows = [",".join(f"{v:.17g}" for v in (ti, *qi)) for ti, qi in zip(t, q)]
    return write_csv(tmp_path / "traj.csv", "t,shoulder,elbow,wrist", rows), t, q


def assert_consistent_derivatives(traj, t: np.ndarray, h: float = 1e-5) -> None:
    """Each derivative matches the central difference of the previous order."""
    ref, plus, minus = traj.evaluate(t), traj.evaluate(t + h), traj.evaluate(t - h)
    for lower, higher in (("q", "dq"), ("dq", "ddq"), ("ddq", "dddq")):
        fd = (getattr(plus, lower) - getattr(minus, lower)) / (2 * h)
        exact = getattr(ref, higher)
        np.testing.assert_allclose(
            fd,
            exact,
            rtol=1e-6,
            atol=1e-6 * (1 + np.abs(exact).max()),
            err_msg=f"{higher} vs finite difference of {lower}",
        )


@pytest.mark.parametrize("name", KINDS)
def test_reference_shapes(name):
    traj = build(KINDS[name])
    for t in (np.array([0.3]), np.linspace(0.0, traj.duration, 7)):
        ref = traj.evaluate(t)
        assert isinstance(ref, Reference)
        for series in (ref.q, ref.dq, ref.ddq, ref.dddq):
            assert series.shape == (t.size, N)
            assert series.dtype == np.float64
            assert np.all(np.isfinite(series))


@pytest.mark.parametrize("name", KINDS)
def test_derivatives_match_finite_differences(name):
    traj = build(KINDS[name])
    # Interior times away from the quintic waypoints (where the jerk jumps).
    t = np.linspace(0.05, 0.95, 13) * traj.duration + 0.0123
    assert_consistent_derivatives(traj, t)


def test_from_file_derivatives_match_finite_differences(tmp_path):
    path, _, _ = sample_csv(tmp_path)
    traj = build({"kind": "from_file", "file": path.name}, base_dir=tmp_path)
    assert_consistent_derivatives(traj, np.linspace(0.1, 1.9, 11) + 0.0037)


def test_sinusoid_values():
    traj = build(
        {"kind": "sinusoid", "offset": 1.0, "amplitude": 2.0, "omega": 3.0, "phase": 0.5, "duration": 1.0}, n=2
    )
    ref = traj.evaluate(np.array([0.2]))
    np.testing.assert_allclose(ref.q, 1.0 + 2.0 * np.sin(3.0 * 0.2 + 0.5) * np.ones((1, 2)))
    np.testing.assert_allclose(ref.dq, 6.0 * np.cos(3.0 * 0.2 + 0.5) * np.ones((1, 2)))


def test_critically_damped_step_reaches_start_plus_amplitude():
    traj = build(KINDS["critically_damped_step"])
    ref = traj.evaluate(np.array([0.0, 3.0, 20.0]))
    start, amplitude = np.array([0.0, 0.5, -0.5]), np.pi / 2
    np.testing.assert_allclose(ref.q[0], start)
    np.testing.assert_allclose(ref.dq[0], 0.0)
    np.testing.assert_allclose(ref.ddq[0], amplitude * np.array([5.0, 3.0, 8.0]) ** 2)
    np.testing.assert_allclose(ref.q[1], start + amplitude, atol=2e-3)  # (1 + 9) e^-9 at ωₙ = 3
    np.testing.assert_allclose(ref.q[2], start + amplitude, atol=1e-12)
    np.testing.assert_allclose(ref.dq[2], 0.0, atol=1e-12)


def test_critically_damped_step_holds_start_before_zero():
    ref = build(KINDS["critically_damped_step"]).evaluate(np.array([-1.0]))
    np.testing.assert_allclose(ref.q[0], [0.0, 0.5, -0.5])
    assert not ref.dq.any() and not ref.ddq.any() and not ref.dddq.any()


def test_quintic_stops_at_waypoints_and_holds():
    traj = build(KINDS["quintic"])
    assert traj.duration == 2.5
    ref = traj.evaluate(np.array([0.0, 1.0, 2.5, 4.0]))
    held = [[0, 0, 0], [1.0, -1.0, 0.5], [0.2, 0.3, 0.4], [0.2, 0.3, 0.4]]
    np.testing.assert_allclose(ref.q, held)
    np.testing.assert_allclose(ref.dq, 0.0, atol=1e-12)
    np.testing.assert_allclose(ref.ddq, 0.0, atol=1e-12)
    assert not ref.dddq[3].any()


def test_quintic_spline_passes_through_waypoints_at_rest_ends():
    traj = build(KINDS["quintic_spline"])
    ref = traj.evaluate(np.array([0.0, 1.0, 2.5, 3.0]))
    waypoints = [[0, 0, 0], [1.0, -1.0, 0.5], [0.2, 0.3, 0.4], [0, 0, 0]]
    np.testing.assert_allclose(ref.q, waypoints, atol=1e-12)
    np.testing.assert_allclose(ref.dq[[0, 3]], 0.0, atol=1e-10)
    np.testing.assert_allclose(ref.ddq[[0, 3]], 0.0, atol=1e-10)
    assert np.abs(ref.dq[1]).max() > 0.1  # passes through, does not stop


def test_fourier_random_respects_amplitude_and_is_periodic():
    traj = build(KINDS["fourier_random"])
    period = 1 / 0.1
    assert traj.duration == pytest.approx(period)
    t = np.linspace(0.0, period, 20001)
    deviation = np.abs(traj.evaluate(t).q).max(axis=0)
    amplitude = np.array([0.5, 1.0, 0.25])
    assert np.all(deviation <= amplitude + 1e-12)
    assert np.all(deviation >= 0.3 * amplitude)  # scaled to the bound, not vanishing
    shifted = traj.evaluate(t + period)
    np.testing.assert_allclose(shifted.q, traj.evaluate(t).q, atol=1e-12)
    np.testing.assert_allclose(shifted.dddq, traj.evaluate(t).dddq, atol=1e-9)


def test_fourier_random_is_reproducible():
    q1 = build(KINDS["fourier_random"]).evaluate(np.array([1.3])).q
    q2 = build(KINDS["fourier_random"]).evaluate(np.array([1.3])).q
    q3 = build({**KINDS["fourier_random"], "seed": 8}).evaluate(np.array([1.3])).q
    np.testing.assert_array_equal(q1, q2)
    assert not np.allclose(q1, q3)


def test_fourier_given_coefficients():
    traj = build({"kind": "fourier", "base_frequency": 0.5, "offset": 0.1, "a": [[0.3]], "b": [[0.2]]}, n=1)
    w = 2 * np.pi * 0.5
    t = 0.4
    ref = traj.evaluate(np.array([t]))
    np.testing.assert_allclose(ref.q, [[0.1 + 0.3 / w * np.sin(w * t) - 0.2 / w * np.cos(w * t)]])
    np.testing.assert_allclose(ref.dq, [[0.3 * np.cos(w * t) + 0.2 * np.sin(w * t)]])


@pytest.mark.parametrize("name", ["sinusoid_periodic", "fourier", "quintic_closed"])
def test_repeat_multiplies_duration_and_repeats(name):
    bases = {
        "sinusoid_periodic": {
            "kind": "sinusoid",
            "amplitude": 0.5,
            "omega": [np.pi, 2 * np.pi, 3 * np.pi],
            "phase": [0.0, 0.4, 1.0],
            "duration": 2.0,
        },
        "fourier": {**KINDS["fourier"], "duration": 10.0},
        "quintic_closed": {"kind": "quintic", "points": [0.0, 1.0, 0.0], "times": [0.0, 1.0, 2.0]},
    }
    base = build(bases[name])
    traj = build({**bases[name], "repeat": 3})
    period = base.duration
    assert traj.duration == pytest.approx(3 * period)
    t = np.linspace(0.0, period, 101)[:-1] + 1e-3
    first, second, third = (traj.evaluate(t + k * period) for k in range(3))
    for later in (second, third):
        for field in ("q", "dq", "ddq"):
            np.testing.assert_allclose(getattr(later, field), getattr(first, field), atol=1e-9)
    np.testing.assert_allclose(first.q, base.evaluate(t).q, atol=1e-12)


def test_repeat_holds_after_the_last_lap():
    traj = build({**KINDS["quintic"], "repeat": 2})
    ref = traj.evaluate(np.array([5.0, 7.0]))
    np.testing.assert_allclose(ref.q, [[0.2, 0.3, 0.4]] * 2)
    assert not ref.dq.any()


def test_constant_holds():
    ref = build(KINDS["constant"]).evaluate(np.array([0.0, 0.5, 3.0]))
    np.testing.assert_array_equal(ref.q, [[0.1, 0.2, 0.3]] * 3)
    assert not (ref.dq.any() or ref.ddq.any() or ref.dddq.any())


def test_scalar_fields_broadcast():
    traj = build({"kind": "constant", "position": 0.7, "duration": 1.0}, n=4)
    ref = traj.evaluate(np.array([0.1]))
    np.testing.assert_array_equal(ref.q, [[0.7] * 4])


def test_from_file_round_trip(tmp_path):
    path, t, q = sample_csv(tmp_path)
    traj = build({"kind": "from_file", "file": "traj.csv"}, base_dir=tmp_path)
    assert traj.duration == pytest.approx(2.0)
    ref = traj.evaluate(t)
    np.testing.assert_allclose(ref.q, q, atol=1e-12)
    np.testing.assert_allclose(ref.dq[100], [np.cos(1.0), -np.sin(2.0), 0.5], atol=1e-7)
    after = traj.evaluate(np.array([3.0]))
    np.testing.assert_allclose(after.q[0], q[-1], atol=1e-12)
    assert not after.dq.any()


def test_from_file_times_relative_to_first_row(tmp_path):
    rows = [f"{10 + 0.1 * k},{0.1 * k}" for k in range(8)]
    path = write_csv(tmp_path / "a.csv", "t,q1", rows)
    traj = build({"kind": "from_file", "file": str(path)}, n=1)
    assert traj.duration == pytest.approx(0.7)
    q = traj.evaluate(np.array([0.0, 0.35])).q[:, 0]
    np.testing.assert_allclose(q, [0.0, 0.35], atol=1e-12)


def test_available_trajectories_lists_every_kind():
    kinds = available_trajectories()
    assert set(kinds) == {"sinusoid", "critically_damped_step", "quintic", "fourier", "from_file", "constant"}
    assert all(isinstance(text, str) and text and "\n" not in text for text in kinds.values())


@pytest.mark.parametrize(
    "data",
    [
        {"kind": "spiral", "duration": 1.0},
        {"kind": "constant", "position": 0.0, "duration": 1.0, "speed": 2.0},
        {"kind": "constant", "position": 0.0, "duration": 0.0},
        {"kind": "constant", "position": 0.0, "duration": -1.0},
        {"kind": "constant", "position": float("nan"), "duration": 1.0},
        {"kind": "constant", "position": [0.0, float("inf")], "duration": 1.0},
        {"kind": "constant", "position": 0.0, "duration": 1.0, "repeat": 0},
        {"kind": "sinusoid", "amplitude": 1.0, "duration": 1.0},
        {"kind": "critically_damped_step", "amplitude": 1.0, "omega_n": [5.0, -1.0], "duration": 1.0},
        {"kind": "quintic", "points": [], "times": []},
        {"kind": "quintic", "points": [0.0], "times": [0.0]},
        {"kind": "quintic", "points": [0.0, 1.0], "times": [0.5, 1.0]},
        {"kind": "quintic", "points": [0.0, 1.0, 2.0], "times": [0.0, 1.0, 1.0]},
        {"kind": "quintic", "points": [0.0, 1.0, 2.0], "times": [0.0, 1.0]},
        {"kind": "quintic", "points": [0.0, 1.0], "times": [0.0, 1.0], "interpolation": "linear"},
        {"kind": "fourier", "base_frequency": 0.1},
        {"kind": "fourier", "base_frequency": 0.0, "harmonics": 2, "amplitude": 1.0},
        {"kind": "fourier", "base_frequency": 0.1, "a": [[1.0]]},
        {"kind": "fourier", "base_frequency": 0.1, "a": [[1.0, 2.0], [1.0]], "b": [[1.0, 2.0], [1.0]]},
        {"kind": "fourier", "base_frequency": 0.1, "a": [[1.0, 2.0]], "b": [[1.0]]},
        {"kind": "fourier", "base_frequency": 0.1, "a": [[1.0]], "b": [[1.0]], "amplitude": 1.0},
        {"kind": "fourier", "base_frequency": 0.1, "harmonics": 3},
        {"kind": "fourier", "base_frequency": 0.1, "harmonics": 3, "amplitude": 1.0, "a": [[1.0]]},
        {"kind": "from_file", "file": ""},
    ],
)
def test_bad_specs_fail_validation(data):
    with pytest.raises(ValidationError):
        SPEC.validate_python(data)


def test_spec_models_are_frozen():
    spec = SPEC.validate_python(KINDS["constant"])
    with pytest.raises(ValidationError):
        spec.duration = 2.0


@pytest.mark.parametrize(
    ("data", "path"),
    [
        ({"kind": "sinusoid", "amplitude": [1.0, 2.0], "omega": 1.0, "duration": 1.0}, "trajectory.amplitude"),
        (
            {"kind": "critically_damped_step", "amplitude": 1.0, "omega_n": [1.0] * 4, "duration": 1.0},
            "trajectory.omega_n",
        ),
        ({"kind": "quintic", "points": [0.0, [1.0, 2.0]], "times": [0.0, 1.0]}, "trajectory.points.1"),
        ({"kind": "fourier", "base_frequency": 0.1, "a": [[1.0]], "b": [[1.0]]}, "trajectory.a"),
        ({"kind": "fourier", "base_frequency": 0.1, "harmonics": 2, "amplitude": [1.0, 1.0]}, "trajectory.amplitude"),
        ({"kind": "constant", "position": [], "duration": 1.0}, "trajectory.position"),
    ],
)
def test_per_joint_length_errors_name_the_field(data, path):
    with pytest.raises(SpecError) as info:
        build(data)
    assert info.value.path == path


@pytest.mark.parametrize(
    ("header", "rows", "message"),
    [
        ("t,a,b", [f"{0.1 * k},0,0" for k in range(8)], "joint columns"),
        ("time,a,b,c", [f"{0.1 * k},0,0,0" for k in range(8)], "header"),
        ("t,a,b,c", [f"{0.1 * k},0,0,0" for k in range(7)] + ["0.8,0,0"], "expected 4 values"),
        ("t,a,b,c", [f"{0.1 * k},0,0,0" for k in range(7)] + ["0.8,0,nan,0"], "NaN"),
        ("t,a,b,c", [f"{0.1 * k},0,0,0" for k in range(7)] + ["0.8,0,x,0"], "not a number"),
        ("t,a,b,c", [f"{0.1 * k},0,0,0" for k in range(7)] + ["0.6,0,0,0"], "strictly increasing"),
        ("t,a,b,c", [f"{0.1 * k},0,0,0" for k in range(3)], "at least"),
    ],
)
def test_bad_files_raise_spec_error_on_file(tmp_path, header, rows, message):
    write_csv(tmp_path / "bad.csv", header, rows)
    with pytest.raises(SpecError, match=message) as info:
        build({"kind": "from_file", "file": "bad.csv"}, base_dir=tmp_path)
    assert info.value.path == "trajectory.file"


def test_missing_file_raises_spec_error(tmp_path):
    with pytest.raises(SpecError, match="cannot read") as info:
        build({"kind": "from_file", "file": "nowhere.csv"}, base_dir=tmp_path)
    assert info.value.path == "trajectory.file"


def test_bad_file_error_names_the_line(tmp_path):
    rows = [f"{0.1 * k},0,0,0" for k in range(7)] + ["0.8,0,nan,0"]
    write_csv(tmp_path / "bad.csv", "t,a,b,c", rows)
    with pytest.raises(SpecError, match=r"bad\.csv:9:"):
        build({"kind": "from_file", "file": "bad.csv"}, base_dir=tmp_path)


def test_evaluate_rejects_non_1d_time():
    with pytest.raises(ValueError):
        build(KINDS["constant"]).evaluate(np.zeros((2, 2)))
