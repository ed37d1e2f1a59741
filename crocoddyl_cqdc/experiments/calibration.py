"""Calibration: the model's contact parameters identified from a torque plant's one-step transitions.

A transition is what the plant does over one MPC step ``h`` from a configuration
at rest under the model's input ``u``: the joint PD (eq. 24, no feed-forward)
tracks the commanded positions ``q_hand + u`` ramped over the step, as the
model's joint springs ``K_r (q + u - q+)`` assume. The states and inputs are
those the MPC met and chose in closed-loop runs of the system on that plant,
so the model is judged where it is used; the model is the MPC's (its joint
springs saturating at the actuator limit: `configure_model`). `fit` finds the
joint stiffness ``K_r``, the friction coefficient ``mu`` and the barrier's
``kappa`` that minimize the model's one-step prediction error of the object's
motion and the hand's (least squares in log space); `prediction_error`
measures it, on transitions of other seeds for the held-out figure.

``cqdc experiment calibration SYSTEM`` collects, fits and reports: one
``.npz`` of transitions per run seed as it goes (a rerun reuses them), then
``calibration.json`` (the parameters, the errors before and after, and those of the
model's own parameters under Coulomb's law, ``coulomb``) and ``calibration.md``.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..cli import options
from ..cli.checks import check_runs, make_folder
from ..cli.run import run_system
from ..control import JointTarget
from ..control.pd import JointPD, JointPDParams
from ..errors import UsageError
from ..planning import configure_model
from ..sim import CQDCPlant
from ..sim.engines import plant_class
from ..systems import System, load_system
from .run import RunConfig, execute

COULOMB_ITERATIONS = 3
"""The report's ``coulomb`` row: the model's own parameters with sliding pairs that touch
(`ActionModelCQDC.coulomb_iterations`, the designs' setting)."""


@dataclass(frozen=True)
class Transitions:
    """One-step transitions ``(q, u) -> q_next`` of a plant, ``seed`` the run each came from."""

    q: np.ndarray  # (N, nq)
    u: np.ndarray  # (N, nu)
    q_next: np.ndarray  # (N, nq)
    seed: np.ndarray  # (N,)

    def __len__(self) -> int:
        return len(self.q)

    def save(self, path: Path) -> None:
        np.savez(path, q=self.q, u=self.u, q_next=self.q_next, seed=self.seed)

    @classmethod
    def load(cls, path: Path) -> Transitions:
        with np.load(path) as data:
            return cls(data["q"], data["u"], data["q_next"], data["seed"])

    @classmethod
    def concatenate(cls, parts: list[Transitions]) -> Transitions:
        return cls(*(np.concatenate([getattr(p, name) for p in parts])
                     for name in ("q", "u", "q_next", "seed")))


@dataclass(frozen=True)
class ModelParameters:
    """The contact parameters calibration identifies: joint stiffness K_r [N m/rad] (every
    joint), friction coefficient mu and the barrier's kappa."""

    stiffness: float
    friction: float
    kappa: float

    NAMES = ("stiffness", "friction", "kappa")
    LOWER = (1.0, 0.01, 1.0)
    UPPER = (1e4, 3.0, 1e5)

    @classmethod
    def of(cls, system: System, kappa: float) -> ModelParameters:
        """The parameters ``system`` has now, with ``kappa``."""
        return cls(float(np.mean(system.stiffness)), float(system.friction), float(kappa))

    def apply(self, system: System) -> None:
        """Set the stiffness and friction on ``system`` (kappa belongs to the action model)."""
        system.stiffness = np.full(system.nu, self.stiffness)
        system.friction = self.friction

    def log(self) -> np.ndarray:
        return np.log([self.stiffness, self.friction, self.kappa])

    @classmethod
    def from_log(cls, values: np.ndarray) -> ModelParameters:
        return cls(*(float(v) for v in np.exp(values)))


def plan_inputs(config: RunConfig) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """The configurations the MPC planned from and the input it chose there, over one
    closed-loop run of ``config``; and the run's status."""
    states: list[np.ndarray] = []
    inputs: list[np.ndarray] = []
    last: Any = None

    def capture(obs: Any, plan: Any, target: Any) -> None:
        nonlocal last
        if plan is not last:  # a new plan: the MPC stepped
            last = plan
            states.append(np.array(plan.xs[0]))
            inputs.append(np.array(plan.u0))

    metrics = execute(config, on_tick=capture)
    return states, inputs, metrics["status"]


def plant_transitions(config: RunConfig, states: list[np.ndarray], inputs: list[np.ndarray],
                      h: float, pd: JointPDParams = JointPDParams(),
                      on_step: Callable[[int, Any, Any], None] | None = None) -> Transitions:
    """Each ``(q, u)`` stepped on ``config``'s torque plant: reset at ``q`` at rest, the
    joint PD (``pd``: free or contact prediction) tracking ``q_hand + (t / h) u`` for ``h``
    seconds (the PD's mass matrix and gravity from the plant, refreshed every 10 ms as in
    the loop). ``on_step(i, env, obs)`` sees every plant step of transition ``i``."""
    joint_pd = JointPD(pd)
    if joint_pd.needs_tactile:
        raise ValueError("plant_transitions: the PD's tactile prediction needs the loop's "
                         "sensing; use prediction 'free' or 'contact'")
    system = load_system(config.system, contacts=config.contacts)  # the scene's parameters
    hand_q, hand_v = system.hand_q, system.hand_v
    zero = np.zeros(system.nu)
    rows: list[np.ndarray] = []
    with plant_class(config.plant)(system, config.plant_settings(), seed=config.seed) as env:
        steps = int(round(h / env.dt))
        refresh = max(1, int(round(0.01 / env.dt)))
        for i, (q, u) in enumerate(zip(states, inputs)):
            obs = env.reset(q)
            target = JointTarget(0.0, q[hand_q].copy(), u / h, zero)
            for k in range(steps):
                if k % refresh == 0:
                    mass, gravity = env.hand_mass_matrix(), env.hand_gravity()
                blocked = env.blocked_directions(obs.q) if joint_pd.needs_contacts else None
                obs = env.step(joint_pd.torque(obs.q[hand_q], obs.v[hand_v], target,
                                               k * env.dt, mass, gravity, blocked))
                if on_step is not None:
                    on_step(i, env, obs)
            rows.append(env.state()[0])
    n = len(rows)
    return Transitions(np.array(states).reshape(n, -1), np.array(inputs).reshape(n, -1),
                       np.array(rows).reshape(n, -1), np.full(n, config.seed))


def collect(config: RunConfig, out: Path | None = None) -> Transitions:
    """The transitions of one run (`plan_inputs`, then `plant_transitions`); written to
    ``out`` (``.npz``) if given, and read from it if it exists."""
    if out is not None and out.exists():
        return Transitions.load(out)
    states, inputs, _ = plan_inputs(config)
    transitions = plant_transitions(config, states, inputs, config.mpc_config().h)
    if out is not None:
        transitions.save(out)
    return transitions


def _object_errors(system: System, q_pred: np.ndarray, q_true: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Per transition: the object's rotation error [rad] and position error [m] (zeros on
    a hinge) between two configurations."""
    oq = system.object_q
    if not system.free_object:
        return np.abs(q_pred[:, oq[0]] - q_true[:, oq[0]]), np.zeros(len(q_pred))
    position = np.linalg.norm(q_pred[:, oq[:3]] - q_true[:, oq[:3]], axis=1)
    rotation = np.empty(len(q_pred))
    for i, (a, b) in enumerate(zip(q_pred[:, oq[3:]], q_true[:, oq[3:]])):
        Ra = pin.Quaternion(*a[[3, 0, 1, 2]]).normalized().matrix()
        Rb = pin.Quaternion(*b[[3, 0, 1, 2]]).normalized().matrix()
        rotation[i] = np.linalg.norm(pin.log3(Ra.T @ Rb))
    return rotation, position


def predict(system: System, parameters: ModelParameters, data: Transitions, h: float,
            coulomb_iterations: int = 0) -> tuple[np.ndarray, int]:
    """The model's ``q_next`` for each transition with ``parameters`` (and
    `ActionModelCQDC.coulomb_iterations`), and how many steps it refused (predicted as no
    motion). ``system``'s parameters are restored after."""
    saved = ModelParameters.of(system, parameters.kappa)
    parameters.apply(system)
    try:
        plant = CQDCPlant(system, kappa=parameters.kappa, h=h)
        plant.model.coulomb_iterations = coulomb_iterations
        predicted = np.empty_like(data.q_next)
        refused = 0
        for i, (q, u) in enumerate(zip(data.q, data.u)):
            try:
                predicted[i] = plant.transition(q, u)
            except ValueError:
                predicted[i] = q
                refused += 1
    finally:
        saved.apply(system)
    return predicted, refused


@dataclass(frozen=True)
class Scales:
    """RMS of the plant's own motion over a set of transitions: the errors' units, so that
    1 is the error of predicting no motion."""

    rotation: float
    position: float
    hand: float

    @classmethod
    def of(cls, system: System, data: Transitions) -> Scales:
        rotation, position = _object_errors(system, data.q, data.q_next)
        hand = data.q_next[:, system.hand_q] - data.q[:, system.hand_q]
        return cls(float(np.sqrt(np.mean(rotation ** 2))) or 1.0,
                   float(np.sqrt(np.mean(position ** 2))) or 1.0,
                   float(np.sqrt(np.mean(hand ** 2))) or 1.0)


def residuals(system: System, parameters: ModelParameters, data: Transitions, h: float,
              scales: Scales) -> np.ndarray:
    """Per transition the object's rotation and position errors and the hand's joint errors,
    each in `scales` (the hand's weighted so that all 16 joints count as one term)."""
    predicted, _ = predict(system, parameters, data, h)
    rotation, position = _object_errors(system, predicted, data.q_next)
    hand = (predicted[:, system.hand_q] - data.q_next[:, system.hand_q]) / scales.hand
    parts = [rotation / scales.rotation, hand.ravel() / np.sqrt(system.nu)]
    if system.free_object:
        parts.append(position / scales.position)
    return np.concatenate(parts)


def prediction_error(system: System, parameters: ModelParameters, data: Transitions,
                     h: float, coulomb_iterations: int = 0) -> dict[str, float]:
    """The model's one-step errors on ``data``: RMS of the object's rotation [rad], position
    [m] and hand joints [rad]; each also relative to the plant's own motion (`Scales`: 1 is
    predicting no motion); the steps the model refused."""
    predicted, refused = predict(system, parameters, data, h, coulomb_iterations)
    rotation, position = _object_errors(system, predicted, data.q_next)
    hand = predicted[:, system.hand_q] - data.q_next[:, system.hand_q]
    scales = Scales.of(system, data)
    result = {"transitions": len(data), "refused": refused,
              "rotation_rms_rad": float(np.sqrt(np.mean(rotation ** 2))),
              "rotation_relative": float(np.sqrt(np.mean(rotation ** 2)) / scales.rotation),
              "rotation_median_rad": float(np.median(rotation)),
              "hand_rms_rad": float(np.sqrt(np.mean(hand ** 2))),
              "hand_relative": float(np.sqrt(np.mean(hand ** 2)) / scales.hand),
              "hand_median_rad": float(np.median(np.abs(hand)))}
    if system.free_object:
        result["position_rms_m"] = float(np.sqrt(np.mean(position ** 2)))
        result["position_relative"] = float(np.sqrt(np.mean(position ** 2)) / scales.position)
        result["position_median_m"] = float(np.median(position))
    return result


def fit(system: System, data: Transitions, h: float, start: ModelParameters,
        max_evaluations: int = 60) -> ModelParameters:
    """The parameters minimizing `residuals` on ``data`` from ``start``: scipy's bounded
    least squares in log space with forward differences, robust (soft L1 beyond one
    `Scales` unit): the few transitions where the plant's finger snaps to another
    configuration, far beyond its input, would otherwise decide it."""
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise ImportError('calibration needs scipy: pip install ".[calibration]"') from None
    scales = Scales.of(system, data)
    lower, upper = np.log(ModelParameters.LOWER), np.log(ModelParameters.UPPER)
    x0 = np.clip(start.log(), lower + 1e-9, upper - 1e-9)
    solution = least_squares(
        lambda x: residuals(system, ModelParameters.from_log(x), data, h, scales), x0,
        bounds=(lower, upper), diff_step=1e-2, x_scale=1.0, loss="soft_l1", f_scale=1.0,
        max_nfev=max_evaluations)
    return ModelParameters.from_log(solution.x)


# ----------------------------------------------------------------- command
def parents() -> list[argparse.ArgumentParser]:
    return [options.system("rotz_sphere"),
            options.out(None, "folder of the results (default runs/calibration-SYSTEM)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fit-seeds", type=options.seed_range, default=list(range(20)),
                        metavar="A-B", help="runs whose transitions are fitted (default 0-19)")
    parser.add_argument("--test-seeds", type=options.seed_range, default=list(range(100, 110)),
                        metavar="A-B", help="held-out runs (default 100-109)")
    parser.add_argument("--duration", type=options.positive_float, default=5.0,
                        help="seconds per run (default %(default)s)")
    parser.add_argument("--task", choices=("yaw", "goal"), default=None,
                        help="the runs' task (default: the system's)")


def main(args: argparse.Namespace) -> int:
    system_name = run_system(args, "rotz_sphere")
    out = args.out if args.out is not None else Path(f"runs/calibration-{Path(system_name).stem}")
    task = args.task or ("goal" if load_system(system_name).free_object else "yaw")
    configs = {seed: RunConfig(system=args.system, task=task, seed=seed,
                               duration=args.duration)
               for seed in [*args.fit_seeds, *args.test_seeds]}
    if set(args.fit_seeds) & set(args.test_seeds):
        raise UsageError("--fit-seeds and --test-seeds overlap: the held-out error needs "
                         "other runs")
    check_runs(configs.values())
    make_folder(out)
    parts = {seed: collect(config, out / f"transitions-seed{seed}.npz")
             for seed, config in configs.items()}
    system = load_system(args.system)
    mpc_config = configs[args.fit_seeds[0]].mpc_config()
    configure_model(system, mpc_config)  # the MPC's model: its springs saturate
    h = mpc_config.h
    train = Transitions.concatenate([parts[s] for s in args.fit_seeds])
    test = Transitions.concatenate([parts[s] for s in args.test_seeds])
    before = ModelParameters.of(system, mpc_config.kappa)
    after = fit(system, train, h, before)
    report = {"system": args.system, "task": task, "h": h,
              "fit_seeds": [args.fit_seeds[0], args.fit_seeds[-1]],
              "test_seeds": [args.test_seeds[0], args.test_seeds[-1]],
              "before": asdict(before), "after": asdict(after),
              "coulomb_iterations": COULOMB_ITERATIONS,
              **{f"{subset}_error": {
                  "before": prediction_error(system, before, data, h),
                  "after": prediction_error(system, after, data, h),
                  "coulomb": prediction_error(system, before, data, h, COULOMB_ITERATIONS)}
                 for subset, data in (("fit", train), ("test", test))}}
    (out / "calibration.json").write_text(json.dumps(report, indent=2))
    text = markdown(report)
    (out / "calibration.md").write_text(text)
    print(text, end="")
    print(f"wrote {out / 'calibration.json'}, calibration.md")
    return 0


def markdown(report: dict[str, Any]) -> str:
    """The parameters before and after, and the errors on the fitted and held-out runs."""
    lines = [f"Calibration of `{report['system']}` ({report['task']} runs; fitted on seeds "
             f"{report['fit_seeds'][0]}-{report['fit_seeds'][1]}, held out "
             f"{report['test_seeds'][0]}-{report['test_seeds'][1]})", "",
             "| | K_r [N m/rad] | mu | kappa |", "|---|---|---|---|"]
    for when in ("before", "after"):
        p = report[when]
        lines.append(f"| {when} | {p['stiffness']:.4g} | {p['friction']:.3g} | {p['kappa']:.4g} |")
    names = ["rotation_rms_rad", "rotation_relative", "rotation_median_rad", "hand_rms_rad",
             "hand_relative", "hand_median_rad"]
    if "position_rms_m" in report["test_error"]["before"]:
        names += ["position_rms_m", "position_relative", "position_median_m"]
    lines += ["", "| transitions | parameters | " + " | ".join(names) + " | refused |",
              "|---|---|" + "---|" * (len(names) + 1)]
    for subset in ("fit_error", "test_error"):
        for when in ("before", "after", "coulomb"):
            e = report[subset][when]
            lines.append(f"| {subset.split('_')[0]} ({e['transitions']}) | {when} | "
                         + " | ".join(f"{e[n]:.3g}" for n in names) + f" | {e['refused']} |")
    return "\n".join(lines) + "\n"
