"""The compiled kernels (robctl/kernels/) equal the dense numpy formulas they replace, compiled or not."""

from __future__ import annotations

import numpy as np
import pytest

from robctl.kernels import passivity_regressor as regressor_kernels
from robctl.kernels import tracking_errors
from robctl.kernels.compiled import compile_kernel
from robctl.kernels.zonotope_hull import HULL_SIGNATURE, hull_parameters, zonotope_hull

COMPILED = pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])


def _kernel(function, signature, compiled):
    return compile_kernel(function, signature) if compiled else function


def _sparse(rng: np.random.Generator, p: int, m: int, density: float) -> np.ndarray:
    H = rng.normal(size=(p, m))
    H[rng.random((p, m)) > density] = 0.0
    return H


@COMPILED
@pytest.mark.parametrize("density", [0.05, 0.5, 1.0])
def test_the_hull_is_the_dense_centre_and_radius(compiled, density):
    rng = np.random.default_rng(2)
    n, p, k = 6, 78, 40
    Y, G = _sparse(rng, n, p, 0.5), _sparse(rng, p, k, density)  # zeros in Y too: they are skipped
    theta0, dtheta = rng.normal(size=p), _sparse(rng, p, 1, density)[:, 0]
    d_center, d_radius = rng.normal(size=n), rng.uniform(0.0, 1.0, n)
    out = np.full((6, n), np.nan)
    hull = _kernel(zonotope_hull, HULL_SIGNATURE, compiled)
    parameters = hull_parameters(theta0, dtheta, G)
    rho_norm = hull(Y, *parameters, np.array([d_center, d_radius]), np.zeros(parameters.dense.shape[1]), out)
    center = Y @ dtheta - d_center
    radius = np.abs(Y @ G).sum(axis=1) + d_radius
    rho = np.maximum(np.abs(center - radius), np.abs(center + radius))
    expected = np.array([Y @ theta0, center, radius, center - radius, center + radius, rho])
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    assert rho_norm == pytest.approx(np.linalg.norm(rho), rel=1e-13)


def _full_product_hull(Y, theta0, dtheta, G, d_center, d_radius):
    """The hull by the full product Y [θ0 | θ_c − θ0 | G], term by term in the kernel's order (no split)."""
    H = np.column_stack([theta0, dtheta, G])
    out = np.zeros((6, Y.shape[0]))
    for i in range(Y.shape[0]):
        products = np.zeros(H.shape[1])
        for j in range(Y.shape[1]):
            if Y[i, j] != 0.0:
                for column in range(H.shape[1]):
                    products[column] += Y[i, j] * H[j, column]
        radius = 0.0
        for column in range(2, H.shape[1]):
            radius += abs(products[column])
        center, radius = products[1] - d_center[i], radius + d_radius[i]
        out[:, i] = products[0], center, radius, center - radius, center + radius, abs(center) + radius
    return out


@COMPILED
def test_box_sides_and_dense_generators_give_the_full_products_bits(compiled):
    """Box sides interleaved with dense generators: bit for bit the full product, in the generators' order."""
    rng = np.random.default_rng(5)
    n, p = 6, 30
    G = np.zeros((p, 9))
    for column in (0, 2, 3, 5, 8):  # box sides, some on the same parameter
        G[rng.integers(p), column] = rng.normal()
    G[:, [1, 4, 7]] = _sparse(rng, p, 3, 0.4)  # dense; column 6 stays zero
    Y, theta0, dtheta = _sparse(rng, n, p, 0.5), rng.normal(size=p), rng.normal(size=p)
    d_center, d_radius = rng.normal(size=n), rng.uniform(0.0, 1.0, n)
    parameters = hull_parameters(theta0, dtheta, G)
    box = [0, 2, 3, 5, 8]
    assert list(parameters.dense_column) == [-1, 2, -1, -1, 3, -1, 4, 5, -1]
    assert list(parameters.box_row) == [int(np.flatnonzero(G[:, c])[0]) if c in box else -1 for c in range(9)]
    assert list(parameters.box_value) == [G[:, c].sum() if c in box else 0.0 for c in range(9)]
    np.testing.assert_array_equal(parameters.dense, np.column_stack([theta0, dtheta, G[:, [1, 4, 6, 7]]]))
    out = np.full((6, n), np.nan)
    hull = _kernel(zonotope_hull, HULL_SIGNATURE, compiled)
    hull(Y, *parameters, np.array([d_center, d_radius]), np.zeros(parameters.dense.shape[1]), out)
    np.testing.assert_array_equal(out, _full_product_hull(Y, theta0, dtheta, G, d_center, d_radius))


@COMPILED
def test_the_hull_of_a_point_set_is_the_point(compiled):
    """No generators, no disturbance: lower = upper = Y (θ_c − θ0), ρ its absolute value."""
    rng = np.random.default_rng(3)
    Y, theta0, dtheta = rng.normal(size=(3, 8)), rng.normal(size=8), rng.normal(size=8)
    out = np.zeros((6, 3))
    hull = _kernel(zonotope_hull, HULL_SIGNATURE, compiled)
    hull(Y, *hull_parameters(theta0, dtheta, np.zeros((8, 0))), np.zeros((2, 3)), np.zeros(2), out)
    np.testing.assert_allclose(out[3], Y @ dtheta, rtol=1e-13)
    np.testing.assert_array_equal(out[3], out[4])
    np.testing.assert_array_equal(out[2], 0.0)
    np.testing.assert_allclose(out[5], np.abs(Y @ dtheta), rtol=1e-13)


@COMPILED
def test_the_polarised_inputs(compiled):
    rng = np.random.default_rng(4)
    v, v_a, a_a = rng.normal(size=(3, 5))
    out = np.zeros((4, 5))
    polarise = _kernel(regressor_kernels.polarised_inputs, regressor_kernels.POLARISED_INPUTS_SIGNATURE, compiled)
    polarise(v, v_a, a_a, out)
    np.testing.assert_array_equal(out, [v + v_a, v - v_a, 2 * a_a, -2 * a_a])


@COMPILED
@pytest.mark.parametrize("fill", [(True, True, True), (True, False, False), (False, True, True)])
def test_the_regressor_fill(compiled, fill):
    rng = np.random.default_rng(5)
    n, nb = 4, 40
    first, second = rng.normal(size=(2, n, nb))
    v, a = rng.normal(size=(2, n))
    Y = np.zeros((n, nb + 3 * n))
    fill_regressor = _kernel(regressor_kernels.fill_regressor, regressor_kernels.FILL_SIGNATURE, compiled)
    fill_regressor(first, second, 0.25, v, a, 0.3, np.array(fill), Y)
    diagonals = [np.diag(a), np.diag(v), np.diag(np.tanh(v / 0.3))]
    expected = np.hstack([(first - second) * 0.25] + [d if f else np.zeros((n, n)) for d, f in zip(diagonals, fill)])
    np.testing.assert_allclose(Y, expected, rtol=1e-15, atol=0)


@COMPILED
def test_the_passivity_reference(compiled):
    rng = np.random.default_rng(6)
    q, dq, q_d, dq_d, ddq_d = rng.normal(size=(5, 6))
    gain = rng.uniform(1.0, 20.0, 6)
    out = np.zeros((5, 6))
    reference = _kernel(tracking_errors.passivity_reference, tracking_errors.REFERENCE_SIGNATURE, compiled)
    e_norm, r_norm = reference(q, dq, q_d, dq_d, ddq_d, gain, out)
    e, de = q_d - q, dq_d - dq
    expected = [e, de, de + gain * e, dq_d + gain * e, ddq_d + gain * de]
    np.testing.assert_allclose(out, expected, rtol=1e-15, atol=1e-15)
    assert (e_norm, r_norm) == pytest.approx((np.linalg.norm(e), np.linalg.norm(de + gain * e)), rel=1e-14)


def test_a_kernel_compiles_without_a_writable_cache(monkeypatch):
    """numba refuses ``cache=True`` where no directory is writable; the kernel is then compiled per process."""
    import numba

    real_njit, asked = numba.njit, []

    def njit(*args, cache=False, **options):
        asked.append(cache)
        if cache:
            raise RuntimeError("cannot cache function 'polarised_inputs': no locator available")
        return real_njit(*args, cache=cache, **options)

    monkeypatch.setattr(numba, "njit", njit)
    kernel = compile_kernel.__wrapped__(
        regressor_kernels.polarised_inputs, regressor_kernels.POLARISED_INPUTS_SIGNATURE
    )
    out = np.zeros((4, 2))
    kernel(np.array([1.0, 2.0]), np.array([0.5, 0.25]), np.array([3.0, -1.0]), out)
    np.testing.assert_array_equal(out, [[1.5, 2.25], [0.5, 1.75], [6.0, -2.0], [-6.0, 2.0]])
    assert asked == [True, False]


@COMPILED
def test_the_outer_loop_acceleration(compiled):
    rng = np.random.default_rng(7)
    q, dq, q_d, dq_d, ddq_d = rng.normal(size=(5, 3))
    kp, kd = rng.uniform(100.0, 300.0, 3), rng.uniform(5.0, 30.0, 3)
    out = np.zeros((3, 3))
    outer_loop = _kernel(tracking_errors.outer_loop_acceleration, tracking_errors.OUTER_LOOP_SIGNATURE, compiled)
    outer_loop(q, dq, q_d, dq_d, ddq_d, kp, kd, out)
    e, de = q_d - q, dq_d - dq
    np.testing.assert_array_equal(out, [e, de, (kp * e + kd * de) + ddq_d])  # numpy's operations, in its order


@COMPILED
def test_the_robust_command(compiled):
    """τ0 + s·g, bit for bit numpy's multiply-then-add (no fused multiply-add)."""
    rng = np.random.default_rng(8)
    nominal, direction = rng.normal(size=(2, 6)) * 10.0
    gain = float(rng.uniform(0.5, 50.0))
    out = np.full(6, np.nan)
    _kernel(tracking_errors.robust_command, tracking_errors.ROBUST_COMMAND_SIGNATURE, compiled)(
        nominal, direction, gain, out
    )
    np.testing.assert_array_equal(out, np.add(nominal, np.multiply(direction, gain)))


def test_hull_parameters_of_integer_arrays_are_the_kernels_float64():
    """A set given as integers (a box of whole kg): the arrays the compiled hull takes, float64 and contiguous."""
    G = np.array([[2, 0], [0, 1], [0, 3]])
    parameters = hull_parameters(np.array([1, 2, 3]), np.array([0, 1, 0]), G)
    assert parameters.dense.dtype == np.float64 and parameters.dense.flags.c_contiguous
    assert parameters.box_value.dtype == np.float64 and parameters.box_row.dtype == np.int64
    assert parameters.dense_column.dtype == np.int64
    out = np.zeros((6, 1))
    hull = compile_kernel(zonotope_hull, HULL_SIGNATURE)
    hull(np.array([[1.0, 1.0, 1.0]]), *parameters, np.zeros((2, 1)), np.zeros(parameters.dense.shape[1]), out)
    np.testing.assert_array_equal(out[:, 0], [6.0, 1.0, 6.0, -5.0, 7.0, 7.0])
