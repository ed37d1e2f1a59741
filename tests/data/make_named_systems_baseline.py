"""Writes named_systems_baseline.npz: everything that makes up each named system.

Written with the code path before the scene files (main at 25da449: the
`SceneSpec` literals and the object URDFs of ``urdf/``), so that
`tests/test_scene_files.py::test_named_systems_unchanged` shows the systems
loaded from their TOML files to be the same bit for bit: ``q0``, the model's
joints, inertias, limits and gravity, every collision and visual geometry
(shape, size, placement, parent), the contact pairs and parameters, the
settings of the MPC and the contact controller, and a rollout of model
steps from ``q0`` with each choice of contacts.

    PYTHONPATH=. python tests/data/make_named_systems_baseline.py
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import crocoddyl_cqdc as cq  # noqa: E402
from crocoddyl_cqdc.systems import CONTACTS  # noqa: E402
from conftest import make_model  # noqa: E402

STEPS = 4
SHAPE_FIELDS = ("radius", "halfSide", "halfLength")


def _geometries(model) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for geometry in model.geometryObjects:
        shape = geometry.geometry
        sizes = [np.ravel(getattr(shape, name)) for name in SHAPE_FIELDS if hasattr(shape, name)]
        out[geometry.name] = np.concatenate(
            [[geometry.parentJoint, geometry.parentFrame != 0], geometry.placement.homogeneous.ravel(),
             *sizes, np.asarray(geometry.meshColor)])
    return out


def fingerprint(name: str) -> dict[str, np.ndarray]:
    """The arrays (and JSON texts) of system `name`, keyed ``name/field``."""
    system = cq.load_system(name)
    model, scene, spec = system.model, system.scene, system.spec
    out = {
        "q0": system.q0,
        "joint_placements": np.stack([p.homogeneous for p in model.jointPlacements]),
        "inertias": np.stack([np.concatenate([[i.mass], i.lever, i.inertia.ravel()])
                              for i in model.inertias]),
        "limits": np.stack([model.lowerPositionLimit, model.upperPositionLimit]),
        "gravity": np.asarray(model.gravity.vector),
        "joint_names": np.array(list(model.names)),
        "contact_parameters": np.array([*system.stiffness, system.friction,
                                        system.detection_distance, system.u_bound]),
        "pairs": np.array([*system.pair_names, "|", *scene.environment_geometries,
                           "|", scene.object_geometry, scene.object_joint, spec.kind]),
        "settings": np.array(json.dumps({
            "mpc": asdict(spec.mpc), "contact": asdict(spec.contact),
            "reset_postures": spec.reset_postures, "reset_phases": dict(spec.reset_phases),
            "reset_period_steps": spec.reset_period_steps,
            "start_posture": spec.start_posture}, sort_keys=True, default=list)),
    }
    for kind, geometry_model in (("collision", scene.collision_model),
                                 ("visual", scene.visual_model)):
        for geometry, row in _geometries(geometry_model).items():
            out[f"{kind}:{geometry}"] = row
        out[f"{kind}_order"] = np.array([g.name for g in geometry_model.geometryObjects])
    rng = np.random.default_rng(20261224)
    for contacts in CONTACTS:
        contact_system = cq.load_system(name, contacts=contacts)
        action = make_model(contact_system)
        data = action.createData()
        q = contact_system.q0
        for k in range(STEPS):  # a short rollout from q0 under random inputs
            u = rng.uniform(-contact_system.u_bound, contact_system.u_bound, contact_system.nu)
            action.calc(data, q, u)
            out[f"{contacts}/{k}/u"], out[f"{contacts}/{k}/xnext"] = u, data.xnext.copy()
            q = data.xnext.copy()
    return {f"{name}/{key}": value for key, value in out.items()}


def main() -> None:
    out: dict[str, np.ndarray] = {}
    for name in cq.SYSTEM_NAMES:
        out.update(fingerprint(name))
    np.savez_compressed(HERE / "named_systems_baseline.npz", **out)
    print(f"wrote {len(out)} arrays")


if __name__ == "__main__":
    main()
