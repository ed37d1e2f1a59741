"""`scripts/touching_reset.py`: a reset posture that touches the object, written as a scene."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import SCRIPTS, load_script

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.planning import default_hand_reference
from crocoddyl_cqdc.systems.postures import body_clearances

SCRIPT = SCRIPTS / "touching_reset.py"


@pytest.fixture(scope="module")
def script():
    return load_script("touching_reset")


def test_every_finger_ends_just_clear_and_the_scene_uses_it(script, tmp_path: Path) -> None:
    """0.5 mm: the authors' posture has bodies more than 5 mm inside the sphere; the moved one
    has every finger's nearest body within 0.05 mm of 0.5 mm clear, and the scene file it
    writes gives the MPC that posture as its reset reference."""
    system = cq.load_system("free_sphere")
    q = system.q0.copy()
    q[system.hand_idx_q] = system.hand_reset_posture
    assert min(body_clearances(system, q).values()) < -5e-3
    hand, clearances = script.touching_reset(system, 5e-4)
    for finger in ("index", "middle", "ring", "thumb"):
        nearest = min(v for k, v in clearances.items() if k.startswith(finger))
        assert nearest == pytest.approx(5e-4, abs=5e-5)
    out = tmp_path / "touching.toml"
    subprocess.run([sys.executable, str(SCRIPT), "free_sphere", "0.5", str(out)], check=True,
                   capture_output=True)
    moved = cq.load_system(str(out))
    reference = default_hand_reference(moved, 0.1)(moved.q0, np.zeros(2))[0]
    np.testing.assert_allclose(reference, hand, atol=1e-6)
