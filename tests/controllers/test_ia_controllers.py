"""IA-ID and IA-PB controllers (seed 001): soundness of the logged bound, GUUB, robust performance."""

from __future__ import annotations

import numpy as np
import pytest

from robctl.controllers.ia_id import lyapunov_matrix
from robctl.errors import SpecError
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec
from tests.helpers import small_spec

SET = {
    "scale": 0.1,
    "payload": {"link": "tool", "mass": [0.0, 2.0]},
    "friction": {"viscous": [0.0, 0.5], "armature": [0.0, 0.1]},
    "disturbance": {"bound": 0.5},
}
SINE = {"kind": "sinusoid", "amplitude": [0.8, 0.6], "omega": [3.1416, 3.1416], "duration": 2.0}


def _spec(controller, **over):
    spec = small_spec(
        uncertainty=SET, plant="random", nominal="center", trajectory=SINE, controller=controller, sensors={"dt": 0.004}
    )
    spec.update(over)
    return spec


def _run(write_spec, tmp_path, spec, name="spec.yaml"):
    [result] = run_loaded(load_spec(write_spec(spec, name)), out_dir=tmp_path)
    return result


def test_lyapunov_matrix_hand_case():
    """n = 1, KP = KD = 1, Q = I: P = [[1.5, 0.5], [0.5, 1]] (by hand from AᵀP + PA = −Q)."""
    P = lyapunov_matrix(np.array([1.0]), np.array([1.0]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(P, [[1.5, 0.5], [0.5, 1.0]], atol=1e-12)


FILTERED = {"dt": 0.004, "velocity": {"kind": "moving_average", "window": 3}, "quantization": 1e-5}
NOISY = {"dt": 0.001, "velocity_noise": 0.01, "quantization": 1e-5}


@pytest.mark.parametrize(
    "controller, sensors",
    [
        ({"kind": "ia_id"}, NOISY),  # eq. (17)'s gain grows with ‖ρ‖²: 4 ms is too slow for it on this set
        ({"kind": "ia_pb", "variant": "guub"}, FILTERED),
        ({"kind": "ia_pb", "bounds": "interval_rnea", "integral_start": 0.5}, FILTERED),
    ],
)
def test_bound_is_sound_at_every_logged_sample(write_spec, tmp_path, controller, sensors):
    """Random plant of the set, noisy measurements, a disturbance inside the box."""
    spec = _spec(controller, sensors=sensors, disturbance={"kind": "sinusoid", "amplitude": 0.4, "omega": 5.0})
    result = _run(write_spec, tmp_path, spec)
    assert result.status == "ok" and result.summary["plant_in_set"]
    assert result.summary["bound_soundness"] == 1.0
    run = read_run(result.path, series=["perturbation/true", "perturbation/lower", "perturbation/upper"])
    true, lo, hi = (run.series[f"perturbation/{k}"] for k in ("true", "lower", "upper"))
    assert np.all(np.isfinite(true)) and np.all(lo <= true + 1e-9) and np.all(true <= hi + 1e-9)
    assert np.ptp(true, axis=0).min() > 1e-3  # a real, varying perturbation was bounded


def test_soundness_check_catches_a_plant_outside_the_set(write_spec, tmp_path):
    """The same check on a plant with a 6 kg payload (set: 0–2 kg) reports violations."""
    result = _run(write_spec, tmp_path, _spec({"kind": "ia_id"}, plant={"payload": 6.0}))
    assert not result.summary["plant_in_set"]
    assert result.summary["bound_soundness"] < 0.5


def test_sampling_bound_is_flagged_and_misses_a_vertex_plant(write_spec, tmp_path):
    sampled = _run(
        write_spec,
        tmp_path,
        _spec({"kind": "ia_pb", "variant": "guub", "bounds": "sampling", "bound_samples": 200}, plant="upper"),
        "s.yaml",
    )
    exact = _run(write_spec, tmp_path, _spec({"kind": "ia_pb", "variant": "guub"}, plant="upper"), "e.yaml")
    assert sampled.summary["bound_guaranteed"] is False and exact.summary["bound_guaranteed"] is True
    assert exact.summary["bound_soundness"] == 1.0
    assert sampled.summary["bound_soundness"] < 0.5


def test_ia_id_beats_the_nominal_law_without_robust_term(write_spec, tmp_path):
    """At 1 ms (at 4 ms eq. (17)'s gain is too high for this set and IA-ID diverges), both runs whole."""
    ia = _run(write_spec, tmp_path, _spec({"kind": "ia_id"}, plant="upper", sensors={"dt": 0.001}), "a.yaml")
    nominal = _run(
        write_spec,
        tmp_path,
        _spec({"kind": "computed_torque", "kp": 225, "kd": 19.5}, plant="upper", sensors={"dt": 0.001}),
        "b.yaml",
    )
    assert ia.status == "ok" and nominal.status == "ok"
    assert ia.summary["rms_error_rad"] < 0.8 * nominal.summary["rms_error_rad"]


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_ia_pb_guub_stays_below_its_ultimate_bound_on_ten_plants(write_spec, tmp_path):
    """seed 001 §III-B-1: ultimately ‖r‖ ≤ (1/κP) sqrt(λM/λm); 10 random plants, 2 s each."""
    for seed in range(10):
        spec = _spec(
            {"kind": "ia_pb", "variant": "guub", "kappa_p": 2.0},
            seed=seed,
            simulation={"settle_time": 1.0},
            initial={"q_offset": [0.2, -0.2]},
        )
        result = _run(write_spec, tmp_path, spec, f"p{seed}.yaml")
        s = result.summary
        assert result.status == "ok"
        expected = np.sqrt(s["const.lambda_M"] / s["const.lambda_m"]) / 2.0
        assert s["ultimate_bound"] == pytest.approx(expected)
        assert s["ultimate_within_bound"] and s["ultimate_observed"] < s["ultimate_bound"]


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_robust_performance_meets_epsilon_in_the_last_run(write_spec, tmp_path):
    """ε = 3 mrad, three 2 s runs, integrals from the second: ‖e‖ < ε for ≥ 95 % of the last run.

    The GUUB variant on the same plant does not meet ε (so the integral action did it).
    """
    base = _spec(
        None,
        plant="upper",
        trajectory={**SINE, "repeat": 3},
        sensors={"dt": 0.001},
        simulation={"settle_time": 4.0, "epsilon": 0.003},
    )
    rp = _run(
        write_spec,
        tmp_path,
        {
            **base,
            "controller": {"kind": "ia_pb", "epsilon": 0.003, "kappa_i": 2000, "phi_i": 2000, "integral_start": 2.0},
        },
        "rp.yaml",
    )
    guub = _run(write_spec, tmp_path, {**base, "controller": {"kind": "ia_pb", "variant": "guub"}}, "g.yaml")
    assert rp.status == "ok" and rp.summary["within_epsilon_settled"] >= 0.95
    assert guub.summary["within_epsilon_settled"] < 0.5


def test_kappa_and_phi_integrate_f_of_the_error(write_spec, tmp_path):
    """κ(t) = κP + κI ∫f, φ(t) = φP + φI ∫f, f = ‖e‖ outside ε, 0 inside, from integral_start on."""
    p = {
        "kind": "ia_pb",
        "kappa_p": 1.5,
        "phi_p": 2.0,
        "kappa_i": 3.0,
        "phi_i": 40.0,
        "epsilon": 0.004,
        "integral_start": 0.4,
        "integral_stop": 1.6,
    }
    result = _run(write_spec, tmp_path, _spec(p, initial={"q_offset": [0.05, 0.0]}))
    run = read_run(result.path, series=["time", "controller/e", "controller/kappa", "controller/phi"])
    t, e = run.series["time"], np.linalg.norm(run.series["controller/e"], axis=1)
    f = np.where((e >= 0.004) & (t >= 0.4) & (t < 1.6), e, 0.0) * 0.004
    integral = np.concatenate([[0.0], np.cumsum(f)[:-1]])
    np.testing.assert_allclose(run.series["controller/kappa"], 1.5 + 3.0 * integral, rtol=1e-12)
    np.testing.assert_allclose(run.series["controller/phi"], 2.0 + 40.0 * integral, rtol=1e-12)
    assert integral[-1] > 0 and np.all(f[t >= 1.6] == 0)


@pytest.mark.parametrize(
    "controller, path",
    [
        ({"kind": "ia_pb", "variant": "guub", "kappa_i": 3.0}, "controller.kappa_i"),
        ({"kind": "ia_pb", "integral_start": 2.0, "integral_stop": 1.0}, "controller.integral_stop"),
        ({"kind": "ia_pb", "k_r": [1.0, 2.0, 3.0]}, "controller.k_r"),
        ({"kind": "ia_id", "q_weights": [1.0, 2.0, 3.0]}, "controller.q_weights"),
        ({"kind": "ia_id", "kd": -1.0}, "controller.kd"),
    ],
)
def test_bad_parameters_are_spec_errors(write_spec, tmp_path, controller, path):
    with pytest.raises(SpecError) as err:
        run_loaded(load_spec(write_spec(_spec(controller))), out_dir=tmp_path)
    assert err.value.path == path


def test_bad_bound_settings_exit_2(write_spec, cli):
    result = cli("validate", write_spec(_spec({"kind": "ia_pb", "inflate": 0.5})))
    assert result.exit_code == 2 and "inflate" in result.output
