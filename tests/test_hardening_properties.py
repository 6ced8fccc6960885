"""Property-based: generated task files and CSVs either parse or raise the one user error type, and
the CLI's stderr is exactly one line whenever it exits 2.

Inputs are valid task files and CSVs mutated field by field (unbounded integers, nan/inf, huge
floats, odd Unicode, odd whitespace, wrong types, deep nesting, unknown keys) plus raw text edits.
The default profile (100 derandomized examples a property) keeps the file to seconds;
``HYPOTHESIS_PROFILE=thorough`` runs 1,000 random ones a property (README, Development).
"""

import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from youbot_capstone.cli import main
from youbot_capstone.csv_io import CSV_BOUNDS, CSVError, read_csv
from youbot_capstone.errors import PlanningError, UserError
from youbot_capstone.planning import plan_task
from youbot_capstone.task import TASK_KEYS, Task, TaskError, load_task, parse_task

settings.register_profile("default", max_examples=100, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

GOOD_ROW = [0.5, -0.2, 0.1, 0.0, -0.3, -0.6, -1.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]

# --- values a user might type ----------------------------------------------------------------------

odd_text = st.text(
    st.characters(blacklist_categories=("Cs",)) | st.sampled_from("\n\r\t\x00\x1b\u2028$\\\"'[]{}=#,٠１_"),
    max_size=20,
)
numbers = (
    st.integers()
    | st.integers(min_value=10**300, max_value=10**400)
    | st.integers(min_value=-10**400, max_value=-10**300)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([0, 1, -1, 0.5, 1e308, -1e308, 5e-324, 2.356, math.pi])
)
scalars = numbers | st.booleans() | odd_text
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=7) | st.dictionaries(odd_text, inner, max_size=3),
                      max_leaves=20)


def toml_key(key):
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else toml_string(key)


def toml_string(s):
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_value(v):
    """TOML for any generated value (TOML has no null; integers are unbounded)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def _array_of_tables(v):
    return isinstance(v, list) and v and all(isinstance(t, dict) for t in v)


def task_text(data):
    """TOML of a task dict: tables as [name], arrays of tables as [[name]] blocks."""
    top = [f"{toml_key(k)} = {toml_value(v)}" for k, v in data.items()
           if not isinstance(v, dict) and not _array_of_tables(v)]
    tables = [f"[{toml_key(k)}]\n" + "".join(f"{toml_key(sk)} = {toml_value(sv)}\n" for sk, sv in v.items())
              for k, v in data.items() if isinstance(v, dict)]
    arrays = [f"[[{toml_key(k)}]]\n" + "".join(f"{toml_key(sk)} = {toml_value(sv)}\n" for sk, sv in t.items())
              for k, v in data.items() if _array_of_tables(v) for t in v]
    return "\n".join(top) + "\n" + "\n".join(tables + arrays)


FIELDS = [(section, key) for section, table in TASK_KEYS.items() for key in table]


@st.composite
def mutated_tasks(draw):
    """A valid task dict (the defaults) with one to three fields changed, removed or added."""
    data = {s: dict(t) for s, t in TASK_KEYS.items() if s}
    data["description"] = "generated"
    for _ in range(draw(st.integers(1, 3))):
        section, key = draw(st.sampled_from(FIELDS))
        table = data if section == "" else data[section]
        action = draw(st.sampled_from(["value", "value", "value", "delete", "unknown", "element"]))
        if action == "value":
            table[key] = draw(values)
        elif action == "delete":
            table.pop(key, None)
        elif action == "unknown":
            table[draw(odd_text)] = draw(scalars)
        elif isinstance(table.get(key), list) and table[key]:
            copy = [list(x) if isinstance(x, list) else x for x in table[key]]
            i = draw(st.integers(0, len(copy) - 1))
            copy[i] = draw(numbers)
            table[key] = copy
    return data


def good_obstacle(i):
    """An obstacle far from the default task's robot, cube start and goal (valid as it stands)."""
    if i % 2:
        return {"center": [-2.0 - 0.6 * i, 2.0], "radius": 0.15, "height": 0.4}
    return {"center": [-2.0 - 0.6 * i, -2.0], "size": [0.4, 0.2], "yaw": 0.3, "height": 0.4}


OBSTACLE_KEYS = ["center", "size", "yaw", "height", "radius"]


@st.composite
def mutated_sections(draw):
    """The default task plus the new sections — ``[[obstacles]]`` (0-3 valid ones, or a count past
    the bound), ``[planner]`` and ``[throw]`` — with fields changed, removed or added."""
    data = {"description": "generated"}
    kind = draw(st.sampled_from(["obstacles", "obstacles", "planner", "throw", "count"]))
    if kind == "count":  # far past or just past the bound: refused before any obstacle is checked
        data["obstacles"] = [good_obstacle(i % 4) for i in range(draw(st.sampled_from([65, 200, 5000])))]
        return data
    data["obstacles"] = [good_obstacle(i) for i in range(draw(st.integers(0, 3)))]
    data["planner"] = {}
    if kind == "throw":
        data["throw"] = {"target": [2.0, 0.5]}
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(["obstacle", "planner", "throw"] if kind == "throw" else ["obstacle", "planner"]))
        action = draw(st.sampled_from(["value", "value", "delete", "unknown", "element"]))
        if where == "obstacle":
            if not data["obstacles"]:
                data["obstacles"].append(draw(st.dictionaries(odd_text, scalars, max_size=3)))
                continue
            table = data["obstacles"][draw(st.integers(0, len(data["obstacles"]) - 1))]
            key = draw(st.sampled_from(OBSTACLE_KEYS))
        elif where == "planner":
            table = data["planner"]
            key = draw(st.sampled_from(["clearance", "seed", "iterations"]))
        else:
            table, key = data["throw"], "target"
        if action == "value":
            table[key] = draw(values | st.sampled_from([10**6, 10**5 + 1, 2**63, -1, 0, 20_000]))
        elif action == "delete":
            table.pop(key, None)
        elif action == "unknown":
            table[draw(odd_text)] = draw(scalars)
        elif isinstance(table.get(key), list) and table[key]:
            copy = list(table[key])
            copy[draw(st.integers(0, len(copy) - 1))] = draw(numbers)
            table[key] = copy
    if draw(st.booleans()):
        data["obstacles"] = draw(st.sampled_from([{}, 1, "x", [1, 2], [[]]])) if kind != "throw" else data["obstacles"]
    return data


@st.composite
def raw_edits(draw):
    """The text of a valid task file with characters inserted, deleted or nesting added."""
    text = task_text({"cube": {"initial": [1.0, 0.0, 0.0]}, "controller": {"Kp": 1.5}})
    kind = draw(st.sampled_from(["insert", "delete", "nest", "dup"]))
    if kind == "nest":
        depth = draw(st.integers(10, 3000))
        return "[controller]\nKp = " + "[" * depth + "1" + "]" * depth + "\n"
    if kind == "dup":
        return text + text
    i = draw(st.integers(0, len(text)))
    if kind == "insert":
        return text[:i] + draw(odd_text | st.sampled_from([" ", "\t", "\r\n", "\ufeff", "\u00a0"])) + text[i:]
    j = draw(st.integers(i, len(text)))
    return text[:i] + text[j:]


def assert_one_line(exc):
    message = str(exc)
    assert message and "\n" not in message and "\r" not in message, repr(message)
    message.encode("utf-8")  # printable: no lone surrogates


def write(folder, name, text):
    path = Path(folder) / name
    path.write_bytes(text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text)
    return path


# --- task files --------------------------------------------------------------------------------------


@given(mutated_tasks())
def test_mutated_task_files_parse_or_raise_task_error(data):
    text = task_text(data)
    with tempfile.TemporaryDirectory() as folder:
        write(folder, "task.toml", text)
        try:
            task = load_task(folder)
        except TaskError as exc:
            assert_one_line(exc)
            event("refused by the task checks")
            return
    assert isinstance(task, Task)
    try:
        plan_task(task)  # a valid task is planned or refused with the planner's error
        event("valid and planned")
    except PlanningError as exc:
        assert_one_line(exc)
        event("valid, refused by the planner")


@given(raw_edits())
def test_edited_task_text_parses_or_raises_task_error(text):
    with tempfile.TemporaryDirectory() as folder:
        write(folder, "task.toml", text)
        try:
            load_task(folder)
        except TaskError as exc:
            assert_one_line(exc)


@given(st.dictionaries(odd_text, values, max_size=4))
def test_any_parsed_dict_is_a_task_or_a_task_error(data):
    try:
        parse_task(data)
    except TaskError as exc:
        assert_one_line(exc)


@given(mutated_sections())
def test_new_task_sections_parse_or_raise_task_error(data):
    """``[[obstacles]]``, ``[planner]`` and ``[throw]``: a task or one TaskError line, quickly
    (the bounds on obstacle counts and planner work hold before anything is placed or planned)."""
    import time

    text = task_text(data)
    with tempfile.TemporaryDirectory() as folder:
        write(folder, "task.toml", text)
        t0 = time.perf_counter()
        try:
            task = load_task(folder)
        except TaskError as exc:
            assert_one_line(exc)
            event("refused by the task checks")
            return
        finally:
            assert time.perf_counter() - t0 < 30.0  # a generous ceiling: reading is milliseconds
    assert isinstance(task, Task) and len(task.obstacles) <= 64 and task.planner_iterations <= 100_000
    assert len(task.obstacles) * task.planner_iterations <= 1_000_000
    event("valid")


# --- CSVs --------------------------------------------------------------------------------------------

#: The oracle, written independently of csv_io: a cell Scene 6 reads as a number.
ASCII_NUMBER = re.compile(r"[ \t\r]*[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?[ \t\r]*")

cells = (
    st.floats(-2e3, 2e3).map(lambda x: f"{x:.8f}")
    | st.floats(allow_nan=True, allow_infinity=True).map(repr)
    | st.integers().map(str)
    | odd_text
    | st.sampled_from(["0.5_0", "-０.２", "٠", "1e5", " 1.5 ", "+.5", "5.", "1e", "--1", "", "0x1", "1,5"])
)


@st.composite
def mutated_csvs(draw):
    n = draw(st.integers(1, 6))
    rows = [[f"{v:.8f}" if i < 12 else "0" for i, v in enumerate(GOOD_ROW)] for _ in range(n)]
    for _ in range(draw(st.integers(0, 3))):
        r = draw(st.integers(0, n - 1))
        c = draw(st.integers(0, max(0, len(rows[r]) - 1)))  # rows shrink and grow as they are edited
        action = draw(st.sampled_from(["cell", "cell", "drop", "add"]))
        if action == "cell" and rows[r]:
            rows[r][c] = draw(cells)
        elif action == "drop":
            del rows[r][c:c + 1]
        elif action == "add":
            rows[r].insert(c, draw(cells))
    sep = draw(st.sampled_from([",", ", ", " ,", " , ", ",\t"]))
    end = draw(st.sampled_from(["\n", "\r\n", ",\n", "\n\n"]))
    header = draw(st.sampled_from(["", "", "", "phi,x,y,J1,J2,J3,J4,J5,W1,W2,W3,W4,gripper\n"]))
    return header + end.join(sep.join(row) for row in rows) + draw(st.sampled_from(["", end]))


@given(mutated_csvs())
def test_mutated_csvs_read_or_raise_csv_error(text):
    with tempfile.TemporaryDirectory() as folder:
        path = write(folder, "c.csv", text)
        try:
            configs = read_csv(path)
        except CSVError as exc:
            assert_one_line(exc)
            event("refused")
            return
    event("accepted")
    # accepted: every value is an ASCII decimal, within bounds, the gripper 0/1, 13 a line
    assert configs.ndim == 2 and configs.shape[1] == 13 and len(configs) >= 2
    assert np.isfinite(configs).all() and (np.abs(configs[:, :12]) <= CSV_BOUNDS).all()
    assert set(np.unique(configs[:, 12])) <= {0.0, 1.0}
    for line in text.replace("\r\n", "\n").split("\n"):
        if line.strip(" \t\r"):
            parts = line.split(",")
            parts = parts[:13] if len(parts) == 14 and not parts[13].strip(" \t\r") else parts
            assert len(parts) == 13 and all(ASCII_NUMBER.fullmatch(p) for p in parts), line


@given(st.lists(st.lists(st.floats(-1e3, 1e3), min_size=12, max_size=12), min_size=2, max_size=5),
       st.sampled_from([",", ", ", " , "]), st.sampled_from(["\n", "\r\n"]), st.booleans())
def test_what_students_write_reads_back_exactly(rows, sep, end, trailing):
    text = end.join(sep.join([repr(v) for v in row] + ["1"]) + ("," if trailing else "") for row in rows) + end
    with tempfile.TemporaryDirectory() as folder:
        configs = read_csv(write(folder, "c.csv", text))
    np.testing.assert_array_equal(configs[:, :12], np.array(rows))


# --- the CLI: one line on exit 2 ---------------------------------------------------------------------


@given(mutated_tasks(), mutated_csvs(), st.sampled_from(["check", "replay"]))
def test_cli_check_and_replay_print_one_line_on_exit_2(capsys, data, csv, command):
    with tempfile.TemporaryDirectory() as folder:
        write(folder, "task.toml", task_text(data))
        write(folder, "youbot.csv", csv)
        status = main([command, folder] + (["--timestep", "1e-300"] if command == "replay" else []))
    captured = capsys.readouterr()
    if command == "replay":
        assert status == 2  # bad task, bad CSV, or at the latest the bad timestep
    assert status in (0, 1, 2)
    if status == 2:
        assert captured.err.count("\n") == 1 and captured.err.startswith("error: "), repr(captured.err)
    else:
        assert captured.err == ""


@given(st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00/") | st.sampled_from("\n$ ")
               , min_size=1, max_size=40),
       st.sampled_from(["run", "check", "replay"]))
def test_cli_with_odd_path_names_prints_one_line(capsys, tmp_path, name, command):
    status = main([command, str(tmp_path / name)])
    captured = capsys.readouterr()
    assert status == 2 and captured.err.count("\n") == 1 and captured.err.startswith("error: "), repr(captured.err)


@pytest.mark.parametrize("argv", [["sweep"], ["replay", "x", "--timestep"], ["check", "x", "--json=1"]])
def test_cli_usage_errors_print_one_line(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")


# --- options: every command's, with values a user might type ----------------------------------------

option_numbers = st.sampled_from(["-1e-3", "1e308", "-inf", "nan", "0", "-0", "1e-300", "abc", "", "--", "-",
                                  "0x10", "１", "1_0", "-1e-3,0,1", "2" * 400, "-.5", "+1", "5e-324"])


@st.composite
def command_lines(draw):
    """argv for drive, reference, sweep (never run: a bad value or an address that refuses) and grade."""
    command = draw(st.sampled_from(["drive", "reference", "sweep", "grade"]))
    if command == "drive":
        argv = ["drive", "--out", "OUT/d.csv"]
        choice = draw(st.sampled_from(["controls", "sample", "both", "none"]))
        if choice in ("controls", "both"):
            argv += ["--controls", *draw(st.lists(option_numbers, min_size=0, max_size=10))]
        if choice in ("sample", "both"):
            argv += ["--sample", draw(st.sampled_from(["forward", "spin", "up", ""]))]
        for option in draw(st.lists(st.sampled_from(["--seconds", "--max-speed", "--start"]), max_size=2)):
            argv += [option, *draw(st.lists(option_numbers, min_size=1, max_size=3 if option != "--start" else 14))]
        return argv
    if command == "reference":
        return ["reference", "TASK", "--out", draw(st.sampled_from(["OUT/r.csv", "TASK/task.toml", "TASK", "",
                                                                    "OUT/", "OUT/x/", "/dev/full"]))]
    if command == "sweep":
        argv = ["sweep", draw(option_numbers | st.sampled_from(["0", "-1", "1000000001"]))]
        for option in draw(st.lists(st.sampled_from(["--seed", "--jobs", "--obstacles", "--engine"]), max_size=3)):
            argv += [option, draw(option_numbers | st.sampled_from(["bullet", "both", "65", "1000"]))]
        return argv + ["--scheduler", draw(st.sampled_from(["", "garbage", "tcp://", "ucx://h:1", "x" * 400,
                                                            "tcp://127.0.0.1:abc", "tls://h:1"])), "--out", "OUT/s"]
    argv = ["grade", "TASK"]
    if draw(st.booleans()):
        argv += ["--tse-initial", *draw(st.lists(option_numbers, min_size=1, max_size=16))]
    if draw(st.booleans()):
        argv += ["--html", draw(st.sampled_from(["OUT/r.html", "TASK/task.toml", "TASK", "OUT/", "/proc/version"]))]
    return argv + ["--no-physics"]


@given(command_lines())
def test_options_of_every_command_give_one_line_or_run(capsys, tmp_path_factory, argv):
    root = tmp_path_factory.mktemp("opts")
    (root / "TASK").mkdir()
    (root / "TASK" / "task.toml").write_text("# the task\n")
    (root / "OUT").mkdir()
    argv = [a.replace("TASK", str(root / "TASK")).replace("OUT", str(root / "OUT")) if a.startswith(("TASK", "OUT"))
            else a for a in argv]
    status = main(argv)
    captured = capsys.readouterr()
    assert status in (0, 1, 2)
    if status == 2:
        assert captured.err.count("\n") == 1 and captured.err.startswith("error: "), repr(captured.err)
        assert "Traceback" not in captured.err
    assert (root / "TASK" / "task.toml").read_text() == "# the task\n"  # an input is never overwritten
    assert not [n for n in os.listdir(root / "OUT") if n.startswith(".")]  # no temporary left


def test_one_user_error_type():
    assert issubclass(TaskError, UserError) and issubclass(CSVError, UserError) and issubclass(UserError, ValueError)
