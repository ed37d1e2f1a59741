"""Joint PD (eq. 24): the stable (implicit) form is stable with the hand's tiny inertia, explicit is not."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import JointPD, JointPDParams, JointTarget, PinocchioHandDynamics
from crocoddyl_cqdc.control.pd import TactileBlocking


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


def _pushing_target(g: np.ndarray, depth: float) -> JointTarget:
    """A set-point ``depth`` rad into the surface along the blocked direction ``g``."""
    return JointTarget(0.0, -depth * g / np.linalg.norm(g), np.zeros(16), np.zeros(16))


def test_free_prediction_gives_a_blocked_joint_a_fraction_of_its_spring_torque(hand_mass):
    """At rest against a surface the free prediction applies M (M + c)^-1 (K e): the defect
    that ``prediction="contact"`` removes."""
    M, _ = hand_mass
    g = np.zeros(16)
    g[3] = 1.0  # the index's distal joint blocked (its smallest inertia)
    target = _pushing_target(g, 0.01)
    free = JointPD(prediction="free").torque(np.zeros(16), np.zeros(16), target, 0.0, M, None,
                                             g[None])
    c = 1e-3 * 2.0 + 1e-6 * 200.0
    expected = M @ np.linalg.solve(M + c * np.eye(16), 200.0 * target.q_d)
    np.testing.assert_allclose(free, expected, atol=1e-12)
    assert abs(free[3]) < 0.05 * 200.0 * 0.01  # under 5 % of K e on that joint


def test_contact_prediction_gives_a_blocked_direction_its_full_spring_torque(hand_mass):
    """Along the blocked direction the torque is eq. 24's K e; the predicted motion keeps
    g' (v + dt a) = 0; directions the prediction pulls away from stay free."""
    M, _ = hand_mass
    rng = np.random.default_rng(0)
    g = np.zeros(16)
    g[:4] = rng.normal(size=4)  # one finger's fingertip against the object
    target = _pushing_target(g, 0.01)
    target.q_d[:8] += 0.003 * rng.normal(size=8)  # and some motion in free directions
    pd = JointPD(prediction="contact")
    tau = pd.torque(np.zeros(16), np.zeros(16), target, 0.0, M, None, g[None])
    spring = 200.0 * target.q_d
    assert g @ tau == pytest.approx(g @ spring, rel=1e-9)
    # the predicted acceleration behind tau (tau = K e - (dt D + dt^2 K) a) keeps the
    # fingertip on the surface, and is not zero
    a = (spring - tau) / (2e-3 + 2e-4)
    assert np.linalg.norm(a) > 1.0
    assert abs(g @ a) < 1e-9 * np.linalg.norm(g) * np.linalg.norm(a)
    # pulling away from the surface: the contact does not hold, the free prediction applies
    away = JointTarget(0.0, -target.q_d, np.zeros(16), np.zeros(16))
    np.testing.assert_allclose(
        pd.torque(np.zeros(16), np.zeros(16), away, 0.0, M, None, g[None]),
        JointPD(prediction="free").torque(np.zeros(16), np.zeros(16), away, 0.0, M, None),
        atol=1e-12)
    # no contact, or the same direction twice (redundant rows): well defined
    np.testing.assert_allclose(pd.torque(np.zeros(16), np.zeros(16), target, 0.0, M, None,
                                         np.zeros((0, 16))),
                               JointPD(prediction="free").torque(np.zeros(16), np.zeros(16),
                                                                 target, 0.0, M, None))
    twice = pd.torque(np.zeros(16), np.zeros(16), target, 0.0, M, None, np.stack([g, 2 * g]))
    np.testing.assert_allclose(twice, tau, atol=1e-9)


def test_unknown_prediction_is_refused():
    with pytest.raises(ValueError, match="prediction"):
        JointPD(prediction="rigid")


def test_a_sticking_fingertip_gets_the_full_torque_across_its_force_too(hand_mass):
    """``stick``: a fingertip felt in contact is held along its force and across it, so a
    set-point that drags it along the surface gets eq. 24's full spring torque for that
    drag; without it the drag is free motion and the torque a fraction of it."""
    M, _ = hand_mass
    system = cq.load_system("rotz_sphere")
    tactile = np.zeros((4, 3))
    tactile[0] = [0.0, 0.0, -1.0]  # the index tip felt pushing down on the object
    rows = {}
    for stick in (False, True):
        blocking = TactileBlocking(system, 0.15, 1e-9, stick=stick)  # no unfelt fingertip
        blocking.update(system.q0)
        rows[stick] = blocking.rows(tactile)
    assert rows[False].shape == (1, 16) and rows[True].shape == (5, 16)
    np.testing.assert_allclose(rows[True][0], rows[False][0])
    across = rows[True][1:3]
    np.testing.assert_allclose(across, -rows[True][3:5])  # both ways
    J = blocking._J[0]  # the index tip's Jacobian: the rows are t' J with t across +z
    t = across @ np.linalg.pinv(J)
    np.testing.assert_allclose(t @ [0.0, 0.0, 1.0], 0.0, atol=1e-9)
    np.testing.assert_allclose(t @ t.T, np.eye(2), atol=1e-9)
    # a set-point dragging the index tip 3 mm sideways along the surface
    drag = np.linalg.pinv(J) @ np.array([0.003, 0.0, 0.0])
    target = JointTarget(0.0, drag, np.zeros(16), np.zeros(16))
    spring = 200.0 * drag
    pd = JointPD(prediction="tactile")
    stuck = pd.torque(np.zeros(16), np.zeros(16), target, 0.0, M, None, rows[True])
    slid = pd.torque(np.zeros(16), np.zeros(16), target, 0.0, M, None, rows[False])
    np.testing.assert_allclose(across @ stuck, across @ spring, rtol=1e-9, atol=1e-12)
    along = across[np.argmax(np.abs(across @ spring))]  # the drag's direction
    assert abs(along @ spring) > 0.5  # the drag reaches the spring torque
    assert abs(along @ slid) < 0.05 * abs(along @ spring)


def test_stick_is_checked():
    with pytest.raises(ValueError, match="stick"):
        JointPDParams(stick="yes")


def _reactions(pd: JointPD, M: np.ndarray, tau: np.ndarray, free: np.ndarray,
               rows: np.ndarray) -> np.ndarray:
    """The prediction's reactions ``lambda`` behind ``tau``: ``tau - free = -c (M + c I)^-1
    G' lambda`` with ``c = dt kd + dt^2 kp`` (the stable PD's ``tau_pd = K e + D ed - c a``)."""
    p = pd.params
    c = p.dt * p.kd + p.dt * p.dt * p.kp
    generalized = -(M + c * np.eye(16)) @ (tau - free) / c
    return np.linalg.lstsq(rows.T, generalized, rcond=None)[0]


def test_a_coulomb_fingertip_sticks_inside_its_cone_and_slides_on_its_edge(hand_mass):
    """``stick="coulomb"``: a felt fingertip pressed into the object and dragged along it
    gets the drag's full spring torque while the drag needs less than mu times the normal
    reaction (it sticks in the prediction), and the prediction's tangential reaction is
    mu times the normal one, against the motion, when the drag needs more (it slides)."""
    M, _ = hand_mass
    system = cq.load_system("rotz_sphere")
    tactile = np.zeros((4, 3))
    tactile[0] = [0.0, 0.0, -1.0]  # the index tip felt
    blocking = TactileBlocking(system, 0.15, 1e-9, stick="coulomb")
    blocking.update(system.q0)
    cones = blocking.rows(tactile)
    assert cones.rows.shape == (1, 3, 16) and cones.mu.tolist() == [system.friction]
    G = cones.rows[0]
    J = blocking._J[0]
    n = G[0] @ np.linalg.pinv(J)  # the model's normal, object to fingertip
    t = G[1] @ np.linalg.pinv(J)  # one direction across it
    pd = JointPD(prediction="tactile")
    zero = np.zeros(16)

    def push(press: float, drag: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_d = np.linalg.pinv(J) @ (-press * n + drag * t)
        target = JointTarget(0.0, q_d, np.zeros(16), np.zeros(16))
        tau = pd.torque(zero, zero, target, 0.0, M, None, cones)
        free = JointPD(prediction="free").torque(zero, zero, target, 0.0, M, None)
        return tau, _reactions(pd, M, tau, free, G), 200.0 * q_d

    tau, lam, spring = push(0.003, 0.001)  # inside the cone: sticks
    assert lam[0] > 0.0 and np.linalg.norm(lam[1:]) < system.friction * lam[0]
    np.testing.assert_allclose(G @ tau, G @ spring, rtol=1e-6, atol=1e-9)
    tau, lam, spring = push(0.001, 0.004)  # beyond it: slides, on the cone's edge
    assert np.linalg.norm(lam[1:]) == pytest.approx(system.friction * lam[0], rel=1e-6)
    assert lam[1] < 0.0  # against the drag along +t
    assert G[0] @ tau == pytest.approx(G[0] @ spring, rel=1e-6)  # the press delivered
    assert abs(G[1] @ tau) < 0.9 * abs(G[1] @ spring)  # the drag is not
    # pulling away: no reaction, the free prediction
    target = JointTarget(0.0, np.linalg.pinv(J) @ (0.003 * n), np.zeros(16), np.zeros(16))
    np.testing.assert_allclose(
        pd.torque(zero, zero, target, 0.0, M, None, cones),
        JointPD(prediction="free").torque(zero, zero, target, 0.0, M, None), atol=1e-12)
    # a fingertip near the object but not felt: frictionless
    near = TactileBlocking(system, 0.15, 1.0, stick="coulomb")  # every fingertip near
    near.update(system.q0)
    assert near.rows(np.zeros((4, 3))).mu.tolist() == [0.0] * 4
