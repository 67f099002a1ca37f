"""Property-based tests (hypothesis): the exact bound over random zonotopes and states, `--set`
merge semantics over random override sequences, and random spec mutations (exit 2, never a
traceback). Few examples each, no deadline: the suite stays fast and deterministic (derandomized)."""

from __future__ import annotations

import copy
import itertools
import json

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robctl.bounds import PerturbationBound
from robctl.errors import SpecError
from robctl.robots import load_robot
from robctl.specio import apply_overrides
from robctl.uncertainty import DisturbanceBox, ParameterZonotope, UncertaintySet
from tests.helpers import small_spec
from tests.law_reference import Model

FAST = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
ROBOT = load_robot("planar2")
THETA0 = ROBOT.theta_urdf
NON_MASS = [j for j in range(ROBOT.n_params) if not (j < ROBOT.n_body_params and j % 10 == 0)]

# -- the exact bound (seed 001 eq. (8), (24); DESIGN.md: centre Y dθ − d_c, radius |Y G|·1 + d_r) -----------

joint_values = st.lists(st.floats(-2.0, 2.0), min_size=2, max_size=2).map(np.array)


@st.composite
def zonotopes(draw):
    """A random told set around θ_urdf: 1-3 generators on random non-mass parameters, an offset centre."""
    k = draw(st.integers(1, 3))
    G = np.zeros((ROBOT.n_params, k))
    for i in range(k):
        for j in draw(st.lists(st.sampled_from(NON_MASS), min_size=1, max_size=3, unique=True)):
            G[j, i] = draw(st.floats(-0.5, 0.5).filter(lambda x: abs(x) > 1e-3))
    offset = np.zeros(ROBOT.n_params)
    offset[draw(st.sampled_from(NON_MASS))] = draw(st.floats(-0.3, 0.3))
    d_c = np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=2, max_size=2)))
    d_r = np.array(draw(st.lists(st.floats(0.0, 0.5), min_size=2, max_size=2)))
    zonotope = ParameterZonotope(THETA0 + offset, G, tuple(f"g{i}" for i in range(k)))
    return UncertaintySet(zonotope, DisturbanceBox(d_c, d_r))


def _w(uset, delta, d, q, v, v_a, a_a):
    """The true perturbation at θ = c + G δ and disturbance d: independent of robctl (law_reference)."""
    theta = uset.parameters.center + uset.parameters.generators @ delta
    return Model(ROBOT, theta).passivity(q, v, v_a, a_a) - Model(ROBOT, THETA0).passivity(q, v, v_a, a_a) - d


@FAST
@given(uset=zonotopes(), q=joint_values, v=joint_values, v_a=joint_values, a_a=joint_values, seed=st.integers(0, 2**16))
def test_exact_bound_contains_sampled_perturbations_and_is_touched_at_a_vertex(uset, q, v, v_a, a_a, seed):
    bound = PerturbationBound(ROBOT, uset, THETA0, "exact")
    bound.passivity(q, v, v_a, a_a)
    lower, upper = bound.lower.copy(), bound.upper.copy()
    scale = 1e-9 * max(1.0, float(np.abs(lower).max()), float(np.abs(upper).max()))
    rng = np.random.default_rng(seed)
    k, box = uset.parameters.k, uset.disturbance
    for _ in range(8):
        w = _w(uset, rng.uniform(-1, 1, k), box.center + rng.uniform(-1, 1, 2) * box.radius, q, v, v_a, a_a)
        assert np.all(w >= lower - scale) and np.all(w <= upper + scale)
    corners = [
        _w(uset, np.array(s), box.center + np.array(e) * box.radius, q, v, v_a, a_a)
        for s in itertools.product([-1.0, 1.0], repeat=k)
        for e in itertools.product([-1.0, 1.0], repeat=2)
    ]
    corners = np.array(corners)
    np.testing.assert_allclose(corners.max(axis=0), upper, atol=scale)
    np.testing.assert_allclose(corners.min(axis=0), lower, atol=scale)
    np.testing.assert_allclose(bound.rho, np.maximum(np.abs(lower), np.abs(upper)), atol=scale)


# -- --set merge semantics -------------------------------------------------------------------------

KEYS = st.sampled_from(["a", "b", "c"])
LEAF = st.integers(-5, 5) | st.lists(st.integers(-5, 5), max_size=2)
VALUES = LEAF | st.dictionaries(KEYS, LEAF | st.dictionaries(KEYS, LEAF, max_size=2), max_size=2)
DATA = st.dictionaries(KEYS, VALUES, max_size=3)
OVERRIDES = st.lists(st.tuples(st.lists(KEYS, min_size=1, max_size=3), VALUES), max_size=5)


def _merged(old, new):
    """The documented semantics: a mapping merges into a mapping, anything else replaces."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = dict(old)
        for key, value in new.items():
            out[key] = _merged(old[key], value) if key in old else value
        return out
    return new


def _expected(data, path, value):
    """Apply one override to a copy, or None where the parent path is missing / not a mapping (an error)."""
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    if not isinstance(node, dict):
        return None
    node[path[-1]] = _merged(node[path[-1]], value) if path[-1] in node else value
    return out


@FAST
@given(data=DATA, overrides=OVERRIDES)
def test_set_overrides_merge_mappings_and_replace_the_rest_in_order(data, overrides):
    original = copy.deepcopy(data)
    expected, texts = data, []
    for path, value in overrides:
        texts.append(f"{'.'.join(path)}={json.dumps(value)}")
        step = _expected(expected, path, value)
        if step is None:
            with pytest.raises(SpecError, match="--set"):
                apply_overrides(expected, texts[-1:])
            texts.pop()
            continue
        expected = step
    result = apply_overrides(data, texts)
    assert result == expected
    assert data == original  # the input is not modified
    if texts:  # applying in two goes is the same as in one
        assert apply_overrides(apply_overrides(data, texts[:1]), texts[1:]) == expected


# -- random spec mutations: exit 2 and one clear message, never a traceback ---------------------------

BASE = small_spec(
    sensors={"dt": 0.002, "position_noise": 1e-5},
    controllers=[{"kind": "ia_pb", "k_r": 15.0}, {"kind": "pd", "kp": [100.0, 50.0]}],
)
del BASE["controller"]
BASE["trajectory"]["duration"] = 0.05
FREE_TEXT = {("name",)}  # any string is a valid name


def _paths(node, prefix=()):
    """(path, value) of every leaf of the spec."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list) and node and isinstance(node[0], dict):
        for i, value in enumerate(node):
            yield from _paths(value, prefix + (i,))
    else:
        yield prefix, node


LEAVES = [p for p, _ in _paths(BASE) if p not in FREE_TEXT]
SECTIONS = [()] + [p[:-1] for p in LEAVES if len(p) > 1]
JUNK = st.sampled_from(["banana", "-1e9x", "[", "{}", "", "NaN-ish", "🙂"]) | st.dictionaries(
    st.sampled_from(["zz", "kind"]), st.integers(), min_size=1, max_size=1
)


def _set(data, path, value):
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


@st.composite
def mutations(draw):
    data = copy.deepcopy(BASE)
    what = draw(st.sampled_from(["unknown_key", "junk_value", "missing_required"]))
    if what == "unknown_key":
        section = draw(st.sampled_from(SECTIONS))
        node = data
        for key in section:
            node = node[key]
        key = draw(st.sampled_from(["kpp", "duration_s", "robott", "zz_top"]))
        node[key] = draw(st.integers())
        return data, key
    if what == "junk_value":
        path = draw(st.sampled_from(LEAVES))
        _set(data, path, draw(JUNK))
        return data, str(path[-1])
    key = draw(st.sampled_from(["robot", "trajectory"]))
    del data[key]
    return data, key


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=mutations())
def test_random_spec_mutations_exit_2_with_a_message_never_a_traceback(cli, tmp_path, case):
    data, _key = case
    path = tmp_path / "mutated.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    result = cli("validate", path)
    assert result.exit_code == 2, (data, result.stderr)
    assert "Traceback" not in result.stderr and "failed:" not in result.stderr
    assert result.stderr.strip() and len(result.stderr.splitlines()) <= 20
