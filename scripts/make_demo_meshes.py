#!/usr/bin/env python3
"""Writes the demos' convex meshes into crocoddyl_cqdc/scenes/meshes/ (committed: no download).

- ``hex_prism.obj``: a hexagonal prism, circumradius 0.04 m, 0.05 m tall along z
  (12 vertices; hex_prism.toml turns it on a hinge about z);
- ``egg.obj``: an egg lying along y, 0.11 m long, 0.084 m across, blunter at +y
  (12 rings of 16 vertices and two poles: 194 vertices; egg.toml sets it free on the table).

    python scripts/make_demo_meshes.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "crocoddyl_cqdc" / "scenes" / "meshes"


def write_obj(path: Path, vertices: np.ndarray, faces: list[list[int]], comment: str) -> None:
    """An OBJ file: 0-based `faces` (outward, counter-clockwise) written 1-based."""
    lines = [f"# {comment}", *(f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices),
             *("f " + " ".join(str(k + 1) for k in face) for face in faces)]
    path.write_text("\n".join(lines) + "\n")


def hex_prism(radius: float = 0.04, height: float = 0.05) -> tuple[np.ndarray, list[list[int]]]:
    angles = np.arange(6) * np.pi / 3
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(6)], axis=1)
    vertices = np.concatenate([ring - [0, 0, height / 2], ring + [0, 0, height / 2]])
    faces = [list(range(5, -1, -1)), list(range(6, 12))]  # bottom (down), top (up)
    faces += [[k, (k + 1) % 6, 6 + (k + 1) % 6, 6 + k] for k in range(6)]
    return vertices, faces


def egg(length: float = 0.11, width: float = 0.084, rings: int = 12, segments: int = 16
        ) -> tuple[np.ndarray, list[list[int]]]:
    """Along y: the radius at y is that of an ellipse, widened towards +y (still convex)."""
    half, radius = length / 2, width / 2
    ys = -half * np.cos(np.linspace(0.0, np.pi, rings + 2))[1:-1]
    profile = radius * np.sqrt(1.0 - (ys / half) ** 2) * (1.0 + 0.12 * ys / half)
    angles = np.arange(segments) * 2 * np.pi / segments
    vertices = [[0.0, -half, 0.0]]
    for y, r in zip(ys, profile):
        vertices += [[r * np.cos(a), y, r * np.sin(a)] for a in angles]
    vertices.append([0.0, half, 0.0])
    top = len(vertices) - 1

    def at(ring: int, k: int) -> int:
        return 1 + ring * segments + k % segments

    faces = [[0, at(0, k), at(0, k + 1)] for k in range(segments)]
    for ring in range(rings - 1):
        faces += [[at(ring, k), at(ring + 1, k), at(ring + 1, k + 1), at(ring, k + 1)]
                  for k in range(segments)]
    faces += [[top, at(rings - 1, k + 1), at(rings - 1, k)] for k in range(segments)]
    return np.array(vertices), faces


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    write_obj(OUT / "hex_prism.obj", *hex_prism(),
              "hexagonal prism, circumradius 0.04 m, height 0.05 m (scripts/make_demo_meshes.py)")
    write_obj(OUT / "egg.obj", *egg(),
              "egg along y, 0.11 x 0.084 m (scripts/make_demo_meshes.py)")
    print(f"wrote {OUT}/hex_prism.obj and egg.obj")


if __name__ == "__main__":
    main()
