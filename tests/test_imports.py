"""Every module imports on its own, first in a fresh interpreter: no import cycle hides
behind the order in which the package's `__init__` happens to import them."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import pytest

import crocoddyl_cqdc

MODULES = sorted(name for _, name, _ in pkgutil.walk_packages(crocoddyl_cqdc.__path__,
                                                              "crocoddyl_cqdc.")
                 if not name.endswith("__main__"))


def test_every_module_imports_first() -> None:
    script = "; ".join(
        f"import subprocess, sys; r = subprocess.run([sys.executable, '-P', '-c', 'import {name}'], "
        f"capture_output=True, text=True); print('{name}', r.returncode, r.stderr[-300:])"
        for name in MODULES)
    # One interpreter per module, started from one parent: about 1 s each.
    # -P: the source tree (the cwd of pytest) must not shadow the installed package.
    done = subprocess.run([sys.executable, "-P", "-c", script], capture_output=True, text=True,
                          timeout=600)
    results = [line.split(" ", 2) for line in done.stdout.splitlines() if line.startswith("crocoddyl")]
    failed = [" ".join(result) for result in results if result[1] != "0"]
    assert len(results) == len(MODULES)
    assert done.returncode == 0 and not failed, "\n".join(failed) or done.stderr


@pytest.mark.parametrize("module", ["crocoddyl_cqdc", "crocoddyl_cqdc.cli.command"])
def test_the_package_imports_no_simulator_or_plotting(module: str) -> None:
    """PyBullet (which prints on import) and matplotlib load only where a run or a plot needs them."""
    done = subprocess.run([sys.executable, "-P", "-c", f"import sys, {module}; "
                           "print(sorted(m for m in ('pybullet', 'matplotlib') "
                           "if m in sys.modules))"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
