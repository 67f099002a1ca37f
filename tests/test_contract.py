"""The contract checks of `robctl.contract` over every registered controller (cf. sklearn's estimator_checks).

Each kind of `robctl.controllers.REGISTRY` is built on its natural small robot
(planar2 for torque controllers, rled1 for voltage controllers) from its
default parameters and must pass every check; `robctl check-controller` runs
the same checks on a plugin (tests/controllers/test_plugins.py).
"""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from robctl import contract
from robctl.controllers import REGISTRY, BoundingController
from robctl.controllers.current_loop import CurrentLoop
from tests.helpers import KINDS, motor_planar2


def subject(kind: str) -> contract.Subject:
    return contract.subject(REGISTRY[kind])


@pytest.mark.parametrize("kind", KINDS)
def test_params_are_frozen_strict_and_round_trip(kind):
    contract.check_params(subject(kind))
    params = REGISTRY[kind].Params()
    assert params.kind == kind and params.display_name == kind
    with pytest.raises(ValidationError):
        REGISTRY[kind].Params(kind="some_other_kind")


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_step_before_reset_raises(kind):
    contract.check_step_before_reset(subject(kind))


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_steps_give_finite_commands_and_fixed_signals(kind):
    contract.check_outputs(subject(kind))


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_reset_and_rebuild_reproduce_the_run(kind):
    contract.check_reset_reproduces(subject(kind))


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_no_allocation_growth_per_step(kind):
    contract.check_no_allocation_growth(subject(kind))


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_no_temporaries_per_step(kind):
    contract.check_no_per_step_allocation(subject(kind))


def test_the_temporaries_limit_leaves_no_room_for_an_n_by_64_array():
    n = 2  # planar2, where torque controllers are checked
    assert contract.TEMPORARY_BYTES_PER_STEP + contract.numpy_overhead(n) < n * 64 * 8


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pd", "computed_torque", "ia_pb"])
def test_a_torque_controller_in_its_current_loop_passes_the_contract_on_rled1(kind):
    s = contract.subject(REGISTRY[kind], "rled1")
    built = s.build()
    assert isinstance(built, CurrentLoop) and built.inner.params.current_loop == contract.LOOP_GAINS
    assert isinstance(built, BoundingController) == (kind == "ia_pb")
    results = contract.run_contract(REGISTRY[kind], "rled1")
    assert all(r.passed for r in results), [r for r in results if not r.passed]


@pytest.mark.slow  # the contract battery over every registered controller
@pytest.mark.parametrize("kind", KINDS)
def test_context_and_controller_hold_no_true_plant(kind):
    contract.check_no_true_plant(subject(kind))


@pytest.mark.parametrize("kind", KINDS)
def test_module_docstring_cites_seed_and_equation(kind):
    contract.check_cites_source(subject(kind))


@pytest.mark.parametrize("kind", KINDS)
def test_every_params_field_is_documented(kind):
    contract.check_params_documented(subject(kind))


def test_the_checks_are_the_ones_run_here():
    tested = {name.removeprefix("check_") for name in dir(contract) if name.startswith("check_")}
    assert set(contract.CHECKS.values()) == {getattr(contract, f"check_{n}") for n in tested}


@pytest.mark.slow
def test_the_current_loop_makes_no_temporaries_on_a_two_joint_motor_robot(tmp_path):
    """On n = 2 numpy's own bookkeeping is small, so the limit is tight (rled1's n = 1 is not)."""
    s = contract.subject(REGISTRY["computed_torque"], str(motor_planar2(tmp_path)))
    assert isinstance(s.build(), CurrentLoop)
    contract.check_no_per_step_allocation(s)
    contract.check_outputs(s)
    contract.check_reset_reproduces(s)
