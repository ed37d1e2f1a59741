"""Convex pairs (two convex shapes, no sphere needed): geometry and derivatives.

A convex pair's distance comes from coal and is refined in closed form at
the features of the witness points (vertex, edge, face, capsule side or cap,
cylinder side, cap or rim); its derivatives follow from the same local
geometry. Checked here:

- phi, normal and witness points against coal and against the optimality
  certificate of the distance problem (each witness point is its body's
  support point along the normal, and their difference is phi n), at random
  placements in and near contact;
- Fx, Fu against central finite differences, on small systems (a free
  object against a shape on one revolute joint) for every kind of pair and
  on the Allegro systems whose object is the cuboid or the valve with the
  whole hand's collision boxes, at points where no feature changes within
  the finite-difference steps (where one does, edge to face say, the true
  derivative is discontinuous: those points are skipped, and counted);
- that a convex pair reduces to the sphere pair's exact formulas (a sphere
  against a box given as a mesh), and that the sphere pairs of today's
  systems give the same numbers bit for bit as before convex pairs existed.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import coal
import crocoddyl
import numpy as np
import pinocchio as pin
import pytest
from conftest import make_model
from test_model_derivatives import finite_differences, random_point, relative_error

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.systems import allegro
from crocoddyl_cqdc.systems import build_scene

BASELINE = Path(__file__).resolve().parent / "data" / "sphere_pair_baseline.npz"


# --- shapes and their support functions (brute force, numpy) -----------------------------------

def box(x: float, y: float, z: float) -> coal.Box:
    return coal.Box(2 * x, 2 * y, 2 * z)


def mesh(points: np.ndarray) -> coal.ConvexBase:
    vertices = coal.StdVec_Vec3s()
    for p in points:
        vertices.append(np.asarray(p, dtype=float))
    return coal.Convex.convexHull(vertices, False, "")


def box_mesh(x: float, y: float, z: float) -> coal.ConvexBase:
    return mesh([(sx * x, sy * y, sz * z) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def random_mesh(rng: np.random.Generator, scale: float, count: int = 14) -> coal.ConvexBase:
    return mesh(rng.normal(0.0, scale, (count, 3)))


def support(shape: coal.CollisionGeometry, M: pin.SE3, d: np.ndarray) -> float:
    """max over the shape (placed at M) of d'x."""
    R, t = M.rotation, M.translation
    dl = R.T @ d
    r = shape.getSweptSphereRadius()
    if isinstance(shape, coal.Sphere):
        h = shape.radius
    elif isinstance(shape, coal.Box):
        h = np.abs(dl) @ shape.halfSide
    elif isinstance(shape, coal.Capsule):
        h = shape.halfLength * abs(dl[2]) + shape.radius
    elif isinstance(shape, coal.Cylinder):
        h = shape.radius * np.hypot(dl[0], dl[1]) + shape.halfLength * abs(dl[2])
    elif isinstance(shape, coal.ConvexBase):
        h = (np.asarray(shape.points()) @ dl).max()
    else:
        raise TypeError(type(shape))
    return float(d @ t + h + r)


# --- small systems: a free object against one shape on a revolute joint --------------------------

@dataclasses.dataclass
class PairSystem:
    system: cq.QuasiDynamicSystem
    model: cq.ActionModelCQDC
    object_shape: coal.CollisionGeometry
    other_shape: coal.CollisionGeometry
    other_placement: pin.SE3  # of the other shape on its joint
    target: tuple[float, float] = (-0.002, 0.006)  # phi range of the random points

    @property
    def state(self):
        return self.system.state


def pair_system(object_shape, other_shape, gravity: bool = True,
                placement: pin.SE3 | None = None) -> PairSystem:
    model = pin.Model()
    jo = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
    # The hand: a revolute joint about z 4 cm from the other shape, which it turns and moves.
    jh = model.addJoint(0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([-0.04, 0.0, 0.0])), "hand")
    for joint, inertia in ((jo, pin.Inertia(1.0, np.zeros(3), 1e-3 * np.eye(3))),
                           (jh, pin.Inertia(0.1, np.zeros(3), 1e-4 * np.eye(3)))):
        frame = model.addJointFrame(joint)
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        model.addBodyFrame(f"{model.names[joint]}_body", joint, pin.SE3.Identity(), frame)
    if not gravity:
        model.gravity.linear[:] = 0.0
    if placement is None:
        placement = pin.SE3(pin.exp3(np.array([0.3, -0.5, 0.2])), np.array([0.04, 0.0, 0.0]))
    geometry = pin.GeometryModel()
    geometry.addGeometryObject(pin.GeometryObject("object", jo, pin.SE3.Identity(), object_shape))
    geometry.addGeometryObject(pin.GeometryObject("other", jh, placement, other_shape))
    system = cq.QuasiDynamicSystem(model, geometry, "object", [("object", "other")], 200.0)
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    q0 = pin.neutral(model)
    residual = cq.ResidualModelConfiguration(system.state, q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, residual), 1.0)
    return PairSystem(system, cq.ActionModelCQDC(system, costs, h=0.1, kappa=100.0),
                      object_shape, other_shape, placement)


def other_placement(ps: PairSystem, q: np.ndarray) -> pin.SE3:
    data = ps.system.model.createData()
    pin.forwardKinematics(ps.system.model, data, q)
    return data.oMi[2] * ps.other_placement


def object_placement(q: np.ndarray) -> pin.SE3:
    return pin.XYZQUATToSE3(q[:7])


def coal_distance(ps: PairSystem, q: np.ndarray, tolerance: float = 1e-10) -> float:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance = tolerance
    request.epa_tolerance = tolerance
    result = coal.DistanceResult()
    Mo, Mh = object_placement(q), other_placement(ps, q)
    return coal.distance(ps.object_shape, coal.Transform3s(Mo.rotation, Mo.translation),
                         ps.other_shape, coal.Transform3s(Mh.rotation, Mh.translation),
                         request, result)


def random_pair_point(ps: PairSystem, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The object at a random orientation, moved along a random ray from the other shape's
    centre until phi is a random value of the target range (phi is convex along the ray)."""
    q = pin.neutral(ps.system.model)
    q[7] = rng.uniform(-0.4, 0.4)
    centre = other_placement(ps, q).translation
    quaternion = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
    ray = rng.normal(size=3)
    ray /= np.linalg.norm(ray)
    target = rng.uniform(*ps.target)

    def phi(s: float) -> float:
        q[:3], q[3:7] = centre + s * ray, quaternion
        return coal_distance(ps, q, 1e-8)

    lo, hi = 0.0, 0.05
    while phi(hi) < target:
        hi *= 2
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if phi(mid) < target else (lo, mid)
    phi(0.5 * (lo + hi))
    return q.copy(), rng.uniform(-0.05, 0.05, ps.system.nu)


# --- finite differences that also watch the features -----------------------------------------

def signature(data) -> list:
    """Which pairs are active and their features: the finite differences must not cross a
    change of either."""
    return [(c.active, c.feature_object, c.feature_other) for c in data.contacts]


def check_derivatives(model, points, count: int, wanted=lambda contacts: True, label: str = "",
                      tolerance_x: float = 1e-3, tolerance_u: float = 1e-5):
    """Fx, Fu against finite differences at `count` of the points (x, u) that `wanted` accepts,
    every active convex pair refined and no feature changing within the steps. Returns the
    worst relative errors and the features seen. The default tolerances are those of the
    sphere pairs' tests (test_model_derivatives.py)."""
    data = model.createData()
    errors_x, errors_u, features, skipped = [], [], set(), 0
    for q, u in points:
        if len(errors_x) == count:
            break
        try:
            model.calc(data, q, u)
        except ValueError:
            continue  # no strictly feasible start (deep penetration): not a model point
        contacts = data.contacts
        if not wanted(contacts) or not all(c.refined for c in contacts if c.active and c.feature_object):
            continue
        fd = finite_differences(model, data, q, u, signature)
        if fd is None:
            skipped += 1
            continue
        model.calc(data, q, u)
        model.calcDiff(data, q, u)
        assert data.barrier_status == "converged"
        errors_x.append(relative_error(data.Fx, fd[0]))
        errors_u.append(relative_error(np.reshape(data.Fu, fd[1].shape), fd[1]))  # nu = 1: a vector
        features |= {f"{c.feature_other}/{c.feature_object}" for c in contacts
                     if c.active and c.feature_object}
    assert len(errors_x) == count, f"{label}: only {len(errors_x)} points ({skipped} at a feature change)"
    print(f"\n{label}: max relative error Fx {max(errors_x):.1e}, Fu {max(errors_u):.1e} "
          f"({count} points, {skipped} skipped at a feature change; features {sorted(features)})")
    assert max(errors_u) <= tolerance_u, errors_u
    assert max(errors_x) <= tolerance_x, errors_x
    return max(errors_x), max(errors_u), features


# The other shape (on the revolute joint) against the object (free): every kind of pair.
PAIRS = {
    "box/box": (lambda rng: box(0.02, 0.012, 0.03), lambda rng: box(0.01, 0.014, 0.02)),
    "box/capsule": (lambda rng: coal.Capsule(0.02, 0.1), lambda rng: box(0.01, 0.014, 0.02)),
    "capsule/box": (lambda rng: box(0.03, 0.025, 0.02), lambda rng: coal.Capsule(0.012, 0.04)),
    "capsule/capsule": (lambda rng: coal.Capsule(0.02, 0.1), lambda rng: coal.Capsule(0.012, 0.04)),
    "box/cylinder": (lambda rng: coal.Cylinder(0.03, 0.04), lambda rng: box(0.01, 0.014, 0.02)),
    "cylinder/box": (lambda rng: box(0.03, 0.025, 0.02), lambda rng: coal.Cylinder(0.015, 0.04)),
    "box/mesh": (lambda rng: random_mesh(rng, 0.02), lambda rng: box(0.01, 0.014, 0.02)),
    "mesh/mesh": (lambda rng: random_mesh(rng, 0.02), lambda rng: random_mesh(rng, 0.012)),
    "sphere/cylinder": (lambda rng: coal.Cylinder(0.03, 0.04), lambda rng: coal.Sphere(0.012)),
    "sphere/mesh": (lambda rng: random_mesh(rng, 0.02), lambda rng: coal.Sphere(0.012)),
}


@pytest.fixture(scope="module", params=sorted(PAIRS))
def pair(request) -> tuple[str, PairSystem]:
    rng = np.random.default_rng(7)
    make_object, make_other = PAIRS[request.param]
    return request.param, pair_system(make_object(rng), make_other(rng))


def test_pair_kinds(pair) -> None:
    name, ps = pair
    assert ps.system.pair_kinds == ["convex"]


def test_geometry_against_coal_and_the_optimality_certificate(pair) -> None:
    """phi equals coal's; each witness point is its body's support point along the normal
    (the brute-force support function), and p_object - p_other = phi normal."""
    name, ps = pair
    rng = np.random.default_rng(11)
    data = ps.model.createData()
    curved = "cylinder" in name
    worst = np.zeros(3)
    refined = 0
    for _ in range(40):
        q, u = random_pair_point(ps, rng)
        ps.model.calc(data, q, u)
        c = data.contacts[0]
        assert c.active
        n = c.normal  # from the other body into the object
        Mo, Mh = object_placement(q), other_placement(ps, q)
        errors = [abs(c.phi - coal_distance(ps, q, 1e-7 if curved else 1e-10)),
                  abs(support(ps.object_shape, Mo, -n) + n @ c.point_object)
                  + abs(support(ps.other_shape, Mh, n) - n @ c.point_other),
                  np.linalg.norm(c.point_object - c.point_other - c.phi * n)]
        assert abs(np.linalg.norm(n) - 1.0) < 1e-14
        if c.refined:
            refined += 1
            worst = np.maximum(worst, errors)
    print(f"\n{name}: {refined}/40 refined; |phi - coal| {worst[0]:.1e}, support gap {worst[1]:.1e}, "
          f"|p_o - p_b - phi n| {worst[2]:.1e}")
    assert refined >= 36
    assert worst[0] <= (1e-6 if curved else 1e-9)
    assert worst[1] <= 1e-13
    assert worst[2] <= 1e-14


def test_dynamics_derivatives(pair) -> None:
    name, ps = pair
    rng = np.random.default_rng(13)
    points = (random_pair_point(ps, rng) for _ in range(200))
    check_derivatives(ps.model, points, 12, label=name, tolerance_x=1e-5, tolerance_u=1e-6)


def test_face_against_box_halfspace() -> None:
    """A box object against a halfspace (a floor on the revolute joint)."""
    ps = pair_system(box(0.02, 0.012, 0.03), coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0),
                     placement=pin.SE3(np.eye(3), np.array([0.04, 0.0, -0.05])))
    rng = np.random.default_rng(3)
    data = ps.model.createData()
    points = []
    for _ in range(60):
        q = pin.neutral(ps.system.model)
        q[7] = rng.uniform(-0.3, 0.3)
        q[3:7] = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
        Mh = other_placement(ps, q)
        up = Mh.rotation[:, 2]
        # Lowest point of the box at a random height over the floor.
        q[:3] = Mh.translation + up * (support(ps.object_shape, pin.SE3(pin.XYZQUATToSE3(q[:7]).rotation,
                                                                         np.zeros(3)), -up)
                                       + rng.uniform(-0.002, 0.006))
        ps.model.calc(data, q, np.zeros(1))
        c = data.contacts[0]
        assert c.feature_other == "face" and c.refined
        assert abs(c.phi - coal_distance(ps, q)) < 1e-9
        np.testing.assert_allclose(c.normal, up, atol=1e-14)
        points.append((q, rng.uniform(-0.05, 0.05, 1)))
    check_derivatives(ps.model, points, 10, label="halfspace/box", tolerance_x=1e-5,
                      tolerance_u=1e-6)


def evaluate_both(a: PairSystem, b: PairSystem, rng: np.random.Generator, count: int,
                  tolerance: float):
    """calc and calcDiff of two systems at the same random points (drawn on a): their Fx and
    Fu agree to `tolerance` of their size; yields the two pairs' contacts."""
    da, db = a.model.createData(), b.model.createData()
    for _ in range(count):
        q, u = random_pair_point(a, rng)
        for ps, d in ((a, da), (b, db)):
            ps.model.calc(d, q, u)
            ps.model.calcDiff(d, q, u)
        for F in ("Fx", "Fu"):
            reference = getattr(da, F)
            np.testing.assert_allclose(getattr(db, F), reference, rtol=0,
                                       atol=tolerance * np.abs(reference).max())
        yield da.contacts[0], db.contacts[0]


def test_a_convex_pair_reduces_to_the_sphere_pair() -> None:
    """A sphere against a box given as a mesh (a convex pair) equals the sphere against the
    box (a sphere pair, exact): phi, normal, points, Fx and Fu."""
    exact = pair_system(box(0.02, 0.012, 0.03), coal.Sphere(0.012))
    convex = pair_system(box_mesh(0.02, 0.012, 0.03), coal.Sphere(0.012))
    assert exact.system.pair_kinds == ["sphere"] and convex.system.pair_kinds == ["convex"]
    features = set()
    for ce, cc in evaluate_both(exact, convex, np.random.default_rng(5), 30, 1e-8):
        assert cc.refined
        features.add(cc.feature_object)
        assert abs(ce.phi - cc.phi) < 1e-12
        np.testing.assert_allclose(cc.normal, ce.normal, atol=1e-10)
        np.testing.assert_allclose(cc.point_object, ce.point_object, atol=1e-12)
    assert features == {"vertex", "edge", "face"}


def test_mesh_of_a_box_equals_the_box(rng: np.random.Generator) -> None:
    """A box against a box, the object as a box or as its mesh: the same numbers (to rounding)."""
    other = box(0.01, 0.014, 0.02)
    as_box = pair_system(box(0.02, 0.012, 0.03), other)
    as_mesh = pair_system(box_mesh(0.02, 0.012, 0.03), other)
    for cb, cm in evaluate_both(as_box, as_mesh, rng, 20, 1e-9):
        assert cb.feature_object == cm.feature_object and cb.refined and cm.refined
        assert abs(cb.phi - cm.phi) < 1e-12


# --- the Allegro systems with the whole hand's collision geometry ------------------------------

HAND_BODY = re.compile(r"(palm_link|link_\d+\.0)_0")


def distal_link_system(name: str) -> cq.System:
    """The system with the object paired with the two distal link boxes of each finger too."""
    scene = build_scene(name)
    links = [allegro.body_geometry(f"{finger} {role}") for finger in allegro.FINGERS
             for role in ("middle", "distal")]
    pairs = tuple(scene.contact_pairs) + tuple((scene.object_geometry, g) for g in links)
    return cq.System(dataclasses.replace(scene, contact_pairs=pairs))


def whole_hand_system(name: str) -> cq.System:
    """The system with the object paired with the palm and every link box too."""
    scene = build_scene(name)
    hand = [g.name for g in scene.collision_model.geometryObjects if HAND_BODY.fullmatch(g.name)]
    pairs = tuple(scene.contact_pairs) + tuple((scene.object_geometry, g) for g in hand)
    return cq.System(dataclasses.replace(scene, contact_pairs=pairs))


def degenerate(c) -> bool:
    """A line or patch of contact (an edge or a face flat on a face) modelled by one witness
    point, coal's choice: its position along the line or patch is arbitrary (parallel
    edges are degenerate too, but not told by the feature names)."""
    return c.active and "face" in (c.feature_object, c.feature_other) and \
        {c.feature_object, c.feature_other} <= {"face", "edge"}


@pytest.mark.parametrize("name", ["rotz_cuboid", "rotz_valve"])
def test_whole_hand_dynamics_derivatives(name: str) -> None:
    """Points where a link box is within 5 mm of the object and no pair is degenerate. The
    detection distance is 2 cm: the palm, 27 mm under the cuboid and face to face with it
    (the hinge is its normal), is then left out."""
    system = whole_hand_system(name)
    assert system.pair_kinds.count("convex") == 17  # the palm and 16 link boxes
    system.detection_distance = 0.02
    model = make_model(system)
    rng = np.random.default_rng(17)
    points = (random_point(system, rng) for _ in range(1000))

    def near_link(contacts) -> bool:
        return any(c.active and c.feature_object and c.phi < 0.005 for c in contacts) and \
            not any(degenerate(c) for c in contacts)

    check_derivatives(model, points, 10, wanted=near_link, label=f"{name} whole hand",
                      tolerance_x=1e-5, tolerance_u=1e-6)


def test_whole_hand_degenerate_contacts() -> None:
    """rotz_cuboid at the default detection distance: the palm face to face with the cuboid and
    link edges lying on its top face (the fingers' flexion axes are parallel to it) are line or
    patch contacts, modelled by coal's witness point taken as a material point of the hand's
    body. Its derivatives are one-sided there; they still pass the sphere pairs' tolerances."""
    system = whole_hand_system("rotz_cuboid")
    model = make_model(system)
    rng = np.random.default_rng(19)
    points = (random_point(system, rng) for _ in range(400))

    def near_degenerate(contacts) -> bool:
        return any(c.active and c.feature_object and c.phi < 0.005 for c in contacts) and \
            sum(degenerate(c) for c in contacts) >= 2

    check_derivatives(model, points, 10, wanted=near_degenerate, label="rotz_cuboid degenerate")


# --- sphere pairs: unchanged ------------------------------------------------------------------

def test_sphere_pair_results_unchanged() -> None:
    """The default systems' (and the link-contact systems') calc and calcDiff give the same
    numbers bit for bit as the build before convex pairs (tests/data/make_sphere_pair_baseline.py)."""
    stored = np.load(BASELINE)
    cases = sorted({key.split("/")[0] for key in stored.files})
    assert len(cases) == 6
    for case in cases:
        name, links = (case[:-len("_links")], True) if case.endswith("_links") else (case, False)
        system = distal_link_system(name) if links else cq.load_system(name)
        assert set(system.pair_kinds) == {"sphere"}
        model = make_model(system)
        data = model.createData()
        for k, (q, u) in enumerate(zip(stored[f"{case}/q"], stored[f"{case}/u"])):
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
            got = dict(xnext=data.xnext, cost=data.cost, Fx=data.Fx, Fu=data.Fu, Lx=data.Lx,
                       Lu=data.Lu, phi=[c.phi for c in data.contacts],
                       normal=[c.normal for c in data.contacts],
                       force=[c.force for c in data.contacts])
            for field, value in got.items():
                np.testing.assert_array_equal(np.asarray(value), stored[f"{case}/{field}"][k],
                                              err_msg=f"{case} point {k} {field}")


# --- errors ------------------------------------------------------------------------------------

def test_unsupported_shapes_name_the_pair_and_the_supported_shapes() -> None:
    scene = build_scene("rotz_cuboid")
    geometry = scene.collision_model.copy()
    triangles = coal.BVHModelOBBRSS()
    triangles.beginModel(1, 3)
    triangles.addTriangle(np.zeros(3), np.array([0.01, 0.0, 0.0]), np.array([0.0, 0.01, 0.0]))
    triangles.endModel()
    link = geometry.getGeometryId("link_1.0_0")
    geometry.addGeometryObject(pin.GeometryObject("soup", geometry.geometryObjects[link].parentJoint,
                                                  pin.SE3.Identity(), triangles))
    with pytest.raises(ValueError, match=r"unsupported geometry 'soup' in contact pair 'cuboid_0/soup'"
                                         r": supported shapes are sphere, box, capsule, cylinder, convex mesh"):
        cq.QuasiDynamicSystem(scene.model, geometry, scene.object_joint, [("cuboid_0", "soup")], 200.0)


def test_two_unbounded_shapes_are_refused() -> None:
    ps = pair_system(box(0.02, 0.02, 0.02), box(0.01, 0.01, 0.01))
    geometry = ps.system.geometry_model.copy()
    geometry.geometryObjects[0].geometry = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    geometry.geometryObjects[1].geometry = coal.Plane(np.array([0.0, 0.0, 1.0]), 0.0)
    with pytest.raises(ValueError, match="at most one side may be a halfspace or a plane"):
        cq.QuasiDynamicSystem(ps.system.model, geometry, "object", [("object", "other")], 200.0)
