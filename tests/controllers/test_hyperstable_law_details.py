"""The hyperstable controller's offline constants c1…c4 (seed 003 eq. (18)-(21)), recomputed independently.

seed 003_9cfbf1fee71bece6.txt, eq. (19): ‖d(e, u0)‖ ≤ c1‖e‖ + c2‖e‖² + c3‖u0‖ + c4, with
c3 = max‖D⁻¹D0 − I‖ (18), c1 = c5 + c3‖[A0 A1]‖ (20), c2 and c5 from ‖D⁻¹C̃q̇‖ (21) and
c4 = max_t ‖E q̈_d + D⁻¹g̃‖ + … (20). robctl's procedure (the module docstring of
robctl/controllers/hyperstable.py) is redone here from Pinocchio alone: D(θ), the Christoffel
symbols and the inverse dynamics come from `law_reference.Model` (``crba``,
``computeCoriolisMatrix``, ``rnea``) at θ0, at the set's centre and at the centre plus each
generator; everything affine in θ is then evaluated by that linearity, at the vertices of each
sub-box (through the interval hull for more than 10 generators). Every D⁻¹ bound is the smaller
of the Neumann bound max‖Dc⁻¹L‖/(1 − β), β = max‖Dc⁻¹ΔD‖, and max‖L‖/min λmin(D). robctl's
regressors and bound helpers are not called for the expected values.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from robctl.controllers.hyperstable import Hyperstable
from robctl.errors import SpecError
from tests.helpers import close, small_spec, spec_for
from tests.law_reference import Model, controller, error_matrix, experiment, lyapunov, step

BETA_TARGET, VERTEX_LIMIT, SAMPLED_VERTICES = 0.1, 10, 256  # documented in robctl/controllers/hyperstable.py


def spectral(A: np.ndarray) -> float:
    return float(np.linalg.norm(A, 2))


def euclid(x: np.ndarray) -> float:
    return float(np.linalg.norm(x))


def sign_vectors(k: int) -> list[tuple[float, ...]]:
    return list(itertools.product([-1.0, 1.0], repeat=k))


def at_vertices(L0: np.ndarray, Li: list[np.ndarray]) -> np.ndarray:
    """L0 + Σ s_i L_i for every sign vector s ∈ {−1, 1}^k, stacked along a first axis."""
    if not Li:
        return L0[None]
    return L0 + np.tensordot(np.array(sign_vectors(len(Li))), np.array(Li), axes=1)


def affine_max(L0: np.ndarray, Li: list[np.ndarray], norm) -> float:
    """max over δ ∈ [−1, 1]^k of norm(L0 + Σ δ_i L_i): the vertices for k ≤ 10, else the interval hull."""
    if len(Li) > VERTEX_LIMIT:
        return norm(np.abs(L0) + sum(np.abs(x) for x in Li))
    return max(norm(value) for value in at_vertices(L0, Li))


def quantities(m: Model, q, dq, ddq) -> dict[str, np.ndarray]:
    """What the constants are made of at one sample, for one parameter vector (all affine in θ)."""
    n = len(q)
    return {
        "M": m.M(q),
        "Gamma": np.stack([m.C(q, e) for e in np.eye(n)], axis=1),  # Γ[i, j, k] = C(q, e_j)[i, k]
        "tau": m.inverse_dynamics(q, dq, ddq),
        "viscous": np.diag(m.viscous),
        "coulomb": m.coulomb,
    }


class SubBox:
    """θ = θc + (G/pieces) δ about the sub-box centre θc = centre + G δc: the D⁻¹ bounds of (18)-(21)."""

    def __init__(self, nom: dict, cen: dict, diff: list[dict], delta_c: np.ndarray, half: float) -> None:
        self.nom, self.cen, self.diff, self.delta_c, self.half = nom, cen, diff, delta_c, half
        self.Dc = self.value("M")
        self.Dc_inv = np.linalg.inv(self.Dc)
        Di = [half * d["M"] for d in diff]
        self.beta = affine_max(np.zeros_like(self.Dc), [self.Dc_inv @ x for x in Di], spectral)
        if not Di:
            self.lam = np.linalg.eigvalsh(self.Dc)[0]
        elif len(Di) <= VERTEX_LIMIT:
            self.lam = np.linalg.eigvalsh(at_vertices(self.Dc, Di))[:, 0].min()
        else:  # Weyl
            self.lam = np.linalg.eigvalsh(self.Dc)[0] - spectral(sum(np.abs(x) for x in Di))

    def value(self, name: str) -> np.ndarray:
        """The quantity at the sub-box centre."""
        return self.cen[name] + sum(d * x[name] for d, x in zip(self.delta_c, self.diff))

    def tilde(self, name: str) -> tuple[np.ndarray, list[np.ndarray]]:
        """Its θ0 − θ over the sub-box: (at θ0 minus at the centre, the generator terms −(G_i/pieces) part)."""
        return self.nom[name] - self.value(name), [-self.half * x[name] for x in self.diff]

    def combine(self, centred: float, plain: float) -> float:
        return min(
            ([centred / (1 - self.beta)] if self.beta < 1 else []) + ([plain / self.lam] if self.lam > 0 else [])
        )

    def inverse(self, name: str, norm) -> float:
        """Bound on ‖D⁻¹ (θ0 − θ)-part of ``name``‖ over the sub-box."""
        L0, Li = self.tilde(name)
        return self.combine(affine_max(self.Dc_inv @ L0, [self.Dc_inv @ x for x in Li], norm), affine_max(L0, Li, norm))

    def christoffel(self) -> float:
        """k_c ≥ ‖D⁻¹Γ̃(u, w)‖/(‖u‖‖w‖): √Σ_a ‖interval hull of (A Γ̃)_a‖² for A = Dc⁻¹ and A = I."""
        G0, Gi = self.tilde("Gamma")

        def tensor(A: np.ndarray) -> float:
            hull = np.abs(np.einsum("ab,bjk->ajk", A, G0)) + sum(np.abs(np.einsum("ab,bjk->ajk", A, x)) for x in Gi)
            return math.sqrt(sum(spectral(h) ** 2 for h in hull))

        return self.combine(tensor(self.Dc_inv), tensor(np.eye(len(self.Dc))))

    def residual(self, d_abs: np.ndarray) -> float:
        """‖D⁻¹(τ(θ0) − τ(θ))‖ at (q_d, q̇_d, q̈_d) + ‖D⁻¹ (2|coulomb0 − coulomb| + |d|)‖ (c4, (20))."""
        C0, Ci = self.tilde("coulomb")
        radius = 2.0 * (np.abs(C0) + sum(np.abs(x) for x in Ci)) + d_abs
        return self.inverse("tau", euclid) + self.combine(euclid(np.abs(self.Dc_inv) @ radius), euclid(radius))


def reference_constants(exp, A0A1: float, max_samples: int, budget: int) -> dict[str, float]:
    """c1…c5, c3_sampled, the samples and most sub-boxes, by robctl's documented procedure."""
    Z, robot, ref = exp.uncertainty.parameters, exp.robot, exp.reference
    k = Z.k
    nominal, centre = Model(robot, exp.nominal.theta), Model(robot, Z.center)
    plus = [Model(robot, Z.center + g) for g in Z.generators.T]
    d = exp.uncertainty.disturbance
    d_abs = np.abs(d.center) + d.radius
    N = ref.q.shape[0]
    samples = set(np.linspace(0, N - 1, min(N, max_samples)).round().astype(int).tolist())
    samples |= {int(np.argmax(np.linalg.norm(ref.dq, axis=1))), int(np.argmax(np.linalg.norm(ref.ddq, axis=1)))}
    signs = (
        np.array(sign_vectors(k))
        if k <= VERTEX_LIMIT
        else np.random.default_rng(0).choice([-1.0, 1.0], size=(SAMPLED_VERTICES, k))
    )
    max_pieces = max(1, math.floor(budget ** (1.0 / max(k, 1)) + 1e-9))
    out = {"c2": 0.0, "c3": 0.0, "c4": 0.0, "c5": 0.0, "c3_sampled": 0.0}
    boxes = 1
    for i in sorted(samples):
        q, dq, ddq = ref.q[i], ref.dq[i], ref.ddq[i]
        nom, cen = quantities(nominal, q, dq, ddq), quantities(centre, q, dq, ddq)
        diff = [{key: value - cen[key] for key, value in quantities(m, q, dq, ddq).items()} for m in plus]
        D = cen["M"] + np.tensordot(signs, np.array([x["M"] for x in diff]), axes=1) if k else cen["M"][None]
        E = np.linalg.solve(D, np.broadcast_to(nom["M"], D.shape)) - np.eye(robot.n)  # at the (sampled) vertices
        out["c3_sampled"] = max(out["c3_sampled"], max(spectral(x) for x in E))
        whole = SubBox(nom, cen, diff, np.zeros(k), 1.0)
        pieces = min(max_pieces, math.ceil(whole.beta / BETA_TARGET)) if k else 1
        mids = [-1.0 + (2 * j + 1) / pieces for j in range(pieces)]
        subs = (
            [whole]
            if pieces <= 1
            else [SubBox(nom, cen, diff, np.array(c), 1.0 / pieces) for c in itertools.product(mids, repeat=k)]
        )
        boxes = max(boxes, len(subs))
        for sub in subs:
            k_c = sub.christoffel()
            out["c3"] = max(out["c3"], sub.inverse("M", spectral))  # (18)
            out["c2"] = max(out["c2"], k_c)  # (21)
            out["c5"] = max(out["c5"], 2.0 * k_c * euclid(dq) + sub.inverse("viscous", spectral))
            out["c4"] = max(out["c4"], sub.residual(d_abs))  # (20)
    out["c1"] = out["c5"] + out["c3"] * A0A1  # (20)
    return out | {"bound_samples": len(samples), "bound_subboxes": boxes}


GAINS = {"kind": "hyperstable", "kp": [100.0, 80.0], "kd": [20.0, 25.0], "bound_samples": 6}
A0A1 = max(math.hypot(100.0, 20.0), math.hypot(80.0, 25.0))  # ‖[diag A0, diag A1]‖₂ (c1 of (20))
FRICTION = {"viscous": [0.1, 0.3], "coulomb": [[0.05, 0.2], [0.1, 0.1]]}
DISTURBANCE = {"bound": [0.5, 0.3], "center": [0.1, -0.2]}
CASES = {  # (uncertainty, nominal, extra gains[, spec overrides]): each reaches other branches of the procedure
    # k = 4 ≤ 10: vertices; β > 0.1 splits the box (2 pieces per generator, 16 sub-boxes); θ0 off-centre
    "sub-boxes": (
        {"payload": {"link": "tool", "mass": [0.0, 0.5]}, "friction": FRICTION, "disturbance": DISTURBANCE},
        {"delta": [-0.4, 0.7, -0.5, 0.3]},
        {},
    ),
    # k = 3, budget 64 = 4³ (the cube root rounds to 3.9999…: 4 pieces), β/0.1 asks for more
    "budget": (
        {"payload": {"link": "tool", "mass": [0.0, 0.6]}, "friction": {"viscous": [0.1, 0.3]}},
        {"delta": [0.2, -0.3, 0.4]},
        {"subboxes": 64},
    ),
    # k = 1: a budget of 9 allows 9 pieces, β/0.1 asks for 5
    "one generator": ({"payload": {"link": "tool", "mass": [0.0, 0.6]}}, {"delta": [0.3]}, {"subboxes": 9}),
    # k = 10: still the vertices (2^10), no split (32^(1/10) < 2)
    "ten generators": (
        {
            "links": {"link1": {"inertia": {"izz": [0.82, 0.85]}}, "link2": {"mass": [4.9, 5.1]}},
            "payload": {"link": "tool", "mass": [0.0, 0.1]},
            "friction": {"armature": [0.01, 0.02], "viscous": [[0.1, 0.3], [0.2, 0.2]], "coulomb": FRICTION["coulomb"]},
        },
        "upper",
        {"bound_samples": 3},
    ),
    # k = 14 > 10: interval hulls, Weyl's λmin, 256 random vertices for c3_sampled; a phase-shifted motion
    # whose largest ‖q̇_d‖ and ‖q̈_d‖ (samples 165 and 389) lie off the six evenly spaced samples
    "many generators": (
        {"scale": 0.03, "friction": {"viscous": [0.1, 0.3], "armature": [0.01, 0.02]}, "disturbance": DISTURBANCE},
        "upper",
        {},
        {
            "trajectory": {
                "kind": "sinusoid",
                "amplitude": [0.5, 0.4],
                "omega": [4.0, 6.0],
                "phase": [-1.5, -0.75],
                "duration": 0.5,
            }
        },
    ),
    # k = 0: a point set off the nominal model only through the disturbance
    "point": ({"disturbance": DISTURBANCE}, "center", {"bound_samples": 4}),
    # k = 0 with the nominal model outside the set: 80 % of the plant (seed 003's choice), viscous friction known
    "point, 80 % nominal": ({"friction": {"viscous": [0.2, 0.2]}}, 0.8, {"bound_samples": 4}),
}


# generators, most sub-boxes, samples (the evenly spaced ones, plus the two largest-rate ones when they are off them)
K_BOXES_SAMPLES = {
    "sub-boxes": (4, 16, 6),
    "budget": (3, 64, 6),
    "many generators": (14, 1, 8),
    "point": (0, 1, 4),
    "ten generators": (10, 1, 3),
    "one generator": (1, 5, 6),
    "point, 80 % nominal": (0, 1, 4),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_hyperstable_constants_are_the_documented_sound_procedure(case):
    """seed 003 (18)-(21): c1…c4, the vertex estimate of c3, the samples and the sub-boxes, to 1e-10."""
    uncertainty, nominal, extra, *overrides = CASES[case]
    gains = {**GAINS, **extra}
    exp, ctrl = controller(spec_for(gains, nominal=nominal, uncertainty=uncertainty, **(overrides or [{}])[0]))
    expected = reference_constants(exp, A0A1, gains["bound_samples"], gains.get("subboxes", 32))
    c = ctrl.constants() | {"c5": ctrl.bounds.c5}
    assert (exp.uncertainty.parameters.k, expected["bound_subboxes"], expected["bound_samples"]) == K_BOXES_SAMPLES[
        case
    ]
    assert {key: c[key] for key in expected} == pytest.approx(expected, rel=1e-10, abs=1e-12)


def refusal(uncertainty: dict, nominal) -> SpecError:
    with pytest.raises(SpecError) as err:
        controller(spec_for(GAINS, nominal=nominal, uncertainty=uncertainty))
    assert err.value.path == "controller"
    return err.value


WIDE_TEN = {**CASES["ten generators"][0], "payload": {"link": "tool", "mass": [0.0, 2.0]}}
VIOLATING = {  # (uncertainty, nominal, sub-box budget)
    "0-0.8 kg, lower": ({"payload": {"link": "tool", "mass": [0.0, 0.8]}}, "lower", 32),
    "0-2 kg, one box": ({"payload": {"link": "tool", "mass": [0.0, 2.0]}}, "center", 1),
    "0-2 kg and nine more, one box": (WIDE_TEN, "center", 1),
}


@pytest.mark.parametrize("case", sorted(VIOLATING))
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_a_set_violating_assumption_1_is_refused_with_the_sound_and_the_vertex_c3(case):
    """seed 003 Assumption 1 (18): c3 < 1. A 0-0.8 kg payload with the nominal model at its lower end breaks it;
    so does a 0-2 kg one about the centre in one box (alone or with nine more generators), where
    β = max‖Dc⁻¹ΔD‖ > 1 leaves only max‖L‖/min λmin(D)."""
    uncertainty, nominal, budget = VIOLATING[case]
    expected = reference_constants(
        experiment(spec_for({"kind": "pd"}, nominal=nominal, uncertainty=uncertainty)),
        A0A1,
        GAINS["bound_samples"],
        budget,
    )
    assert expected["c3"] > 1.0
    with pytest.raises(SpecError) as err:
        controller(spec_for({**GAINS, "subboxes": budget}, nominal=nominal, uncertainty=uncertainty))
    assert err.value.message == (
        f"c3 = max‖D⁻¹D0 − I‖ ≤ {expected['c3']:.3g} is not below 1 (seed 003 Assumption 1, eq. (18); at the "
        f"vertices: {expected['c3_sampled']:.3g}): the nominal model is too far from the set, or the set too wide, "
        "for the hyperstable controller"
    )


RLED_WIDE = {"links": {"load": {"mass": [0.434 - 2.5 * 0.434, 0.434 + 2.5 * 0.434]}}}
TOO_WIDE = {  # (spec, β range): planar2 with a link mass from −8 kg; the 1-joint rled1 (D scalar: λ ≤ 0 ⇔ β ≥ 1)
    "planar2": (
        spec_for({**GAINS}, nominal="center", uncertainty={"links": {"link2": {"mass": [-8.0, 12.0]}}}),
        (10.0, 20.0),
    ),
    "rled1": (
        small_spec(
            robot="rled1",
            uncertainty=RLED_WIDE,
            nominal="center",
            plant="center",
            trajectory={"kind": "sinusoid", "offset": 0.123456, "amplitude": 1.0, "omega": 1.0, "duration": 0.5},
            controller={**GAINS, "kp": 100.0, "kd": 20.0, "current_loop": {"kp": 5.0}},
        ),
        (1.0, 2.0),
    ),
}


@pytest.mark.parametrize("case", sorted(TOO_WIDE))
def test_a_set_admitting_a_singular_inertia_cannot_bound_the_inverse(case):
    """β = max‖Dc⁻¹ΔD‖ ≥ 1 and min λmin(D) ≤ 0 at the first sample: no sound D⁻¹ bound (q shown to 3 decimals)."""
    spec, (beta_lo, beta_hi) = TOO_WIDE[case]
    exp = experiment({**spec, "controller": {"kind": "pd"}})
    Z, q = exp.uncertainty.parameters, exp.reference.q[0]
    zero = quantities(Model(exp.robot, Z.center), q, q, q)
    box = SubBox(
        zero,
        zero,
        [
            {key: value - zero[key] for key, value in quantities(Model(exp.robot, Z.center + g), q, q, q).items()}
            for g in Z.generators.T
        ],
        np.zeros(Z.k),
        1.0,
    )
    assert beta_lo <= box.beta < beta_hi and box.lam <= 0
    with pytest.raises(SpecError) as err:
        controller(spec)
    assert err.value.path == "controller"
    assert err.value.message == (
        f"the parameter set is too wide to bound D⁻¹ at q = {np.round(q, 3).tolist()} "
        f"(λmin(D) ≥ {box.lam:.3g}, ‖Dc⁻¹ΔD‖ ≤ {box.beta:.3g})"
    )


def test_a_set_whose_centre_has_a_massless_link_is_refused():
    """link 2 with mass and izz intervals symmetric about 0: D at the centre is singular (no Neumann centre)."""
    uncertainty = {"links": {"link2": {"mass": [-8.0, 8.0], "inertia": {"izz": [-1.0, 1.0]}}}}
    assert refusal(uncertainty, "upper").message == "the inertia matrix of the set's centre is singular"


def test_the_constants_need_the_desired_trajectory():
    """c4 of (20) is a maximum over the desired motion: no reference in the context, no controller."""
    exp = experiment(spec_for(GAINS, nominal="center", uncertainty={"disturbance": DISTURBANCE}))
    ctx = dataclasses.replace(exp.controller_context(), reference=None)
    with pytest.raises(SpecError) as err:
        Hyperstable(exp.spec.controller_list[0], ctx)
    assert err.value.message == "needs the desired trajectory in the controller context (c4, eq. (20))"


POINT = {"disturbance": DISTURBANCE}  # k = 0: c1 = c2 = c3 = 0, c4 = ‖D⁻¹|d|‖ bound > 0


@pytest.mark.parametrize("boundary_layer", [0.0, 0.5])
def test_no_error_no_unit_vector_term(boundary_layer):
    """e = 0: v = BᵀPe = 0 and u0 = 0 (31) both with the unit vector (its direction undefined: robctl takes 0)
    and inside a boundary layer; T = D0 q̈_d + C0 q̇ + g0 + f0 (10)."""
    exp, ctrl = controller(
        spec_for({**GAINS, "bound_samples": 4, "boundary_layer": boundary_layer}, nominal="center", uncertainty=POINT)
    )
    assert ctrl.constants()["c4"] > 0
    q, dq, ddq = np.array([0.3, -0.7]), np.array([0.4, -1.1]), np.array([-1.3, 2.1])
    nominal = Model(exp.robot, exp.nominal.theta)
    close(step(ctrl, 0.0, q, dq, q, dq, ddq), nominal.M(q) @ ddq + nominal.C(q, dq) @ dq + nominal.g(q) + nominal.f(dq))
    assert np.array_equal(ctrl.signals["u0"], np.zeros(2)) and ctrl.signals["u0_norm"] == 0.0


def test_inside_a_boundary_layer_below_one_the_term_is_v_over_delta():
    """‖v‖ < δ = 0.5: u0 = −v (c4/(1 − c3))/δ (robctl's boundary layer on (31)), here with c1 = c2 = c3 = 0."""
    _, ctrl = controller(
        spec_for({**GAINS, "bound_samples": 4, "boundary_layer": 0.5, "Q": 1.0}, nominal="center", uncertainty=POINT)
    )
    c4 = ctrl.constants()["c4"]
    P = lyapunov(error_matrix([100.0, 80.0], [20.0, 25.0]), np.eye(4))
    q, dq, qd, dqd, ddqd = [0.3, -0.7], [0.4, -1.1], [0.301, -0.7], [0.4, -1.102], [-1.3, 2.1]
    v = P[2:] @ np.concatenate([np.subtract(q, qd), np.subtract(dq, dqd)])
    assert 0 < np.linalg.norm(v) < 0.5
    step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    close(ctrl.signals["u0"], -c4 * v / 0.5)
    close(ctrl.signals["v"], v)


UR5_TRAJECTORY = {
    "kind": "sinusoid",
    "amplitude": [0.5, 0.4, 0.3, 0.3, 0.3, 0.3],
    "omega": [2.0, 3.0, 1.0, 1.0, 1.0, 1.0],
    "duration": 0.2,
}
UR5_SETS = {  # D(q) of the 6-joint arm varies along many directions: 256 random vertices miss the largest ‖E‖
    10: {
        "links": {"wrist_1_link": {"mass": [1.15, 1.25]}},
        "payload": {"link": "tool", "mass": [0.0, 0.1]},
        "friction": {"armature": [[0.01, 0.02]] * 2 + [[0.0, 0.0]] * 4},
    },
    40: {"scale": 0.02},
}


@pytest.mark.parametrize("k", sorted(UR5_SETS))
def test_the_vertex_estimate_of_c3_takes_every_vertex_up_to_ten_generators_else_256_seeded_ones(k):
    """c3_sampled = max ‖D⁻¹D0 − I‖ (18) at the desired samples, over all 2^k vertices for k ≤ 10, else over
    256 sign vectors of numpy's default_rng(0) (the documented lower estimate next to the sound c3); ur5."""
    spec = small_spec(
        robot="ur5",
        uncertainty=UR5_SETS[k],
        nominal="upper" if k > VERTEX_LIMIT else "center",
        plant="center",
        trajectory=UR5_TRAJECTORY,
        controller={"kind": "hyperstable", "bound_samples": 2, "subboxes": 1},
    )
    exp, ctrl = controller(spec)
    Z, ref = exp.uncertainty.parameters, exp.reference
    assert Z.k == k
    signs = (
        np.array(sign_vectors(k))
        if k <= VERTEX_LIMIT
        else np.random.default_rng(0).choice([-1.0, 1.0], size=(SAMPLED_VERTICES, k))
    )
    nominal, centre = Model(exp.robot, exp.nominal.theta), Model(exp.robot, Z.center)
    plus = [Model(exp.robot, Z.center + g) for g in Z.generators.T]
    N = ref.q.shape[0]
    samples = {
        0,
        N - 1,
        int(np.argmax(np.linalg.norm(ref.dq, axis=1))),
        int(np.argmax(np.linalg.norm(ref.ddq, axis=1))),
    }
    worst = 0.0
    for i in samples:
        q = ref.q[i]
        Dc = centre.M(q)
        D = Dc + np.tensordot(signs, np.array([m.M(q) - Dc for m in plus]), axes=1)
        E = np.linalg.solve(D, np.broadcast_to(nominal.M(q), D.shape)) - np.eye(6)
        worst = max(worst, max(spectral(x) for x in E))
    c = ctrl.constants()
    assert c["bound_samples"] == len(samples)
    assert c["c3_sampled"] == pytest.approx(worst, rel=1e-10)
