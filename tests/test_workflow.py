"""The course's workflow beyond the final program: milestone CSVs, the exact feedforward start (IK),
and the notebook."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from committed import assert_reproduces, locked
from conftest import RESULTS, ROOT
from youbot_capstone.cli import main
from youbot_capstone.csv_io import read_csv
from youbot_capstone.inverse_kinematics import IKError, configuration_for_pose
from youbot_capstone.milestones import drive, sample_controls
from youbot_capstone.next_state import odometry_many
from youbot_capstone.simulation import reference_of, simulate
from youbot_capstone.task import COURSE_TSE_INITIAL, parse_task
from youbot_capstone.youbot import DEFAULT_JOINT_LIMITS, end_effector_pose

#: The manipulability floor [m²] the singularity term keeps on the plain-pseudoinverse task (README
#: "Active singularity avoidance"): 0.38 · L2·L3, an elbow bent at least 22° (0.39 rad).
SINGULARITY_FLOOR = 0.008

# --- Milestone 1: drive -------------------------------------------------------------------------


@pytest.mark.parametrize("name, final", [("forward", (0.0, 0.475, 0.0)), ("sideways", (0.0, 0.0, 0.475)),
                                         ("spin", (1.234, 0.0, 0.0))])
def test_drive_samples_reach_the_page_s_figures_and_half_with_the_limit(tmp_path, capsys, name, final):
    out = tmp_path / f"{name}.csv"
    assert main(["drive", "--sample", name, "--out", str(out)]) == 0
    rows = read_csv(out)
    assert rows.shape == (101, 13) and not rows[:, 12].any()
    np.testing.assert_allclose(rows[0, :12], 0.0)  # the start is line 1
    np.testing.assert_allclose(rows[-1, :3], final, atol=5e-4)  # the page gives 3 decimals
    np.testing.assert_allclose(rows[-1, 3:8], sample_controls(name)[4:], atol=1e-8)  # arm: θ̇ · 1 s
    # every line's chassis motion is the odometry of its wheel motion
    q = odometry_many(rows[:-1, :3], np.diff(rows[:, 8:12], axis=0))
    np.testing.assert_allclose(q, rows[1:, :3], atol=2e-8)
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("chassis final (φ, x, y)") and f"{final[1]:.4f}" in last
    half = tmp_path / f"{name}5.csv"
    assert main(["drive", "--sample", name, "--max-speed", "5", "--out", str(half)]) == 0
    np.testing.assert_allclose(read_csv(half)[-1, :3], np.array(final) / 2, atol=5e-4)


def test_drive_with_own_controls_start_and_duration(tmp_path):
    start = [0.3, 1.0, -1.0, 0.1, 0.2, -0.5, -0.6, 0.0, 1.0, 2.0, 3.0, 4.0, 0]
    controls = [1, 2, 3, 4, 0.1, 0.0, 0.0, 0.0, -0.1]
    out = tmp_path / "own.csv"
    assert main(["drive", "--controls", *map(str, controls), "--start", *map(str, start), "--seconds", "0.5",
                 "--out", str(out)]) == 0
    rows = read_csv(out)
    assert len(rows) == 51
    np.testing.assert_allclose(rows, np.round(drive(start, controls, 0.5), 8), atol=1e-9)


@pytest.mark.parametrize("argv, field", [
    (["--sample", "diagonal"], "--sample"),
    (["--sample", "forward", "--seconds", "-1"], "--seconds"),
    (["--controls", "1", "2", "3", "4", "5", "6", "7", "8"], "--controls"),
    (["--sample", "forward", "--controls", *["0"] * 9], "--sample"),
    (["--sample", "forward", "--max-speed", "0"], "--max-speed"),
    (["--sample", "forward", "--start", "1", "2"], "--start"),
])
def test_drive_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, argv, field):
    out = tmp_path / "x.csv"
    assert main(["drive", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert field in err[-1]
    assert not out.exists()


def test_committed_milestone1_results_are_what_the_runscript_writes(tmp_path):
    import runpy

    module = runpy.run_path(str(ROOT / "code" / "run_milestone1.py"), run_name="not_main")
    assert module["main"](["--out", str(tmp_path)]) == 0
    for path in (RESULTS / "milestone1").iterdir():
        if path.suffix == ".csv":
            assert (tmp_path / path.name).read_text() == path.read_text(), path.name


# --- Milestone 2: reference ---------------------------------------------------------------------


def test_reference_command_writes_the_rows_the_loop_tracks(tmp_path):
    task = parse_task({})
    out = tmp_path / "ref.csv"
    assert main(["reference", str(RESULTS / "milestone2"), "--out", str(out)]) == 0
    rows = np.loadtxt(out, delimiter=",")
    np.testing.assert_allclose(rows, reference_of(task), atol=1e-10)
    assert out.read_text() == (RESULTS / "milestone2" / "reference.csv").read_text()
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = rows[0, :9].reshape(3, 3), rows[0, 9:12]
    np.testing.assert_allclose(T0, COURSE_TSE_INITIAL, atol=1e-12)


def test_reference_with_k_2_has_all_200_rows_a_second(tmp_path):
    (tmp_path / "task.toml").write_text("[trajectory]\nk = 2\n")
    assert main(["reference", str(tmp_path)]) == 0
    rows = np.loadtxt(tmp_path / "reference.csv", delimiter=",")
    one = reference_of(parse_task({}))
    assert len(rows) - 1 == 2 * (len(one) - 1)


def test_reference_bad_task_is_exit_2(tmp_path, capsys):
    (tmp_path / "task.toml").write_text("[trajectory]\nk = 0\n")
    assert main(["reference", str(tmp_path)]) == 2
    assert "trajectory.k" in capsys.readouterr().err
    assert not (tmp_path / "reference.csv").exists()


# --- the exact start of the feedforward test -----------------------------------------------------


def test_ik_reaches_the_course_tse_initial_with_the_chassis_free_and_given():
    T = np.array(COURSE_TSE_INITIAL)
    free = configuration_for_pose(T)
    np.testing.assert_allclose(end_effector_pose(free), T, atol=1e-12)
    given = configuration_for_pose(T, chassis=[0.0, -0.45, 0.0])
    np.testing.assert_allclose(given[:3], [0.0, -0.45, 0.0])
    np.testing.assert_allclose(end_effector_pose(given), T, atol=1e-12)
    for c in (free, given):
        assert np.all(c[3:8] >= DEFAULT_JOINT_LIMITS.lower) and np.all(c[3:8] <= DEFAULT_JOINT_LIMITS.upper)
        assert not c[8:].any()


def test_ik_round_trips_random_configurations_within_the_limits():
    rng = np.random.default_rng(5)
    lim = DEFAULT_JOINT_LIMITS
    for _ in range(200):
        cfg = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(lim.lower, lim.upper), np.zeros(4)])
        T = end_effector_pose(cfg)
        for chassis in (None, cfg[:3]):
            sol = configuration_for_pose(T, chassis=chassis)
            np.testing.assert_allclose(end_effector_pose(sol), T, atol=1e-9)
            assert np.all(sol[3:8] >= lim.lower - 1e-12) and np.all(sol[3:8] <= lim.upper + 1e-12)


def test_ik_says_why_when_there_is_no_configuration():
    T = np.array(COURSE_TSE_INITIAL)
    with pytest.raises(IKError, match="out of the arm's vertical plane"):
        configuration_for_pose(T, chassis=[0.0, -0.45, 0.2])
    with pytest.raises(IKError, match="reach"):
        configuration_for_pose(T, chassis=[0.0, -3.0, 0.0])
    high = T.copy()
    high[2, 3] = 1.5
    with pytest.raises(IKError, match="reach"):
        configuration_for_pose(high)
    # a pitch the limits forbid: z_e straight up with J3, J4 <= -0.2 bent backwards
    up = np.eye(4)
    up[:3, 3] = (0.5, 0.0, 0.7)
    with pytest.raises(IKError):
        configuration_for_pose(up, chassis=[0.0, 0.0, 0.0])


@pytest.mark.parametrize("text, field", [
    ('[robot]\ninitial = "on_refernce"\n', "robot.initial"),
    ('[robot]\ninitial = "on_reference"\nchassis = [0.0, -0.45, 0.2]\n', "robot.initial"),  # out of plane
    ('[robot]\ninitial = "on_reference"\nchassis = [0.0, -3.0, 0.0]\n', "robot.initial"),  # out of reach
    ('[robot]\ninitial = "on_reference"\nchassis = [0.0, -0.45]\n', "robot.chassis"),
    ("[robot]\nchassis = [0.0, -0.45, 0.0]\n", "robot.chassis"),  # only with on_reference
    ('[controller]\nfeedforward = "yes"\n', "controller.feedforward"),
    ("[controller]\nsingularity_gain = -1\n", "controller.singularity_gain"),
])
def test_workflow_keys_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, text, field):
    (tmp_path / "task.toml").write_text(text)
    assert main(["run", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {field}: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.toml"]


def test_on_reference_start_puts_e_exactly_at_tse_initial_and_the_log_says_so(tmp_path):
    given = parse_task({"robot": {"initial": "on_reference", "chassis": [0.0, -0.45, 0.0]}})
    np.testing.assert_allclose(given.robot_initial[:3], [0.0, -0.45, 0.0])
    for task in (parse_task({"robot": {"initial": "on_reference"}}), given):
        assert task.initial_on_reference
        np.testing.assert_allclose(end_effector_pose(task.robot_initial), COURSE_TSE_INITIAL, atol=1e-12)
    (tmp_path / "task.toml").write_text('[robot]\ninitial = "on_reference"\n')
    assert main(["run", str(tmp_path), "--quiet"]) == 0
    log = (tmp_path / "log.txt").read_text()
    start = parse_task({"robot": {"initial": "on_reference"}}).robot_initial
    line = next(x for x in log.splitlines() if x.startswith("robot initial:"))
    assert f"{start[4]:.4f}" in line and "on_reference" in line  # the configuration it chose
    assert "initial error: 0.0000 m, 0.00°" in log
    np.testing.assert_allclose(read_csv(tmp_path / "youbot.csv")[0, :12], start[:12], atol=1e-8)


def test_feedforward_only_from_the_exact_start_tracks_the_reference_and_places_the_cube():
    """The page's "Testing feedforward control": Kp = Ki = 0 from {e} exactly on the reference.

    What is left is the integration error of the step.  With J_e at each step's predicted midpoint
    (the default) it is second order in Δt and stays below 1e-4 (2.3e-5 at k = 1, a quarter at k = 2);
    with the course's J_e at the step's start (``jacobian_at = "start"``, the Euler step) it is first
    order: 1.7e-3 at k = 1, half that at k = 2.  Feedback removes either (the page: "should come close")."""
    pytest.importorskip("mujoco")
    from youbot_capstone.physics.replay import replay

    errors, results = {}, {}
    for at in ("midpoint", "start"):
        for k in (1, 2):
            task = parse_task({"robot": {"initial": "on_reference"}, "trajectory": {"k": k},
                               "controller": {"Kp": 0.0, "Ki": 0.0, "feedforward": True, "jacobian_at": at}})
            result = simulate(task)
            assert not result.xerr[0].any() or np.abs(result.xerr[0]).max() < 1e-12  # no initial error
            errors[at, k] = float(np.linalg.norm(result.xerr, axis=1).max())
            results[at, k] = task, result
    assert errors["midpoint", 1] < 1e-4 and errors["midpoint", 2] < errors["midpoint", 1]
    np.testing.assert_allclose(errors["midpoint", 1] / errors["midpoint", 2], 4.0, rtol=0.1)  # second order
    assert errors["start", 2] < 1e-3 < errors["start", 1] < 2e-3
    np.testing.assert_allclose(errors["start", 1] / errors["start", 2], 2.0, rtol=0.05)  # first order
    task, result = results["midpoint", 1]
    physics = replay(task, np.round(result.configs, 8))
    assert physics.success and physics.position_error_m < 0.005


def test_jacobian_at_bad_value_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "task.toml").write_text('[controller]\njacobian_at = "end"\n')
    assert main(["run", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: controller.jacobian_at: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.toml"]


PLAIN_PSEUDOINVERSE = {"joint_weight": 1.0, "posture_gain": 0.0}  # with [limits] joint_limits = false


def test_singularity_term_keeps_the_elbow_bent_where_the_plain_pseudoinverse_straightens_it():
    from youbot_capstone.manipulability import elbow_manipulability

    mu = {}
    for gain in (0.0, 1.0):
        task = parse_task({"controller": {**PLAIN_PSEUDOINVERSE, "singularity_gain": gain},
                           "limits": {"joint_limits": False}})
        mu[gain] = float(elbow_manipulability(simulate(task).configs[:, 5]).min())
    assert mu[0.0] < 1e-4  # the arm passes (nearly) through θ3 = 0
    assert mu[1.0] > SINGULARITY_FLOOR  # stays bent


def test_singularity_term_changes_nothing_on_a_run_that_stays_away(default_result):
    task = parse_task({"controller": {"singularity_gain": 5.0}})
    result = simulate(task)
    assert np.array_equal(result.configs, default_result.configs)


# --- controller variants -------------------------------------------------------------------------


def variants_physics_column(line: str) -> tuple[str, str]:
    """results/variants/README.txt's table: (the row up to its physics column, the physics column).

    The dashes under the column are the engine's too: their run is as long as the widest cell."""
    m = re.search(r"cube (?:NOT )?at the goal \(|-+$", line)
    return (line, "") if m is None else (line[: m.start()], line[m.start() :])


def test_committed_variants_are_what_the_runscript_writes_and_teach_what_the_readme_says(tmp_path, monkeypatch):
    import runpy

    pytest.importorskip("mujoco")  # the table's physics column

    module = runpy.run_path(str(ROOT / "code" / "run_variants.py"), run_name="not_main")
    monkeypatch.chdir(tmp_path)  # run as from the repository root, into results/variants
    assert module["main"](["--out", "results/variants"]) == 0
    fresh, committed = tmp_path / "results" / "variants", RESULTS / "variants"
    # the table's last column is the MuJoCo replay's: by value (±0.5 mm) unless under .ci/lock.txt
    assert_reproduces(fresh / "README.txt", committed / "README.txt", variants_physics_column)
    if locked():  # the figures are matplotlib's bytes: the same only with the lock's versions
        for figure in ("Xerr_variants.png", "Xerr_variants.pdf"):
            assert_reproduces(fresh / figure, committed / figure)
    for folder, *_ in module["VARIANTS"]:
        assert (fresh / folder / "task.toml").read_text() == (committed / folder / "task.toml").read_text()
    rows = {line.split("  ")[0]: line for line in (committed / "README.txt").read_text().splitlines()}
    assert "4.52 s" in rows["feedforward + P"] and "right" in rows["feedforward + P"]
    assert "never" in rows["feedforward only"] and "NOT at the goal" in rows["feedforward only"]
    for name in ("P only", "PI only"):  # no feedforward: a lag, so never below 1e-3 and a wrong CSV
        assert "never" in rows[name] and "wrong" in rows[name]
    # each variant's log names its variant
    from youbot_capstone.cli import main as cli

    assert cli(["run", "results/variants/pi_only", "--out", str(tmp_path / "pi"), "--quiet"]) == 1
    assert "controller: PI only" in (tmp_path / "pi" / "log.txt").read_text()


@pytest.mark.parametrize("old, new, fails", [
    ("(0.5 mm off)", "(0.4 mm off)", False),  # mujoco 4.2.0's last digit
    ("(1414 mm off)", "(1415 mm off)", False),  # printed in whole mm: its last digit may move
    ("(1414 mm off)", "(1416 mm off)", True),
    ("(1414 mm off)", "(999 mm off)", True),  # and the dashes under the column get shorter
    ("(0.5 mm off)", "(1.1 mm off)", True),
    ("cube at the goal (0.2 mm off)", "cube NOT at the goal (0.2 mm off)", True),
    ("moves 6.9 mm while", "moves 7.0 mm while", True),  # the kinematic check's column
])
def test_the_variants_table_compares_its_physics_column_by_value(tmp_path, old, new, fails):
    committed = RESULTS / "variants" / "README.txt"
    text = committed.read_text()
    assert old in text
    (tmp_path / "README.txt").write_text(text.replace(old, new))
    if fails or locked():
        with pytest.raises(AssertionError, match="README.txt"):
            assert_reproduces(tmp_path / "README.txt", committed, variants_physics_column)
    else:
        assert_reproduces(tmp_path / "README.txt", committed, variants_physics_column)


# --- the notebook --------------------------------------------------------------------------------


def test_notebook_runs_top_to_bottom_and_is_committed_without_outputs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    path = ROOT / "code" / "notebooks" / "capstone.ipynb"
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    shutil.copytree(RESULTS / "best", tmp_path / "results" / "best")
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError on any error
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "0.475" in text and "21.4087" in text and "157.4512" in text
    assert "check: RIGHT" in text and "cube at the goal: True" in text
