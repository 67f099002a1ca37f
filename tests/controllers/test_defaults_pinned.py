"""Every controller default, pinned to the paper (seed file, section and the printed text) or marked robctl's.

One row per default: (kind, key, value, source, section, printed text). A paper
row asserts both the default (read through the public spec path) and that the
seed's OCR text prints it; a ``robctl`` row documents a choice no seed makes
(changing it must be a conscious edit of this table and of the docstring).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from robctl.controllers import REGISTRY
from robctl.spec import spec_from_data
from tests.helpers import ROOT, small_spec

SEEDS = Path("/work/shared/seeds") if Path("/work/shared/seeds").is_dir() else ROOT / "seeds"
S000, S001, S002 = "000_3b4f5ed51169e167.txt", "001_061f90cfaac33ab3.txt", "002_116e717fbd0db67c.txt"
ROBCTL = "robctl"

DEFAULTS = [
    # seed 001 §IV-B, eq. (38) and the text after it: IA-ID and the classical robust benchmark
    ("ia_id", "kp", 225.0, S001, "§IV-B eq. (38)", r"\mathbf{K}_P = 225"),
    ("ia_id", "kd", 19.5, S001, "§IV-B eq. (38)", r"\mathbf{K}_D = 19.5"),
    ("ia_id", "q_weights", [10.0, 1.0], S001, "§IV-B eq. (38)", r"10 \,\mathbf{I} & 0 \\ 0 & \mathbf{I}"),
    ("ia_id", "kappa_p", 3.0, S001, "§IV-B", r"we set  $\kappa_P = 3$"),
    ("ia_id", "bounds", "exact", ROBCTL, "robctl/bounds.py: the exact hull (the paper uses IANEA)", None),
    ("classical_robust", "kp", 225.0, S001, "§IV-B eq. (38)", r"\mathbf{K}_P = 225"),
    ("classical_robust", "kd", 19.5, S001, "§IV-B eq. (38)", r"\mathbf{K}_D = 19.5"),
    ("classical_robust", "q_weights", [10.0, 1.0], S001, "§IV-B eq. (38)", r"10 \,\mathbf{I} & 0"),
    ("classical_robust", "delta", 0.4, S001, "§IV-B", r"resulting in  $\delta = 0.4$"),
    ("classical_robust", "samples", 100_000, S001, "§IV-B", r"sampling procedure with  $10^5$  samples"),
    ("classical_robust", "nominal_inertia", "scalar", S001, "footnote 5 (M0 = 2/(B_M + B_m) I)", None),
    # seed 001 §IV-C: IA-PB, adaptive sliding mode, r-α as benchmarks
    ("ia_pb", "k_r", 15.0, S001, "§IV-C", r"$$K_r = 15$$"),
    ("ia_pb", "kappa_p", 1.0, S001, "§IV-C", r"$\kappa_P = 1$"),
    ("ia_pb", "phi_p", 1.0, S001, "§IV-C", r"$\phi_P = 1$"),
    ("ia_pb", "kappa_i", 2.0, S001, "§IV-C", r"$\kappa_I = 2$"),
    ("ia_pb", "phi_i", 500.0, S001, "§IV-C", r"$\phi_I = 500$"),
    ("ia_pb", "epsilon", 0.015, S001, "§IV-C, Fig. 8", r"\varepsilon = 0.015 \, rad"),
    ("ia_pb", "variant", "robust_performance", S001, "§IV-C: (30) from the second run", r"uses (30)"),
    ("ia_pb", "f", "norm", S001, "§III-B-2: f(‖e‖) = ‖e‖ outside the ε-ball", None),
    (
        "adaptive_sliding_mode",
        "Lambda",
        25.0,
        S001,
        "§IV-C (diag(25, 40, 25, ...): the common 25)",
        r"\mathbf{\Lambda}_{asm} = \text{diag}(25,40,25",
    ),
    ("adaptive_sliding_mode", "Q", 25.0, S001, "§IV-C", r"\mathbf{Q}_{asm} = \text{diag}(25,40,25"),
    ("adaptive_sliding_mode", "alpha", [0.07, 0.3, 0.3], S001, "§IV-C", r"\alpha_1 = 0.07$ , and  $\alpha_{2,3} = 0.3"),
    ("adaptive_sliding_mode", "k_hat0", 0.1, ROBCTL, "K̂_i(0) > 0 (the seed prints no value)", None),
    (
        "adaptive_sliding_mode",
        "adaptation_law",
        "leakage",
        ROBCTL,
        "σ-modification; the printed law diverges (module docstring)",
        None,
    ),
    ("r_alpha", "samples", 100_000, S001, "§IV-C", r"by taking  $10^5$"),
    # seed 002 §6: r-α (α = 1, r = 0.3; the OCR reads r as T) and Spong's ε
    ("r_alpha", "alpha", 1.0, S002, "§6", r"The parameters we chose for the 1 ,"),
    ("r_alpha", "r", 0.3, S002, "§6", r"T = 0.3"),
    ("spong_robust", "epsilon", 0.07, S002, "§6", r"we consid er ( = 0.07"),
    ("spong_robust", "Lambda", 1.0, ROBCTL, "not legible in the OCR of seed 002 §6", None),
    ("spong_robust", "K", 20.0, ROBCTL, "not legible in the OCR of seed 002 §6", None),
    ("spong_robust", "rho_scale", 1.0, ROBCTL, "ρ is the bound itself", None),
    # seed 000 §4: You & Hall
    ("you_hall", "K", 200.0, S000, "§4", r"K=200"),
    ("you_hall", "epsilon", 2.0, S000, "§4", r"\varepsilon=2.0"),
    ("you_hall", "sigma", 0.1, S000, "§4", r"\sigma=0.1"),
    ("you_hall", "kappa", 0.0, S000, "§4", r"\kappa=0)"),
    ("you_hall", "P_s", [15.0, 5.0, 5.0], S000, "§4 (printed U_u)", r"U_u=\text{diag}(15.0, \ 5.0, \ 5.0)"),
    ("you_hall", "omega_s", 0.1, S000, "§4", r"\omega_s=0.1"),
    ("you_hall", "c_hat0", None, S000, "§4: ĉ(0) = 0 (None means zeros)", r"c(0) = [0.0 \ 0.0 \ 0.0]^{T}"),
    ("you_hall", "adaptive", True, S000, "§3 eq. (5): the seed's adaptive law", None),
    # robctl's choices: baselines and the controllers whose seeds print no gains
    ("pd", "kp", 100.0, ROBCTL, "baseline", None),
    ("pd", "kd", 20.0, ROBCTL, "baseline", None),
    ("pd", "gravity_compensation", False, S000, "§4: the PD baseline has none", None),
    ("computed_torque", "kp", 100.0, ROBCTL, "critically damped at 10 rad/s", None),
    ("computed_torque", "kd", 20.0, ROBCTL, "critically damped at 10 rad/s", None),
    ("slotine_li", "Lambda", 5.0, ROBCTL, "seed 004 P3 gives no gains", None),
    ("slotine_li", "K", 20.0, ROBCTL, "seed 004 P3 gives no gains", None),
    ("slotine_li", "gamma", 1.0, ROBCTL, "seed 004 P3 gives no gains", None),
    ("slotine_li", "projection", False, ROBCTL, "P3 assumes none", None),
    ("hyperstable", "kp", 100.0, ROBCTL, "seed 003 prints no gains in the OCR", None),
    ("hyperstable", "kd", 20.0, ROBCTL, "seed 003 prints no gains in the OCR", None),
    ("hyperstable", "Q", 1.0, ROBCTL, "Q = I", None),
    ("hyperstable", "boundary_layer", 0.0, ROBCTL, "0: the paper's discontinuous unit vector (31)", None),
    ("rled_adaptive_backstepping", "p", 10.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "k0", 200.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "k1", 2.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "k2", 10.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "gamma1", 1.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "gamma2", 1.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "gamma3", 1.0, ROBCTL, "seed 004 §IV prints no gains", None),
    ("rled_adaptive_backstepping", "projection", True, ROBCTL, "the 'standard projection' of seed 004 §III", None),
    ("rled_passivity_observer", "p", 10.0, ROBCTL, "seed 004 gives no equations for it", None),
    ("rled_passivity_observer", "k0", 200.0, ROBCTL, "seed 004 gives no equations for it", None),
    ("rled_passivity_observer", "kd", 1.8, ROBCTL, "seed 004 gives no equations for it", None),
    ("rled_passivity_observer", "k2", 10.0, ROBCTL, "seed 004 gives no equations for it", None),
]


def default_params(kind: str):
    """The validated parameters of ``{kind: ...}`` with every default (the public spec path)."""
    robot = "rled1" if kind.startswith("rled") else "planar2"
    spec = small_spec(robot=robot, controller={"kind": kind})
    if robot == "rled1":
        spec["uncertainty"] = {"payload": {"link": "load", "mass": [0.0, 0.2]}}
    return spec_from_data(spec, None, "<defaults>", None).spec.controller


@pytest.mark.parametrize(
    "kind, key, value, source, section, printed", DEFAULTS, ids=[f"{row[0]}.{row[1]}" for row in DEFAULTS]
)
def test_default_comes_from_its_source(kind, key, value, source, section, printed):
    assert getattr(default_params(kind), key) == value, f"{kind}.{key}: {source} {section}"
    if source == ROBCTL:
        return
    module = sys.modules[REGISTRY[kind].__module__]
    assert source[:3] in module.__doc__ or source in module.__doc__, f"{kind} does not cite seed {source}"
    if printed is not None and SEEDS.is_dir():  # the OCR text lives outside the repository (not in CI)
        assert printed in (SEEDS / source).read_text(), f"{source} {section} does not print {printed!r}"


def test_the_table_covers_every_controller_and_every_gain():
    """Every registered controller has rows; every numeric default of its own is in the table."""
    shared = {
        "label",
        "current_loop",
        "kind",
        "inflate",
        "bound_samples",
        "bound_seed",
        "seed",
        "state_box",
        "subboxes",
        "integral_start",
        "adaptive_start",
    }
    table = {(row[0], row[1]) for row in DEFAULTS}
    for kind, cls in REGISTRY.items():
        assert any(row[0] == kind for row in DEFAULTS), kind
        for name, field in cls.Params.model_fields.items():
            if name in shared or field.default is None:
                continue
            if isinstance(field.default, (int, float, list)) and not isinstance(field.default, bool):
                assert (kind, name) in table, f"{kind}.{name} = {field.default!r} is not pinned"
