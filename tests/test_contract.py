"""The contract checks of `robctl.contract` over every registered controller (cf. sklearn's estimator_checks).

Each kind of `robctl.controllers.REGISTRY` is built on its natural small robot
(planar2 for torque controllers, rled1 for voltage controllers) from its
default parameters and must pass every check; `robctl check-controller` runs
the same checks on a plugin (tests/test_plugins.py).
"""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from robctl import contract
from robctl.controllers import REGISTRY

KINDS = sorted(REGISTRY)


def subject(kind: str) -> contract.Subject:
    return contract.subject(REGISTRY[kind])


def robot_for(kind: str) -> str:
    """The natural small robot of a controller kind."""
    return contract.natural_robot(REGISTRY[kind])


@pytest.mark.parametrize("kind", KINDS)
def test_params_are_frozen_strict_and_round_trip(kind):
    contract.check_params(subject(kind))
    params = REGISTRY[kind].Params()
    assert params.kind == kind and params.display_name == kind
    with pytest.raises(ValidationError):
        REGISTRY[kind].Params(kind="some_other_kind")


@pytest.mark.parametrize("kind", KINDS)
def test_step_before_reset_raises(kind):
    contract.check_step_before_reset(subject(kind))


@pytest.mark.parametrize("kind", KINDS)
def test_steps_give_finite_commands_and_fixed_signals(kind):
    contract.check_outputs(subject(kind))


@pytest.mark.parametrize("kind", KINDS)
def test_reset_and_rebuild_reproduce_the_run(kind):
    contract.check_reset_reproduces(subject(kind))


@pytest.mark.parametrize("kind", KINDS)
def test_no_allocation_growth_per_step(kind):
    contract.check_no_allocation_growth(subject(kind))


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
