"""The `cqdc` command: argument parsing, checking and printing only.

    cqdc run SYSTEM [--controller contact] [--plant pybullet|mujoco|cqdc] [--duration 10] [--seed 0] [--out DIR]
    cqdc demo [SYSTEM] [--live]  the main job: a run, its replay and its gaiting plot
    cqdc view RUN_DIR            open (or serve) a run's replay.html
    cqdc experiment NAME ...     a paper result into a folder (table1, kappa, gaiting, complex, robustness)
    cqdc bench [--out FILE]      the benchmarks of benchmarks/ into one JSON
    cqdc systems                 the systems, their sizes and parameters

Every bad name or value is one line on stderr with exit status 2
(`crocoddyl_cqdc.errors.UsageError`), found before anything is written.

Modules: `command` (the parser and `main`, the console script's entry),
`options` (the options several commands share, as parent parsers, and their
value types), `assignments` (``--set``/``--mpc`` NAME=VALUE), `checks` (the
runs built before they start, the output folder), `run` (`cqdc run`, `cqdc
demo`), `report` (a run's printed metrics), `systems`, `view`, `bench`.
This package imports nothing at its top, so the experiments can import
`options` and `checks` while `command` imports the experiments.
"""
