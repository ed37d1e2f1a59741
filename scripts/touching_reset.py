"""A scene whose finger reset posture touches the object instead of pressing into it.

The authors' reset posture (`allegro.RESET_POSTURE`) puts the sphere's fingertips and distal
links inside the object (docs/plan-plant.md measures how far), so the reset cost pulls every
plan towards a squeeze. This writes a copy of a scene file whose reset posture is moved, finger by
finger, along the straight line in joint space towards the start posture until every body of
that finger is at least ``CLEARANCE_MM`` from the object at its nominal pose (negative: at
most that deep inside it); bisection on the line, with coal's signed distances.

    python scripts/touching_reset.py free_sphere 0.5 OUT.toml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import crocoddyl_cqdc
from crocoddyl_cqdc.systems import System, allegro, load_system
from crocoddyl_cqdc.systems.postures import body_clearances

SCENES = Path(crocoddyl_cqdc.__file__).parent / "scenes"


def touching_reset(system: System, clearance: float) -> tuple[np.ndarray, dict[str, float]]:
    """The moved reset posture (hand joints, Pinocchio order) and its bodies' clearances [m]."""
    fingers = allegro.finger_indices(system.scene.hand_joint_names)
    reset, start = system.hand_reset_posture, system.hand_start_posture

    def clear(hand: np.ndarray) -> dict[str, float]:
        q = system.q0.copy()
        q[system.hand_idx_q] = hand
        return body_clearances(system, q)

    hand = reset.copy()
    for finger, index in fingers.items():
        def blend(a: float) -> np.ndarray:
            moved = hand.copy()
            moved[index] = reset[index] + a * (start[index] - reset[index])
            return moved

        def clear_enough(a: float) -> bool:
            return min(v for k, v in clear(blend(a)).items() if k.startswith(finger)) >= clearance

        if clear_enough(0.0):
            continue
        if not clear_enough(1.0):
            raise ValueError(f"the {finger} finger is closer than {clearance * 1e3:g} mm to the "
                             "object at its start posture too")
        low, high = 0.0, 1.0
        for _ in range(40):
            middle = 0.5 * (low + high)
            low, high = (low, middle) if clear_enough(middle) else (middle, high)
        hand = blend(high)
    return hand, clear(hand)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", help="a scene name (its file in the package) or a scene file")
    parser.add_argument("clearance_mm", type=float)
    parser.add_argument("out", type=Path)
    args = parser.parse_args()
    source = Path(args.scene) if args.scene.endswith(".toml") else SCENES / f"{args.scene}.toml"
    text = source.read_text()
    if "hand.reset" in text:
        raise SystemExit(f"{source} has its own reset postures")
    system = load_system(str(source) if args.scene.endswith(".toml") else args.scene)
    hand, clearances = touching_reset(system, 1e-3 * args.clearance_mm)
    fingers = allegro.finger_indices(system.scene.hand_joint_names)
    rows = "\n".join(f"{finger} = [{', '.join(f'{x:.6f}' for x in hand[index])}]"
                     for finger, index in fingers.items())
    args.out.write_text(text.rstrip() + f"\n\n# The reset posture {args.clearance_mm:g} mm clear "
                        f"of the object (scripts/touching_reset.py).\n[[hand.reset]]\n{rows}\n")
    print(f"wrote {args.out}: " + ", ".join(f"{body} {1e3 * v:.1f} mm"
                                           for body, v in clearances.items() if v < 0.01))


if __name__ == "__main__":
    main()
