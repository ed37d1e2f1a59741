"""Contact controller: compliant model (eqs. 10-11), force-motion model, LQ problem (eq. 23)."""

import numpy as np
import pytest
import scipy.linalg

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import ContactController, ContactControllerParams
from crocoddyl_cqdc.planning import held_plan, synthetic_plan
from crocoddyl_cqdc.control.compliance import (
    NF, NH, dissipation, force_motion_model, normal_force, normal_stiffness)
from crocoddyl_cqdc.sim.plant import Observation

P = ContactControllerParams()


@pytest.fixture(scope="module")
def sphere():
    return cq.load_system("rotz_sphere")


def test_stiffness_is_the_derivative_of_the_compliant_force():
    phi = np.linspace(-0.01, 0.01, 41)
    for phidot in (-0.3, -0.05, 0.0, 0.05, 0.15, 0.3):
        eps = 1e-8
        fd = (normal_force(phi + eps, phidot, P.sigma, P.k, P.v_d)
              - normal_force(phi - eps, phidot, P.sigma, P.k, P.v_d)) / (2 * eps)
        np.testing.assert_allclose(normal_stiffness(phi, phidot, P.sigma, P.k, P.v_d), np.abs(fd),
                                   rtol=1e-6, atol=1e-6)
        assert np.all(fd <= 0.0)
    # values: k/2 at phi = 0 at rest, sigma k log 2 of force
    assert normal_stiffness(0.0, 0.0, P.sigma, P.k, P.v_d) == pytest.approx(P.k / 2)
    assert normal_force(0.0, 0.0, P.sigma, P.k, P.v_d) == pytest.approx(P.sigma * P.k * np.log(2))


def test_dissipation_is_continuous_with_continuous_slope():
    e = 1e-9
    for x in (0.0, 2 * P.v_d):
        assert dissipation(x - e, P.v_d) == pytest.approx(dissipation(x + e, P.v_d), abs=1e-7)
    assert dissipation(0.0, P.v_d) == pytest.approx(1.0)
    assert dissipation(2 * P.v_d, P.v_d) == 0.0 and dissipation(1.0, P.v_d) == 0.0
    # slope -1/v_d on both sides of 0, 0 on both sides of 2 v_d
    d = lambda x: (dissipation(x + e, P.v_d) - dissipation(x - e, P.v_d)) / (2 * e)  # noqa: E731
    assert d(-1e-6) == pytest.approx(-1 / P.v_d, rel=1e-4)
    assert d(1e-6) == pytest.approx(-1 / P.v_d, rel=1e-4)
    assert abs(d(2 * P.v_d - 1e-6)) < 1e-3 and d(2 * P.v_d + 1e-6) == 0.0


def _random_model(sphere, discretization="exact", seed=0):
    rng = np.random.default_rng(seed)
    ctrl = ContactController(sphere, ContactControllerParams(discretization=discretization))
    frames = ctrl.frames.compute(sphere.q0)
    stiff = np.array([250.0, 120.0, 0.0, 300.0])
    return ctrl, force_motion_model(frames, stiff, ctrl.params), rng


def test_exact_discretization_matches_the_matrix_exponential(sphere):
    ctrl, m, _ = _random_model(sphere)
    p = ctrl.params
    nx = 2 * NH + NF
    Ac = np.zeros((nx, nx))
    Ac[:NH, :NH] = -p.kp / p.kd * np.eye(NH)
    Ac[:NH, NH:2 * NH] = p.kp / p.kd * np.eye(NH)
    Ac[:NH, 2 * NH:] = -m.Jc.T / p.kd
    Bc = np.vstack([np.eye(NH), np.eye(NH), m.P])
    aug = np.zeros((nx + NH, nx + NH))
    aug[:nx, :nx], aug[:nx, nx:] = Ac, Bc
    E = scipy.linalg.expm(p.dt * aug)
    np.testing.assert_allclose(m.A, E[:nx, :nx], atol=1e-12)
    np.testing.assert_allclose(m.B, E[:nx, nx:], atol=1e-12)


def test_force_model_rows_out_of_contact_are_identity(sphere):
    _, m, _ = _random_model(sphere)
    np.testing.assert_array_equal(m.P[6:9], 0.0)  # ring finger: K_c = 0
    np.testing.assert_allclose(m.M[6:9, 6:9], np.eye(3))
    # a sphere on a hinge: normal forces exert no torque, K_o = 0 (pseudo-inverse -> 0)
    np.testing.assert_allclose(m.Ko, 0.0, atol=1e-9)


def _dense_kkt(lq, x0):
    """The LQ problem of eq. 23 as one KKT system over z = [x_0..x_N, u_0..u_{N-1}]."""
    N = len(lq) - 1
    nx, nu = lq[0][1].shape
    nz = (N + 1) * nx + N * nu
    H = np.zeros((nz, nz))
    g = np.zeros(nz)
    xi = lambda k: slice(k * nx, (k + 1) * nx)  # noqa: E731
    ui = lambda k: slice((N + 1) * nx + k * nu, (N + 1) * nx + (k + 1) * nu)  # noqa: E731
    C = np.zeros(((N + 1) * nx, nz))
    b = np.zeros((N + 1) * nx)
    C[:nx, xi(0)] = np.eye(nx)
    b[:nx] = x0
    for k, (A, B, f, Q, q, R, r) in enumerate(lq):
        H[xi(k), xi(k)] += Q
        g[xi(k)] += q
        if k < N:
            H[ui(k), ui(k)] += R
            g[ui(k)] += r
            row = slice((k + 1) * nx, (k + 2) * nx)
            C[row, xi(k + 1)] = np.eye(nx)
            C[row, xi(k)] = -A
            C[row, ui(k)] = -B
            b[row] = f
    K = np.block([[H, C.T], [C, np.zeros((C.shape[0], C.shape[0]))]])
    sol = np.linalg.solve(K, np.concatenate([-g, b]))
    return np.array([sol[ui(k)] for k in range(N)])


@pytest.mark.parametrize("discretization", ["exact", "euler"])
@pytest.mark.parametrize("feedforward", [False, True])
def test_lqr_solution_equals_the_dense_kkt_solve(sphere, discretization, feedforward):
    rng = np.random.default_rng(3)
    params = ContactControllerParams(discretization=discretization, feedforward=feedforward)
    ctrl = ContactController(sphere, params)
    frames = ctrl.frames.compute(sphere.q0)
    model = force_motion_model(frames, np.array([250.0, 120.0, 0.0, 300.0]), params)
    n = params.horizon + 1
    qbar = sphere.q0[sphere.hand_q] + 0.05 * rng.standard_normal((n, NH))
    qbar_d = qbar + 0.02 * rng.standard_normal((n, NH))
    Fbar = 5 * rng.standard_normal((n, NF))
    ubar = 0.3 * rng.standard_normal((n - 1, NH))
    x0 = np.concatenate([sphere.q0[sphere.hand_q], qbar_d[0], 3 * rng.standard_normal(NF)])
    ctrl.set_problem(x0, model, qbar, qbar_d, Fbar, ubar, Fbar[:-1])
    ctrl.solve()
    us = np.array(ctrl.solver.us)
    dense = _dense_kkt(ctrl.lq(), x0)
    np.testing.assert_allclose(us, dense, atol=1e-9, rtol=0)
    # and the problem is non-trivial
    assert np.abs(dense).max() > 1e-2


def test_controller_at_rest_on_a_held_plan_commands_nothing(sphere):
    """Measured = planned, no forces planned or measured: q_d stays, qdot_d = 0."""
    ctrl = ContactController(sphere)
    q = sphere.q0.copy()
    obs = Observation(0.0, q, np.zeros(sphere.nv), np.zeros((4, 3)))
    ctrl.reset(obs)
    plan = held_plan(sphere, q)
    target = ctrl.update(obs, plan)
    np.testing.assert_allclose(target.qdot_d, 0.0, atol=1e-10)
    np.testing.assert_allclose(target.q_d, q[sphere.hand_q])


def test_controller_pushes_a_finger_toward_a_missing_planned_force(sphere):
    """Planned 5 N on the object by the index finger (along -n), none measured: the
    index fingertip is commanded into the object, the others barely move."""
    ctrl = ContactController(sphere)
    q = sphere.q0.copy()
    obs = Observation(0.0, q, np.zeros(sphere.nv), np.zeros((4, 3)))
    ctrl.reset(obs)
    frames = ctrl.frames.compute(q)
    n0 = frames.normal[0].copy()
    J0 = frames.J[0].copy()
    plan = held_plan(sphere, q, forces=np.array([-5.0 * n0, 0 * n0, 0 * n0, 0 * n0]))
    target = ctrl.update(obs, plan)
    tip_velocity = J0 @ target.qdot_d
    assert n0 @ tip_velocity < -1e-3  # toward the object
    np.testing.assert_array_equal(ctrl.model.active, frames.phi < ctrl.params.contact_distance)
    assert ctrl.model.active[0]  # the index fingertip is within 3 mm at q0


def test_params_are_checked():
    with pytest.raises(ValueError, match="w_u"):
        ContactControllerParams(w_u=0.0)
    with pytest.raises(ValueError, match="discretization"):
        ContactControllerParams(discretization="rk4")


def test_synthetic_plan_references(sphere):
    rng = np.random.default_rng(0)
    N = 4
    xs = np.tile(sphere.q0, (N + 1, 1))
    xs[:, sphere.hand_q] += np.cumsum(0.01 * rng.standard_normal((N + 1, NH)), axis=0)
    us = 0.03 * rng.standard_normal((N, NH))
    forces = rng.standard_normal((N, 4, 3))
    plan = synthetic_plan(sphere, xs, us, forces, t=1.0)
    np.testing.assert_allclose(plan.setpoint(1.15), xs[1, sphere.hand_q] + us[1])
    # the spring offset at knot j + 1 is the stretch at the end of step j
    np.testing.assert_allclose(plan.spring_offset(1.2), xs[1, sphere.hand_q] + us[1] - xs[2, sphere.hand_q])
    np.testing.assert_allclose(plan.joints(1.2), xs[2, sphere.hand_q])
    np.testing.assert_allclose(plan.fingertip_forces(1.2), forces[1])


def test_planned_forces_are_limited_to_the_actuators(sphere):
    """A 100 N plan is scaled per finger so that |J_i' Fbar_i| <= torque_limit; small ones stay."""
    ctrl = ContactController(sphere)
    frames = ctrl.frames.compute(sphere.q0)
    n = frames.normal
    Fbar = np.tile(np.concatenate([-100.0 * n[0], -1e-3 * n[1], 0 * n[2], 0 * n[3]]), (3, 1))
    limited = ctrl.limit_forces(Fbar, frames.J).reshape(3, 4, 3)
    tau = np.abs(np.einsum("fjk,nfj->nfk", frames.J, limited)).max(axis=2)
    assert tau[:, 0].max() == pytest.approx(ctrl.params.torque_limit)
    np.testing.assert_allclose(limited[:, 1], Fbar.reshape(3, 4, 3)[:, 1])
    assert np.allclose(limited[:, 0] / np.linalg.norm(limited[:, 0], axis=1, keepdims=True), -n[0])
    free = ContactController(sphere, ContactControllerParams(torque_limit=None))
    np.testing.assert_array_equal(free.limit_forces(Fbar, frames.J), Fbar)


def test_input_reference_is_the_rate_of_the_qd_reference(sphere):
    rng = np.random.default_rng(3)
    N = 3
    xs = np.tile(sphere.q0, (N + 1, 1))
    xs[:, sphere.hand_q] += np.cumsum(0.01 * rng.standard_normal((N + 1, NH)), axis=0)
    plan = synthetic_plan(sphere, xs, 0.03 * rng.standard_normal((N, NH)),
                          np.zeros((N, len(sphere.pair_names), 3)))
    ctrl = ContactController(sphere)
    times = 0.05 + ctrl.params.dt * np.arange(ctrl.params.horizon + 1)
    _, qbar_d, _, ubar = ctrl.references(plan, times)
    np.testing.assert_allclose(ubar, np.diff(qbar_d, axis=0) / ctrl.params.dt)


def test_qd_anchor_starts_each_plan_on_its_setpoint(sphere):
    """With qd_anchor, a new plan moves q_d to the plan's set-point q* + u* at once (within
    max_offset of q); the same plan again does not; without the anchor q_d starts at q."""
    q = sphere.q0.copy()
    hand = sphere.hand_q
    obs = Observation(0.0, q, np.zeros(sphere.nv), np.zeros((4, 3)))
    N = 3
    us = np.zeros((N, NH))
    us[:, 0], us[:, 5] = 0.02, -0.08  # one input beyond the 0.05 rad offset bound
    plan = synthetic_plan(sphere, np.tile(q, (N + 1, 1)), us, np.zeros((N, len(sphere.pair_names), 3)))
    params = dict(qd_reference="setpoint", feedforward=False, max_offset=0.05)
    anchored = ContactController(sphere, ContactControllerParams(qd_anchor=True, **params))
    plain = ContactController(sphere, ContactControllerParams(**params))
    for ctrl in (anchored, plain):
        ctrl.reset(obs)
    first = anchored.update(obs, plan)
    expected = q[hand].copy()
    expected[0] += 0.02
    expected[5] -= 0.05
    np.testing.assert_allclose(first.q_d, expected, atol=1e-12)
    np.testing.assert_allclose(plain.update(obs, plan).q_d, q[hand])
    # the same plan: q_d moves on from where the LQ took it, not back to the set-point
    anchored.q_d = q[hand].copy()
    again = anchored.update(Observation(0.01, q, np.zeros(sphere.nv), np.zeros((4, 3))), plan)
    assert abs(again.q_d[0] - q[hand][0]) < 0.01


def test_valve_contact_controller_defaults_and_overrides():
    from crocoddyl_cqdc.control import make_controller

    valve = cq.load_system("rotz_valve")
    params = make_controller("contact", valve).params
    assert (params.qd_anchor, params.qd_reference, params.feedforward, params.max_offset) == (
        True, "setpoint", False, 0.05)
    assert make_controller("contact", valve, qd_anchor=False).params.qd_anchor is False
    explicit = ContactControllerParams()
    assert make_controller("contact", valve, params=explicit).params is explicit
    assert make_controller("contact", valve, params=explicit, w_qd=5.0).params == ContactControllerParams(w_qd=5.0)
    with pytest.raises(ValueError, match="takes no parameters"):
        make_controller("ff-pos", valve, w_qd=5.0)
    assert make_controller("contact", cq.load_system("rotz_sphere")).params == ContactControllerParams()
