"""Uncertainty sets: payload generator, sound enclosure of physical intervals, choices."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robctl.errors import SpecError
from robctl.robots import load_robot
from robctl.uncertainty import (
    DeltaChoice,
    UncertaintySpec,
    build_uncertainty,
    choose_parameters,
    load_uncertainty_file,
    uncertainty_to_dict,
)


@pytest.fixture(scope="module")
def planar2():
    return load_robot("planar2")


def test_payload_is_one_exact_generator(planar2):
    uset = build_uncertainty(UncertaintySpec.model_validate({"payload": {"link": "tool", "mass": [0.0, 5.0]}}), planar2)
    Z = uset.parameters
    assert Z.k == 1 and Z.names == ("payload.mass",)
    # delta = +1 is the robot with a 5 kg point mass at the tool (x = 1 m in link 2's body frame).
    theta = Z.point([1.0])
    robot_with_mass = planar2.theta_urdf.copy()
    sl = planar2.body_slice("tool")
    placement = planar2.link_placement("tool")
    robot_with_mass[sl] += pin.Inertia(5.0, placement.translation, np.zeros((3, 3))).toDynamicParameters()
    np.testing.assert_allclose(theta, robot_with_mass, atol=1e-12)
    np.testing.assert_allclose(Z.point([-1.0]), planar2.theta_urdf, atol=1e-12)


def test_payload_choice_maps_mass_to_coefficient(planar2):
    uset = build_uncertainty(UncertaintySpec.model_validate({"payload": {"link": "tool", "mass": [1.0, 5.0]}}), planar2)
    rng = np.random.default_rng(0)
    theta = choose_parameters(DeltaChoice(payload=2.0), uset, planar2, rng, None, "plant")
    np.testing.assert_allclose(theta, uset.parameters.point([-0.5]))
    with pytest.raises(SpecError):
        choose_parameters(DeltaChoice(payload=2.0), build_uncertainty(None, planar2), planar2, rng, None, "plant")


def test_physical_intervals_are_enclosed(planar2):
    """Sampled physical parameters always map inside the enclosure (nonlinear map)."""
    spec = UncertaintySpec.model_validate(
        {
            "links": {
                "link2": {
                    "mass": [4.0, 6.0],
                    "com": [[0.4, 0.6], [-0.05, 0.05], [-0.02, 0.02]],
                    "inertia": {"izz": [0.3, 0.5], "ixx": [0.01, 0.02], "iyy": [0.3, 0.5]},
                }
            }
        }
    )
    Z = build_uncertainty(spec, planar2).parameters
    sl = planar2.body_slice("link2")
    lo, hi = Z.center[sl] - Z.radius[sl], Z.center[sl] + Z.radius[sl]
    rng = np.random.default_rng(1)
    R = planar2.link_placement("link2").rotation
    for _ in range(2000):
        m = rng.uniform(4, 6)
        c = rng.uniform([0.4, -0.05, -0.02], [0.6, 0.05, 0.02])
        Ic = np.diag([rng.uniform(0.01, 0.02), rng.uniform(0.3, 0.5), rng.uniform(0.3, 0.5)])
        pi = pin.Inertia(m, R @ c, R @ Ic @ R.T).toDynamicParameters()
        assert np.all(pi >= lo - 1e-12) and np.all(pi <= hi + 1e-12)
    # The enclosure is not absurdly loose: the mass interval is exact.
    assert lo[0] == pytest.approx(4.0) and hi[0] == pytest.approx(6.0)


def test_scale_friction_and_disturbance(planar2):
    spec = UncertaintySpec.model_validate(
        {"scale": 0.2, "friction": {"viscous": [0.0, 1.0]}, "disturbance": {"bound": [1.0, 2.0]}}
    )
    uset = build_uncertainty(spec, planar2)
    body = planar2.theta_urdf[: planar2.n_body_params]
    np.testing.assert_allclose(uset.parameters.radius[: planar2.n_body_params], 0.2 * np.abs(body))
    sl = planar2.joint_param_slice("viscous")
    np.testing.assert_allclose(uset.parameters.center[sl], 0.5)
    np.testing.assert_allclose(uset.disturbance.radius, [1.0, 2.0])


def test_named_choices_and_containment(planar2):
    uset = build_uncertainty(UncertaintySpec.model_validate({"scale": 0.1}), planar2)
    rng = np.random.default_rng(2)
    Z = uset.parameters
    upper = choose_parameters("upper", uset, planar2, rng, None, "plant")
    assert Z.contains(upper) and Z.contains(choose_parameters("random", uset, planar2, rng, None, "plant"))
    assert not Z.contains(1.5 * Z.center)
    nominal = choose_parameters(0.8, uset, planar2, rng, upper, "nominal")
    np.testing.assert_allclose(nominal, 0.8 * upper)


def test_uncertainty_file_round_trip(planar2, tmp_path):
    import yaml

    uset = build_uncertainty(
        UncertaintySpec.model_validate(
            {"payload": {"link": "tool", "mass": [0.0, 2.0]}, "disturbance": {"bound": 0.5}}
        ),
        planar2,
    )
    path = tmp_path / "bounds.yaml"
    path.write_text(yaml.safe_dump(uncertainty_to_dict(uset, planar2)))
    back = load_uncertainty_file(path, planar2)
    np.testing.assert_allclose(back.parameters.center, uset.parameters.center)
    np.testing.assert_allclose(back.parameters.generators, uset.parameters.generators)
    np.testing.assert_allclose(back.disturbance.radius, uset.disturbance.radius)
    via_spec = build_uncertainty(UncertaintySpec.model_validate({"from": "bounds.yaml"}), planar2, tmp_path)
    np.testing.assert_allclose(via_spec.parameters.generators, uset.parameters.generators)
