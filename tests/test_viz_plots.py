"""Plots: each writes a non-empty PNG and PDF with the expected axis labels."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from crocoddyl_cqdc.viz import plots


@pytest.fixture(autouse=True)
def _capture_labels(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    labels: list[str] = []
    save = plots._save

    def spy(fig: plt.Figure, folder: Path, name: str):
        for ax in fig.axes:
            labels.extend([ax.get_xlabel(), ax.get_ylabel()])
        return save(fig, folder, name)

    monkeypatch.setattr(plots, "_save", spy)
    return labels


def _written(paths: tuple[Path, Path]) -> None:
    png, pdf = paths
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 1000


def test_finger_gaiting(tmp_path: Path, _capture_labels: list[str]) -> None:
    t = np.arange(0.0, 5.0, 0.1)
    phi = np.stack([0.002 + 0.006 * (np.sin(t + k) > 0) for k in range(4)], axis=1)
    _written(plots.finger_gaiting(tmp_path, t, phi, 0.3 * t))
    assert "time [s]" in _capture_labels and "object yaw [rad] (black line)" in _capture_labels


def test_kappa_study(tmp_path: Path, _capture_labels: list[str]) -> None:
    yaws = {kappa: np.linspace(0, 1, 50) * kappa / 100 for kappa in (10, 100, 1000)}
    _written(plots.kappa_study(tmp_path, yaws))
    assert {"MPC iteration", "object yaw [rad]"} <= set(_capture_labels)


def test_controller_table(tmp_path: Path, _capture_labels: list[str]) -> None:
    paper = {"contact": {"slippage": 3.26, "rotation_speed": 0.30, "joint_speed": 0.93},
             "ff-torque": {"slippage": 9.47, "rotation_speed": 0.85, "joint_speed": 1.17}}
    results = {c: {m: (v, 0.1 * v) for m, v in d.items()} for c, d in paper.items()}
    _written(plots.controller_table(tmp_path, results, paper=paper))
    assert "rotation speed [rad/s]" in _capture_labels


def test_tracking_errors(tmp_path: Path, _capture_labels: list[str]) -> None:
    t = np.linspace(0, 5, 60)
    _written(plots.tracking_errors(tmp_path, t, np.abs(np.sin(t)), 1e-3 * t, [(1.0, 1.5)]))
    assert {"orientation error [rad]", "position error [mm]", "time [s]"} <= set(_capture_labels)


def test_robustness(tmp_path: Path, _capture_labels: list[str]) -> None:
    levels = np.arange(5)
    rng = np.random.default_rng(0)
    panels = {"orientation error [rad]": {"ours": rng.random((5, 10)), "open loop": rng.random((5, 10))}}
    _written(plots.robustness(tmp_path, levels, panels))
    assert "orientation error [rad]" in _capture_labels
