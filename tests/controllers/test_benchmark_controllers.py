"""The benchmark controllers of seed 001 §IV-A and their offline constants.

classical_robust (§IV-A-1), r_alpha (§IV-A-2; seed 002 §3, §6),
adaptive_sliding_mode (§IV-A-3, eq. (37)) and robctl.offline_bounds.
Short planar2 horizons; offline constants with a few thousand samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.offline_bounds import (
    StateBoxSpec,
    build_state_box,
    classical_robust_constants,
    r_alpha_bounds,
    sample_chunks,
)
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec
from robctl.trajectories import Reference
from robctl.uncertainty import UncertaintySpec, build_uncertainty
from tests.helpers import small_spec

SAMPLES = 4000
PAYLOAD_0_5 = {"payload": {"link": "tool", "mass": [0.0, 5.0]}}
PAYLOAD_2_3 = {"payload": {"link": "tool", "mass": [2.0, 3.0]}}
TRAJ = {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 1.5}
SEED002_JOINT_MAP = np.array([[1.0, 0.0], [-1.0, 1.0]])  # q_robctl = T q_seed (seed 002 measures q2 absolutely)


def simulate(write_spec, tmp_path, controller: dict, **overrides):
    """Run a small planar2 spec with one controller; (RunResult, RunData with every series)."""
    controller = {"samples": SAMPLES, **controller} if controller["kind"] != "adaptive_sliding_mode" else controller
    spec = small_spec(controller=controller, **{"trajectory": TRAJ, **overrides})
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    return result, read_run(result.path, series=True)


def error_norm(data) -> np.ndarray:
    """‖e(t)‖ (N,), rad."""
    return np.linalg.norm(data.series["q_des"] - data.series["q"], axis=1)


def planar2_set(spec: dict):
    robot = load_robot("planar2")
    return robot, build_uncertainty(UncertaintySpec.model_validate(spec), robot)


# -- offline bounds ---------------------------------------------------------------


def test_sampled_terms_match_pinocchio_on_ur5_with_friction():
    """M, g + f, n and the Christoffel tensor of a chunk equal Pinocchio's on the sampled (q, q̇, θ)."""
    robot = load_robot("ur5")
    uset = build_uncertainty(
        UncertaintySpec.model_validate({"scale": 0.1, "friction": {"viscous": [0.1, 0.5], "coulomb": [0.2, 1.0]}}),
        robot,
    )
    box = build_state_box(StateBoxSpec(q="full", dq=[[-2.0, 2.0]] * 6, ddq_norm=1.0), 6, None)
    chunk = next(sample_chunks(robot, uset, box, uset.parameters.center, 40, seed=5, christoffel=True))
    rng = np.random.default_rng(0)
    for s, k in zip(rng.integers(0, chunk.q.shape[0], 3), rng.integers(0, chunk.christoffel.shape[1], 3)):
        q, dq, dyn = chunk.q[s], chunk.dq[s], robot.dynamics(chunk.theta[s, k])
        np.testing.assert_allclose(chunk.M[s, k], dyn.mass_matrix(q), atol=1e-10)
        np.testing.assert_allclose(chunk.gf[s, k], dyn.gravity(q) + dyn.friction(dq), atol=1e-9)
        np.testing.assert_allclose(chunk.nle[s, k], dyn.nonlinear_effects(q, dq), atol=1e-9)
        C = np.einsum("ijk,k->ij", chunk.christoffel[s, k], dq)
        np.testing.assert_allclose(C @ dq, dyn.nonlinear_effects(q, dq) - dyn.gravity(q) - dyn.friction(dq), atol=1e-9)
        C_pin = dyn.coriolis_matrix(q, dq)
        np.testing.assert_allclose(C + C.T, C_pin + C_pin.T, atol=1e-9)  # both equal Ṁ
        np.testing.assert_allclose(chunk.christoffel[s, k], np.swapaxes(chunk.christoffel[s, k], 1, 2))


def test_offline_constants_are_deterministic_and_bound_every_sample():
    robot, uset = planar2_set(PAYLOAD_0_5)
    box = build_state_box(StateBoxSpec(q="full", dq=[[-1.0, 1.0]] * 2, ddq_norm=2.0), 2, None)
    beta = r_alpha_bounds(robot, uset, box, SAMPLES, seed=3)
    assert beta == r_alpha_bounds(robot, uset, box, SAMPLES, seed=3)
    assert beta != r_alpha_bounds(robot, uset, box, SAMPLES, seed=4)
    eig = np.concatenate(
        [
            np.linalg.eigvalsh(c.M).reshape(-1, 2)
            for c in sample_chunks(robot, uset, box, uset.parameters.center, SAMPLES, 3, all_vertices=True)
        ]
    )
    assert eig[:, 0].min() == pytest.approx(beta.beta0, rel=1e-12)  # attained: the sampled minimum
    assert eig[:, 1].max() == pytest.approx(beta.beta1, rel=1e-12)
    assert np.all(eig[:, 0] >= beta.beta0) and np.all(eig[:, 1] <= beta.beta1)
    theta0 = uset.parameters.center
    cr = classical_robust_constants(robot, uset, box, theta0, SAMPLES, 3, scalar=False)
    assert cr == classical_robust_constants(robot, uset, box, theta0, SAMPLES, 3, scalar=False)
    for chunk in sample_chunks(robot, uset, box, theta0, SAMPLES, 3):
        inv_eig = 1.0 / np.linalg.eigvalsh(chunk.M)
        assert inv_eig.min() >= cr.B_m * (1 - 1e-12) and inv_eig.max() <= cr.B_M * (1 + 1e-12)
        residual = np.eye(2) - np.linalg.solve(chunk.M, np.broadcast_to(chunk.M0[:, None], chunk.M.shape))
        assert np.linalg.norm(residual, ord=2, axis=(-2, -1)).max() <= cr.alpha * (1 + 1e-12)
        assert np.linalg.norm(chunk.nle0[:, None] - chunk.nle, axis=-1).max() <= cr.eta * (1 + 1e-12)


def test_scalar_nominal_inertia_of_footnote_5_gives_alpha_below_one():
    robot, uset = planar2_set(PAYLOAD_0_5)
    box = build_state_box(StateBoxSpec(q="full", dq=[[-1.0, 1.0]] * 2, ddq_norm=2.0), 2, None)
    model = classical_robust_constants(robot, uset, box, uset.parameters.center, SAMPLES, 0, scalar=False)
    scalar = classical_robust_constants(robot, uset, box, uset.parameters.center, SAMPLES, 0, scalar=True)
    assert model.alpha > 1  # the centre model does not satisfy the assumption for a 0-5 kg payload
    assert scalar.scalar_inertia == pytest.approx(2 / (scalar.B_M + scalar.B_m))
    assert scalar.alpha == pytest.approx((scalar.B_M - scalar.B_m) / (scalar.B_M + scalar.B_m), rel=1e-9)
    assert scalar.alpha < 1


def test_r_alpha_bounds_reproduce_seed_002_section_6_in_its_coordinates():
    """β0 = 0.83, β1 = 18.21, β2 = 10.61, β3 = 164.35 (g = 9.8) with seed 002's absolute q2."""
    robot, uset = planar2_set(PAYLOAD_0_5)
    box = build_state_box(StateBoxSpec(q="full", dq=[[-1.0, 1.0]] * 2, ddq_norm=1.0), 2, None)
    seed_coords = r_alpha_bounds(robot, uset, box, 20000, seed=0, joint_map=SEED002_JOINT_MAP)
    assert seed_coords.beta0 == pytest.approx(0.83, abs=0.005)
    assert seed_coords.beta1 == pytest.approx(18.21, abs=0.005)
    assert seed_coords.beta2 == pytest.approx(10.61, abs=0.005)
    assert seed_coords.beta3 == pytest.approx(164.35 * 9.81 / 9.8, rel=2e-3)  # robctl's g = 9.81
    own = r_alpha_bounds(robot, uset, box, 20000, seed=0)
    assert own.beta1 > 2 * seed_coords.beta1  # relative q2: another inertia matrix, other bounds


def test_state_box_from_reference_and_its_errors():
    t = np.linspace(0, 1, 11)[:, None]
    ref = Reference(np.hstack([t, -t]), np.hstack([t, 2 * t]), np.hstack([3 * t, 4 * t]), np.zeros((11, 2)))
    box = build_state_box(StateBoxSpec(q_margin=0.1, dq_margin=0.5), 2, ref)
    np.testing.assert_allclose([box.q_lo, box.q_hi], [[-0.1, -1.1], [1.1, 0.1]])
    np.testing.assert_allclose([box.dq_lo, box.dq_hi], [[-0.5, -0.5], [1.5, 2.5]])
    assert box.ddq_norm_max == pytest.approx(5.0)
    with pytest.raises(SpecError) as info:
        build_state_box(StateBoxSpec(), 2, None)
    assert info.value.path == "state_box.q"
    with pytest.raises(SpecError) as info:
        build_state_box(StateBoxSpec(q=[[0.0, 1.0]], dq=[[0.0, 1.0]] * 2, ddq_norm=1.0), 2, None)
    assert info.value.path == "state_box.q"


# -- controllers on planar2 ---------------------------------------------------------


def test_classical_robust_tracks_the_exact_nominal_model(write_spec, tmp_path):
    """M0 = M(q, θ0) on a plant equal to the nominal: near-zero error; the robust term stays active."""
    result, data = simulate(
        write_spec,
        tmp_path,
        {"kind": "classical_robust", "nominal_inertia": "model"},
        uncertainty=PAYLOAD_2_3,
        plant="center",
        nominal="center",
    )
    assert result.status == "ok"
    assert result.summary["max_error_rad"] < 1e-3
    assert np.all(data.series["controller/rho"] > result.summary["const.rho_cr_0"] * (1 - 1e-9))
    assert 0 < result.summary["const.alpha_cr"] < 1


def test_r_alpha_tracks_the_exact_nominal_model(write_spec, tmp_path):
    result, data = simulate(
        write_spec,
        tmp_path,
        {"kind": "r_alpha", "alpha": 2.0, "r": 0.05},
        uncertainty=PAYLOAD_2_3,
        plant="center",
        nominal="center",
        sensors={"dt": 2e-4},
    )
    assert result.status == "ok"
    assert error_norm(data).max() < 0.05 / 3


@pytest.mark.parametrize(
    "controller",
    [
        {"kind": "classical_robust"},
        {"kind": "r_alpha", "alpha": 1.0, "r": 0.3},
        {"kind": "adaptive_sliding_mode", "Lambda": 100, "Q": 20, "k_hat0": 5.0},
    ],
)
@pytest.mark.parametrize("plant", ["lower", "upper"])
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_stays_bounded_on_a_vertex_plant(write_spec, tmp_path, controller, plant):
    result, data = simulate(
        write_spec, tmp_path, controller, uncertainty=PAYLOAD_0_5, plant=plant, initial={"q_offset": [0.05, -0.05]}
    )
    assert result.status == "ok" and result.summary["plant_in_set"]
    e = error_norm(data)
    assert e[len(e) // 2 :].max() < 0.3
    assert np.all(np.isfinite(data.series["tau"]))


def test_r_alpha_property_holds_on_a_vertex_plant(write_spec, tmp_path):
    """‖e(t)‖ ≤ (‖e0‖ + R0 t) e^(−αt) + r with R0 = sqrt(β1/β0) ‖r(0)‖ (Λ = αI; seed 002 §2-3)."""
    alpha, r = 2.0, 0.05
    result, data = simulate(
        write_spec,
        tmp_path,
        {"kind": "r_alpha", "alpha": alpha, "r": r},
        uncertainty=PAYLOAD_0_5,
        plant="upper",
        nominal="center",
        initial={"q_offset": [0.15, -0.1]},
        sensors={"dt": 2e-4},
    )
    assert result.status == "ok"
    t, e = data.series["time"], error_norm(data)
    s = result.summary
    R0 = math.sqrt(s["const.beta1"] / s["const.beta0"]) * data.series["controller/r_norm"][0]
    envelope = (e[0] + R0 * t) * np.exp(-alpha * t) + r
    assert np.all(e <= envelope)
    assert e[-1] < r < e[0]  # it did converge into the ball from outside


def test_r_alpha_design_follows_the_conditions(write_spec, tmp_path):
    result, _ = simulate(
        write_spec,
        tmp_path,
        {"kind": "r_alpha", "alpha": 1.0, "r": 0.3},
        uncertainty=PAYLOAD_0_5,
        trajectory={**TRAJ, "duration": 0.05},
    )
    s = result.summary
    assert s["const.Lambda"] == pytest.approx([1.0, 1.0])
    assert s["const.Q"] == pytest.approx([s["const.beta1"]] * 2)
    assert s["const.delta"] == pytest.approx(0.3**2 * s["const.beta1"] * s["const.beta0"] / s["const.beta1"])


def test_asm_without_adaptation_is_lambda_r(write_spec, tmp_path):
    lam, qg = np.array([100.0, 60.0]), np.array([20.0, 15.0])
    _, data = simulate(
        write_spec,
        tmp_path,
        {"kind": "adaptive_sliding_mode", "Lambda": lam.tolist(), "Q": qg.tolist(), "adaptive": False},
        uncertainty=PAYLOAD_0_5,
    )
    se = data.series
    r = (se["dq_des"] - se["dq_meas"]) + qg * (se["q_des"] - se["q_meas"])
    np.testing.assert_allclose(se["tau_command"], lam * r, atol=1e-9)
    assert np.all(se["controller/k_hat"] == 0.1) and np.all(se["controller/rho"] == 0)


def test_asm_adaptation_starts_at_adaptive_start_and_lowers_the_error(write_spec, tmp_path):
    base = {"kind": "adaptive_sliding_mode", "Lambda": 100, "Q": 20, "k_hat0": 20.0}
    runs = {}
    for name, extra in {"off": {"adaptive": False}, "on": {}, "late": {"adaptive_start": 0.5}}.items():
        runs[name] = simulate(write_spec, tmp_path, {**base, **extra}, uncertainty=PAYLOAD_0_5, plant="upper")
    _, late = runs["late"]
    t, k_hat, rho = late.series["time"], late.series["controller/k_hat"], late.series["controller/rho"]
    assert np.all(k_hat[t <= 0.5] == 20.0) and np.all(rho[t < 0.5] == 0)
    assert np.all(rho[t >= 0.5] > 0) and np.any(k_hat[-1] != 20.0)
    assert runs["on"][0].summary["rms_error_rad"] < 0.95 * runs["off"][0].summary["rms_error_rad"]


def test_asm_printed_law_drives_gains_negative_where_leakage_does_not(write_spec, tmp_path):
    """Good tracking (‖r‖‖ξ‖^i < α_i‖ξ‖): the printed law's K̂_1, K̂_2 cross zero; σ-modification stays > 0."""
    traj = {
        "kind": "sinusoid",
        "offset": [-math.pi / 2, 0.0],
        "amplitude": [0.2, 0.2],
        "omega": [2.0, 3.0],
        "duration": 2.0,
    }
    k_min = {}
    for law in ("printed", "leakage"):
        _, data = simulate(
            write_spec,
            tmp_path,
            {
                "kind": "adaptive_sliding_mode",
                "Lambda": 100,
                "Q": 20,
                "k_hat0": 0.01,
                "alpha": 1.0,
                "adaptation_law": law,
            },
            uncertainty=PAYLOAD_0_5,
            plant="upper",
            trajectory=traj,
        )
        k_min[law] = data.series["controller/k_hat"].min(axis=0)
    assert k_min["printed"][2] < 0 and k_min["printed"][1] < 0
    assert np.all(k_min["leakage"] > 0)


# -- one step against the printed laws ---------------------------------------------


def one_step(write_spec, controller: dict, uncertainty: dict = PAYLOAD_0_5):
    """(controller, nominal Dynamics, measurement, reference sample, command) after one step off the reference."""
    from robctl.controllers.base import Measurement, ReferenceSample

    spec = small_spec(controller=controller, uncertainty=uncertainty)
    exp = build_experiment(load_spec(write_spec(spec)))
    ctrl = exp.make_controller(0)
    ctrl.reset()
    ref = ReferenceSample(np.array([0.3, -0.2]), np.array([0.5, 1.0]), np.array([-2.0, 3.0]), np.zeros(2))
    meas = Measurement(np.array([0.25, -0.1]), np.array([0.9, 0.4]), np.zeros(2))
    out = ctrl.step(0.0, meas, ref)
    return ctrl, exp.nominal, meas, ref, out.command.copy()


@pytest.mark.parametrize("inertia", ["scalar", "model"])
def test_classical_robust_step_is_the_printed_law(write_spec, inertia):
    from scipy.linalg import solve_continuous_lyapunov

    ctrl, nominal, meas, ref, u = one_step(
        write_spec,
        {"kind": "classical_robust", "samples": 2000, "delta": 0.05, "nominal_inertia": inertia},
        PAYLOAD_2_3,
    )
    s = ctrl.constants()
    kp, kd = 225.0, 19.5
    e, de = ref.q - meas.q, ref.dq - meas.dq
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-kp * np.eye(2), -kd * np.eye(2)]])
    P = solve_continuous_lyapunov(A.T, -np.diag([10.0, 10.0, 1.0, 1.0]))
    z = P[2:] @ np.concatenate([e, de])
    rho = (
        s["alpha_cr"] * s["Q_M"]
        + s["alpha_cr"] * math.hypot(kp, kd) * math.hypot(*e, *de)
        + s["B_M"] * (s["eta_cr"] + s["beta_d"])
    ) / (1 - s["alpha_cr"])
    nu = rho * z / max(np.linalg.norm(z), 0.05)
    M0 = s["M0_scalar"] * np.eye(2) if inertia == "scalar" else nominal.mass_matrix(meas.q)
    expected = M0 @ (ref.ddq + kd * de + kp * e + nu) + nominal.nonlinear_effects(meas.q, meas.dq)
    np.testing.assert_allclose(u, expected, rtol=1e-9)


def test_r_alpha_step_is_the_printed_law(write_spec):
    ctrl, _, meas, ref, u = one_step(write_spec, {"kind": "r_alpha", "samples": 2000, "alpha": 2.0, "r": 0.1})
    s = ctrl.constants()
    lam, Q, delta = np.array(s["Lambda"]), np.array(s["Q"]), s["delta"]
    e, de = ref.q - meas.q, ref.dq - meas.dq
    r, dq_a, ddq_a = de + lam * e, ref.dq + lam * e, ref.ddq + lam * de
    rho = s["beta1"] * np.linalg.norm(ddq_a) + s["beta2"] * np.linalg.norm(dq_a) * np.linalg.norm(meas.dq) + s["beta3"]
    np.testing.assert_allclose(u, Q * r + rho**2 * r / (rho * np.linalg.norm(r) + delta), rtol=1e-12)


def test_asm_step_is_eq_37_and_integrates_the_law(write_spec):
    ctrl, _, meas, ref, u = one_step(
        write_spec, {"kind": "adaptive_sliding_mode", "Lambda": [30, 20], "Q": [5, 8], "k_hat0": [1.0, 2.0, 3.0]}
    )
    e, de = ref.q - meas.q, ref.dq - meas.dq
    r, xi = de + np.array([5, 8]) * e, math.hypot(*e, *de)
    rho = 1.0 + 2.0 * xi + 3.0 * xi**2
    np.testing.assert_allclose(u, np.array([30, 20]) * r + rho * np.sign(r), rtol=1e-12)
    rate = np.linalg.norm(r) * xi ** np.arange(3) - np.array([0.07, 0.3, 0.3]) * np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(ctrl.state.k_hat, [1.0, 2.0, 3.0] + 1e-3 * rate, rtol=1e-12)


# -- parameter validation ------------------------------------------------------------


@pytest.mark.parametrize(
    "controller, path",
    [
        ({"kind": "classical_robust", "kp": [100, -1]}, "controller.kp"),
        ({"kind": "classical_robust", "delta": 0.0}, "controller.delta"),
        ({"kind": "classical_robust", "q_weights": [1, 1, 1]}, "controller.q_weights"),
        ({"kind": "classical_robust", "nominal_inertia": "model"}, "controller.nominal_inertia"),
        ({"kind": "classical_robust", "state_box": {"q": [[0, 1]]}}, "controller.state_box.q"),
        ({"kind": "classical_robust", "samples": 0}, "controller.samples"),
        ({"kind": "r_alpha", "alpha": -1.0}, "controller.alpha"),
        ({"kind": "r_alpha", "r": 0.0}, "controller.r"),
        ({"kind": "r_alpha", "Lambda": 0.5}, "controller.Lambda"),
        ({"kind": "r_alpha", "Q": 1.0}, "controller.Q"),
        ({"kind": "r_alpha", "delta": 10.0}, "controller.delta"),
        ({"kind": "adaptive_sliding_mode", "Lambda": [10, 0]}, "controller.Lambda"),
        ({"kind": "adaptive_sliding_mode", "Q": -2}, "controller.Q"),
        ({"kind": "adaptive_sliding_mode", "alpha": [0.1, 0.2]}, "controller.alpha"),
        ({"kind": "adaptive_sliding_mode", "k_hat0": [1, 0, 1]}, "controller.k_hat0"),
    ],
)
def test_bad_parameters_are_spec_errors_with_their_key_path(write_spec, controller, path):
    if controller["kind"] != "adaptive_sliding_mode":
        controller = {"samples": 2000, **controller}
    spec = small_spec(controller=controller, uncertainty=PAYLOAD_0_5)
    with pytest.raises(SpecError) as info:
        build_experiment(load_spec(write_spec(spec))).make_controller(0)
    assert info.value.path == path
    assert info.value.line is not None


def test_cli_refuses_a_bad_design_with_exit_2(cli, write_spec):
    spec = small_spec(controller={"kind": "r_alpha", "samples": 2000, "Q": 1.0}, uncertainty=PAYLOAD_0_5)
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2
    assert "controller.Q" in result.stderr and "Traceback" not in result.stderr
