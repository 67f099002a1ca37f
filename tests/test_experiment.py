"""robctl.experiment: plant and nominal choices, random streams, time grid, initial state, what controllers see."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robctl.errors import SpecError
from robctl.experiment import (
    STREAM_CONTROLLER,
    STREAM_DISTURBANCE,
    STREAM_MOTORS,
    STREAM_PLANT,
    STREAM_SENSORS,
    STREAM_VOLTAGE_DISTURBANCE,
    build_experiment,
    rng_for,
)
from robctl.robots import Dynamics, load_robot
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec, spec_from_data
from tests.helpers import small_spec

# A payload of 0–5 kg at (0.5, 0.2, 0) m from the tool, i.e. at (1.5, 0.2, 0) m in link2's frame (tool at x = 1 m).
PAYLOAD = {"payload": {"link": "tool", "mass": [0.0, 5.0], "com": [0.5, 0.2, 0.0]}}
X, Y = 1.5, 0.2
# A unit point mass there, link2's [m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about its origin, by hand.
UNIT_PAYLOAD = np.array([1.0, X, Y, 0.0, Y**2, -X * Y, X**2, 0.0, 0.0, X**2 + Y**2])
LINK2 = slice(10, 20)
SHORT = {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.05}


def _build(**overrides):
    overrides.setdefault("uncertainty", PAYLOAD)
    overrides.setdefault("trajectory", SHORT)
    return build_experiment(spec_from_data(small_spec(**overrides), None, "<test>", None))


def _added_mass(theta: np.ndarray) -> np.ndarray:
    """theta minus the URDF's: must be a multiple of UNIT_PAYLOAD on link2 and zero elsewhere."""
    delta = theta - load_robot("planar2").theta_urdf
    others = np.delete(delta, np.arange(10, 20))
    np.testing.assert_array_equal(others, 0.0)
    return delta[LINK2]


@pytest.mark.parametrize(
    ("choice", "mass"),
    [
        ("center", 2.5),
        ("upper", 5.0),
        ("lower", 0.0),
        ({"payload": 1.2}, 1.2),
        ({"delta": [0.5]}, 3.75),
        ({"vertex": [-1]}, 0.0),
    ],
)
def test_plant_choices_put_the_payload_mass_on_its_link(choice, mass):
    exp = _build(plant=choice)
    np.testing.assert_allclose(_added_mass(exp.plant.theta), mass * UNIT_PAYLOAD, atol=1e-14)
    assert exp.plant_in_set


@pytest.mark.parametrize(("choice", "mass"), [("center", 2.5), ("upper", 5.0), ({"payload": 4.0}, 4.0)])
def test_nominal_choices_are_points_of_the_same_set(choice, mass):
    exp = _build(plant="lower", nominal=choice)
    np.testing.assert_allclose(_added_mass(exp.nominal.theta), mass * UNIT_PAYLOAD, atol=1e-14)
    np.testing.assert_allclose(_added_mass(exp.plant.theta), 0.0, atol=1e-14)


def test_a_fraction_nominal_scales_the_plant_and_urdf_is_the_robots_own():
    exp = _build(plant="upper", nominal=0.8)
    np.testing.assert_allclose(exp.nominal.theta, 0.8 * exp.plant.theta, rtol=1e-15)
    np.testing.assert_array_equal(_build(plant="urdf").plant.theta, load_robot("planar2").theta_urdf)
    with pytest.raises(SpecError, match="relative to the plant") as err:
        _build(plant={"fraction": 0.5})
    assert err.value.path == "plant"


def test_a_payload_beyond_the_set_gives_a_plant_outside_it():
    exp = _build(plant={"payload": 6.0})
    np.testing.assert_allclose(_added_mass(exp.plant.theta), 6.0 * UNIT_PAYLOAD, atol=1e-14)
    assert not exp.plant_in_set


def test_a_plant_with_a_non_positive_mass_is_refused():
    with pytest.raises(SpecError, match="body mass is not positive") as err:
        _build(plant={"theta": {"link2.m": -1.0}})
    assert err.value.path == "plant" and err.value.file == "<test>"


def test_random_streams_are_deterministic_and_distinct():
    streams = (
        STREAM_PLANT,
        STREAM_SENSORS,
        STREAM_DISTURBANCE,
        STREAM_CONTROLLER,
        STREAM_MOTORS,
        STREAM_VOLTAGE_DISTURBANCE,
    )
    assert len(set(streams)) == 6
    draws = [rng_for(3, s).random(4) for s in streams]
    for s, d in zip(streams, draws):
        np.testing.assert_array_equal(rng_for(3, s).random(4), d)  # same seed and stream, same numbers
    assert len({tuple(d) for d in draws}) == 6
    assert not np.array_equal(rng_for(4, STREAM_PLANT).random(4), draws[0])


def test_a_random_plant_is_drawn_from_the_plant_stream():
    exp = _build(plant="random", seed=9)
    delta = rng_for(9, STREAM_PLANT).uniform(-1.0, 1.0, 1)
    np.testing.assert_allclose(_added_mass(exp.plant.theta), (2.5 + 2.5 * delta[0]) * UNIT_PAYLOAD, rtol=1e-14)
    np.testing.assert_array_equal(_build(plant="random", seed=9).plant.theta, exp.plant.theta)
    assert not np.array_equal(_build(plant="random", seed=10).plant.theta, exp.plant.theta)


def test_the_sensor_noise_does_not_depend_on_the_plant_drawn(tmp_path):
    """A random plant draws from its own stream: the noise realisation is that of a fixed plant."""
    noise = []
    for plant in ("random", "upper"):
        spec = small_spec(
            plant=plant,
            uncertainty=PAYLOAD,
            trajectory=SHORT,
            sensors={"position_noise": 1e-3},
            controller={"kind": "pd", "kp": 100, "kd": 10},
            seed=5,
        )
        [result] = run_loaded(spec_from_data(spec, None, "<test>", None), out_dir=tmp_path / plant)
        s = read_run(result.path, series=["q", "q_meas"]).series
        noise.append(s["q_meas"] - s["q"])
    assert np.std(noise[0]) == pytest.approx(1e-3, rel=0.3)
    np.testing.assert_allclose(noise[0], noise[1], rtol=0, atol=1e-15)


def test_the_time_grid_and_reference():
    exp = _build(sensors={"dt": 0.002}, simulation={"duration": 0.03})
    assert exp.n_samples == 15 and exp.dt == 0.002
    np.testing.assert_allclose(exp.time, np.arange(15) * 0.002, rtol=0, atol=0)
    np.testing.assert_allclose(exp.reference.q, np.sin(np.outer(exp.time, [2.0, 3.0])) * [0.5, 0.4], rtol=1e-15)
    np.testing.assert_allclose(exp.reference.dq, np.cos(np.outer(exp.time, [2.0, 3.0])) * [1.0, 1.2], rtol=1e-15)
    assert exp.substeps == 2  # RK4 steps of at most 1 ms
    assert _build(sensors={"dt": 0.0025}).substeps == 3
    assert _build(sensors={"dt": 0.0025}, simulation={"substeps": 1}).substeps == 1
    with pytest.raises(SpecError, match="shorter than one sample") as err:
        _build(simulation={"duration": 1e-4})
    assert err.value.path == "simulation.duration"
    with pytest.raises(SpecError, match="shorter than one sample") as err:  # the key that set the length
        _build(sensors={"dt": 0.2})
    assert err.value.path == "sensors.dt"
    with pytest.raises(SpecError, match="shorter than one sample"):  # half a sample rounds to none
        _build(sensors={"dt": 0.1})


def test_the_initial_state_is_on_the_reference_plus_the_offset():
    traj = {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "phase": [0.3, 0.0], "duration": 0.05}
    exp = _build(trajectory=traj, initial={"q_offset": [0.1, -0.2]})
    np.testing.assert_allclose(exp.q0, [0.5 * np.sin(0.3) + 0.1, -0.2], rtol=1e-15)
    np.testing.assert_allclose(exp.dq0, [0.5 * 2.0 * np.cos(0.3), 0.4 * 3.0], rtol=1e-15)
    assert exp.reference.q[0, 1] == 0.0  # the offset is not on the reference
    exp = _build(initial={"q": [1.0, 2.0], "dq": 0.5, "q_offset": 0.25})
    np.testing.assert_array_equal(exp.q0, [1.25, 2.25])
    np.testing.assert_array_equal(exp.dq0, [0.5, 0.5])


def test_torque_limits_default_to_the_robots_and_can_be_set():
    np.testing.assert_array_equal(_build().torque_limit, [np.inf, np.inf])  # planar2 has none
    np.testing.assert_array_equal(_build(actuators={"torque_limit": 30.0}).torque_limit, [30.0, 30.0])
    np.testing.assert_array_equal(_build(actuators={"torque_limit": [50.0, 20.0]}).torque_limit, [50.0, 20.0])


def _arrays(obj, depth: int = 0, seen=None):
    """Every ndarray and `Dynamics` reachable from ``obj`` through attributes, dicts and sequences."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 6:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        yield obj
        return
    if isinstance(obj, Dynamics):
        yield obj
    if isinstance(obj, dict):
        children = list(obj.values())
    elif isinstance(obj, (list, tuple)):
        children = list(obj)
    elif dataclasses.is_dataclass(obj) or type(obj).__module__.startswith("robctl"):
        children = list(vars(obj).values()) if hasattr(obj, "__dict__") else []
    else:
        return
    for child in children:
        yield from _arrays(child, depth + 1, seen)


@pytest.mark.parametrize(
    "kind",
    [
        "pd",
        "computed_torque",
        "spong_robust",
        "you_hall",
        "slotine_li",
        "ia_id",
        "ia_pb",
        "classical_robust",
        "r_alpha",
        "adaptive_sliding_mode",
    ],
)
def test_the_controller_context_carries_no_true_plant(kind):
    """Plant at 3.7 kg of payload, nominal at the centre: nothing a controller gets or keeps holds the plant's θ."""
    exp = _build(plant={"payload": 3.7}, nominal="center", controller={"kind": kind})
    plant_theta = exp.plant.theta
    ctx = exp.controller_context()
    assert ctx.nominal is not exp.nominal and ctx.nominal is not exp.plant
    np.testing.assert_array_equal(ctx.nominal.theta, exp.nominal.theta)
    for holder in (ctx, exp.make_controller(0)):
        found = list(_arrays(holder))
        assert any(isinstance(x, Dynamics) for x in found)  # the walk does reach the nominal model
        for x in found:
            assert x is not exp.plant
            values = x.theta if isinstance(x, Dynamics) else x
            assert not (values.shape == plant_theta.shape and np.allclose(values, plant_theta)), type(holder)


def test_controller_contexts_are_private_copies():
    exp = _build(actuators={"torque_limit": 30.0})
    ctx = exp.controller_context()
    ctx.torque_limit[:] = 0.0
    np.testing.assert_array_equal(exp.torque_limit, [30.0, 30.0])
    assert exp.controller_context().nominal is not ctx.nominal


MOTOR_BOX = {"motors": {"R": [4.0, 6.0], "L": [0.02, 0.03], "K_B": [0.81, 0.99], "K_T": [0.81, 0.99]}}


def _rled(**overrides):
    data = {
        "name": "rled",
        "seed": 2,
        "robot": "rled1",
        "plant": "center",
        "nominal": "center",
        "uncertainty": MOTOR_BOX,
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.05},
        "controller": {"kind": "pd", "kp": 40, "kd": 4, "current_loop": {"kp": 20.0, "ki": 100.0}},
    }
    data.update(overrides)
    return build_experiment(spec_from_data(data, None, "<test>", None))


def test_motor_choices_pick_points_of_the_motor_box():
    """φ = [R, L, K_B, K_T]: upper is the box's upper corner, the nominal its centre; outside is outside."""
    exp = _rled(plant="upper", actuators={"torque_limit": 1.8})
    np.testing.assert_allclose(exp.plant_motors.vector(), [6.0, 0.03, 0.99, 0.99], rtol=1e-15)
    np.testing.assert_allclose(exp.nominal_motors.vector(), [5.0, 0.025, 0.9, 0.9], rtol=1e-15)
    np.testing.assert_allclose(exp.current_limit, [1.8 / 0.99], rtol=1e-15)  # τ_max / (N K_T), N = 1, true K_T
    assert exp.plant_in_set
    np.testing.assert_allclose(
        _rled(plant={"vertex": [1, -1, 1, -1]}).plant_motors.vector(), [6.0, 0.02, 0.99, 0.81], rtol=1e-15
    )
    outside = _rled(plant={"theta": {"joint1.R": 7.0}})
    np.testing.assert_allclose(outside.plant_motors.vector(), [7.0, 0.025, 0.9, 0.9], rtol=1e-15)
    assert not outside.plant_in_set


def test_motor_settings_are_refused_where_they_cannot_hold():
    with pytest.raises(SpecError, match="exceeds the current limit") as err:
        _rled(actuators={"torque_limit": 1.8}, initial={"current": 3.0})  # 3 A > 1.8 / 0.9 A
    assert err.value.path == "initial.current"
    for overrides, path in (
        ({"initial": {"current": 1.0}}, "initial.current"),
        ({"actuators": {"voltage_limit": 12.0}}, "actuators.voltage_limit"),
        ({"voltage_disturbance": {"kind": "sinusoid", "amplitude": 0.5, "omega": 7.0}}, "voltage_disturbance"),
    ):
        with pytest.raises(SpecError, match="no motors") as err:
            _build(**overrides)  # planar2 is torque-driven
        assert err.value.path == path


def test_a_random_nominal_is_not_the_random_plant():
    """`plant: random` and `nominal: random` draw from streams of their own (they once coincided)."""
    exp = _build(plant="random", nominal="random")
    assert exp.uncertainty.parameters.contains(exp.nominal.theta)
    assert not np.allclose(exp.plant.theta, exp.nominal.theta)
    assert np.array_equal(exp.nominal.theta, _build(plant="center", nominal="random").nominal.theta)


def test_the_simulation_setup_resolves_the_run_limits():
    """velocity and error limits from ``simulation:``; saturation off: infinite torque limit; null: no limit."""
    limits = _build(
        simulation={"velocity_limit": 7.0, "max_error": 0.25}, actuators={"torque_limit": [30.0, 20.0]}
    ).setup.limits
    assert (limits.velocity_limit, limits.max_error) == (7.0, 0.25)
    np.testing.assert_array_equal(limits.torque_limit, [30.0, 20.0])
    assert limits.voltage_limit is None and limits.current_limit is None
    free = _build(simulation={"max_error": None}, actuators={"torque_limit": 30.0, "saturate": False}).setup.limits
    assert free.max_error == np.inf
    np.testing.assert_array_equal(free.torque_limit, [np.inf, np.inf])
    motor = _rled(actuators={"torque_limit": 1.8, "voltage_limit": 12.0}).setup.limits
    np.testing.assert_array_equal(motor.voltage_limit, [12.0])
    np.testing.assert_allclose(motor.current_limit, [1.8 / 0.9], rtol=1e-15)
    unsaturated = _rled(actuators={"torque_limit": 1.8, "voltage_limit": 12.0, "saturate": False}).setup.limits
    np.testing.assert_array_equal(unsaturated.voltage_limit, [np.inf])
    assert unsaturated.current_limit is None


def test_the_setup_hands_out_fresh_sensors_and_disturbances_per_run():
    """Each run starts the noise stream over: two sensor models of one setup measure the same noise."""
    exp = _build(
        sensors={"position_noise": 1e-3, "velocity": {"kind": "moving_average", "window": 3}},
        disturbance={"kind": "random", "std": 0.5},
    )
    q, dq, tau = np.array([0.1, 0.2]), np.array([0.0, 1.0]), np.zeros(2)
    first, second = exp.setup.sensors(("q", "dq")), exp.setup.sensors(("q", "dq"))
    assert first is not second
    for sensors in (first, second):
        sensors.reset(q, dq)
    for _ in range(3):
        a, b = first.measure(q, dq, tau), second.measure(q, dq, tau)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.dq, b.dq)
    one, two = exp.setup.disturbance(), exp.setup.disturbance()
    assert one.out is not two.out and one.active
    e = np.zeros(2)
    d1 = one(3, 0.003, e).copy()
    two(7, 0.007, e)  # another run's sample leaves the first run's output alone
    np.testing.assert_array_equal(one.out, d1)
    np.testing.assert_array_equal(two(3, 0.003, e), d1)


def test_a_disturbance_of_the_wrong_length_is_refused_at_build_with_its_key(write_spec):
    """Checked when the experiment is built (before any run), naming the signal's own key and line."""
    bad = {"kind": "constant", "value": [1.0, 2.0, 3.0]}  # planar2 has 2 joints
    with pytest.raises(SpecError, match="3") as err:
        _build(disturbance=[{"kind": "constant", "value": 0.1}, bad])
    assert err.value.path == "disturbance[1].value"
    with pytest.raises(SpecError) as err:
        _build(disturbance=bad)
    assert err.value.path == "disturbance.value"
    with pytest.raises(SpecError) as err:
        _rled(voltage_disturbance={"kind": "constant", "value": [1.0, 2.0]})  # rled1 has 1 joint
    assert err.value.path == "voltage_disturbance.value"
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(small_spec(disturbance=[bad]))))
    assert err.value.path == "disturbance[0].value" and err.value.line is not None
