"""The robustness study (Fig. 7) and the trials engine under it: definitions, statistics,
determinism across 1 and 2 local workers and Ray, resuming after SIGKILL and SIGINT,
failures recorded as data. Trials here are tiny (4 MPC steps = 0.2 s simulated)."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from crocoddyl_cqdc.experiments import robustness as rb
from crocoddyl_cqdc.experiments import table1
from crocoddyl_cqdc.experiments.run import RunConfig
from crocoddyl_cqdc.systems import SPECS
from crocoddyl_cqdc.experiments.trials import (TRIALS_FILE, Trial, fingerprint, latest_records,
                                              read_records, run_trials)

ROOT = Path(__file__).resolve().parents[1]
VOLATILE = ("wall_s", "cpu_s", "realtime_factor", "mpc_solve_ms")
"""Fields of a record that measure the machine, not the trial."""
TINY = dict(levels=(0.1, 0.5), trials=2, controllers=("contact", "open-loop"), steps=4)


def _stable(records: list[dict]) -> dict[str, dict]:
    return {r["key"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in records}


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-P", "-m", "crocoddyl_cqdc.cli", "experiment", "robustness", *args]


def _tiny_args(out: Path, workers: int = 2) -> list[str]:
    return ["--levels", "0.1", "0.5", "--trials", "2", "--steps", "4",
            "--workers", str(workers), "--out", str(out)]


# ----------------------------------------------------------------- definitions
def test_trials_map_levels_to_disturbance_noise_steps_and_seeds():
    trials = rb.make_trials((0.1, 0.3), 3, ("contact", "open-loop"), steps=40, seed=7)
    assert len(trials) == 2 * 3 * 2
    assert len({t.key for t in trials}) == len(trials)
    for t in trials:
        c = t.config
        assert c.system == "free_sphere" and c.plant == "pybullet" and c.task == "yaw"
        assert c.euler_disturbance == t.labels["level"]
        assert c.measurement_noise == pytest.approx(t.labels["level"] / 0.1)
        assert c.duration == pytest.approx(40 * 0.05)  # 40 MPC steps at 20 Hz
        assert c.seed == 7 + t.labels["trial"]  # common random numbers across levels, controllers
        assert c.mpc == SPECS["free_sphere"].mpc and c.mpc.nthreads == 1
    only = rb.make_trials((0.4,), 1, ("contact",), perturbation="disturbance")[0].config
    assert (only.euler_disturbance, only.measurement_noise) == (0.4, 0.0)
    only = rb.make_trials((0.4,), 1, ("contact",), perturbation="noise", task="goal")[0].config
    assert only.euler_disturbance == 0.0 and only.measurement_noise == pytest.approx(4.0)
    assert only.task == "goal"
    with pytest.raises(ValueError, match="perturbation"):
        rb.make_trials((0.1,), 1, ("contact",), perturbation="wind")


def test_trials_take_a_plan_plant_design_and_the_command_names_it():
    """``--design`` applies a design of `experiments.designs` to every trial (its MPC fields
    and hand bodies), and the summary's command line names it, and the hand bodies."""
    (plain,) = rb.make_trials((0.1,), 1, ("contact",))
    (touch,) = rb.make_trials((0.1,), 1, ("contact",), design="whole_hand+touch")
    assert plain.config.contacts == "fingertips" and not plain.config.mpc.touch_references
    assert touch.config.contacts == "whole_hand" and touch.config.mpc.touch_references
    assert touch.config.mpc.nthreads == 1 and touch.config.seed == plain.config.seed
    study = {"task": "yaw", "steps": 4, "design": "whole_hand+touch", "contacts": "whole_hand"}
    cells = {"contact": [{"level": 0.1, "trials": 1}]}
    line = rb.command({"study": study, "controllers": cells})
    assert "--design whole_hand+touch" in line and "--contacts whole_hand" in line
    assert "--design" not in rb.command({"study": {**study, "design": "default",
                                                   "contacts": "fingertips"}, "controllers": cells})


def _record(controller, level, trial, rot, pos, status="ok", pos_max=None):
    record = {"key": rb.trial_key(controller, level, trial), "controller": controller,
              "level": level, "trial": trial, "seed": trial, "status": status, "wall_s": 1.0}
    if rot is not None:
        record["orientation_error_rad"] = {"mean": rot, "final": 2 * rot, "max": 3 * rot}
        record["position_error_m"] = {"mean": pos, "final": pos,
                                      "max": pos if pos_max is None else pos_max}
    return record


def test_summary_statistics_drops_errors_and_order_independence():
    records = [_record("contact", 0.1, 0, 0.1, 0.001), _record("contact", 0.1, 1, 0.3, 0.003),
               _record("contact", 0.1, 2, None, None, status="error"),
               _record("contact", 0.2, 0, 0.5, 0.01, status="diverged", pos_max=0.12),
               _record("open-loop", 0.1, 0, 1.0, 0.02, pos_max=0.031)]
    summary = rb.summarize(records)
    row = summary["contact"][0]
    assert row["level"] == 0.1 and row["trials"] == 3 and row["errors"] == 1
    assert row["measured"] == 2 and row["dropped"] == 0 and row["drop_rate"] == 0.0
    assert row["orientation_error_rad"]["mean"] == pytest.approx(0.2)
    assert row["orientation_error_rad"]["std"] == pytest.approx(0.1)  # population std
    assert row["final_orientation_error_rad"]["mean"] == pytest.approx(0.4)
    assert row["position_error_m"]["mean"] == pytest.approx(0.002)
    assert summary["contact"][1]["ended_early"] == 1 and summary["contact"][1]["dropped"] == 1
    assert summary["open-loop"][0]["dropped"] == 1  # 31 mm > 30 mm from the start
    assert rb.summarize(records, drop_distance=0.05)["open-loop"][0]["dropped"] == 0
    left = _record("contact", 0.2, 1, 0.5, 0.01, status="diverged", pos_max=0.101)
    left["reason"] = "simulation diverged: object 0.101 m from its start (bound 0.1 m) at t = 1 s"
    assert rb.is_dropped(left, drop_distance=0.5)  # the plant stopped it: dropped at any bound
    assert rb.is_dropped(_record("contact", 0.2, 1, None, None, status="error")) is None
    shuffled = records[:]
    random.Random(3).shuffle(shuffled)
    assert rb.summarize(shuffled) == summary


def test_an_early_end_holds_its_last_error_for_the_rest_of_the_steps():
    record = _record("contact", 0.3, 0, 0.5, 0.01, status="diverged")  # final rot 1.0
    record["simulated_s"] = 1.0  # 20 of 40 MPC steps
    assert rb.held_mean(record, "orientation_error_rad", 40) == pytest.approx(0.75)
    assert rb.held_mean(record, "orientation_error_rad", 20) == pytest.approx(0.5)  # ran all
    assert rb.held_mean(record, "orientation_error_rad", None) == 0.5
    row = rb.summarize([record], steps=40)["contact"][0]
    assert row["orientation_error_rad"]["mean"] == pytest.approx(0.75)
    assert row["orientation_error_rad_ran"]["mean"] == pytest.approx(0.5)


# ---------------------------------------------------------------- the engine
def test_failing_trial_is_recorded_and_not_rerun(tmp_path):
    bad = Trial("bad", RunConfig(system="free_sphere", controller="no-such-controller"),
                {"controller": "x"})
    seen = []
    records = run_trials([bad], tmp_path, workers=1, on_record=seen.append)
    assert records[0]["status"] == "error" and "no-such-controller" in records[0]["reason"]
    assert "traceback" in records[0] and records[0]["wall_s"] >= 0
    assert len(seen) == 1
    run_trials([bad], tmp_path, workers=1, on_record=seen.append)
    assert len(seen) == 1  # finished (even as an error): skipped on rerun
    run_trials([bad], tmp_path, workers=1, on_record=seen.append, retry_errors=True)
    assert len(seen) == 2
    with (tmp_path / TRIALS_FILE).open("a") as file:
        file.write('{"key": "torn", "sta')  # a record torn by a kill
    assert [r["key"] for r in read_records(tmp_path)] == ["bad", "bad"]
    run_trials([bad], tmp_path, workers=1, retry_errors=True)
    assert [r["key"] for r in read_records(tmp_path)] == ["bad", "bad", "bad"]
    with pytest.raises(ValueError, match="unique"):
        run_trials([bad, bad], tmp_path)


def crash_on_seed_99(metrics):
    """A `summarize` that kills its worker process (a stand-in for a crash in C++)."""
    if metrics["config"]["seed"] == 99:
        os._exit(3)
    return rb.summarize_run(metrics)


def test_worker_crash_is_recorded_and_the_rest_finish(tmp_path):
    trials = [Trial(f"t{seed}", rb.trial_config("open-loop", 0.1, 0, steps=2, seed=seed),
                    {"controller": "open-loop", "level": 0.1, "trial": seed})
              for seed in (0, 99, 1, 2)]
    records = {r["key"]: r for r in run_trials(trials, tmp_path, workers=2,
                                               summarize=crash_on_seed_99)}
    assert set(records) == {"t0", "t99", "t1", "t2"}
    assert records["t99"]["status"] == "error" and "died" in records["t99"]["reason"]
    assert all(records[k]["status"] == "ok" for k in ("t0", "t1", "t2"))


def test_same_results_with_one_and_two_workers(tmp_path):
    trials = rb.make_trials(**TINY)
    one = run_trials(trials, tmp_path / "one", workers=1, summarize=rb.summarize_run)
    two = run_trials(trials, tmp_path / "two", workers=2, summarize=rb.summarize_run)
    assert len(one) == len(trials) and all(r["status"] == "ok" for r in one)
    assert _stable(one) == _stable(two)
    # ... and rerunning finds every trial finished
    assert run_trials(trials, tmp_path / "two", workers=2, on_record=pytest.fail) == two


def test_same_results_on_ray(tmp_path):
    ray = pytest.importorskip("ray")
    trials = rb.make_trials(**{**TINY, "levels": (0.5,)})
    local = run_trials(trials, tmp_path / "local", workers=1, summarize=rb.summarize_run)
    try:  # "local": run_trials starts a Ray of this process's own
        remote = run_trials(trials, tmp_path / "ray", ray_address="local",
                            summarize=rb.summarize_run)
    finally:
        ray.shutdown()
    assert _stable(local) == _stable(remote)


def _session(sid: int) -> list[int]:
    """The live processes of session ``sid`` (Linux: /proc/PID/stat, zombies left out)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            state, _, _, session = stat.read_text().rsplit(")", 1)[1].split()[:4]
        except OSError:  # it ended meanwhile
            continue
        if int(session) == sid and state != "Z":
            pids.append(int(stat.parent.name))
    return pids


@pytest.fixture
def ray_head() -> Iterator[str]:
    """The address of a one-node Ray cluster of 2 CPUs (`ray start --head`), not this
    process's. `ray start` runs in a session of its own, which every process of the cluster
    inherits: the teardown kills that session, so nothing outlives the test and no other Ray
    on the machine is touched (`ray stop` stops every Ray of the user)."""
    pytest.importorskip("ray")
    if not sys.platform.startswith("linux"):
        pytest.skip("the teardown finds the cluster's processes in /proc")
    with tempfile.TemporaryDirectory(prefix="ray-") as temp:  # short: Ray's socket paths
        log = Path(temp) / "start.log"  # a file, not a pipe: the cluster's processes keep it
        with log.open("w") as file:
            start = subprocess.Popen(
                [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--port=0",
                 "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
                 f"--temp-dir={temp}"], stdout=file, stderr=subprocess.STDOUT,
                start_new_session=True)
        try:
            assert start.wait(timeout=180) == 0, log.read_text()
            yield (Path(temp) / "ray_current_cluster").read_text().strip()
        finally:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                for pid in _session(start.pid):
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, sig)
                deadline = time.monotonic() + 10
                while _session(start.pid) and time.monotonic() < deadline:
                    time.sleep(0.1)
            assert not _session(start.pid)


def test_a_study_on_a_ray_cluster_from_the_clone_root(tmp_path, ray_head):
    """Ray puts the driver's working directory on its workers' sys.path: from the clone's
    root, the source tree (no compiled _core in a fresh clone) would shadow the installed
    package. From there, and from a folder whose crocoddyl_cqdc cannot be imported at all,
    the study on a cluster has the records of the same study run locally."""
    study = ("--levels", "0.5", "--trials", "2", "--controllers", "contact", "--steps", "4")
    local = subprocess.run(_cli(*study, "--workers", "1", "--out", str(tmp_path / "local")),
                           cwd=ROOT, capture_output=True, text=True)
    assert local.returncode == 0, local.stderr
    expected = _stable(read_records(tmp_path / "local"))
    assert len(expected) == 2 and all(r["status"] == "ok" for r in expected.values())
    shadow = tmp_path / "shadow"
    (shadow / "crocoddyl_cqdc").mkdir(parents=True)
    (shadow / "crocoddyl_cqdc" / "__init__.py").write_text(
        'raise ImportError("a folder\'s crocoddyl_cqdc shadowed the installed package")\n')
    for name, cwd in (("root", ROOT), ("shadow", shadow)):
        out = tmp_path / name
        on_ray = subprocess.run(_cli(*study, "--ray-address", "auto", "--out", str(out)),
                                cwd=cwd, capture_output=True, text=True,
                                env={**os.environ, "RAY_ADDRESS": ray_head})
        assert on_ray.returncode == 0, on_ray.stderr
        assert _stable(read_records(out)) == expected, name


# ------------------------------------------------------------------- the CLI
def _wait_for_records(out: Path, count: int, process: subprocess.Popen, timeout: float = 120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(read_records(out)) >= count:
            return
        assert process.poll() is None, process.communicate()
        time.sleep(0.05)
    pytest.fail(f"no {count} records in {out} after {timeout} s")


def test_killed_study_resumes_to_the_same_summary(tmp_path):
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_cli(*_tiny_args(full)), cwd=ROOT, check=True, capture_output=True)
    total = len(read_records(full))
    assert total == 2 * 2 * 2

    process = subprocess.Popen(_cli(*_tiny_args(killed)), cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    _wait_for_records(killed, 1, process)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial = read_records(killed)
    assert 1 <= len(partial) < total
    assert not (killed / rb.SUMMARY_FILE).exists()

    resumed = subprocess.run(_cli(*_tiny_args(killed)), cwd=ROOT, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    records = read_records(killed)
    keys = [r["key"] for r in records]
    assert len(keys) == len(set(keys)) == total  # the finished trials were not rerun
    assert records[:len(partial)] == partial
    assert (killed / rb.SUMMARY_FILE).read_text() == (full / rb.SUMMARY_FILE).read_text()
    for name in ("robustness", "robustness_dropped"):
        assert (killed / f"{name}.png").stat().st_size > 0 and (killed / f"{name}.pdf").is_file()

    # --summarize rewrites the same summary from trials.jsonl alone
    (killed / rb.SUMMARY_FILE).unlink()
    again = subprocess.run(_cli("--summarize", str(killed)), cwd=ROOT, capture_output=True,
                           text=True)
    assert again.returncode == 0, again.stderr
    assert (killed / rb.SUMMARY_FILE).read_text() == (full / rb.SUMMARY_FILE).read_text()
    summary = json.loads((full / rb.SUMMARY_FILE).read_text())
    assert set(summary["controllers"]) == {"contact", "open-loop"}
    assert [row["level"] for row in summary["controllers"]["contact"]] == [0.1, 0.5]
    assert summary["study"]["steps"] == 4 and summary["study"]["task"] == "yaw"


def _default_sigint() -> None:
    # A shell's background job inherits SIGINT ignored, and Python then never
    # raises KeyboardInterrupt: restore the default, as in a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_study_stops_its_workers_and_resumes(tmp_path):
    out = tmp_path / "study"
    process = subprocess.Popen(_cli(*_tiny_args(out)), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True, preexec_fn=_default_sigint)
    _wait_for_records(out, 1, process)
    process.send_signal(signal.SIGINT)
    stdout, _ = process.communicate(timeout=30)
    assert process.returncode == 130 and "resume" in stdout
    partial = read_records(out)
    time.sleep(1.0)
    assert read_records(out) == partial  # nothing runs on behind our back
    done = subprocess.run(_cli(*_tiny_args(out, workers=1)), cwd=ROOT, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    assert len({r["key"] for r in read_records(out)}) == len(read_records(out)) == 8


def _main(*args: str) -> int:
    from crocoddyl_cqdc.cli.command import main

    return main(["experiment", "robustness", *args])


def test_usage_errors_are_one_line_with_status_2(tmp_path, capsys):
    result = subprocess.run(_cli("--controllers", "contact", "psychic", "--out", str(tmp_path)),
                            cwd=ROOT, capture_output=True, text=True)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1
    assert "psychic" in lines[0] and "open-loop" in lines[0]

    def error(*args):
        code = _main(*args)
        lines = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(lines) == 1, lines
        return lines[0]

    assert "goal" in error("--task", "spin", "--out", str(tmp_path / "a"))
    assert "disturbance" in error("--perturbation", "wind", "--out", str(tmp_path / "a"))
    assert "--trials" in error("--trials", "0", "--out", str(tmp_path / "a"))
    assert "trials.jsonl" in error("--summarize", str(tmp_path / "nothing"))
    # a study folder keeps its settings: resuming with other steps is refused
    out = tmp_path / "b"
    tiny = ("--levels", "0.1", "--trials", "1", "--controllers", "open-loop", "--workers", "1",
            "--out", str(out))
    assert _main(*tiny, "--steps", "2") == 0
    capsys.readouterr()
    assert "steps 2 -> 3" in error(*tiny, "--steps", "3")
    assert _main("--summarize", "--out", str(out)) == 0  # --summarize with --out


def test_ray_missing_is_a_clear_message(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ray" else real(name, *a))
    assert _main("--ray-address", "auto", "--out", str(tmp_path)) == 2
    assert not (tmp_path / TRIALS_FILE).exists()


@pytest.mark.slow
def test_paper_length_trial_runs_both_controllers(tmp_path):
    """One trial of each controller at the paper's 400 MPC steps (minutes)."""
    trials = rb.make_trials((0.4,), 1, rb.CONTROLLERS, steps=rb.STEPS)
    records = run_trials(trials, tmp_path, workers=2, summarize=rb.summarize_run)
    assert all(r["status"] in ("ok", "diverged") for r in records)
    assert all(r["mpc_steps"] <= rb.STEPS for r in records)
    assert np.isfinite([r["orientation_error_rad"]["mean"] for r in records]).all()


def test_summaries_read_the_last_record_of_a_retried_trial(tmp_path):
    lines = [{"key": "a", "status": "error"}, {"key": "b", "status": "ok"},
             {"key": "a", "status": "ok"}]
    (tmp_path / TRIALS_FILE).write_text("".join(json.dumps(r) + "\n" for r in lines))
    assert [r["key"] for r in read_records(tmp_path)] == ["a", "b", "a"]  # the log, as written
    assert latest_records(tmp_path) == [lines[2], lines[1]]


def test_a_folder_is_not_reused_for_another_configuration(tmp_path):
    """Resuming matches records by key: a study rerun with other settings into the same folder
    must raise, not silently keep the old results."""
    bad = Trial("bad", RunConfig(system="free_sphere", controller="no-such-controller"))
    run_trials([bad], tmp_path, workers=1)
    run_trials([bad], tmp_path, workers=1)  # the same configuration resumes
    other = Trial("bad", RunConfig(system="free_sphere", controller="no-such-controller",
                                   pd={"prediction": "contact"}))
    with pytest.raises(ValueError, match="another configuration"):
        run_trials([other], tmp_path, workers=1)


def test_a_pool_broken_between_two_submits_loses_no_trial(tmp_path, monkeypatch):
    """A worker can die after one trial is submitted and before the next: `submit` then
    raises. The trial not yet started runs in the next pool, the study goes on."""
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    import crocoddyl_cqdc.experiments.trials as engine

    class BreaksAtSecondSubmit:
        def __init__(self) -> None:
            self.submits = 0

        def submit(self, fn, *args):
            self.submits += 1
            if self.submits == 2:
                raise BrokenProcessPool("a worker died")
            future = Future()
            future.set_result(fn(*args))
            return future

        def shutdown(self, wait=True, cancel_futures=False) -> None:
            pass

    real_pool, pools = engine._pool, []

    def first_pool_breaks(workers: int):
        pools.append(BreaksAtSecondSubmit() if not pools else real_pool(workers))
        return pools[-1]

    monkeypatch.setattr(engine, "_pool", first_pool_breaks)
    trials = [Trial(f"t{k}", RunConfig(system="free_sphere", controller="no-such-controller",
                                       seed=k)) for k in range(3)]
    records = run_trials(trials, tmp_path, workers=2)
    assert [r["key"] for r in records] == ["t0", "t1", "t2"]
    assert all("no-such-controller" in r["reason"] for r in records)  # each ran, none crashed
    assert len(pools) == 2


def test_a_trial_replanned_at_another_period_is_another_trial() -> None:
    """The default replanning period leaves a trial's fingerprint as it was before the period
    was a field (older folders resume); another period changes it (not resumed into)."""
    default, = table1.trials("rotz_sphere", ("contact",), 1, 3.0, ("nominal",))
    faster, = table1.trials("rotz_sphere", ("contact",), 1, 3.0, ("nominal",), mpc_period=0.02)
    assert faster.config.mpc_period == 0.02 and faster.key == default.key
    fields = dataclasses.asdict(default.config)
    del fields["mpc_period"]
    before = hashlib.sha1(json.dumps(fields, sort_keys=True, default=repr).encode()).hexdigest()
    assert fingerprint(default.config) == before[:16]
    assert fingerprint(faster.config) != fingerprint(default.config)
