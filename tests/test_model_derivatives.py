"""Fx, Fu (implicit function theorem) against central finite differences."""

from __future__ import annotations

import crocoddyl
import numpy as np
import pytest
from conftest import make_model

import crocoddyl_cqdc as cq

EPS = 1e-6
SAMPLES = 20


def random_point(system: cq.System, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A configuration near q0 (fingers in or near contact) and a control."""
    dq = np.zeros(system.nv)
    dq[system.hand_v] = rng.normal(0.0, 0.04, system.nu)
    if system.kind == "RotZ":
        spread = np.pi if system.name == "rotz_sphere" else 0.3
        dq[system.object_v] = rng.uniform(-spread, spread)
    else:
        dq[system.object_v[:3]] = rng.normal(0.0, 0.002, 3)
        dq[system.object_v[3:]] = rng.normal(0.0, 0.5, 3)
    q = system.state.integrate(system.q0, dq)
    model = system.model
    q[system.hand_q] = np.clip(q[system.hand_q], model.lowerPositionLimit[system.hand_q], model.upperPositionLimit[system.hand_q])
    u = rng.uniform(-system.u_bound, system.u_bound, system.nu)
    return q, u


def active_pairs(data: cq.ActionDataCQDC) -> list:
    return [c.active for c in data.contacts]


def finite_differences(model: cq.ActionModelCQDC, data: cq.ActionDataCQDC, q: np.ndarray, u: np.ndarray,
                       signature=active_pairs):
    """Central differences of xnext (in the tangent space); None if the `signature` of the
    contacts (by default which pairs are active) changes within the steps."""
    state = model.state
    model.calc(data, q, u)
    reference = signature(data)
    nv, nu = state.ndx, model.nu
    Fx, Fu = np.zeros((nv, nv)), np.zeros((nv, nu))

    def step(qq: np.ndarray, uu: np.ndarray) -> np.ndarray | None:
        try:
            model.calc(data, qq, uu)
        except ValueError:  # at the edge of the configurations that have a feasible step
            return None
        if signature(data) != reference:
            return None
        return data.xnext.copy()

    for k in range(nv):
        dx = np.zeros(nv)
        dx[k] = EPS
        xp, xm = step(state.integrate(q, dx), u), step(state.integrate(q, -dx), u)
        if xp is None or xm is None:
            return None
        Fx[:, k] = state.diff(xm, xp) / (2 * EPS)
    for k in range(nu):
        du = np.zeros(nu)
        du[k] = EPS
        xp, xm = step(q, u + du), step(q, u - du)
        if xp is None or xm is None:
            return None
        Fu[:, k] = state.diff(xm, xp) / (2 * EPS)
    return Fx, Fu


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


def test_dynamics_derivatives(system: cq.System, rng: np.random.Generator) -> None:
    model = make_model(system)
    data = model.createData()
    errors_x, errors_u, in_contact = [], [], 0
    attempts = 0
    while len(errors_x) < SAMPLES:
        attempts += 1
        assert attempts < 10 * SAMPLES, "could not draw configurations with a stable set of pairs"
        q, u = random_point(system, rng)
        model.calc(data, q, u)
        if min(c.phi for c in data.contacts) > 0.01:
            continue  # not near contact
        fd = finite_differences(model, data, q, u)
        if fd is None:
            continue
        model.calc(data, q, u)
        model.calcDiff(data, q, u)
        assert data.barrier_status == "converged"
        in_contact += any(c.phi < 0.0 for c in data.contacts)
        errors_x.append(relative_error(data.Fx, fd[0]))
        errors_u.append(relative_error(data.Fu, fd[1]))
    print(f"\n{system.name}: max relative error Fx {max(errors_x):.2e}, Fu {max(errors_u):.2e} "
          f"({SAMPLES} points, {in_contact} penetrating)")
    assert max(errors_u) <= 1e-5, errors_u
    assert max(errors_x) <= 1e-3, errors_x


def test_derivatives_do_not_depend_on_stale_data(rotz_sphere: cq.System, rng: np.random.Generator) -> None:
    """calcDiff uses the calc at its own (x, u): a second data gives the same result."""
    model = make_model(rotz_sphere)
    d1, d2 = model.createData(), model.createData()
    q, u = random_point(rotz_sphere, rng)
    q_other, u_other = random_point(rotz_sphere, rng)
    model.calc(d1, q, u)
    model.calcDiff(d1, q, u)
    model.calc(d2, q_other, u_other)
    model.calcDiff(d2, q_other, u_other)
    model.calc(d2, q, u)
    model.calcDiff(d2, q, u)
    np.testing.assert_array_equal(d1.Fx, d2.Fx)
    np.testing.assert_array_equal(d1.Fu, d2.Fu)


def test_cost_derivatives(system: cq.System, rng: np.random.Generator) -> None:
    """Gauss-Newton terms of a configuration cost are exact gradients."""
    model = make_model(system)
    data = model.createData()
    q, u = random_point(system, rng)
    model.calc(data, q, u)
    model.calcDiff(data, q, u)
    Lx = np.zeros(system.nv)
    for k in range(system.nv):
        dx = np.zeros(system.nv)
        dx[k] = EPS
        model.calc(data, system.state.integrate(q, dx), u)
        cp = data.cost
        model.calc(data, system.state.integrate(q, -dx), u)
        Lx[k] = (cp - data.cost) / (2 * EPS)
    Lu = np.zeros(system.nu)
    for k in range(system.nu):
        du = np.zeros(system.nu)
        du[k] = EPS
        model.calc(data, q, u + du)
        cp = data.cost
        model.calc(data, q, u - du)
        Lu[k] = (cp - data.cost) / (2 * EPS)
    model.calc(data, q, u)
    model.calcDiff(data, q, u)
    np.testing.assert_allclose(data.Lx, Lx, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(data.Lu, Lu, rtol=1e-6, atol=1e-8)


def test_crocoddyl_state_residual_on_hinge_systems(rng: np.random.Generator) -> None:
    """crocoddyl.ResidualModelState is exact when every joint is Euclidean-like."""
    system = cq.load_system("rotz_cuboid")
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    residual = crocoddyl.ResidualModelState(system.state, system.q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, residual), 1.0)
    model = cq.ActionModelCQDC(system, costs)
    data = model.createData()
    q, u = random_point(system, rng)
    model.calc(data, q, u)
    model.calcDiff(data, q, u)
    np.testing.assert_allclose(data.Lx, system.state.diff(system.q0, q), rtol=1e-12, atol=1e-14)


def check_random_points(system: cq.System, model: cq.ActionModelCQDC, rng: np.random.Generator,
                        count: int, wanted=lambda data: True, u_scale: float = 1.0,
                        tolerance_u: float = 1e-5, tolerance_x: float = 1e-3
                        ) -> tuple[float, float]:
    """Fx, Fu against finite differences at `count` random points (controls scaled by
    `u_scale`) whose calc's data is `wanted`; returns the largest relative errors."""
    data = model.createData()
    errors_x, errors_u, attempts = [0.0], [0.0], 0
    while len(errors_x) <= count:
        attempts += 1
        assert attempts < 40 * count, "could not draw enough points"
        q, u = random_point(system, rng)
        u *= u_scale
        try:
            model.calc(data, q, u)
        except ValueError:  # no feasible step: the object squeezed between penetrating bodies
            continue
        if not wanted(data):
            continue
        fd = finite_differences(model, data, q, u)
        if fd is None:
            continue
        model.calc(data, q, u)
        model.calcDiff(data, q, u)
        errors_u.append(relative_error(data.Fu, fd[1]))
        errors_x.append(relative_error(data.Fx, fd[0]))
        assert errors_u[-1] <= tolerance_u and errors_x[-1] <= tolerance_x, (errors_x, errors_u)
    return max(errors_x), max(errors_u)


@pytest.mark.parametrize("kappa", [10.0, 1e3, 1e4])
def test_dynamics_derivatives_other_kappa(rotz_sphere: cq.System, rng: np.random.Generator, kappa: float) -> None:
    check_random_points(rotz_sphere, make_model(rotz_sphere, kappa=kappa), rng, 5)


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_dynamics_derivatives_with_the_whole_hand(name: str, rng: np.random.Generator) -> None:
    """Sphere object against the palm and the moving link boxes (faces, edges and vertices)."""
    system = cq.load_system(name, "whole_hand")
    boxes = [not name.endswith("tip_0") and "table" not in name
             for name in (c.split("/")[-1] for c in system.pair_names)]
    check_random_points(system, make_model(system), rng, 10,
                        wanted=lambda data: any(c.active for c, box in zip(data.contacts, boxes) if box))


@pytest.mark.parametrize("contacts", ["fingertips", "whole_hand"])
@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_structured_factorization_equals_a_dense_solve(name: str, contacts: str,
                                                       rng: np.random.Generator) -> None:
    """The barrier's Hessian is factorized by its sparsity (the object's
    coordinates couple with every finger, the fingers only through the
    object): dv*/du = H^-1 [0; K_r], read off Fu's hand rows, equals a dense
    solve of the H that the data exposes."""
    system = cq.load_system(name, contacts)
    model = make_model(system)
    data = model.createData()
    hand = np.asarray(system.hand_v)
    rhs = np.zeros((system.nv, system.nu))
    rhs[hand, np.arange(system.nu)] = system.stiffness
    touching, tried = 0, 0
    while tried < 10:
        q, u = random_point(system, rng)
        try:
            model.calc(data, q, u)
        except ValueError:  # the free sphere squeezed between the palm and the table
            continue
        tried += 1
        model.calcDiff(data, q, u)
        active = sum(c.active for c in data.contacts)
        touching += active >= 2  # two fingers coupled through the object
        H = data.H
        assert np.allclose(H, H.T, rtol=0, atol=1e-12 * np.abs(H).max())
        dense = np.linalg.solve(H, rhs)
        np.testing.assert_allclose(data.Fu[hand], model.h * dense[hand], rtol=1e-10,
                                   atol=1e-12 * np.abs(dense).max())
        assert data.barrier_status == "converged"
    assert touching >= 3


def test_whole_hand_contacts_on_a_box_object_are_convex_pairs() -> None:
    """The cuboid against the palm and every link box: box-box pairs (tests/test_convex_pairs.py
    checks their geometry and derivatives)."""
    system = cq.load_system("rotz_cuboid", "whole_hand")
    assert system.pair_kinds == ["sphere"] * 4 + ["convex"] * 17


def _stacked_forces(data: cq.ActionDataCQDC, pairs: set[int]) -> np.ndarray:
    return np.concatenate([c.force for i, c in enumerate(data.contacts) if c.active and i in pairs]
                          or [np.zeros(0)])


def test_force_regularization_and_its_derivatives(system: cq.System, rng: np.random.Generator) -> None:
    """force_weight adds 1/2 w sum |f_i|^2 over the hand's pairs to the running cost (the
    table's reaction left out): its Lx, Lu match central differences of the cost, and its
    Hessian increments are w J'J with J the finite-difference Jacobian of the stacked hand
    contact forces (Gauss-Newton)."""
    weight = 1e-3
    hand = {int(i) for i in system.body_pairs if i >= 0}
    plain, regularized = make_model(system), make_model(system)
    regularized.force_weight = weight
    assert plain.force_weight == 0.0
    d0, d1 = plain.createData(), regularized.createData()
    checked = 0
    for _ in range(8):
        q, u = random_point(system, rng)
        for model, data in ((plain, d0), (regularized, d1)):
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
        forces = _stacked_forces(d1, hand)
        if forces.size == 0:
            continue
        assert d1.cost - d0.cost == pytest.approx(0.5 * weight * forces @ forces, rel=1e-12)
        active = [c.active for c in d1.contacts]
        nv, nu = system.nv, system.nu
        Lx, Lu = np.zeros(nv), np.zeros(nu)
        Jx, Ju = np.zeros((forces.size, nv)), np.zeros((forces.size, nu))
        same = True
        for k in range(nv + nu):
            values = []
            for sign in (1.0, -1.0):
                if k < nv:
                    dx = np.zeros(nv)
                    dx[k] = sign * EPS
                    regularized.calc(d1, system.state.integrate(q, dx), u)
                else:
                    du = np.zeros(nu)
                    du[k - nv] = sign * EPS
                    regularized.calc(d1, q, u + du)
                same = same and [c.active for c in d1.contacts] == active
                values.append((d1.cost, _stacked_forces(d1, hand)))
            if not same:
                break
            (cp, fp), (cm, fm) = values
            if k < nv:
                Lx[k], Jx[:, k] = (cp - cm) / (2 * EPS), (fp - fm) / (2 * EPS)
            else:
                Lu[k - nv], Ju[:, k - nv] = (cp - cm) / (2 * EPS), (fp - fm) / (2 * EPS)
        if not same:
            continue
        regularized.calc(d1, q, u)
        regularized.calcDiff(d1, q, u)
        scale_x = 1e-8 + 1e-6 * np.abs(Lx).max()
        np.testing.assert_allclose(d1.Lx, Lx, rtol=1e-5, atol=scale_x)
        np.testing.assert_allclose(d1.Lu, Lu, rtol=1e-5, atol=1e-8 + 1e-6 * np.abs(Lu).max())
        for mine, plain_term, expected in ((d1.Lxx, d0.Lxx, Jx.T @ Jx), (d1.Lxu, d0.Lxu, Jx.T @ Ju),
                                           (d1.Luu, d0.Luu, Ju.T @ Ju)):
            assert relative_error(mine - plain_term, weight * expected) < 1e-5
        checked += 1
    assert checked >= 3


def test_dynamics_derivatives_with_an_object_wrench(system: cq.System,
                                                   rng: np.random.Generator) -> None:
    """The object's world wrench (of the order of its weight) turns with the object: its
    derivative in the object's orientation is in Fx."""
    model = make_model(system)
    weight = float(system.object_mass[0, 0] * np.linalg.norm(system.model.gravity.linear))
    model.object_wrench = np.concatenate([rng.normal(0.0, weight, 3),
                                          rng.normal(0.0, 0.05 * weight, 3)])
    check_random_points(system, model, rng, 5)


def test_object_wrench_is_checked_and_copied(rotz_sphere: cq.System) -> None:
    import copy

    model = make_model(rotz_sphere)
    with pytest.raises(ValueError, match="object_wrench has wrong dimension"):
        model.object_wrench = np.zeros(3)
    with pytest.raises(ValueError, match="object_wrench contains NaN"):
        model.object_wrench = np.array([0.0, float("nan"), 0.0, 0.0, 0.0, 0.0])
    wrench = np.arange(1.0, 7.0)
    model.object_wrench = wrench
    np.testing.assert_array_equal(copy.copy(model).object_wrench, wrench)
    np.testing.assert_array_equal(copy.deepcopy(model).object_wrench, wrench)


def test_force_weight_is_checked_and_copied(rotz_sphere: cq.System) -> None:
    import copy

    model = make_model(rotz_sphere)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="force_weight"):
            model.force_weight = bad
    model.force_weight = 0.5
    assert copy.copy(model).force_weight == 0.5
    assert copy.deepcopy(model).force_weight == 0.5


def test_torque_penalty_and_its_derivatives(system: cq.System, rng: np.random.Generator) -> None:
    """torque_weight adds 1/2 w sum_j (|tau_j| - limit)_+^2 with tau = K_r (u - h v_r*): data's
    joint_torque is K_r (u - dq_r), and the penalty's Lx, Lu match central differences of the
    cost; its Hessian increments are w J'J over the joints beyond the limit (Gauss-Newton)."""
    weight = 10.0
    plain, penalized = make_model(system), make_model(system)
    penalized.torque_weight = weight
    d0, d1 = plain.createData(), penalized.createData()
    hand = np.asarray(system.hand_v)
    checked = 0
    for _ in range(8):
        q, u = random_point(system, rng)
        plain.calc(d0, q, u)
        # a limit that some joints exceed and others do not, at this point
        limit = penalized.torque_limit = 0.5 * np.abs(d0.joint_torque).max() + 1e-9
        for model, data in ((plain, d0), (penalized, d1)):
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
        tau = d1.joint_torque
        np.testing.assert_allclose(tau, system.stiffness * (u - d1.dq[hand]), rtol=1e-12, atol=1e-12)
        excess = np.maximum(np.abs(tau) - limit, 0.0)
        assert d1.cost - d0.cost == pytest.approx(0.5 * weight * excess @ excess, rel=1e-10, abs=1e-14)
        beyond = excess > 0.0
        if not beyond.any() or np.min(np.abs(np.abs(tau) - limit)) < 1e-4:
            continue  # a joint at the kink has no second derivative
        nv, nu = system.nv, system.nu
        active = [c.active for c in d1.contacts]
        grad, jac = np.zeros(nv + nu), np.zeros((int(beyond.sum()), nv + nu))
        same = True
        for k in range(nv + nu):
            values = []
            for sign in (1.0, -1.0):
                if k < nv:
                    dx = np.zeros(nv)
                    dx[k] = sign * EPS
                    penalized.calc(d1, system.state.integrate(q, dx), u)
                else:
                    du = np.zeros(nu)
                    du[k - nv] = sign * EPS
                    penalized.calc(d1, q, u + du)
                same = same and [c.active for c in d1.contacts] == active
                values.append((d1.cost, d1.joint_torque[beyond]))
            (cp, tp), (cm, tm) = values
            grad[k], jac[:, k] = (cp - cm) / (2 * EPS), (tp - tm) / (2 * EPS)
        if not same:
            continue
        penalized.calc(d1, q, u)
        penalized.calcDiff(d1, q, u)
        np.testing.assert_allclose(d1.Lx, grad[:nv], rtol=1e-5, atol=1e-8 + 1e-6 * np.abs(grad[:nv]).max())
        np.testing.assert_allclose(d1.Lu, grad[nv:], rtol=1e-5, atol=1e-8 + 1e-6 * np.abs(grad[nv:]).max())
        Jx, Ju = jac[:, :nv], jac[:, nv:]
        for mine, plain_term, expected in ((d1.Lxx, d0.Lxx, Jx.T @ Jx), (d1.Lxu, d0.Lxu, Jx.T @ Ju),
                                           (d1.Luu, d0.Luu, Ju.T @ Ju)):
            assert relative_error(mine - plain_term, weight * expected) < 1e-5
        checked += 1
    assert checked >= 3


def test_torque_penalty_is_checked_and_copied(rotz_sphere: cq.System) -> None:
    import copy

    model = make_model(rotz_sphere)
    assert model.torque_weight == 0.0 and model.torque_limit == float("inf")
    for name, bad in (("torque_weight", -1.0), ("torque_weight", float("nan")),
                      ("torque_limit", 0.0), ("torque_limit", float("nan"))):
        with pytest.raises(ValueError, match=name):
            setattr(model, name, bad)
    model.torque_weight, model.torque_limit = 2.0, 0.7
    for other in (copy.copy(model), copy.deepcopy(model)):
        assert (other.torque_weight, other.torque_limit) == (2.0, 0.7)


def frictional_pairs(data: cq.ActionDataCQDC) -> tuple[tuple[bool, bool], ...]:
    return tuple((c.active, c.frictional) for c in data.contacts)


def test_derivatives_without_friction_across_gaps(system: cq.System, rng: np.random.Generator
                                                  ) -> None:
    """With a friction distance, pairs beyond it have a frictionless cone (a force along the
    normal only) and Fx, Fu still match central differences where no pair crosses it. The
    distance is set between the two nearest pairs at each point, so both kinds are there."""
    try:
        model = make_model(system)
        data = model.createData()
        errors_x, errors_u, attempts = [], [], 0
        while len(errors_x) < 4:
            attempts += 1
            assert attempts < 60, "could not draw configurations with a stable set of pairs"
            q, u = random_point(system, rng)
            system.friction_distance = float("inf")
            model.calc(data, q, u)
            phis = np.sort([c.phi for c in data.contacts if c.active])
            if phis.size < 2 or phis[1] - phis[0] < 1e-4:
                continue
            system.friction_distance = 0.5 * (phis[0] + phis[1])
            model.calc(data, q, u)
            kinds = [c.frictional for c in data.contacts if c.active]
            assert kinds.count(True) == 1 and kinds.count(False) == phis.size - 1
            for c in data.contacts:
                if c.active and not c.frictional:
                    assert np.linalg.norm(np.cross(c.force, c.normal)) <= 1e-9 * max(
                        np.linalg.norm(c.force), 1e-12)
            fd = finite_differences(model, data, q, u, signature=frictional_pairs)
            if fd is None:
                continue
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
            errors_x.append(relative_error(data.Fx, fd[0]))
            errors_u.append(relative_error(data.Fu, fd[1]))
        assert max(errors_u) <= 1e-5, errors_u
        assert max(errors_x) <= 1e-3, errors_x
    finally:
        system.friction_distance = float("inf")


def test_derivatives_with_a_frictionless_table(rng: np.random.Generator) -> None:
    """environment_friction False: the table's pair has a frictionless cone (its force along
    the normal only, where it has friction otherwise), the hand's pairs keep theirs, and Fx,
    Fu match central differences with the table in contact."""
    system = cq.load_system("free_sphere")
    table = ["table" in name for name in system.pair_names]
    assert table.count(True) == 1
    model = make_model(system)
    data = model.createData()

    def presses_the_table(data: cq.ActionDataCQDC) -> bool:
        c = data.contacts[table.index(True)]
        return c.active and np.linalg.norm(c.force) > 1e-3

    system.environment_friction = False
    try:
        check_random_points(system, model, rng, 4, wanted=presses_the_table)
        sheared = 0
        for _ in range(10):
            q, u = random_point(system, rng)
            try:
                model.calc(data, q, u)
            except ValueError:
                continue
            for c, is_table in zip(data.contacts, table):
                assert c.frictional != is_table
                if is_table and c.active:
                    assert np.linalg.norm(np.cross(c.force, c.normal)) <= 1e-9 * max(
                        np.linalg.norm(c.force), 1e-12)
            system.environment_friction = True
            model.calc(data, q, u)
            c = data.contacts[table.index(True)]
            sheared += bool(c.frictional and np.linalg.norm(np.cross(c.force, c.normal))
                            > 1e-6 * np.linalg.norm(c.force))
            system.environment_friction = False
        assert sheared >= 3  # with friction, the table shears the sphere at most of them
    finally:
        system.environment_friction = True


def test_smoothed_derivatives_of_a_sharp_step(rotz_sphere: cq.System, rng: np.random.Generator
                                              ) -> None:
    """derivative_kappa: calc is the sharp step (kappa 1e4, no friction beyond 3 mm), calcDiff
    gives the smoothed model's Fx, Fu (kappa 100, friction at every active pair). On a hinge
    (whose integration is linear) they equal the smoothed model's own derivatives."""
    system = rotz_sphere
    smooth, sharp = make_model(system, kappa=100.0), make_model(system, kappa=1e4)
    sharp.derivative_kappa = 100.0
    ds, dh, dp = smooth.createData(), sharp.createData(), make_model(system, kappa=1e4).createData()
    plain_sharp = make_model(system, kappa=1e4)
    checked = 0
    try:
        for _ in range(6):
            q, u = random_point(system, rng)
            system.friction_distance = float("inf")
            smooth.calc(ds, q, u)
            smooth.calcDiff(ds, q, u)
            system.friction_distance = 3e-3
            sharp.calc(dh, q, u)
            plain_sharp.calc(dp, q, u)
            np.testing.assert_array_equal(dh.xnext, dp.xnext)  # the step is the sharp one
            sharp.calcDiff(dh, q, u)
            np.testing.assert_array_equal(dh.xnext, dp.xnext)  # and stays so
            np.testing.assert_allclose(dh.Fx, ds.Fx, rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(dh.Fu, ds.Fu, rtol=1e-6, atol=1e-9)
            checked += 1
    finally:
        system.friction_distance = float("inf")
    assert checked == 6
    with pytest.raises(ValueError, match="derivative_kappa"):
        sharp.derivative_kappa = -1.0
