""".ci/lock.txt agrees with pyproject.toml: every requirement of the test extra is pinned there, at a
version within its range, and .ci/lock.in's pins are the lock's (a range edited without regenerating
the lock fails here; the command that regenerates it is in the lock's header)."""

from __future__ import annotations

import tomllib

import pytest

from committed import LOCK, ROOT, lock_pins

specs = pytest.importorskip("packaging.requirements")
from packaging.utils import canonicalize_name  # noqa: E402

PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def requirements(extra: str | None) -> list:
    """The requirements of the core (None) or of an extra, the project's own extras expanded."""
    name = canonicalize_name(PROJECT["name"])
    found = []
    for text in PROJECT["dependencies"] if extra is None else PROJECT["optional-dependencies"][extra]:
        req = specs.Requirement(text)
        if canonicalize_name(req.name) == name:
            for sub in sorted(req.extras):
                found += requirements(sub)
        else:
            found.append(req)
    return found


def test_every_requirement_of_the_test_extra_is_pinned_in_the_lock_within_its_range():
    pins = lock_pins()
    for req in requirements(None) + requirements("test"):
        version = pins.get(canonicalize_name(req.name))
        assert version is not None, f"{req.name} is not in {LOCK.name}: regenerate it (its header says how)"
        assert req.specifier.contains(version, prereleases=True), f"{req.name}=={version} is outside {req}"


def test_the_lock_holds_lock_in_s_pins_and_its_header_says_how_it_is_made():
    text = LOCK.read_text()
    command = next(line.strip("# ").strip() for line in text.splitlines()[:3] if "compile" in line)
    assert command.startswith("uv pip compile pyproject.toml --extra test --constraint .ci/lock.in")
    assert command.endswith("--output-file .ci/lock.txt")
    pins = lock_pins()
    for line in (ROOT / ".ci" / "lock.in").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            req = specs.Requirement(line)
            assert req.specifier.contains(pins[canonicalize_name(req.name)]), line
