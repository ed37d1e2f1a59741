"""Many runs, in parallel, resumable: the engine under Table I and the robustness study.

A `Trial` is a `RunConfig` with a unique key and a few labels (controller,
level, index...). `run_trials(trials, out)` runs the ones not yet finished
in ``out/trials.jsonl`` and appends each result to that file as soon as it
finishes (one JSON object a line, flushed and synced), so a study that is
killed loses at most the trials in flight, and rerunning it runs only the
missing ones. Each record carries a `fingerprint` of its config: rerunning
a study with other settings into the same folder raises instead of reusing
the old results. A trial that raises is recorded with status ``"error"`` and
its message, not retried, and does not stop the study.

Trials run in local worker processes (``workers``, default one per core) or,
with ``ray_address`` (an address or ``"auto"``), as Ray tasks on a Ray
cluster (`pip install ".[ray]"`), whose workers import the package installed
on their node, whatever folder the study was started from. A run depends
only on its config and seed, so the results do not depend on where or in
which order it ran.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import tempfile
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from .run import RunConfig, execute

TRIALS_FILE = "trials.jsonl"


@dataclass(frozen=True)
class Trial:
    """One run of a study: `key` is unique within it; `labels` are copied into its record."""

    key: str
    config: RunConfig
    labels: dict[str, Any] = field(default_factory=dict)


ADDED_FIELDS = ("mpc_period",)
"""`RunConfig` fields added after studies were first recorded (append a new field here)."""
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(RunConfig)}


def fingerprint(config: RunConfig) -> str:
    """A short hash of everything in ``config``: a record is only reused for the same one.
    The fields of `ADDED_FIELDS` are left out at their defaults, so that the folders
    recorded before them still resume."""
    values = dataclasses.asdict(config)
    for name in ADDED_FIELDS:
        if values[name] == _DEFAULTS[name]:
            del values[name]
    text = json.dumps(values, sort_keys=True, default=repr)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def run_trial(trial: Trial, summarize: Callable[[dict[str, Any]], dict[str, Any]] | None = None
              ) -> dict[str, Any]:
    """Execute one trial; never raises: a failure becomes a record with status "error"."""
    start, cpu = time.perf_counter(), time.process_time()
    record: dict[str, Any] = {"key": trial.key, **trial.labels, "seed": trial.config.seed,
                              "config": fingerprint(trial.config)}
    try:
        metrics = execute(trial.config)
        record.update(summarize(metrics) if summarize is not None else metrics)
        record["status"] = metrics["status"]
        record["reason"] = metrics["reason"]
    except Exception as error:  # noqa: BLE001 - a failed trial is data, not the end of a study
        record.update(status="error", reason=f"{type(error).__name__}: {error}",
                      traceback=traceback.format_exc(limit=5))
    record["wall_s"] = time.perf_counter() - start
    record["cpu_s"] = time.process_time() - cpu  # this process's CPU time: robust to a busy machine
    return record


def read_records(out: Path | str) -> list[dict[str, Any]]:
    """The records of ``out/trials.jsonl`` (a torn last line from a kill is ignored)."""
    path = Path(out) / TRIALS_FILE
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def latest_records(out: Path | str) -> list[dict[str, Any]]:
    """`read_records` with one record per trial key, its last (a trial retried with
    ``retry_errors`` is appended again), in the order the trials first ran."""
    latest: dict[Any, dict[str, Any]] = {}
    for number, record in enumerate(read_records(out)):
        latest[record.get("key", number)] = record
    return list(latest.values())


class _Appender:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        # A kill mid-write can leave a torn last line: end it so the next record starts clean.
        if path.is_file() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
            with path.open("a") as file:
                file.write("\n")
        self._file = path.open("a")

    def write(self, record: dict[str, Any]) -> None:
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def run_trials(trials: Iterable[Trial], out: Path | str, *, workers: int | None = None,
               ray_address: str | None = None,
               summarize: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
               on_record: Callable[[dict[str, Any]], None] | None = None,
               retry_errors: bool = False) -> list[dict[str, Any]]:
    """Run the trials missing from ``out/trials.jsonl``; return all records of ``trials``.

    ``summarize(metrics)`` picks what a record keeps of a run's metrics
    (default: all of them); it must be picklable (a module-level function).
    ``on_record`` sees each new record (progress bars). With ``retry_errors``
    the trials recorded with status "error" run again (the newer record wins).
    An interrupt (KeyboardInterrupt) stops the workers and propagates; every
    record finished before it is in the file.
    """
    trials = list(trials)
    keys = [trial.key for trial in trials]
    if len(set(keys)) != len(keys):
        raise ValueError("trial keys must be unique")
    out = Path(out)
    done = {record["key"]: record for record in read_records(out)}
    if retry_errors:
        done = {key: record for key, record in done.items() if record.get("status") != "error"}
    for trial in trials:
        recorded = done.get(trial.key, {}).get("config")
        if recorded is not None and recorded != fingerprint(trial.config):
            raise ValueError(f"{out / TRIALS_FILE} holds trial {trial.key!r} run with another "
                             "configuration; write this study to another folder")
    missing = [trial for trial in trials if trial.key not in done]
    appender = _Appender(out / TRIALS_FILE)
    results = (_ray_results(missing, ray_address, summarize) if ray_address is not None
               else _local_results(missing, workers, summarize))
    try:
        for record in results:
            appender.write(record)
            done[record["key"]] = record
            if on_record is not None:
                on_record(record)
    finally:
        results.close()  # stops the workers at once when the loop ends by an exception
        appender.close()
    return [done[key] for key in keys if key in done]


def _local_results(trials: list[Trial], workers: int | None,
                   summarize: Callable | None) -> Iterator[dict[str, Any]]:
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if workers == 1:
        for trial in trials:
            yield run_trial(trial, summarize)
        return
    # Fresh interpreters: PyBullet and OpenMP state are not shared with the parent.
    # At most `workers` trials are submitted at a time, so the ones in flight are the
    # ones running. A worker that dies (a crash in C++) breaks the pool: the trials in
    # flight then run again one by one, each alone in a new process, so the one that
    # kills its process is recorded as an error and the others finish.
    queue, suspects = deque(trials), deque()
    while queue or suspects:
        if suspects:
            trial = suspects.popleft()
            pool = _pool(1)
            try:
                record = pool.submit(run_trial, trial, summarize).result()
            except BrokenProcessPool:
                record = _crash_record(trial)
            finally:
                _stop_pool(pool, terminate=True)
            yield record
            continue
        pool = _pool(min(workers, len(queue)))
        pending: dict[Any, Trial] = {}
        try:
            while queue or pending:
                broken = False
                while queue and len(pending) < workers:
                    trial = queue.popleft()
                    try:
                        pending[pool.submit(run_trial, trial, summarize)] = trial
                    except BrokenProcessPool:  # a worker died since the last wait
                        queue.appendleft(trial)  # not started: it goes to the next pool
                        broken = True
                        break
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    trial = pending.pop(future)
                    try:
                        record = future.result()
                    except BrokenProcessPool:
                        suspects.append(trial)
                        broken = True
                        continue
                    yield record
                if broken:
                    suspects.extend(pending.values())  # they failed with the pool
                    pending = {}
                    break
        finally:
            # Normal end, a broken pool, an interrupt (SIGINT) or the consumer closing
            # the generator: stop the trials in flight.
            _stop_pool(pool, terminate=bool(pending) or bool(suspects))


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_worker_init)


def _worker_init() -> None:
    """Local workers die with their parent (Linux), so a killed study leaves no orphans."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def _stop_pool(pool: ProcessPoolExecutor, terminate: bool) -> None:
    if not terminate:
        pool.shutdown(wait=True)
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


def _crash_record(trial: Trial) -> dict[str, Any]:
    return {"key": trial.key, **trial.labels, "seed": trial.config.seed, "status": "error",
            "reason": "its worker process died while running it alone (a crash, or killed)",
            "wall_s": None}


def _ray_results(trials: list[Trial], address: str, summarize: Callable | None
                 ) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--ray-address needs Ray, an optional extra: pip install \".[ray]\" "
                           "(or pip install \"ray>=2.9,<2.59\")") from None
    if not ray.is_initialized():
        # Ray puts the driver's working directory first on its workers' sys.path unless the
        # job has a runtime_env working_dir (ray/_private/worker.py, connect). From a clone's
        # root that is the source tree, whose crocoddyl_cqdc has no compiled _core and shadows
        # the installed package. An empty working_dir (uploaded by ray.init, so the temporary
        # folder can go after it) keeps the workers on the package installed on their node.
        with tempfile.TemporaryDirectory(prefix="cqdc-ray-") as empty:
            ray.init(address=None if address == "local" else address, log_to_driver=False,
                     include_dashboard=False, runtime_env={"working_dir": empty})
    # One core per trial (Ray also sets OMP_NUM_THREADS to it in its workers).
    remote = ray.remote(num_cpus=1, max_retries=0)(run_trial)
    pending = [remote.remote(trial, summarize) for trial in trials]
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                try:
                    record = ray.get(ref)
                except ray.exceptions.RayTaskError as error:  # run_trial itself never raises
                    raise RuntimeError("a Ray worker could not run a trial (every node needs "
                                       "crocoddyl-cqdc installed): "
                                       f"{str(error.cause).splitlines()[0]}") from None
                yield record
    finally:
        for ref in pending:  # an interrupt: do not leave the rest running on the cluster
            ray.cancel(ref, force=True)

