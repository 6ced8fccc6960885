"""Comparing a fresh run with the committed results: what must be equal byte for byte, and what by value.

The committed results were written in the environment of ``.ci/lock.txt``.  What numpy and Python
floats compute (the CSV, X_err, the kinematic lines of log.txt and README.txt) is the same in any
environment within pyproject.toml's ranges and is compared byte for byte everywhere.  What a physics
engine computes (a replay's landing point, the "mm off" of a variant) may move in its last printed
digit with an engine release: it is compared by value, within the tolerances below, unless the
installed versions are the lock's (:func:`locked`), where the whole file must be equal byte for byte.
The words around the engine's numbers (the verdict, "NOT at the goal", the units) are compared exactly,
so a changed verdict or a figure beyond its tolerance still fails.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import cache
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOCK = ROOT / ".ci" / "lock.txt"

#: Tolerance of an engine figure, by the unit printed after it.  A length printed in mm: ±0.5 mm; an
#: angle in degrees: ±0.2°; a length in metres (a coordinate of a landing or resting point, or a
#: flight in m): ±0.0005 m, the same 0.5 mm.  A figure printed more coarsely than its tolerance (a miss
#: in whole mm) may also move by one unit of its last digit.  Any other number (a time step in ms, a
#: count) must be equal.
TOLERANCE = {"mm": 0.5, "°": 0.2, "m": 0.0005}

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;#]+)")
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@cache
def lock_pins(path: Path = LOCK) -> dict[str, str]:
    """The ``name==version`` lines of the lock file, by normalized name."""
    pins = {}
    for line in path.read_text().splitlines():
        if m := _PIN.match(line):
            pins[_normal(m[1])] = m[2]
    return pins


@cache
def locked() -> bool:
    """True when every package pinned in .ci/lock.txt is installed at the lock's version."""
    pins = lock_pins()
    try:
        return bool(pins) and all(metadata.version(name) == version for name, version in pins.items())
    except metadata.PackageNotFoundError:
        return False


def _unit(after: str) -> str | None:
    """The unit of a number from the text that follows it (see TOLERANCE), or None: compare exactly."""
    if after.startswith(" mm") or after.startswith("mm"):
        return "mm"
    if after.startswith("°"):
        return "°"
    if re.match(r" m\b", after) or after[:1] in (",", ")"):  # "0.834 m of flight", "(0.3005, -1.1975)"
        return "m"
    return None


def engine_values_differ(fresh: str, committed: str) -> str | None:
    """Why two engine texts differ beyond tolerance (None: they agree).

    The text between the numbers must be equal (runs of spaces and of dashes count as one, since a
    table's column width follows its widest cell); each number within TOLERANCE of its unit."""
    parts = [_NUMBER.split(t) for t in (fresh, committed)]
    numbers = [_NUMBER.findall(t) for t in (fresh, committed)]

    def words(texts):
        return [re.sub(r"-{2,}", "--", re.sub(r"\s+", " ", t)) for t in texts]

    if words(parts[0]) != words(parts[1]):
        return f"the words differ: {fresh.strip()!r} vs the committed {committed.strip()!r}"
    for a, b, after in zip(numbers[0], numbers[1], parts[1][1:]):
        unit = _unit(after)
        if unit is None:
            if a != b:
                return f"{a} vs the committed {b} (no tolerance: compared exactly)"
        else:
            decimals = len(b.partition(".")[2]) if "e" not in b.lower() else 0
            tolerance = max(TOLERANCE[unit], 10.0**-decimals)
            if abs(float(a) - float(b)) > tolerance + 1e-12:
                return f"{a} {unit} vs the committed {b} {unit}: beyond ±{tolerance:g} {unit}"
    return None


#: Splits a line into (its part computed without an engine, its engine part).
Splitter = Callable[[str], tuple[str, str]]


def after_marker(marker: str) -> Splitter:
    """Lines holding ``marker``: from the marker on is an engine's."""

    def split(line: str) -> tuple[str, str]:
        i = line.find(marker)
        return (line, "") if i < 0 else (line[:i], line[i:])

    return split


def assert_reproduces(fresh: Path | str, committed: Path | str, engine: Splitter | None = None) -> None:
    """The fresh file is the committed one: byte for byte under the lock (or without engine parts),
    else byte for byte outside the engine parts and by value (TOLERANCE) inside them."""
    new, old = Path(fresh).read_bytes(), Path(committed).read_bytes()
    name = Path(committed).name
    if new == old:
        return
    assert engine is not None and not locked(), (
        f"{name}: not byte for byte the committed file" + (" (installed versions = .ci/lock.txt)" if locked() else ""))
    new_lines, old_lines = new.decode().splitlines(), old.decode().splitlines()
    assert len(new_lines) == len(old_lines), f"{name}: {len(new_lines)} lines, the committed {len(old_lines)}"
    for number, (a, b) in enumerate(zip(new_lines, old_lines), 1):
        (exact_a, engine_a), (exact_b, engine_b) = engine(a), engine(b)
        assert exact_a == exact_b, f"{name} line {number}: {a!r} vs the committed {b!r}"
        why = engine_values_differ(engine_a, engine_b)
        assert why is None, f"{name} line {number}: {why}"
