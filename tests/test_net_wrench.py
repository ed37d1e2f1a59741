"""Force references without internal squeeze (`control.net_wrench`): the plan's generalized
force on the object kept, from the same fingertips, inside friction cones, and no larger."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import ContactController, ContactControllerParams
from crocoddyl_cqdc.control.net_wrench import cone_edges, net_wrench_forces
from crocoddyl_cqdc.planning import held_plan
from crocoddyl_cqdc.sim.plant import Observation


@pytest.fixture(scope="module", params=["rotz_sphere", "rotz_cuboid", "free_sphere"])
def frames(request):
    system = cq.load_system(request.param)
    computed = ContactController(system).frames.compute(system.q0)
    return system, computed


def in_cone(F: np.ndarray, normal: np.ndarray, mu: float, tol: float = 1e-9) -> bool:
    """Whether the force on the object lies in the friction cone about -normal."""
    push = -F @ normal
    tangential = np.linalg.norm(F + push * normal)
    return push >= -tol and tangential <= mu * push + tol


def test_cone_edges_lie_on_the_cone():
    n = np.array([0.3, -0.4, 0.866])
    n /= np.linalg.norm(n)
    rays = cone_edges(n, 0.7, 8)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    push = -rays @ n
    tangential = np.linalg.norm(rays + push[:, None] * n, axis=1)
    np.testing.assert_allclose(tangential, 0.7 * push)


def test_the_net_wrench_is_kept_from_less_force_inside_the_cones(frames):
    """Plans made of cone rays with random weights: the references give the object the same
    generalized force to 1e-5 of it, lie in every cone, and are no larger than the plan."""
    system, f = frames
    mu = system.friction
    rng = np.random.default_rng(3)
    for _ in range(20):
        weights = rng.uniform(0.0, 5.0, (4, 8))
        plan = np.einsum("fe,fej->fj", weights, cone_edges(f.normal, mu, 8))
        out = net_wrench_forces(plan, f.normal, f.G, mu)
        wrench_plan = np.einsum("fjo,fj->o", f.G, plan)
        wrench_out = np.einsum("fjo,fj->o", f.G, out)
        np.testing.assert_allclose(wrench_out, wrench_plan, atol=1e-5 * np.abs(wrench_plan).max())
        assert all(in_cone(out[i], f.normal[i], mu) for i in range(4))
        assert np.linalg.norm(out) <= np.linalg.norm(plan) + 1e-9
    # Knots at once: each as on its own.
    plans = np.stack([plan, 0.5 * plan, np.zeros_like(plan)])
    np.testing.assert_allclose(net_wrench_forces(plans, f.normal, f.G, mu),
                               [out, net_wrench_forces(0.5 * plan, f.normal, f.G, mu), 0 * out],
                               atol=1e-9)


def test_pure_squeeze_gives_no_reference():
    """On the hinged sphere normal pushes exert no moment about the hinge: they are all
    squeeze, and are dropped whole."""
    system = cq.load_system("rotz_sphere")
    f = ContactController(system).frames.compute(system.q0)
    plan = -np.array([5.0, 3.0, 4.0, 2.0])[:, None] * f.normal
    np.testing.assert_allclose(np.einsum("fjo,fj->o", f.G, plan), 0.0, atol=1e-12)
    np.testing.assert_allclose(net_wrench_forces(plan, f.normal, f.G, system.friction), 0.0,
                               atol=1e-9)


def test_only_the_planned_fingertips_carry_force(frames):
    system, f = frames
    plan = np.zeros((4, 3))
    plan[1] = -2.0 * f.normal[1] + 0.5 * np.cross(f.normal[1], [0.0, 0.0, 1.0])
    out = net_wrench_forces(plan, f.normal, f.G, system.friction)
    np.testing.assert_array_equal(out[[0, 2, 3]], 0.0)
    np.testing.assert_array_equal(net_wrench_forces(np.zeros((4, 3)), f.normal, f.G, 1.0), 0.0)


def test_bad_input_is_refused(frames):
    system, f = frames
    plan = np.zeros((4, 3))
    plan[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        net_wrench_forces(plan, f.normal, f.G, 1.0)
    with pytest.raises(ValueError, match="friction"):
        net_wrench_forces(np.zeros((4, 3)), f.normal, f.G, 0.0)
    with pytest.raises(ValueError, match="force_reference"):
        ContactControllerParams(force_reference="squeeze")


def test_the_controller_feeds_forward_the_net_wrench_references():
    """On a held plan whose forces are all squeeze, the net-wrench controller feeds forward
    nothing, the default one the plan's squeeze."""
    system = cq.load_system("rotz_sphere")
    q = system.q0.copy()
    obs = Observation(0.0, q, np.zeros(system.nv), np.zeros((4, 3)))
    default = ContactController(system)
    n = default.frames.compute(q).normal.copy()
    plan = held_plan(system, q, forces=-1.0 * n)
    net = ContactController(system, ContactControllerParams(force_reference="net_wrench"))
    for ctrl in (default, net):
        ctrl.reset(obs)
    asked = default.update(obs, plan)
    assert np.abs(asked.tau_ff).max() > 1e-2
    np.testing.assert_allclose(asked.forces, -1.0 * n)  # within the torque limit: unscaled
    dropped = net.update(obs, plan)
    np.testing.assert_allclose(dropped.tau_ff, 0.0, atol=1e-9)
    np.testing.assert_allclose(dropped.forces, 0.0, atol=1e-9)
