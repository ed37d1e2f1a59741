"""The `cqdc` command as a user meets it: help, one-line errors before any folder, a short run."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from crocoddyl_cqdc.cli.command import build_parser, main
from crocoddyl_cqdc.systems import SCENE_NAMES, SYSTEM_NAMES

REQUIRED = ("rotation_speed_rad_s", "avg_slippage", "avg_joint_speed_rad_s", "contact_events",
            "mpc_solve_ms", "peak_torque_nm", "realtime_factor", "status")


def cqdc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    # -P: the source tree (the cwd of pytest) must not shadow the installed package.
    return subprocess.run([sys.executable, "-P", "-m", "crocoddyl_cqdc.cli", *args], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


def one_line_error(code: int, stderr: str) -> str:
    """The single stderr line of a usage error (exit status 2, no traceback)."""
    assert code == 2, stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("cqdc: error: ")
    return lines[0]


def _parsers(parser: argparse.ArgumentParser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


@pytest.mark.parametrize("command", [[], ["run"], ["demo"], ["view"], ["systems"], ["bench"],
                                     ["experiment"], ["experiment", "table1"],
                                     ["experiment", "kappa"], ["experiment", "gaiting"],
                                     ["experiment", "complex"], ["experiment", "robustness"],
                                     ["experiment", "engines"],
                                     ["scene"], ["scene", "check"]])
def test_every_subcommand_has_help(command: list[str]) -> None:
    result = cqdc(*command, "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: cqdc" in result.stdout


def test_every_option_has_a_help_text() -> None:
    missing = [f"{parser.prog} {action.dest}" for parser in _parsers(build_parser())
               for action in parser._actions
               if not isinstance(action, argparse._HelpAction) and not action.help]
    assert not missing


def test_demo_help_gives_the_demos_folder(capsys) -> None:
    assert main(["demo", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "(default runs/demo-SYSTEM)" in help_text


@pytest.mark.parametrize("args, names", [
    (["run", "rotz_banana"], SYSTEM_NAMES),
    (["run", "rotz_sphere", "--controller", "pid"], ("contact", "ff-pos")),
    (["run", "rotz_sphere", "--plant", "gazebo"], ("pybullet", "mujoco", "cqdc")),
    (["demo", "cube"], ("rotz_cuboid",)),
    (["experiment", "fig9"], ("table1", "kappa", "gaiting", "complex", "robustness")),
    (["experiment", "table1", "--controllers", "pid"], ("ff-torque",)),
    (["experiment", "table1", "--plants", "gazebo"], ("pybullet", "mujoco", "drake")),
    (["experiment", "engines", "--plants", "cqdc"], ("pybullet", "mujoco", "drake")),
    (["experiment", "engines", "--tasks", "spin"], ("yaw", "goal")),
    (["run", "rotz_sphere", "--set", "wqd=5"], ("w_qd",)),
    (["run", "rotz_sphere", "--set", "w_qd"], ("NAME=VALUE",)),
    (["run", "free_sphere", "--mpc", "th_stp=1"], ("th_stop",)),
    (["run", "free_sphere", "--mpc", "th_stop=-1"], ("MPCConfig.th_stop",)),
    (["run", "free_sphere", "--mpc", "iterations"], ("NAME=VALUE",)),
    (["run", "free_sphere", "--plant-set", "dampin=1"], ("free_object_damping",)),
    (["run", "rotz_sphere", "--pd-set", "stik=true"], ("stick", "prediction")),
    (["run", "rotz_sphere", "--design", "fastest"], ("saturated+coulomb_pd", "default")),
])
def test_unknown_names_are_one_line_errors(args: list[str], names: tuple[str, ...]) -> None:
    result = cqdc(*args)
    line = one_line_error(result.returncode, result.stderr)
    assert all(name in line for name in names), line


@pytest.mark.parametrize("args, says", [
    (["run", "rotz_sphere", "--set", "w_qd=-5"], "w_qd must be >= 0"),
    (["run", "rotz_sphere", "--set", "w_qd=abc"], "--set w_qd wants a number"),
    (["run", "rotz_sphere", "--controller", "ff-torque", "--set", "dt=abc"], "has none"),
    (["run", "rotz_sphere", "--set", "qd_reference=sideways"], "setpoint"),
    (["run", "rotz_sphere", "--mpc", "iterations=0"], "MPCConfig.iterations"),
    (["run", "rotz_sphere", "--mpc", "iterations=two"], "--mpc iterations wants an integer"),
    (["run", "free_sphere", "--plant-set", "free_object_damping=-1"], "must be >= 0"),
    (["run", "rotz_sphere", "--pd-set", "stick=sometimes"], "--pd-set stick wants"),
    (["run", "rotz_sphere", "--pd-set", "contact_force=-1"], "contact_force must be positive"),
    (["run", "free_sphere", "--plant", "cqdc", "--plant-set", "torque_limit=1"], "has none"),
    (["run", "rotz_sphere", "--seed", "-1"], "--seed"),
    (["run", "rotz_sphere", "--duration", "0"], "--duration"),
    (["run", "rotz_sphere", "--duration", "nan"], "--duration"),
    (["run", "rotz_sphere", "--rate", "inf"], "--rate"),
    (["run", "rotz_sphere", "--task", "spin"], "goal"),
    (["run", "rotz_sphere", "--task", "goal"], "needs a free object"),
    (["demo", "free_sphere", "--plant", "gazebo"], "cqdc"),
    (["experiment", "table1", "--seeds", "0"], "--seeds"),
    (["experiment", "table1", "--variants", "mass x3"], "mass x2"),
    (["experiment", "table1", "--workers", "0"], "--workers"),
    (["experiment", "table1", "--torque-limit", "-1"], "--torque-limit"),
    (["experiment", "kappa", "--steps", "0"], "--steps"),
    (["experiment", "gaiting", "--systems", "rotz_banana"], "free_sphere"),
    (["experiment", "gaiting", "--controller", "pid"], "contact"),
    (["experiment", "complex", "--tasks", "juggle"], "valve"),
    (["experiment", "complex", "--valve-duration", "0"], "--valve-duration"),
    (["experiment", "robustness", "--levels", "-0.1"], "--levels"),
    (["experiment", "robustness", "--noise-target", "nobody"], "mpc"),
])
def test_bad_values_are_one_line_errors_before_any_folder(tmp_path: Path, capsys,
                                                          args: list[str], says: str) -> None:
    out = tmp_path / "out"
    code = main([*args, "--out", str(out)])
    line = one_line_error(code, capsys.readouterr().err)
    assert says in line
    assert not out.exists()


@pytest.mark.parametrize("command", [["run", "rotz_sphere"], ["demo"],
                                     ["experiment", "table1"], ["experiment", "kappa"],
                                     ["experiment", "gaiting"], ["experiment", "complex"],
                                     ["experiment", "robustness"], ["experiment", "engines"]])
def test_out_must_be_a_folder_one_can_create(tmp_path: Path, capsys, command: list[str]) -> None:
    file = tmp_path / "file"
    file.write_text("")
    line = one_line_error(main([*command, "--out", str(file)]), capsys.readouterr().err)
    assert "not a folder" in line
    for place in ("/proc/cqdc-test", "/sys/cqdc-test"):
        line = one_line_error(main([*command, "--out", place]), capsys.readouterr().err)
        assert f"cannot create the folder {place}" in line


def test_bad_values_are_one_line_errors_from_the_console(tmp_path: Path) -> None:
    """Through ``python -m crocoddyl_cqdc.cli`` (the console script's ``main``) too."""
    out = tmp_path / "out"
    result = cqdc("run", "rotz_sphere", "--set", "w_qd=-5", "--out", str(out))
    assert "w_qd" in one_line_error(result.returncode, result.stderr)
    assert not out.exists()
    result = cqdc("run", "rotz_sphere", "--out", "/proc/cqdc-test")
    assert "/proc/cqdc-test" in one_line_error(result.returncode, result.stderr)


def test_importing_the_pybullet_plant_prints_nothing() -> None:
    """PyBullet's ``pybullet build time`` line would break progress bars (once per worker)."""
    pytest.importorskip("pybullet")
    result = subprocess.run([sys.executable, "-P", "-c", "import crocoddyl_cqdc.sim.bullet"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""  # PyBullet prints it on stderr


def test_systems_lists_objects_sizes_masses_and_mpc() -> None:
    result = cqdc("systems")
    assert result.returncode == 0
    text = result.stdout
    assert "free_sphere: Free, nq = 23, nv = 22, nu = 16" in text
    assert "friction 1" in text
    assert "object: sphere, radius 0.06 m, mass 1 kg" in text
    assert "object: box, half-sizes 0.035 x 0.035 x 0.035 m, mass 1 kg" in text
    assert "object: capsule, radius 0.02 m, length 0.2 m" in text
    assert text.count("MPC: horizon=10, h=0.1, kappa=100.0, iterations=") == len(SCENE_NAMES)
    assert "hex_prism: RotZ" in text and "convex mesh, 12 vertices" in text
    assert "iterations=2" in text and "th_stop=500.0" in text  # the free sphere's own


def test_run_writes_metrics_and_series(tmp_path: Path) -> None:
    result = cqdc("run", "rotz_sphere", "--duration", "0.3", "--pd-prediction", "contact",
                  "--pd-set", "contact_gap=0.002",
                  "--mpc", "iterations=2", "--plant-set", "joint_damping=0.01",
                  "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr[-2000:]
    assert "rotation speed" in result.stdout and "real-time factor" in result.stdout
    assert "pybullet build time" not in result.stdout
    if metrics_kernel := json.loads((tmp_path / "run" / "metrics.json").read_text())["blas_kernel"]:
        assert re.search(rf"BLAS kernel\s+{metrics_kernel} ", result.stdout)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert all(key in metrics for key in REQUIRED)
    assert metrics["config"]["pd"]["prediction"] == "contact"
    assert metrics["config"]["pd"]["contact_gap"] == 0.002
    assert metrics["config"]["bullet"]["joint_damping"] == 0.01
    assert metrics["config"]["mpc"]["iterations"] == 2 and metrics["mpc_config"]["iterations"] == 2
    assert metrics["mpc_config"]["horizon"] == 10 and metrics["mpc_config"]["th_stop"] is None
    # the controller's parameters as run: the plant's torque limit, the sphere's paper form
    assert metrics["controller_params"]["torque_limit"] == 0.7
    assert metrics["controller_params"]["qd_anchor"] is False
    assert "controller settings" not in result.stdout  # the sphere runs the defaults
    assert re.search(r"joint PD settings\s+prediction=contact, contact_gap=0.002", result.stdout)
    assert 1.0 <= metrics["mpc_iterations"]["mean"] <= metrics["mpc_iterations"]["max"] <= 2.0
    assert set(metrics["mpc_solve_ms"]) == {"p50", "p95"}
    assert "blas_kernel" in metrics  # what the run repeats bit for bit on
    assert (tmp_path / "run" / "timeseries.npy").stat().st_size > 0


def test_a_design_is_run_by_name_with_the_options_over_it() -> None:
    """``--design``: its MPC, contact-controller and PD settings, each option's fields
    over them; the default design leaves the run as the options give it."""
    from crocoddyl_cqdc.cli.command import build_parser
    from crocoddyl_cqdc.cli.run import run_config
    from crocoddyl_cqdc.control import ContactControllerParams, JointPDParams
    from crocoddyl_cqdc.experiments.designs import COULOMB_PD

    def config(*args: str):
        parsed = build_parser().parse_args(["run", *args])
        return run_config(parsed)

    plain = config("rotz_valve")
    assert plain.pd == JointPDParams() and plain.contact is None and plain.mpc is None
    shared = config("rotz_valve", "--design", "saturated+coulomb_pd+shared_contact")
    assert shared.pd == COULOMB_PD
    assert shared.contact == ContactControllerParams()  # not the valve's own settings
    assert shared.contact_params() != plain.contact_params()
    over = config("rotz_valve", "--design", "saturated+coulomb_pd+shared_contact",
                  "--pd-set", "stick=false", "--set", "w_F=0.01", "--mpc", "iterations=2")
    assert over.pd.stick is False and over.pd.prediction == "tactile"
    assert over.contact.w_F == 0.01 and over.contact.qd_anchor is False
    assert over.mpc.iterations == 2 and over.mpc.actuator_limit == shared.mpc.actuator_limit
    assert config("free_sphere", "--design", "saturated+frictionless_table"
                  ).mpc_config().environment_friction is False


def test_run_prints_the_valves_own_controller_settings(tmp_path: Path) -> None:
    result = cqdc("run", "rotz_valve", "--duration", "0.2", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(r"controller settings\s+qd_reference=setpoint, qd_anchor=True", result.stdout)


def test_view_without_a_replay_is_a_usage_error(tmp_path: Path) -> None:
    result = cqdc("view", str(tmp_path))
    assert "no replay.html" in one_line_error(result.returncode, result.stderr)


@pytest.mark.parametrize("task, expected", [(["--task=yaw"], "yaw"), (["--task", "yaw"], "yaw"),
                                            ([], "goal")])
def test_demo_on_the_free_sphere_defaults_to_the_goal_task(tmp_path: Path, task: list[str],
                                                          expected: str) -> None:
    """An explicit task is kept in either spelling (``--task=yaw`` was turned into goal); the
    printout has the rotation speed on the yaw task only, the goal's errors on both."""
    result = cqdc("demo", "free_sphere", *task, "--plant", "cqdc", "--duration", "0.2",
                  "--out", str(tmp_path / "demo"))
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads((tmp_path / "demo" / "metrics.json").read_text())
    assert metrics["config"]["task"] == expected
    assert ("rotation speed" in result.stdout) == (expected == "yaw")
    assert "orientation error" in result.stdout and "position error" in result.stdout
