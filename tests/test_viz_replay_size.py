"""A 10 s run at 100 Hz with every layer drawn stays under 5 MB, meshes embedded once."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.viz import write_replay
from crocoddyl_cqdc.viz.replay import keep_samples
from crocoddyl_cqdc.viz.scene import contact_points


def test_ten_seconds_under_five_megabytes(tmp_path: Path) -> None:
    system = cq.load_system("rotz_sphere")
    times = np.arange(0.0, 10.0, 0.01)
    qs = np.tile(system.q0, (len(times), 1))
    qs[:, system.object_q[0]] = 0.8 * times
    points = np.array([contact_points(system, q) for q in qs])
    forces = np.ones_like(points)
    plans = np.stack([qs, qs], axis=1)
    page = write_replay(system, qs, times, tmp_path / "replay.html", contact_points=points,
                        forces=forces, planned_forces=forces, plans=plans, targets=times)
    text = page.read_text()
    assert page.stat().st_size < 5e6, page.stat().st_size
    assert "animator.seek(time)" in text  # the ?t= seek script
    assert len(keep_samples(times, 25.0)) == 251


def test_keep_samples_keeps_sparse_ones() -> None:
    times = np.array([0.0, 0.01, 0.02, 0.05, 0.2, 0.21])
    assert keep_samples(times, 25.0).tolist() == [0, 3, 4, 5]
    assert keep_samples(times, None).tolist() == list(range(6))
