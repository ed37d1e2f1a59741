"""Physical claims of the CQDC step: balance of forces, free motion, cones, kappa limit."""

from __future__ import annotations

import crocoddyl
import numpy as np
import pinocchio as pin
import pytest
from conftest import make_model
from test_model_derivatives import random_point

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.systems import build_scene


def no_cost_model(system: cq.QuasiDynamicSystem, kappa: float = 100.0) -> cq.ActionModelCQDC:
    return cq.ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu), h=0.1, kappa=kappa)


def test_optimality_balances_generalized_forces(system: cq.System, rng: np.random.Generator) -> None:
    """Q v* + b = sum_i J_i' f_i, with forces inside the friction cones."""
    model = make_model(system)
    data = model.createData()
    for _ in range(10):
        q, u = random_point(system, rng)
        model.calc(data, q, u)
        generalized = sum(c.jacobian.T @ c.force for c in data.contacts if c.active)
        lhs = model.Q @ data.v + data.b
        assert np.allclose(lhs, generalized, rtol=1e-7, atol=1e-7 * (1 + np.abs(lhs).max()))
        for c in data.contacts:
            if not c.active:
                continue
            assert c.lambda_[0] > 0.0
            assert np.linalg.norm(c.lambda_[1:]) <= c.lambda_[0] * (1 + 1e-9)
            normal_force = c.force @ c.normal
            tangential = c.force - normal_force * c.normal
            assert np.linalg.norm(tangential) <= system.friction * normal_force * (1 + 1e-9)


def test_witness_points_and_normals(system: cq.System, rng: np.random.Generator) -> None:
    model = make_model(system)
    data = model.createData()
    q, u = random_point(system, rng)
    model.calc(data, q, u)
    for c, name in zip(data.contacts, system.pair_names):
        assert c.name == name
        assert abs(np.linalg.norm(c.normal) - 1.0) < 1e-12
        np.testing.assert_allclose(c.point_object - c.point_other, c.phi * c.normal, atol=1e-12)


def test_sphere_held_against_gravity() -> None:
    """Closing fingers hold the free sphere (no table) under the palm: the net
    contact force balances its weight, and it does not fall."""
    scene = build_scene("free_sphere")
    pairs = [p for p in scene.contact_pairs if p[1] not in scene.environment_geometries]
    pairs.append((scene.object_geometry, "palm_link_0"))
    system = cq.QuasiDynamicSystem(scene.model, scene.collision_model, scene.object_joint, pairs, 200.0)
    model = no_cost_model(system)
    data = model.createData()
    mass = system.object_mass[0, 0]
    weight = mass * scene.model.gravity.linear
    close = np.zeros(system.nu)
    for finger in range(4):
        close[4 * finger + 1 : 4 * finger + 4] = 0.01  # flex joints 1..3
    q = scene.q0.copy()
    for _ in range(30):
        model.calc(data, q, close)
        net = sum(c.force for c in data.contacts)
        # Linear momentum of the quasi-dynamic step, in the world frame.
        rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
        np.testing.assert_allclose(net + weight, mass * rotation @ data.v[:3] / model.h, atol=1e-8)
        assert np.linalg.norm(net + weight) < 0.05 * np.linalg.norm(weight)
        q = data.xnext.copy()
    assert np.linalg.norm(q[:3] - scene.q0[:3]) < 0.03  # free fall: 0.1 m per step


def test_free_motion_without_contact(system: cq.System, rng: np.random.Generator) -> None:
    """Beyond the detection distance the hand moves by exactly u; the hinge
    object stays and the free sphere falls by h^2 g."""
    model = no_cost_model(system)
    data = model.createData()
    q = system.q0.copy()
    if system.kind == "RotZ":
        q[system.hand_q] = system.model.lowerPositionLimit[system.hand_q]  # fingers wide open
        q[system.hand_q[[1, 5, 9]]] = -0.19  # proximal joints open
    else:
        q[1] += 0.5  # the sphere far to the side, off the table
    model.calc(data, q, np.zeros(system.nu))
    if any(c.active for c in data.contacts):
        pytest.fail(f"pairs still within the detection distance: {[(c.name, c.phi) for c in data.contacts]}")
    u = rng.uniform(-system.u_bound, system.u_bound, system.nu)
    model.calc(data, q, u)
    np.testing.assert_allclose(data.xnext[system.hand_q], q[system.hand_q] + u, atol=1e-14)
    if system.kind == "RotZ":
        assert data.xnext[system.object_q] == q[system.object_q]
    else:
        drop = model.h**2 * system.model.gravity.linear
        np.testing.assert_allclose(data.xnext[:3], q[:3] + drop, atol=1e-12)
        np.testing.assert_allclose(data.xnext[3:7], q[3:7], atol=1e-12)


def test_sphere_falls_onto_the_table(free_sphere: cq.System) -> None:
    model = no_cost_model(free_sphere)
    data = model.createData()
    q = free_sphere.q0.copy()
    q[1] += 0.12  # away from the fingers, still above the table
    q[0] -= 0.05  # 5 cm up (up is -x)
    for _ in range(40):
        model.calc(data, q, np.zeros(free_sphere.nu))
        q = data.xnext.copy()
    table = data.contacts[-1]
    assert "table" in table.name
    assert 0.0 < table.phi < 1e-3  # resting on the table, smoothing keeps a gap
    weight = free_sphere.object_mass[0, 0] * free_sphere.model.gravity.linear
    # At rest: the table carries the weight. Fingers nearby push with a small
    # force at a distance (smoothing), under which the sphere creeps slowly.
    np.testing.assert_allclose(sum(c.force for c in data.contacts), -weight, atol=1e-2 * np.linalg.norm(weight))
    assert abs(table.force @ table.normal - np.linalg.norm(weight)) < 1e-2 * np.linalg.norm(weight)


def socp_solution(Q: np.ndarray, b: np.ndarray, contacts: list, mu: float, h: float):
    """The exact step problem, solved by the Clarabel conic solver."""
    clarabel = pytest.importorskip("clarabel")
    from scipy import sparse

    rows, rhs, frames = [], [], []
    for c in contacts:
        t1 = np.cross(c.normal, [1.0, 0.0, 0.0] if abs(c.normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(c.normal, t1)
        frames.append((c.normal, t1, t2))
        # s = [J_n v + phi/h ; mu J_t v] in the second-order cone, as s = b - A v.
        rows.append(-np.vstack([c.normal @ c.jacobian, mu * t1 @ c.jacobian, mu * t2 @ c.jacobian]))
        rhs.append([c.phi / h, 0.0, 0.0])
    A = sparse.csc_matrix(np.vstack(rows))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(Q), b, A, np.concatenate(rhs), [clarabel.SecondOrderConeT(3)] * len(contacts), settings
    )
    solution = solver.solve()
    v = np.array(solution.x)
    z = np.array(solution.z).reshape(-1, 3)
    forces = [zi[0] * n + mu * (zi[1] * t1 + zi[2] * t2) for zi, (n, t1, t2) in zip(z, frames)]
    return v, forces


def test_barrier_converges_to_exact_contact(rotz_sphere: cq.System) -> None:
    """As kappa grows from 1e2 to 1e6 the barrier step approaches the SOCP step."""
    q = rotz_sphere.q0.copy()
    u = np.zeros(rotz_sphere.nu)
    u[[1, 2, 5, 6, 9, 10, 13, 14]] = 0.03  # squeeze the sphere
    errors_v, errors_f = [], []
    for kappa in [1e2, 1e3, 1e4, 1e5, 1e6]:
        model = no_cost_model(rotz_sphere, kappa)
        data = model.createData()
        model.calc(data, q, u)
        assert data.barrier_status == "converged"
        active = [c for c in data.contacts if c.active]
        v_exact, f_exact = socp_solution(model.Q, data.b, active, model.friction, model.h)
        errors_v.append(np.linalg.norm(data.v - v_exact) / np.linalg.norm(v_exact))
        errors_f.append(
            np.linalg.norm(np.concatenate([c.force for c in active]) - np.concatenate(f_exact))
            / np.linalg.norm(np.concatenate(f_exact))
        )
    print("\nrelative error of v*:", [f"{e:.1e}" for e in errors_v], "of forces:", [f"{e:.1e}" for e in errors_f])
    assert all(a > b for a, b in zip(errors_v, errors_v[1:]))
    assert all(a > b for a, b in zip(errors_f, errors_f[1:]))
    assert errors_v[-1] < 1e-3 and errors_f[-1] < 1e-2


def test_direct_iterations_keep_a_converged_solution(rotz_sphere: cq.System) -> None:
    """A direct Newton attempt that converges is the solution, not discarded
    for the starting point (it was: |v| = 0 with status 'converged')."""
    reference = make_model(rotz_sphere)
    direct = make_model(rotz_sphere)
    direct.barrier_direct_iterations = 50
    u = np.zeros(rotz_sphere.nu)
    expected, data = reference.createData(), direct.createData()
    reference.calc(expected, rotz_sphere.q0, u)
    direct.calc(data, rotz_sphere.q0, u)
    assert np.linalg.norm(expected.v) > 1e-3  # the hinge does move at q0
    assert data.barrier_status == "converged"
    np.testing.assert_allclose(data.v, expected.v, rtol=1e-7, atol=1e-10)


def test_predictor_keeps_the_solution_and_saves_iterations(system: cq.System, rng: np.random.Generator) -> None:
    """The tangent step between path stages changes where Newton starts, not
    where it ends: the same v* to the tolerance, and fewer iterations."""
    with_predictor, without = make_model(system), make_model(system)
    assert with_predictor.barrier_predictor
    without.barrier_predictor = False
    a, b = with_predictor.createData(), without.createData()
    iterations_a, iterations_b = 0, 0
    for _ in range(20):
        q, u = random_point(system, rng)
        with_predictor.calc(a, q, u)
        without.calc(b, q, u)
        assert a.barrier_status == b.barrier_status == "converged"
        np.testing.assert_allclose(a.v, b.v, rtol=1e-8, atol=1e-10)
        iterations_a += a.iterations
        iterations_b += b.iterations
    assert iterations_a < iterations_b


def test_lambda_in_the_exposed_tangent_basis(system: cq.System, rng: np.random.Generator) -> None:
    """force = lambda_[0] normal + mu (lambda_[1] t1 + lambda_[2] t2), with
    (normal, t1, t2) a right-handed orthonormal frame."""
    model = make_model(system)
    data = model.createData()
    checked = 0
    for _ in range(10):
        q, u = random_point(system, rng)
        model.calc(data, q, u)
        for c in data.contacts:
            if not c.active:
                continue
            frame = np.column_stack([c.normal, c.t1, c.t2])
            np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
            assert np.linalg.det(frame) > 0.0
            rebuilt = c.lambda_[0] * c.normal + system.friction * (c.lambda_[1] * c.t1 + c.lambda_[2] * c.t2)
            np.testing.assert_allclose(rebuilt, c.force, rtol=1e-10, atol=1e-12 * (1 + np.abs(c.force).max()))
            checked += 1
    assert checked > 0


def test_system_parameters_apply_to_built_models(rotz_sphere: cq.System) -> None:
    """The system owns friction, stiffness and detection distance: a change
    after a model is built is what its next calc uses (as if built after)."""
    system = cq.load_system("rotz_sphere")
    model = make_model(system)
    data = model.createData()
    q, u = system.q0, np.full(system.nu, 0.05)

    def fresh(**parameters) -> np.ndarray:
        other = cq.load_system("rotz_sphere")
        for name, value in parameters.items():
            setattr(other, name, value)
        reference = make_model(other)
        reference_data = reference.createData()
        reference.calc(reference_data, q, u)
        return reference_data.v

    model.calc(data, q, u)
    before = data.v.copy()
    system.friction = 0.3
    assert model.friction == 0.3
    model.calc(data, q, u)
    np.testing.assert_array_equal(data.v, fresh(friction=0.3))
    assert np.abs(data.v - before).max() > 1e-4  # friction matters here
    stiffness = np.linspace(100.0, 400.0, system.nu)
    system.stiffness = stiffness
    np.testing.assert_array_equal(model.stiffness, stiffness)
    np.testing.assert_allclose(np.diag(model.Q)[system.hand_v], model.h * stiffness)
    model.calc(data, q, u)
    np.testing.assert_array_equal(data.v, fresh(friction=0.3, stiffness=stiffness))
    model.calcDiff(data, q, u)
    np.testing.assert_allclose(data.Fu, fresh_diff(system, q, u)[1], rtol=1e-12, atol=1e-14)
    system.detection_distance = 1e-6
    model.calc(data, q, u)
    assert not any(c.active for c in data.contacts)


def fresh_diff(system: cq.System, q: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fx, Fu of a model built now on a copy of system's parameters."""
    other = cq.load_system(system.name)
    other.friction, other.stiffness, other.detection_distance = system.friction, system.stiffness, system.detection_distance
    model = make_model(other)
    data = model.createData()
    model.calc(data, q, u)
    model.calcDiff(data, q, u)
    return data.Fx, data.Fu


def test_a_touching_object_among_many_near_bodies_has_a_step() -> None:
    """The free sphere rests on the table (phi = 0 up to rounding) with every hand body
    within the detection distance: the separating start constrains the touching contacts,
    not all 22 (which over-determine the velocity), and the step converges."""
    system = cq.load_system("free_sphere", "whole_hand")
    model = no_cost_model(system, 100.0)
    data = model.createData()
    model.calc(data, system.q0, np.zeros(system.nu))
    assert data.barrier_status == "converged"
    assert sum(c.active for c in data.contacts) == len(system.pair_names)


def test_object_wrench_moves_a_free_object_in_world_axes(system: cq.System,
                                                         rng: np.random.Generator) -> None:
    """Out of contact, a world wrench moves the object as gravity does. The free sphere, at
    any orientation, translates by h^2 (f/m + g) under a force f and, with its weight held,
    turns by h^2 m / I in world axes under a moment m. A hinge turns by h^2 (a . m) / I_aa
    about its axis a, whatever the force at its origin."""
    model = no_cost_model(system)
    data = model.createData()
    q = system.q0.copy()
    if system.kind == "RotZ":
        q[system.hand_q] = system.model.lowerPositionLimit[system.hand_q]
        q[system.hand_q[[1, 5, 9]]] = -0.19
    else:
        q[1] += 0.5
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(0.0, 1.0, 3))).coeffs()
    h, mass = model.h, system.object_mass
    force, moment = rng.normal(0.0, 2.0, 3), rng.normal(0.0, 0.01, 3)
    if system.kind == "RotZ":
        model.object_wrench = np.concatenate([force, moment])
        model.calc(data, q, np.zeros(system.nu))
        assert not any(c.active for c in data.contacts)
        pin_data = system.model.createData()
        pin.forwardKinematics(system.model, pin_data, q)
        axis = pin_data.oMi[system.model.getJointId(system.spec.object_joint)].rotation[:, 2]
        turn = pin.difference(system.model, q, data.xnext)[system.object_v]
        np.testing.assert_allclose(turn, h**2 * (axis @ moment) / mass[0, 0], rtol=1e-9)
        return
    gravity = system.model.gravity.linear
    model.object_wrench = np.concatenate([force, np.zeros(3)])
    model.calc(data, q, np.zeros(system.nu))
    assert not any(c.active for c in data.contacts)
    np.testing.assert_allclose(data.xnext[:3] - q[:3], h**2 * (force / mass[0, 0] + gravity),
                               rtol=1e-9)
    np.testing.assert_allclose(data.xnext[3:7], q[3:7], atol=1e-14)
    model.object_wrench = np.concatenate([-mass[0, 0] * gravity, moment])
    model.calc(data, q, np.zeros(system.nu))
    rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
    rotation_next = pin.Quaternion(data.xnext[3:7]).toRotationMatrix()
    np.testing.assert_allclose(pin.log3(rotation_next @ rotation.T), h**2 * moment / mass[3, 3],
                               rtol=1e-9)


def test_object_wrench_cancels_gravity(free_sphere: cq.System) -> None:
    """A wrench of minus the sphere's weight holds it in the air, beside no body."""
    model = no_cost_model(free_sphere)
    data = model.createData()
    q = free_sphere.q0.copy()
    q[1] += 0.5
    weight = free_sphere.object_mass[0, 0] * free_sphere.model.gravity.linear
    model.object_wrench = np.concatenate([-weight, np.zeros(3)])
    model.calc(data, q, np.zeros(free_sphere.nu))
    np.testing.assert_allclose(data.xnext[free_sphere.object_q], q[free_sphere.object_q],
                               atol=1e-15)
