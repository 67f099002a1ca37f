"""robctl.offline_bounds recomputed independently: the documented draw, and every constant from its samples.

The draw (module docstring) is replayed with numpy's generator; the constants of seed 001 §IV-A-1
(classical robust: B_m, B_M, α_cr, η_cr, β_d) and of seed 002 §3-§4 / seed 001 §IV-A-2 (r-α: β0…β3)
are recomputed from the sampled states and parameters with Pinocchio (crba, rnea) on each sampled
parameter vector, the Christoffel symbols by polarisation of C(q, v) v = rnea(q, v, 0) − g(q).
Small sample counts; planar2 with a multi-generator set and a disturbance, and rled1 (n = 1, where
λ_max(M) < 1 and the Christoffel tensor vanishes).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robctl.errors import SpecError
from robctl.offline_bounds import (
    CHRISTOFFEL_PARAMS_PER_STATE,
    PARAMS_PER_STATE,
    STATES_PER_CHUNK,
    StateBox,
    StateBoxSpec,
    build_state_box,
    classical_robust_constants,
    r_alpha_bounds,
    sample_chunks,
)
from robctl.robots import load_robot
from robctl.uncertainty import UncertaintySpec, build_uncertainty
from tests.law_reference import Model

PLANAR2_SET = {
    "payload": {"link": "tool", "mass": [0.0, 2.0]},
    "friction": {"viscous": [[0.1, 0.3], [0.2, 0.5]], "coulomb": [0.05, 0.2]},
    "disturbance": {"bound": [0.5, 0.3], "center": [0.1, -0.2]},
}
RLED1_SET = {
    "payload": {"link": "load", "mass": [0.0, 0.2]},
    "friction": {"viscous": [0.01, 0.025]},
    "disturbance": {"bound": [0.05], "center": [0.02]},
}


def robot_and_set(name: str, spec: dict):
    robot = load_robot(name)
    return robot, build_uncertainty(UncertaintySpec.model_validate(spec), robot)


def box_of(q, dq, ddq_norm=1.0) -> StateBox:
    return build_state_box(StateBoxSpec(q=q, dq=dq, ddq_norm=ddq_norm), len(q), None)


def replayed_draw(robot, uset, box, samples, seed, all_vertices):
    """(q, dq, θ, d) of each chunk as the module docstring describes the draw, with numpy alone."""
    rng = np.random.default_rng(seed)
    per_state = min(PARAMS_PER_STATE, samples)
    n_states = -(-samples // per_state)
    Z, dist, n = uset.parameters, uset.disturbance, robot.n
    for start in range(0, n_states, STATES_PER_CHUNK):
        c = min(STATES_PER_CHUNK, n_states - start)
        q = rng.uniform(box.q_lo, box.q_hi, size=(c, n))
        dq = rng.uniform(box.dq_lo, box.dq_hi, size=(c, n))
        delta = rng.uniform(-1.0, 1.0, size=(c, per_state, Z.k))
        pushed = slice(None) if all_vertices else slice(None, None, 2)
        delta[:, pushed] = np.sign(delta[:, pushed])
        signs = np.where(rng.random((c, per_state, n)) < 0.5, -1.0, 1.0)
        yield q, dq, Z.center + delta @ Z.generators.T, dist.center + dist.radius * signs, delta


@pytest.mark.parametrize("all_vertices", [False, True])
def test_the_draw_is_the_documented_one_across_chunks(all_vertices):
    """10 400 samples = 260 states = chunks of 250 and 10; every second (or every) δ on a vertex."""
    robot, uset = robot_and_set("planar2", PLANAR2_SET)
    box = box_of([[-0.5, 2.0], [-1.0, 0.3]], [[-1.0, 1.5], [0.2, 0.7]])
    samples = PARAMS_PER_STATE * (STATES_PER_CHUNK + 10)
    theta0 = uset.parameters.center
    chunks = list(sample_chunks(robot, uset, box, theta0, samples, 7, all_vertices=all_vertices))
    expected = list(replayed_draw(robot, uset, box, samples, 7, all_vertices))
    assert [chunk.q.shape[0] for chunk in chunks] == [STATES_PER_CHUNK, 10]
    for chunk, (q, dq, theta, d, _delta) in zip(chunks, expected, strict=True):
        np.testing.assert_array_equal(chunk.q, q)
        np.testing.assert_array_equal(chunk.dq, dq)
        np.testing.assert_allclose(chunk.theta, theta, rtol=1e-14, atol=1e-14)
        np.testing.assert_array_equal(chunk.d, d)
        assert chunk.christoffel is None  # only when requested
    interior = np.abs(expected[0][4]).max(axis=-1) < 1  # (c, K): a parameter vector inside the set
    assert interior[:, 1::2].all() != all_vertices and not interior[:, ::2].any()
    q_all = np.concatenate([chunk.q for chunk in chunks])
    assert (q_all.min(axis=0) < box.q_lo + 0.1).all() and (q_all.max(axis=0) > box.q_hi - 0.1).all()


def test_one_state_when_fewer_samples_than_parameters_per_state():
    robot, uset = robot_and_set("planar2", PLANAR2_SET)
    box = box_of([[-0.5, 2.0], [-1.0, 0.3]], [[-1.0, 1.5], [0.2, 0.7]])
    [chunk] = sample_chunks(robot, uset, box, uset.parameters.center, 7, 1)
    assert chunk.q.shape == (1, 2) and chunk.theta.shape == (1, 7, robot.n_params)


# -- the constants, from the replayed samples ------------------------------------------------


def christoffel(model: Model, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Γ[i, j, k] (n, n, n) of the coordinates q = T q' by polarisation of h(v) = Tᵀ C(q, T v) T v."""
    n = q.size

    def h(v):
        v = T @ v
        zero = np.zeros(n)
        return T.T @ (pin.rnea(model.model, model.data, q, v, zero) - pin.rnea(model.model, model.data, q, zero, zero))

    unit = np.eye(n)
    gamma = np.zeros((n, n, n))
    for j in range(n):
        for k in range(n):
            gamma[:, j, k] = h(unit[j]) if j == k else 0.5 * (h(unit[j] + unit[k]) - h(unit[j]) - h(unit[k]))
    return gamma


def farthest_disturbance(uset) -> float:
    """max ‖d‖ over the 2^n vertices of the disturbance box."""
    d = uset.disturbance
    n = d.center.size
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
    return float(np.linalg.norm(d.center + signs * d.radius, axis=1).max())


CASES = {  # robot, set, box (q, dq), nominal coefficients, samples
    "planar2": (
        "planar2",
        PLANAR2_SET,
        ([[-0.5, 2.0], [-1.0, 0.3]], [[-1.0, 1.5], [0.2, 0.7]]),
        [0.4, -0.7, 0.2, 0.9, -0.3],
        3 * PARAMS_PER_STATE,
    ),
    "rled1": ("rled1", RLED1_SET, ([[-0.1, 0.1]], [[-1.0, 1.0]]), [0.6, -0.2], 2 * PARAMS_PER_STATE),
}


@pytest.mark.parametrize("scalar", [False, True])
@pytest.mark.parametrize("case", sorted(CASES))
def test_classical_robust_constants_are_the_extremes_over_the_samples(case, scalar):
    """seed 001 §IV-A-1: B_m ≤ ‖M⁻¹‖ ≤ B_M, α_cr = max ‖I − M⁻¹ M0‖ (M0 = M(q, θ0), or 2/(B_M + B_m) I by
    footnote 5), η_cr = max ‖n0 − n‖, Q_M the box's, β_d = max ‖d‖ over the disturbance box."""
    name, spec, (q_box, dq_box), nominal, samples = CASES[case]
    robot, uset = robot_and_set(name, spec)
    box = box_of(q_box, dq_box, ddq_norm=2.5)
    Z = uset.parameters
    theta0 = Z.center + Z.generators @ np.array(nominal)
    got = classical_robust_constants(robot, uset, box, theta0, samples, 11, scalar=scalar)
    nominal_model = Model(robot, theta0)
    eig, residual_norm, nle_gap = [], [], []
    for q_c, dq_c, theta_c, _, _ in replayed_draw(robot, uset, box, samples, 11, all_vertices=False):
        for q, dq, thetas in zip(q_c, dq_c, theta_c):
            M0, n0 = nominal_model.M(q), nominal_model.inverse_dynamics(q, dq, np.zeros(robot.n))
            for theta in thetas:
                model = Model(robot, theta)
                M = model.M(q)
                eig.append(np.linalg.eigvalsh(M))
                residual_norm.append(np.linalg.norm(np.eye(robot.n) - np.linalg.solve(M, M0), 2))
                nle_gap.append(np.linalg.norm(n0 - model.inverse_dynamics(q, dq, np.zeros(robot.n))))
    eig = np.array(eig)
    B_m, B_M = 1 / eig.max(), 1 / eig.min()
    m0 = 2 / (B_M + B_m)
    alpha = np.abs(1 - m0 / eig).max() if scalar else max(residual_norm)
    expected = {
        "B_m": B_m,
        "B_M": B_M,
        "alpha": alpha,
        "eta": max(nle_gap),
        "Q_M": 2.5,
        "beta_d": farthest_disturbance(uset),
    }
    assert got.scalar_inertia == (pytest.approx(m0, rel=1e-12) if scalar else None)
    assert {key: getattr(got, key) for key in expected} == pytest.approx(expected, rel=1e-9)
    if case == "rled1":
        assert got.eta < 1


def expected_r_alpha(robot, uset, box, samples, seed, T, all_vertices=True) -> dict[str, float]:
    """β0…β3 over the replayed samples: seed 002 §3 Assumption and §4 (seed 001 §IV-A-2)."""
    eig, christoffel_norm, gfd = [], [], []
    for q_c, dq_c, theta_c, d_c, _ in replayed_draw(robot, uset, box, samples, seed, all_vertices):
        for q, dq, thetas, ds in zip(q_c, dq_c, theta_c, d_c):
            for index, (theta, d) in enumerate(zip(thetas, ds)):
                model = Model(robot, theta)
                eig.append(np.linalg.eigvalsh(T.T @ model.M(q) @ T))
                gfd.append(np.linalg.norm(T.T @ (model.g(q) + model.f(dq) - d)))
                if index < CHRISTOFFEL_PARAMS_PER_STATE:
                    gamma = christoffel(model, q, T)
                    L = [gamma[i].T for i in range(robot.n)]
                    christoffel_norm.append(np.sqrt(sum(np.abs(np.linalg.eigvalsh(Li)).max() ** 2 for Li in L)))
    eig = np.array(eig)
    return {"beta0": eig.min(), "beta1": eig.max(), "beta2": max(christoffel_norm), "beta3": max(gfd)}


@pytest.mark.parametrize("joint_map", [None, [[1.0, 0.0], [-1.0, 1.0]]])
@pytest.mark.parametrize("case", sorted(CASES))
def test_r_alpha_bounds_are_the_extremes_over_the_vertex_samples(case, joint_map):
    """seed 002 §3 Assumption and §4 (seed 001 §IV-A-2): β0 = min λ_min(M), β1 = max λ_max(M),
    β2 = max sqrt(Σ_i ‖L_i‖²) with L_i[k, j] = Γ[i, j, k] (first CHRISTOFFEL_PARAMS_PER_STATE vectors of a
    state), β3 = max ‖g + f − d‖; every parameter vector on a vertex. With a joint map T (q = T q'):
    M' = Tᵀ M T, g' + f' − d' = Tᵀ (g + f − d), Γ' from C'(q', v') v' = Tᵀ C(q, T v') T v'."""
    name, spec, (q_box, dq_box), _, samples = CASES[case]
    if joint_map is not None and case == "rled1":
        joint_map = [[-1.0]]
    robot, uset = robot_and_set(name, spec)
    box = box_of(q_box, dq_box)
    T = np.eye(robot.n) if joint_map is None else np.array(joint_map)
    got = r_alpha_bounds(robot, uset, box, samples, 5, joint_map=joint_map)
    expected = expected_r_alpha(robot, uset, box, samples, 5, T)
    assert vars(got) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    if case == "rled1":  # below the initial values a wrong start of the running maxima would show
        assert got.beta1 < 1 and got.beta2 == 0 and got.beta3 < 1


def test_r_alpha_bounds_put_every_parameter_vector_on_a_vertex():
    """One state, two parameter vectors: the second one, pushed to its vertex, sets β1…β3 (seed 2)."""
    robot, uset = robot_and_set("planar2", PLANAR2_SET)
    box = box_of(*CASES["planar2"][2])
    got = r_alpha_bounds(robot, uset, box, 2, 2)
    expected = expected_r_alpha(robot, uset, box, 2, 2, np.eye(2))
    assert vars(got) == pytest.approx(expected, rel=1e-9)
    half_inside = expected_r_alpha(robot, uset, box, 2, 2, np.eye(2), all_vertices=False)
    assert all(half_inside[key] < expected[key] - 0.5 for key in ("beta1", "beta2", "beta3"))


def test_r_alpha_christoffel_bound_on_six_joints():
    """β2 of seed 002 §4 on ur5: each ‖L_i‖ is the largest |eigenvalue| of L_i (on two joints the
    maximum over i or over the eigenvalue index gives the same sum, on six it does not)."""
    robot, uset = robot_and_set("ur5", {"scale": 0.1})
    box = box_of([[-1.0, 1.0]] * 6, [[-1.0, 1.0]] * 6)
    got = r_alpha_bounds(robot, uset, box, PARAMS_PER_STATE, 2)
    assert vars(got) == pytest.approx(expected_r_alpha(robot, uset, box, PARAMS_PER_STATE, 2, np.eye(6)), rel=1e-9)


# -- the state box ----------------------------------------------------------------------------


def test_contains_allows_a_relative_slack_of_1e_12_at_both_ends():
    """slack = 1e-12 (1 + max(|lo|, |hi|)) per joint, inclusive; ‖q̈‖ ≤ Q_M (1 + 1e-12) + 1e-12."""
    box = StateBox(np.array([-1.0, 0.0]), np.array([2.0, 0.5]), np.array([0.0, -3.0]), np.array([1.0, 3.0]), 0.0)
    slack = 1e-12 * (1.0 + 2.0)  # joint 1: max(|−1|, |2|) = 2
    inside_dq = np.array([[0.5, 0.0]])
    for q1, inside in (
        (-1.0, True),
        (2.0, True),
        (-1.0 - slack, True),
        (2.0 + slack, True),
        (-1.0 - 2e-12, True),
        (2.0 + 2e-12, True),
        (-1.0 - 3.5e-12, False),
        (2.0 + 3.5e-12, False),
    ):
        assert box.contains(np.array([[q1, 0.25]]), inside_dq)[0] == inside, q1
    # Q_M = 0: the ddq test is ‖q̈‖ ≤ 1e-12, inclusive
    q = np.array([[0.0, 0.25]] * 3)
    ddq = np.array([[0.5e-12, 0.0], [1e-12, 0.0], [2e-12, 0.0]])
    assert box.contains(q, np.tile(inside_dq, (3, 1)), ddq).tolist() == [True, True, False]


def test_explicit_intervals_and_their_errors():
    box = build_state_box(
        StateBoxSpec(q=[[0.5, 0.5], [-1.0, 2.0]], dq=[[-3.0, -1.0], [0.0, 4.0]], ddq_norm=1.5), 2, None
    )
    np.testing.assert_array_equal(
        [box.q_lo, box.q_hi, box.dq_lo, box.dq_hi], [[0.5, -1.0], [0.5, 2.0], [-3.0, 0.0], [-1.0, 4.0]]
    )  # lo = hi allowed
    for spec, path, message in (
        (
            StateBoxSpec(q=[[0.0, 1.0]], dq=[[0.0, 1.0]] * 2, ddq_norm=1.0),
            "state_box.q",
            "expected 2 intervals [lo, hi] (one per joint), got 1",
        ),
        (
            StateBoxSpec(q=[[0.0, 1.0]] * 2, dq=[[0.0, 1.0], [2.0, 1.0]], ddq_norm=1.0),
            "state_box.dq",
            "an interval has its lower bound above its upper bound",
        ),
    ):
        with pytest.raises(SpecError) as err:
            build_state_box(spec, 2, None)
        assert (err.value.path, err.value.message) == (path, message)


def test_reference_entries_without_a_reference_and_a_negative_q_m_are_refused_naming_the_key():
    explicit = [[0.0, 1.0]] * 2
    message = "'reference' needs the experiment's reference trajectory; give explicit per-joint intervals"
    for spec, path, text in (
        (StateBoxSpec(q=explicit, dq="reference", ddq_norm=1.0), "box.dq", message),
        (StateBoxSpec(q=explicit, dq=explicit), "box.ddq_norm", message),
        (StateBoxSpec(q=explicit, dq=explicit, ddq_norm=-0.5), "box.ddq_norm", "must be non-negative"),
    ):
        with pytest.raises(SpecError) as err:
            build_state_box(spec, 2, None, path="box")
        assert (err.value.path, err.value.message) == (path, text)
    for q_m in (0.0, 0.5):  # zero and below one are fine
        assert build_state_box(StateBoxSpec(q=explicit, dq=explicit, ddq_norm=q_m), 2, None).ddq_norm_max == q_m
