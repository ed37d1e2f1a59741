"""`cqdc scene check FILE`: a scene file validated, what it derives printed, its start replayed.

It prints the object's derived mass and inertia, the whole-hand model's contact
pairs and every hand body's clearance at the start posture, and writes
``replay.html`` of the start posture (`cqdc view` opens it). A bad file is a
one-line `UsageError` naming the file and the field, before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..systems import System, load_system, scene_name
from ..systems.postures import body_clearances
from .checks import make_folder
from .systems import object_line


def check_scene(path: Path) -> System:
    """The whole-hand system of the scene file `path`; a bad file is a `UsageError`."""
    try:
        return load_system(path, contacts="whole_hand")
    except ValueError as error:  # SceneFileError: FILE: FIELD: what is wrong
        raise UsageError(str(error)) from None


def scene_lines(system: System) -> list[str]:
    """What `cqdc scene check` prints of a system."""
    spec, model = system.spec, system.model
    inertia = model.inertias[system.object_joint_id]
    moments = np.asarray(inertia.inertia)
    diagonal = np.abs(moments - np.diag(np.diag(moments))).max() <= 1e-12 * np.abs(moments).max()
    tensor = (" x ".join(f"{m:.4g}" for m in np.diag(moments)) + " (principal, object frame)"
              if diagonal else np.array2string(moments, precision=4))
    joint = ("free on the table, palm down" if spec.free_object else
             f"hinge about {list(spec.joint.axis)} through {list(spec.joint.point)} (object "
             f"frame), moment of inertia about it {float(system.object_mass[0, 0]):.4g} kg m^2, "
             "palm up")
    task = (f"yaw at {spec.task.rate:g} rad/s" if spec.task.kind == "yaw"
            else f"SO(3) goal {np.degrees(spec.task.angle):g} deg about the vertical")
    clearances = body_clearances(system, system.q0)
    start = "chosen (every fingertip near the object)" if spec.start_posture is None else "given"
    lines = [f"{object_line(system)}; inertia {tensor} kg m^2",
             f"joint: {joint}; friction {system.friction:g}; task: {task}",
             f"contact pairs ({len(system.pair_names)}, whole hand): "
             + ", ".join(system.pair_names),
             f"start posture {start}, clearances [mm]: "
             + ", ".join(f"{body} {phi * 1e3:.1f}" for body, phi in clearances.items())]
    far = [body for body, phi in clearances.items()
           if body.endswith(" tip") and phi > system.detection_distance]
    if far:
        lines.append(f"beyond the detection distance ({system.detection_distance:g} m): "
                     + ", ".join(far))
    return lines


def cmd_scene_check(args: argparse.Namespace) -> int:
    """Check a scene file, print what it derives, write the replay of its start posture."""
    system = check_scene(args.file)
    out = args.out if args.out is not None else Path("runs") / f"scene-{scene_name(args.file)}"
    print(f"{args.file}: valid (version 1), system {system.name!r}, nq = {system.nq}, "
          f"nv = {system.nv}")
    for line in scene_lines(system):
        print(f"  {line}")
    make_folder(out)
    from ..viz.replay import write_replay  # Meshcat: only once the file is valid

    page = write_replay(system, np.stack([system.q0, system.q0]), np.array([0.0, 1.0]),
                        out / "replay.html", title=f"{system.name}: start posture")
    print(f"wrote {page} (cqdc view {out})")
    return 0
