"""Fingertip contact geometry: Jacobians of the witness points and phi against finite differences."""

import numpy as np
import pinocchio as pin
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control.contact_frames import ContactFrameComputer

EPS = 1e-7


@pytest.mark.parametrize("name", ["rotz_sphere", "rotz_cuboid", "free_sphere"])
def test_witness_point_jacobians_match_finite_differences(name):
    system = cq.load_system(name)
    comp = ContactFrameComputer(system)
    rng = np.random.default_rng(1)
    q = pin.integrate(system.model, system.q0, 0.02 * rng.standard_normal(system.nv))
    v = rng.standard_normal(system.nv)
    f = comp.compute(q)
    p_f, p_o, J, G = f.p_finger.copy(), f.p_object.copy(), f.J.copy(), f.G.copy()
    normal = f.normal.copy()
    phi, phidot = f.phi.copy(), f.normal_velocity(v[system.hand_v], v[system.object_v])
    assert J.shape == (4, 3, 16) and G.shape == (4, 3, system.object_v.size)
    np.testing.assert_allclose(np.linalg.norm(f.normal, axis=1), 1.0, atol=1e-12)

    data = system.model.createData()

    def placements(qq):
        pin.forwardKinematics(system.model, data, qq)
        return [data.oMi[j].copy() for j in comp.finger_joint], data.oMi[comp.object_joint].copy()

    m0, o0 = placements(q)
    q1 = pin.integrate(system.model, q, EPS * v)
    m1, o1 = placements(q1)
    for i in range(4):
        fd_f = (m1[i].act(m0[i].actInv(p_f[i])) - p_f[i]) / EPS
        fd_o = (o1.act(o0.actInv(p_o[i])) - p_o[i]) / EPS
        np.testing.assert_allclose(J[i] @ v[system.hand_v], fd_f, atol=1e-6)
        np.testing.assert_allclose(G[i] @ v[system.object_v], fd_o, atol=1e-6)
    # phi's rate is the normal relative velocity of the witness points.
    phi1 = comp.compute(q1).phi.copy()
    np.testing.assert_allclose((phi1 - phi) / EPS, phidot, atol=1e-5)
    # witness points: separated by phi along the normal
    np.testing.assert_allclose(np.einsum("ij,ij->i", p_f - p_o, normal), phi, atol=1e-9)
