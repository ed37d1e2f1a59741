"""An object's convex shape: its coal geometry, mass properties, extent and mesh files.

`make_shape` turns a shape's name and sizes into the coal geometry that the
model, PyBullet and the viewer all use: ``coal.Sphere``, ``coal.Box``,
``coal.Capsule``, ``coal.Cylinder`` (all along their z axis), or a convex
mesh (``coal.Convex``) read from an OBJ or STL file. A mesh must be closed
and convex: `read_mesh` refuses an open or non-convex one (`ShapeError`
says why), since the model's contacts are those of a convex body.
A mesh is re-expressed in its principal frame of inertia about its
centroid, so that PyBullet and the model share one frame with no lever.
"""

from __future__ import annotations

import struct
from pathlib import Path

import coal
import numpy as np

SHAPES = ("sphere", "box", "capsule", "cylinder", "mesh")
MESH_SUFFIXES = (".obj", ".stl")
CONVEX_DEPTH = 1e-5
"""How far [m] a vertex may lie inside its mesh's convex hull, the mesh still convex (the
rounding of a written file: micrometres)."""
CONVEX_VOLUME = 1e-4
"""The fraction of its convex hull's volume a convex mesh may lack (the same rounding)."""


class ShapeError(ValueError):
    """A shape that cannot be built: its message names what is wrong with it."""


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            vertices.append([float(x) for x in words[1:4]])
        elif words[0] == "f":  # "f a b c ...", each "index[/texture[/normal]]", 1-based
            corners = [int(word.split("/")[0]) for word in words[1:]]
            corners = [c - 1 if c > 0 else len(vertices) + c for c in corners]
            faces += [[corners[0], corners[k], corners[k + 1]] for k in range(1, len(corners) - 1)]
    return np.array(vertices, dtype=float).reshape(-1, 3), np.array(faces, dtype=int).reshape(-1, 3)


def _read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    data = path.read_bytes()
    count = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
    if len(data) == 84 + 50 * count:  # binary: normal, three corners, attribute per facet
        corners = np.array([struct.unpack_from("<12f", data, 84 + 50 * k)[3:]
                            for k in range(count)], dtype=float).reshape(-1, 3)
    else:
        corners = np.array([[float(x) for x in line.split()[1:4]]
                            for line in data.decode(errors="replace").splitlines()
                            if line.strip().startswith("vertex")], dtype=float).reshape(-1, 3)
    # STL repeats each corner per facet: weld equal corners into one vertex.
    vertices, index = np.unique(corners, axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3)


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def read_mesh(path: Path, scale: float = 1.0) -> np.ndarray:
    """The vertices (n, 3) of the closed convex mesh of an OBJ or STL file, times `scale`,
    in its principal frame (the centroid at the origin).

    Raises `ShapeError` for a file it cannot read, an open mesh (an edge not shared by
    exactly two faces) or a non-convex one (a vertex inside its convex hull, or a volume
    short of the hull's).
    """
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise ShapeError(f"mesh {path.name}: not an OBJ or STL file")
    if not path.is_file():
        raise ShapeError(f"mesh file {path} does not exist")
    vertices, faces = (_read_obj if suffix == ".obj" else _read_stl)(path)
    vertices = scale * vertices
    if len(vertices) < 4 or len(faces) < 4:
        raise ShapeError(f"mesh {path.name}: {len(vertices)} vertices, {len(faces)} faces: "
                         "no solid")
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    if np.any(uses != 2):
        raise ShapeError(f"mesh {path.name} is open: {int(np.sum(uses != 2))} edges not "
                         "shared by exactly two faces")
    used = vertices[np.unique(faces)]
    hull = convex(used)
    points = np.asarray(hull.points())
    triangles = np.array([[t[0], t[1], t[2]] for t in
                          (hull.polygons(k) for k in range(hull.num_polygons))])
    centre = points.mean(axis=0)
    a, b, c = (points[triangles[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    inward = np.einsum("ij,ij->i", normals, a - centre) < 0.0
    triangles[inward] = triangles[inward][:, [0, 2, 1]]  # outward
    normals[inward] = -normals[inward]
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    # How deep inside the hull each vertex is (0 on its surface).
    depth = (np.einsum("ij,ij->i", normals, a)[None, :] - used @ normals.T).min(axis=1)
    volume, hull_volume = abs(_signed_volume(vertices, faces)), _signed_volume(points, triangles)
    if depth.max() > CONVEX_DEPTH or volume < (1.0 - CONVEX_VOLUME) * hull_volume:
        raise ShapeError(f"mesh {path.name} is not convex: a vertex lies {depth.max() * 1e3:.2g} "
                         f"mm inside its convex hull, its volume is {volume / hull_volume:.2%} "
                         "of the hull's")
    com, second = _mass_properties(points, triangles)
    _, axes = np.linalg.eigh(second)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    # Keep the file's axes when they are already principal (a symmetric mesh).
    principal = np.abs(second - np.diag(np.diag(second))).max() <= 1e-9 * np.abs(second).max()
    return (points - com) @ (np.eye(3) if principal else axes)


def _mass_properties(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and second moment ``int x x' dV`` about it of a closed mesh (unit density)."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    volumes = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0  # tetrahedra from the origin
    com = (volumes[:, None] * (a + b + c)).sum(axis=0) / (4.0 * volumes.sum())
    second = np.zeros((3, 3))
    for v, p, q, r in zip(volumes, a - com, b - com, c - com):
        s = p + q + r
        second += v / 20.0 * (np.outer(p, p) + np.outer(q, q) + np.outer(r, r) + np.outer(s, s))
    return com, second


def convex(vertices: np.ndarray) -> coal.Convex:
    """The convex hull of `vertices` as coal's polytope (its triangles kept: coal computes
    the volume and inertia of those only)."""
    points = coal.StdVec_Vec3s()
    for p in vertices:
        points.append(np.asarray(p, dtype=float))
    return coal.Convex.convexHull(points, True, "Qt")


def make_shape(kind: str, radius: float = 0.0, size: tuple[float, ...] = (), length: float = 0.0,
               mesh: np.ndarray | None = None) -> coal.CollisionGeometry:
    """The coal geometry of a shape of `SHAPES`: a box of full sizes `size`, a capsule or a
    cylinder of `radius` and `length` (the capsule's between the centres of its caps)."""
    if kind == "sphere":
        return coal.Sphere(radius)
    if kind == "box":
        return coal.Box(*size)
    if kind == "capsule":
        return coal.Capsule(radius, length)
    if kind == "cylinder":
        return coal.Cylinder(radius, length)
    if kind == "mesh" and mesh is not None:
        return convex(mesh)
    raise ShapeError(f"unknown shape {kind!r}; valid: {', '.join(SHAPES)}")


def volume_and_inertia(shape: coal.CollisionGeometry) -> tuple[float, np.ndarray]:
    """The volume [m^3] and the unit-density inertia tensor about the centroid [m^5]."""
    return float(shape.computeVolume()), np.asarray(shape.computeMomentofInertiaRelatedToCOM())


def support(shape: coal.CollisionGeometry, direction: np.ndarray) -> float:
    """``max over the shape of direction' x`` in the shape's frame, `direction` a unit vector."""
    d = np.asarray(direction, dtype=float)
    if isinstance(shape, coal.Sphere):
        return float(shape.radius)
    if isinstance(shape, coal.Box):
        return float(np.abs(d) @ np.asarray(shape.halfSide))
    if isinstance(shape, coal.Capsule):
        return float(shape.halfLength * abs(d[2]) + shape.radius)
    if isinstance(shape, coal.Cylinder):
        return float(shape.halfLength * abs(d[2]) + shape.radius * np.hypot(d[0], d[1]))
    return float((np.asarray(shape.points()) @ d).max())


def vertex_count(shape: coal.CollisionGeometry) -> int:
    """How many vertices a convex mesh has (0 for a primitive)."""
    return int(shape.num_points) if isinstance(shape, coal.ConvexBase) else 0
