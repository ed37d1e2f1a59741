"""StateConfiguration: Pinocchio's Lie group over q only."""

from __future__ import annotations

import numpy as np
import pytest
import pinocchio as pin

import crocoddyl_cqdc as cq


def test_dimensions(system: cq.System) -> None:
    assert system.state.nx == system.model.nq
    assert system.state.ndx == system.model.nv
    assert system.state.nq == system.model.nq and system.state.nv == system.model.nv


def test_integrate_diff_roundtrip_and_jacobians(free_sphere: cq.System, rng: np.random.Generator) -> None:
    state = free_sphere.state
    x0 = free_sphere.q0
    dx = rng.normal(0.0, 0.3, state.ndx)
    x1 = state.integrate(x0, dx)
    assert abs(np.linalg.norm(x1[3:7]) - 1.0) < 1e-12  # the quaternion stays unit
    np.testing.assert_allclose(state.diff(x0, x1), dx, atol=1e-12)
    np.testing.assert_allclose(x1, pin.integrate(free_sphere.model, x0, dx))
    eps = 1e-6
    J0, J1 = state.Jdiff(x0, x1)
    Ji0, Ji1 = state.Jintegrate(x0, dx)
    for k in range(state.ndx):
        e = np.zeros(state.ndx)
        e[k] = eps
        fd1 = (state.diff(x0, state.integrate(x1, e)) - state.diff(x0, state.integrate(x1, -e))) / (2 * eps)
        fd0 = (state.diff(state.integrate(x0, e), x1) - state.diff(state.integrate(x0, -e), x1)) / (2 * eps)
        fdi = (state.diff(x1, state.integrate(x0, dx + e)) - state.diff(x1, state.integrate(x0, dx - e))) / (2 * eps)
        np.testing.assert_allclose(J1[:, k], fd1, atol=1e-8)
        np.testing.assert_allclose(J0[:, k], fd0, atol=1e-8)
        np.testing.assert_allclose(Ji1[:, k], fdi, atol=1e-8)
    assert np.allclose(Ji0, pin.dIntegrate(free_sphere.model, x0, dx, pin.ARG0))


def test_random_configurations_are_valid(free_sphere: cq.System) -> None:
    for _ in range(10):
        x = free_sphere.state.rand()
        assert pin.isNormalized(free_sphere.model, x)
        hand = x[free_sphere.hand_q]
        assert np.all(hand >= free_sphere.model.lowerPositionLimit[free_sphere.hand_q])


def test_bad_values_from_python_are_a_value_error(free_sphere: cq.System) -> None:
    """NaN came out of diff and integrate as NaN, a zero quaternion as NaN and a
    non-unit one as another rotation, without an error."""
    state, q = free_sphere.state, free_sphere.q0
    nan = q.copy()
    nan[0] = np.nan
    zero_quaternion, long_quaternion = q.copy(), q.copy()
    zero_quaternion[free_sphere.object_q[3:]] = 0.0
    long_quaternion[free_sphere.object_q[3:]] = [0.0, 0.0, 0.0, 2.0]
    dx = np.zeros(state.ndx)
    for x, message in ((nan, "x1 contains NaN"), (zero_quaternion, "x1 is not a valid configuration"),
                       (long_quaternion, "x1 is not a valid configuration")):
        for call in (state.diff, state.Jdiff):
            with pytest.raises(ValueError, match=message):
                call(q, x)
    for call in (state.integrate, state.Jintegrate):
        with pytest.raises(ValueError, match="x is not a valid configuration"):
            call(long_quaternion, dx)
        with pytest.raises(ValueError, match="dx contains NaN"):
            call(q, np.full(state.ndx, np.inf))
    np.testing.assert_allclose(state.diff(q, state.integrate(q, dx + 0.1)), dx + 0.1, atol=1e-12)
