"""Joint PD (eq. 24): the stable (implicit) form is stable with the hand's tiny inertia, explicit is not."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import JointPD, JointTarget, PinocchioHandDynamics


@pytest.fixture(scope="module")
def hand_mass():
    system = cq.load_system("rotz_sphere")
    M, g = PinocchioHandDynamics(system)(system.q0)
    return M, g


def test_hand_mass_matrix_is_tiny_and_symmetric(hand_mass):
    M, g = hand_mass
    np.testing.assert_allclose(M, M.T)
    w = np.linalg.eigvalsh(M)
    assert 0 < w.min() < 1e-4  # a few 1e-6 kg m^2: explicit PD at 1 kHz cannot be stable
    assert g.shape == (16,)


def spectral_radius(pd, M):
    return np.abs(np.linalg.eigvals(pd.closed_loop_matrix(M))).max()


@pytest.mark.parametrize("kd", [0.05, 2.0, 20.0])
def test_stable_pd_is_stable_where_explicit_is_not(hand_mass, kd):
    M, _ = hand_mass
    assert spectral_radius(JointPD(kp=200.0, kd=kd, mode="implicit"), M) < 1.0
    assert spectral_radius(JointPD(kp=200.0, kd=kd, mode="explicit"), M) > 1.0


def test_scalar_tiny_inertia():
    """One joint, I = 5e-6 kg m^2: explicit needs kp dt^2 / I < 4 (here 40)."""
    M = np.full((1, 1), 5e-6)
    pd = JointPD(kp=200.0, kd=2.0)
    assert spectral_radius(pd, M) < 1.0
    assert spectral_radius(JointPD(kp=200.0, kd=0.0), M) < 1.0
    assert spectral_radius(JointPD(kp=200.0, kd=0.0, mode="explicit"), M) > 1.0
    # explicit is fine with a large inertia (kp dt^2 / I = 2e-3)
    assert spectral_radius(JointPD(kp=200.0, kd=2.0, mode="explicit"), np.full((1, 1), 1e-1)) < 1.0


def test_stable_pd_tracks_a_ramp_and_compensates_gravity(hand_mass):
    """Plant M a = tau - tau_g (semi-implicit Euler, 1 kHz): the joints follow a ramping target."""
    M, g = hand_mass
    pd = JointPD()
    Minv = np.linalg.inv(M)
    q, v = np.zeros(16), np.zeros(16)
    rate = np.linspace(-0.5, 0.5, 16)
    for k in range(200):
        t = k * 1e-3
        target = JointTarget(0.0, np.zeros(16), rate, np.zeros(16))
        tau = pd.torque(q, v, target, t, M, g)
        v = v + 1e-3 * Minv @ (tau - g)
        q = q + 1e-3 * v
    np.testing.assert_allclose(q, rate * 0.2, atol=2e-3)
    np.testing.assert_allclose(v, rate, atol=1e-3)


def test_feedforward_torque_is_added(hand_mass):
    """At rest on target, the torque is tau_g + tau_ff (nothing for the PD to correct)."""
    M, g = hand_mass
    ff = np.linspace(0.0, 0.1, 16)
    target = JointTarget(0.0, np.zeros(16), np.zeros(16), ff)
    for mode in ("implicit", "explicit"):
        tau = JointPD(mode=mode).torque(np.zeros(16), np.zeros(16), target, 0.0, M, g)
        if mode == "explicit":
            np.testing.assert_allclose(tau, g + ff)
        else:
            # the stable form accounts for the acceleration ff will cause: it opposes it
            a = np.linalg.solve(M + (2e-3 + 2e-4) * np.eye(16), ff)
            np.testing.assert_allclose(tau, g + ff - (2e-3 * a + 2e-4 * a) , atol=1e-12)


def test_implicit_needs_the_mass_matrix():
    target = JointTarget(0.0, np.zeros(16), np.zeros(16), np.zeros(16))
    with pytest.raises(ValueError, match="mass matrix"):
        JointPD().torque(np.zeros(16), np.zeros(16), target, 0.0, None, None)
