"""The package's layering, enforced: the import-linter contracts of pyproject.toml hold, every module is
on a floor, no two modules import each other (function-level imports included), the package root is
lazy, and no module is shadowed by a function of the same name."""

from __future__ import annotations

import importlib
import os
import pkgutil
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import youbot_capstone

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = Path(youbot_capstone.__file__).resolve().parent
CODE = PACKAGE_DIR.parent  # the folder holding the package the tests import
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]

grimp = pytest.importorskip("grimp")  # import-linter's graph (the test extra)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(CODE), *filter(None, [env.get("PYTHONPATH")])])
    return env


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("youbot_capstone")


def _layer_modules() -> list[str]:
    layers = next(c for c in CONFIG["contracts"] if c["type"] == "layers")["layers"]
    return [m.strip() for layer in layers for part in layer.split("|") for m in part.split(":")]


def test_lint_imports_keeps_every_contract():
    exe = Path(sys.executable).with_name("lint-imports")
    command = [str(exe)] if exe.exists() else [shutil.which("lint-imports") or "lint-imports"]
    done = subprocess.run([*command, "--no-cache"], cwd=ROOT, env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout and f"{len(CONFIG['contracts'])} kept" in done.stdout, done.stdout[-2000:]


def test_every_module_is_on_a_floor(graph):
    """Each module is named by the layers contract or inside a package it names; the packages' own
    ``__init__`` modules that are not (``physics``, ``obstacles``, ``throw``) import only their children."""
    placed = _layer_modules()
    assert len(placed) == len(set(placed)), "a module is on two floors"
    unplaced = sorted(m for m in graph.modules
                      if not any(m == p or m.startswith(p + ".") for p in placed))
    for package in unplaced:
        assert package == "youbot_capstone" or (PACKAGE_DIR / Path(*package.split(".")[1:]) / "__init__.py").exists(), \
            f"{package} is on no floor: name it in [tool.importlinter]'s layers"
        outside = {m for m in graph.find_modules_directly_imported_by(package) if not m.startswith(package + ".")}
        assert not outside, f"{package}/__init__.py imports {sorted(outside)}: put its code on a floor"


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return found


def test_no_import_cycle_among_modules_counting_function_level_imports(graph):
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    class Two:
        modules = {"a", "b", "c"}

        @staticmethod
        def find_modules_directly_imported_by(m):
            return {"a": {"b"}, "b": {"a"}, "c": {"a"}}[m]

    assert _cycles(Two()) == [["a", "b"]]


def test_grade_cli_loads_neither_numpy_nor_the_core():
    code = ("import sys, youbot_capstone.grade.cli\n"
            "mods = sorted(m for m in sys.modules if m.startswith('youbot_capstone'))\n"
            "print('numpy' in sys.modules, mods)")
    out = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, check=True,
                         timeout=60).stdout
    assert out.startswith("False"), out
    assert "youbot_capstone.simulation" not in out and "youbot_capstone.youbot" not in out, out


def test_the_public_names_of_the_package_work_lazily():
    code = ("import sys, youbot_capstone as y\n"
            "assert 'numpy' not in sys.modules\n"
            "from youbot_capstone.feedback_control import feedback_control\n"
            "from youbot_capstone.next_state import next_state\n"
            "from youbot_capstone.trajectory_generator import trajectory_generator\n"
            "assert y.FeedbackControl is feedback_control and y.NextState is next_state\n"
            "assert y.TrajectoryGenerator is trajectory_generator\n"
            "import youbot_capstone.simulation as s, youbot_capstone.task as t\n"
            "assert y.simulate is s.simulate and y.Result is s.Result and y.load_task is t.load_task\n"
            "assert set(y.__all__) <= set(dir(y))\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "ok", out.stderr[-2000:]


def test_no_module_is_shadowed_by_a_function():
    """``import youbot_capstone.X.Y as m`` gives the module Y, for every module of the package."""
    for info in pkgutil.walk_packages([str(PACKAGE_DIR)], "youbot_capstone."):
        name = info.name
        if name.endswith("__main__"):
            continue
        module = importlib.import_module(name)
        parent, _, leaf = name.rpartition(".")
        assert getattr(sys.modules[parent], leaf) is module, f"{parent}.{leaf} is not the module {name}"
    import youbot_capstone.feedback_control as fc
    import youbot_capstone.physics.replay as replay

    assert fc.__name__ == "youbot_capstone.feedback_control" and callable(fc.feedback_control)
    assert replay.__name__ == "youbot_capstone.physics.replay" and callable(replay.replay)
