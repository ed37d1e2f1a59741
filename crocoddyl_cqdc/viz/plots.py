"""Figures of the paper's Sec. IV from plain arrays (matplotlib, Agg backend).

Every function writes ``<folder>/<name>.png`` and ``.pdf`` and returns the
two paths:

- `finger_gaiting`: contact per finger (``phi < 3 mm``) shaded over time, the
  object's yaw on a twin axis (Fig. 6);
- `kappa_study`: object yaw over MPC iterations per kappa, warmer colours for
  smaller kappa (Fig. 5);
- `controller_table`: Table I as grouped bars with error bars per metric,
  optional paper values as markers;
- `tracking_errors`: orientation [rad] and position [m] errors over time for
  the free sphere, optional disturbance windows shaded;
- `robustness`: error vs disturbance level, mean and +-half-std band per
  controller (Fig. 7).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..metrics import CONTACT_THRESHOLD  # noqa: E402
from ..systems.allegro import FINGERS  # noqa: E402

FINGER_COLORS = dict(zip(FINGERS, ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e"), strict=True))


def _save(fig: plt.Figure, folder: Path | str, name: str) -> tuple[Path, Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = folder / f"{name}.png", folder / f"{name}.pdf"
    fig.savefig(paths[0], dpi=150, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    plt.close(fig)
    return paths


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in `mask` as (first, last + 1) index pairs."""
    padded = np.concatenate([[False], mask, [False]]).astype(int)
    change = np.flatnonzero(np.diff(padded))
    return list(zip(change[::2], change[1::2], strict=True))


def finger_gaiting(folder: Path | str, times: np.ndarray, phi: np.ndarray, yaw: np.ndarray,
                   labels: Sequence[str] = FINGERS, threshold: float = CONTACT_THRESHOLD,
                   name: str = "finger_gaiting", title: str | None = None) -> tuple[Path, Path]:
    """Fig. 6: a row per finger shaded where ``phi < threshold``, yaw [rad] on a twin axis.

    `times` (T,) [s], `phi` (T, n) signed distances [m] per finger (columns
    in the order of `labels`), `yaw` (T,) object yaw [rad].
    """
    times, phi, yaw = np.asarray(times, float), np.asarray(phi, float), np.asarray(yaw, float)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    edges = np.append(times, times[-1] + (times[-1] - times[-2] if len(times) > 1 else 1.0))
    for row, label in enumerate(labels):
        color = FINGER_COLORS.get(label, f"C{row}")
        for first, end in _spans(phi[:, row] < threshold):
            ax.axvspan(edges[first], edges[end], ymin=(row + 0.1) / len(labels),
                       ymax=(row + 0.9) / len(labels), color=color, alpha=0.6, lw=0)
    ax.set_ylim(0, len(labels))
    ax.set_yticks(np.arange(len(labels)) + 0.5, labels)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"finger in contact\n(shaded: phi < {1e3 * threshold:g} mm)")
    twin = ax.twinx()
    twin.plot(times, yaw, color="k", lw=1.8, label="object yaw")
    twin.set_ylabel("object yaw [rad] (black line)")
    ax.set_title(title or "Finger gaiting")
    return _save(fig, folder, name)


def kappa_study(folder: Path | str, yaws: Mapping[float, np.ndarray],
                iterations: np.ndarray | None = None, reference: np.ndarray | None = None,
                name: str = "kappa_study") -> tuple[Path, Path]:
    """Fig. 5: object yaw [rad] over MPC iterations, one curve per kappa.

    `yaws` maps kappa to a (K,) yaw array; warmer colours are smaller kappa.
    `reference` (K,), optional, the commanded yaw (dashed).
    """
    kappas = sorted(yaws)
    cmap = plt.get_cmap("turbo_r")  # no pale middle, unlike coolwarm
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, kappa in enumerate(kappas):
        yaw = np.asarray(yaws[kappa], float)
        x = np.arange(len(yaw)) if iterations is None else np.asarray(iterations)[:len(yaw)]
        color = cmap(0.08 + 0.84 * k / max(len(kappas) - 1, 1))
        ax.plot(x, yaw, color=color, lw=1.8, label=f"kappa = {kappa:g}")
    if reference is not None:
        ax.plot(np.arange(len(reference)) if iterations is None else iterations, reference,
                "k--", lw=1, label="commanded")
    ax.set_xlabel("MPC iteration")
    ax.set_ylabel("object yaw [rad]")
    ax.set_title("Yaw over MPC iterations per barrier weight kappa\n(warmer = smaller kappa)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, folder, name)


TABLE_METRICS = {
    "slippage": "average slippage [x 1e-3]",
    "rotation_speed": "rotation speed [rad/s]",
    "joint_speed": "joint speed [rad/s]",
}




def controller_table(folder: Path | str, results: Mapping[str, Mapping[str, tuple[float, float]]],
                     paper: Mapping[str, Mapping[str, float]] | None = None,
                     metrics: Mapping[str, str] = TABLE_METRICS,
                     name: str = "controller_table") -> tuple[Path, Path]:
    """Table I as bars: one panel per metric, a bar (mean, error bar std) per controller.

    `results[controller][metric] = (mean, std)`; `paper[controller][metric]`
    (optional) is drawn as a black diamond. `metrics` maps metric keys to
    axis labels with units.
    """
    controllers = list(results)
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.4 * len(metrics), 3.4))
    axes = np.atleast_1d(axes)
    x = np.arange(len(controllers))
    for ax, (metric, label) in zip(axes, metrics.items(), strict=True):
        means = [results[c].get(metric, (np.nan, np.nan))[0] for c in controllers]
        stds = [results[c].get(metric, (np.nan, np.nan))[1] for c in controllers]
        ax.bar(x, means, yerr=stds, capsize=4, color=[f"C{i}" for i in x], alpha=0.8,
               label="this run (mean +- std)")
        if paper is not None:
            values = [paper.get(c, {}).get(metric, np.nan) for c in controllers]
            ax.plot(x, values, "kD", ms=6, label="paper")
        ax.set_xticks(x, controllers, rotation=20, ha="right")
        ax.set_ylabel(label)
        ax.set_title(label.split(" [")[0])
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Controllers compared (Table I)")
    fig.tight_layout()
    return _save(fig, folder, name)


def tracking_errors(folder: Path | str, times: np.ndarray, orientation_error: np.ndarray,
                    position_error: np.ndarray,
                    disturbances: Sequence[tuple[float, float]] = (),
                    name: str = "tracking_errors", title: str | None = None) -> tuple[Path, Path]:
    """Free sphere: orientation error [rad] and position error [m] over time [s].

    `disturbances`: (start, end) windows [s] shaded in grey.
    """
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True)
    top.plot(times, orientation_error, color="C0", lw=1.6)
    top.set_ylabel("orientation error [rad]")
    bottom.plot(times, 1e3 * np.asarray(position_error, float), color="C1", lw=1.6)
    bottom.set_ylabel("position error [mm]")
    bottom.set_xlabel("time [s]")
    for ax in (top, bottom):
        for k, (start, end) in enumerate(disturbances):
            ax.axvspan(start, end, color="0.6", alpha=0.3, lw=0,
                       label="disturbance" if k == 0 else None)
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    if disturbances:
        top.legend(loc="upper right", fontsize=8)
    top.set_title(title or "Free sphere: tracking errors")
    return _save(fig, folder, name)


def robustness(folder: Path | str, levels: np.ndarray,
               panels: Mapping[str, Mapping[str, np.ndarray]],
               level_label: str = "disturbance amplitude [multiples of sigma]",
               name: str = "robustness") -> tuple[Path, Path]:
    """Fig. 7: error vs disturbance level, mean line and +-half-std band per controller.

    `panels[error label][controller]` is (n_levels, n_trials) errors at
    `levels` (n_levels,); one panel per error label, e.g.
    ``{"orientation error [rad]": {...}, "position error [m]": {...}}``.
    """
    levels = np.asarray(levels, float)
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8))
    axes = np.atleast_1d(axes)
    for ax, (label, errors) in zip(axes, panels.items(), strict=True):
        for k, (controller, values) in enumerate(errors.items()):
            values = np.asarray(values, float).reshape(len(levels), -1)
            mean, half = np.nanmean(values, axis=1), 0.5 * np.nanstd(values, axis=1)
            ax.plot(levels, mean, "o-", color=f"C{k}", lw=1.8, ms=4, label=controller)
            ax.fill_between(levels, mean - half, mean + half, color=f"C{k}", alpha=0.25, lw=0)
        ax.set_xlabel(level_label)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Robustness: mean over trials (line), +- half std (band)")
    fig.tight_layout()
    return _save(fig, folder, name)


def drop_rates(folder: Path | str, rates: Mapping[str, tuple[Sequence[float], Sequence[float]]],
               level_label: str = "disturbance level", name: str = "dropped") -> tuple[Path, Path]:
    """The fraction of trials that dropped the object, per level, one line per controller.

    `rates[controller] = (levels, fractions)`.
    """
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for k, (controller, (levels, fractions)) in enumerate(rates.items()):
        ax.plot(levels, fractions, "o-", color=f"C{k}", label=controller)
    ax.set_xlabel(level_label)
    ax.set_ylabel("dropped (fraction of trials)")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, folder, name)
