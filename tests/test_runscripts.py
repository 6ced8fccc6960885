"""Runscripts in a core-only install (numpy, modern_robotics, matplotlib): those that need an extra say
which in one line and exit 2 with nothing written; the others run.

A core-only install is simulated in a subprocess whose imports of the optional packages fail, as
they do where the extra is not installed (an import hook on ``sys.meta_path``, set up by ``-c``).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT

#: The top-level modules of the extras sim, plan, bullet, ode and cluster.
OPTIONAL = ("mujoco", "imageio", "imageio_ffmpeg", "ompl", "pybullet", "distributed", "dask")

CORE_ONLY = f"""
import importlib.abc, runpy, sys

class NotInstalled(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {OPTIONAL!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

sys.meta_path.insert(0, NotInstalled())
script, sys.argv = sys.argv[1], sys.argv[1:]
runpy.run_path(script, run_name="__main__")
"""

#: Runscript -> the extra it needs (README: the list of runscripts says the same).
NEEDS = {"run_obstacles.py": "plan", "run_throw.py": "sim", "run_variants.py": "sim"}


def core_only(script: str, *args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CORE_ONLY, str(ROOT / "code" / script), *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_the_core_only_simulation_hides_the_optional_packages(tmp_path):
    (tmp_path / "imports.py").write_text("import numpy, matplotlib\nimport mujoco\n")
    done = subprocess.run([sys.executable, "-c", CORE_ONLY, str(tmp_path / "imports.py")], capture_output=True,
                          text=True, cwd=tmp_path, timeout=60)
    assert done.returncode == 1 and "No module named 'mujoco'" in done.stderr


@pytest.mark.parametrize("script, extra", sorted(NEEDS.items()))
def test_a_runscript_without_its_extra_says_which_in_one_line_exit_2_nothing_written(tmp_path, script, extra):
    out = tmp_path / "out"
    done = core_only(script, "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and f'pip install -e ".[{extra}]"' in err[0], err
    assert list(tmp_path.iterdir()) == []  # no output folder, nothing in the working directory


@pytest.mark.parametrize("script", ["run_milestone2.py", "run_best.py"])
def test_a_core_runscript_runs_without_any_extra(tmp_path, script):
    assert script not in NEEDS
    done = core_only(script, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "README.txt").is_file()


def test_every_runscript_is_listed_here_as_core_or_with_its_extra():
    scripts = sorted(p.name for p in (ROOT / "code").glob("run_*.py"))
    core = {"run_best.py", "run_overshoot.py", "run_newTask.py", "run_milestone1.py", "run_milestone2.py"}
    assert scripts == sorted(core | set(NEEDS))
