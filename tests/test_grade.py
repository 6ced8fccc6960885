"""grade: the project's own results graded as a submission, broken copies, hostile zips, the HTML page."""

import json
import os
import shutil
import struct
import subprocess
import tempfile
import zipfile
import zlib

import numpy as np
import pytest

from conftest import RESULTS, ROOT
from youbot_capstone.cli import main
from youbot_capstone.csv_io import csv_text
from youbot_capstone.grade import FAIL, PASS, SKIP, WARN, grade
from youbot_capstone.grade.archive import MAX_TOTAL_BYTES
from youbot_capstone.grade.infer import DEFAULT_CUBE_INITIAL, infer_csv, initial_error
from youbot_capstone.grade.readme import find_pose, numbers
from youbot_capstone.grade.report import html_report, write_html
from youbot_capstone.grade.svgplot import COLOURS
from youbot_capstone.grade.tables import TableError, read_table
from youbot_capstone.outputs import xerr_text
from youbot_capstone.simulation import simulate
from youbot_capstone.task import parse_task

TOP_README = """youbot-capstone: the Modern Robotics capstone, mobile manipulation with the KUKA youBot.
Feedforward + PI task-space control; see results/*/README.txt for each run.
"""


def make_submission(dest):
    """The project's own results in the page's layout: README.txt, code/, results/."""
    dest.mkdir(parents=True)
    (dest / "README.txt").write_text(TOP_README)
    (dest / "code").mkdir()
    for f in sorted((ROOT / "code").glob("run_*.py")):
        shutil.copy(f, dest / "code" / f.name)
    shutil.copytree(RESULTS, dest / "results")
    return dest


def zip_folder(folder, zpath):
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(folder.rglob("*")):
            zf.write(p, p.relative_to(folder).as_posix())
    return zpath


def fails(report):
    """{(folder, item)} of every FAIL ("submission" for the top-level items)."""
    out = {("submission", i.name) for i in report.items if i.verdict == FAIL}
    return out | {(f.name, i.name) for f in report.folders for i in f.items if i.verdict == FAIL}


def item(report, folder, name):
    f = next(f for f in report.folders if f.name == folder)
    return next(i for i in f.items if i.name == name)


@pytest.fixture(scope="module")
def submission(tmp_path_factory):
    return make_submission(tmp_path_factory.mktemp("grade") / "sub")


@pytest.fixture(scope="module")
def submission_zip(submission, tmp_path_factory):
    return zip_folder(submission, tmp_path_factory.mktemp("gradezip") / "sub.zip")


@pytest.fixture
def copy(submission, tmp_path):
    """A private copy of the submission to break."""
    dest = tmp_path / "copy"
    shutil.copytree(submission, dest)
    return dest


# --- the project's own results --------------------------------------------------------------------


def test_project_results_grade_all_pass_as_a_folder_with_physics(submission, capsys):
    assert main(["grade", str(submission), "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    d = json.loads(out[-1])
    assert d["verdict"] == PASS and d["counts"][FAIL] == 0 and d["counts"][WARN] == 0 and d["counts"][SKIP] == 0
    assert [f["name"] for f in d["folders"]] == ["best", "overshoot", "newTask"]
    names = [i["name"] for i in d["folders"][0]["items"]]
    assert names == ["files", "Scene 6 rules", "cube poses", "initial error", "physics", "X_err", "README"]
    for f in d["folders"]:
        phys = next(i for i in f["items"] if i["name"] == "physics")
        assert phys["figures"]["success"] is True and phys["figures"]["position_error_m"] < 0.002
    assert any(line.startswith("grade: PASS") for line in out)


def test_project_results_grade_all_pass_as_a_zip(submission_zip, capsys):
    assert main(["grade", str(submission_zip), "--no-physics", "--json"]) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert d["source"] == "zip" and d["verdict"] == PASS
    assert d["counts"] == {PASS: 21, WARN: 0, FAIL: 0, SKIP: 3}


def test_figures_of_the_default_results(submission):
    r = grade(submission, physics=False)
    best, over = item(r, "best", "X_err").figures, item(r, "overshoot", "X_err").figures
    assert best["overshoot"] < 0.02 and best["converged_s"] < 0.5 * best["grasp_s"]
    assert 0.2 < over["overshoot"] < 0.35 and over["crossings"] >= 2
    np.testing.assert_allclose(best["grasp_s"], 10.11, atol=1e-9)
    poses = item(r, "newTask", "cube poses").figures
    np.testing.assert_allclose(poses["start"][:2], [-1.0, 0.8], atol=1e-3)  # task.toml's cube.initial
    np.testing.assert_allclose(poses["goal"][:2], [1.4, -0.6], atol=1e-3)
    ie = item(r, "best", "initial error").figures
    np.testing.assert_allclose([ie["position_m"], ie["angle_deg"]], [0.4643, 44.84], atol=5e-3)


def test_one_results_folder_is_graded_by_its_name(tmp_path):
    folder = shutil.copytree(RESULTS / "overshoot", tmp_path / "overshoot")
    r = grade(folder, physics=False)
    assert r.kind == "results folder" and [f.kind for f in r.folders] == ["overshoot"] and r.verdict == PASS


# --- broken copies: each fails on exactly its item ------------------------------------------------


def test_a_missing_video_fails_files(copy):
    (copy / "results/best/youbot.mp4").unlink()
    r = grade(copy, physics=False)
    assert fails(r) == {("best", "files")}
    assert "missing: video" in item(r, "best", "files").reason


def _write_run(folder, result):
    (folder / "youbot.csv").write_text(csv_text(result.configs))
    (folder / "Xerr.csv").write_text(xerr_text(result.xerr))


def test_a_csv_whose_cube_is_5_cm_off_fails_physics(tmp_path):
    folder = shutil.copytree(RESULTS / "best", tmp_path / "best")
    task = parse_task({"cube": {"initial": [1.05, 0.0, 0.0]}, "controller": {"Kp": 1.5}})
    _write_run(folder, simulate(task))
    r = grade(folder, physics=True)  # one replay: the point of this test
    assert fails(r) == {("best", "physics")}
    assert item(r, "best", "cube poses").verdict == WARN  # 50 mm off: near the default, physics decides
    assert 45 < item(r, "best", "cube poses").figures["start_from_default_mm"] < 55
    assert item(r, "best", "physics").figures["success"] is False


def test_a_gripper_that_closes_above_the_cube_fails_the_scene6_rules(copy):
    csv = copy / "results/best/youbot.csv"
    C = read_table(csv).values
    close = int(np.flatnonzero(np.diff(C[:, 12]) > 0)[0]) + 1
    C[close - 100 : close, 12] = 1  # closes at the standoff, 10 cm above the cube
    csv.write_text(csv_text(C))
    r = grade(copy, physics=False)
    assert fails(r) == {("best", "Scene 6 rules")}
    assert "overlap" in item(r, "best", "Scene 6 rules").reason


def test_inferred_poses_agree_with_check_s(submission):
    from youbot_capstone.check import cube_poses_from_csv
    from youbot_capstone.grade.infer import pose_distance

    for name in ("best", "overshoot", "newTask"):
        C = read_table(submission / "results" / name / "youbot.csv").values
        facts, (start, goal) = infer_csv(C), cube_poses_from_csv(C)
        for mine, theirs in ((facts.cube_start, start), (facts.cube_goal, goal)):
            d, yaw = pose_distance(mine, theirs)
            assert d < 1e-3 and yaw < np.radians(0.5), (name, mine, theirs)


def test_a_csv_that_arrives_only_just_is_a_physics_warning(tmp_path):
    folder = shutil.copytree(RESULTS / "best", tmp_path / "best")
    _write_run(folder, simulate(parse_task({"cube": {"initial": [1.016, 0.0, 0.0]}, "controller": {"Kp": 1.5}})))
    r = grade(folder)  # the nominal replay, then the 5 mm probe: the point of this test
    phys = item(r, "best", "physics")
    assert phys.verdict == WARN and fails(r) == set(), phys.reason
    assert phys.figures["success"] is True and phys.figures["margins"]["smallest_shift_m"] < 0.005
    assert "only just" in phys.reason


def test_best_with_an_overshooting_xerr_fails_xerr(copy):
    rows = (RESULTS / "overshoot/Xerr.csv").read_text().splitlines()[:2100]
    (copy / "results/best/Xerr.csv").write_text("\n".join(rows) + "\n")
    r = grade(copy, physics=False)
    assert fails(r) == {("best", "X_err")}
    assert "best must not overshoot" in item(r, "best", "X_err").reason


def test_an_xerr_not_converged_before_the_grasp_fails_xerr(copy):
    E = read_table(RESULTS / "overshoot/Xerr.csv").values
    slow = np.repeat(E, 4, axis=0)[: len(E)]  # the same response, four times slower
    (copy / "results/overshoot/Xerr.csv").write_text(xerr_text(slow))
    r = grade(copy, physics=False)
    assert fails(r) == {("overshoot", "X_err")}
    assert "not gone" in item(r, "overshoot", "X_err").reason


ROBOT_0_1_M = [0.717, -0.394, -0.23, -0.073, -0.008, -0.494, -0.84, 0.341, 0, 0, 0, 0, 0]  # {e} 0.097 m, 45° off


def test_an_initial_error_of_0_1_m_fails_initial_error(copy):
    task = parse_task({"robot": {"initial": ROBOT_0_1_M}, "controller": {"Kp": 1.5}})
    result = simulate(task)
    np.testing.assert_allclose(initial_error(result.configs[0])[0], 0.097, atol=1e-3)
    _write_run(copy / "results/best", result)
    r = grade(copy, physics=False)
    assert fails(r) == {("best", "initial error")}
    assert "position below 0.2 m" in item(r, "best", "initial error").reason


def test_new_task_with_the_default_poses_fails_cube_poses(copy):
    shutil.rmtree(copy / "results/newTask")
    shutil.copytree(RESULTS / "best", copy / "results/newTask")
    r = grade(copy, physics=False)
    assert fails(r) == {("newTask", "cube poses")}
    assert "must differ" in item(r, "newTask", "cube poses").reason


def test_an_xerr_with_a_time_column_and_a_header_passes(copy):
    E = read_table(RESULTS / "best/Xerr.csv").values
    t = np.arange(len(E)) * 0.01
    text = "# X_err log\ntime wx wy wz vx vy vz\n" + "\n".join(
        "\t".join(f"{v:.10g}" for v in (ti, *row)) for ti, row in zip(t, E)) + "\n"
    (copy / "results/best/Xerr.csv").write_text(text)
    r = grade(copy, physics=False)
    x = item(r, "best", "X_err")
    assert x.verdict == PASS and fails(r) == set()
    assert x.figures["time_source"] == "time column" and "1 header line skipped" in x.reason
    assert x.figures["converged_s"] == pytest.approx(2.99, abs=1e-9)


def test_an_xerr_per_control_step_is_mapped_to_time(copy):
    E = read_table(RESULTS / "best/Xerr.csv").values
    (copy / "results/best/Xerr.csv").write_text(xerr_text(np.repeat(E, 2, axis=0)))  # k = 2
    r = grade(copy, physics=False)
    x = item(r, "best", "X_err")
    assert x.verdict == PASS and "2 rows per CSV line" in x.figures["time_source"]
    assert x.figures["converged_s"] == pytest.approx(2.99, abs=0.006)


def test_a_csv_written_the_way_students_write_it_is_read(copy):
    csv = copy / "results/best/youbot.csv"
    rows = csv.read_text().splitlines()
    csv.write_bytes(("\r\n".join(", ".join(r.split(",")) + "," for r in rows) + "\r\n").encode())
    r = grade(copy, physics=False)
    assert fails(r) == set() and item(r, "best", "files").verdict == PASS
    assert item(r, "best", "cube poses").figures["grasp_line"] == 1011


def test_a_csv_with_a_header_line_is_a_warning(copy):
    csv = copy / "results/best/youbot.csv"
    csv.write_text("phi,x,y,J1,J2,J3,J4,J5,W1,W2,W3,W4,gripper\n" + csv.read_text())
    r = grade(copy, physics=False)
    assert fails(r) == set() and item(r, "best", "files").verdict == WARN
    assert "1 non-numeric line" in item(r, "best", "files").reason


def test_a_missing_results_folder_and_code_fail_the_submission_items(copy):
    shutil.rmtree(copy / "code")
    shutil.rmtree(copy / "results/newTask")
    r = grade(copy, physics=False)
    assert fails(r) == {("submission", "code"), ("submission", "results")}


def test_a_readme_pdf_is_read(copy):
    from matplotlib.figure import Figure

    (copy / "results/newTask/README.txt").unlink()
    fig = Figure()
    fig.text(0.05, 0.5, "FF + P, Kp = 2. Cube initial (x, y, theta) = (-1.0, 0.8, 0.6) rad, goal (1.4, -0.6, 2.0)")
    fig.savefig(copy / "results/newTask/README.pdf")
    r = grade(copy, physics=False)
    assert fails(r) == set() and item(r, "newTask", "README").verdict == PASS
    assert "README.pdf names the cube's initial" in item(r, "newTask", "README").reason


def test_a_readme_that_names_other_poses_fails_readme(copy):
    readme = copy / "results/newTask/README.txt"
    readme.write_text(readme.read_text().replace("(-1.000, 0.800, 0.600)", "(-1.000, 0.900, 0.600)"))
    r = grade(copy, physics=False)
    assert fails(r) == {("newTask", "README")}
    assert "initial (-1.000, 0.800, 34.4°)" in item(r, "newTask", "README").reason


def test_a_fifo_in_a_folder_submission_does_not_hang_it(copy):
    os.mkfifo(copy / "results/best/Xerr2.csv")
    os.mkfifo(copy / "results/overshoot/README.txt.fifo")
    r = grade(copy, physics=False)
    assert fails(r) == set()


def test_links_in_a_folder_submission_are_not_followed(copy):
    (copy / "results/best/secret.csv").symlink_to("/etc/passwd")
    r = grade(copy, physics=False)
    assert fails(r) == set() and "secret.csv: a symbolic link, not followed" in item(r, "best", "files").reason


GARBAGE = {
    "youbot.csv": [b"1,2,3\n4,5,6\n", b"\x00\x01binary", b"0,0,0,0,0,0,0,0,0,0,0,0,0\n" * 50,
                   b"1,2,3,4,5,6,7,8,9,10,11,12,0.5\n" * 3, b"1e9," * 12 + b"0\n" + b"0," * 12 + b"0\n"],
    "Xerr.csv": [b"nan,1,2,3,4,5\n", b"1,2,3,4,5,6\n", b"\xff\xfe\x00garbage", b"0,1,2,3,4,5,6\n0,1,2,3,4,5,6\n"],
    "youbot.mp4": [b"\x00\x00\x00\x01moov" + b"\x00" * 8, b"\x00\x00\x00\x10moov\x00\x00\x00\x08mvhd", b""],
    "README.txt": [b"\xff\xfe\x00\x00", b"(" * 100_000],
}


@pytest.mark.parametrize("name, data", [(n, d) for n, ds in GARBAGE.items() for d in ds])
def test_garbage_files_are_failures_not_tracebacks(copy, name, data, capsys):
    (copy / "results/newTask" / name).write_bytes(data)
    assert main(["grade", str(copy), "--no-physics", "--json"]) in (0, 1)
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    new = next(f for f in d["folders"] if f["name"] == "newTask")
    assert all(i["verdict"] != FAIL for f in d["folders"] if f["name"] != "newTask" for i in f["items"])
    assert new["verdict"] in (FAIL, WARN, PASS)


# --- readers -------------------------------------------------------------------------------------


@pytest.mark.parametrize("text", [
    "1,2,3\r\n4,5,6\r\n",
    "1, 2, 3,\n4, 5, 6,\n",
    "a;b;c\n1;2;3\n4;5;6\n",
    "1\t2\t3\n\n4\t2e0\t3\n",
    "% header\nx y z\n1 2 3\n4 5 6\n",
])
def test_read_table_accepts_what_students_write(tmp_path, text):
    p = tmp_path / "t.csv"
    p.write_text(text)
    np.testing.assert_array_equal(read_table(p).values[:, 0], [1, 4])


@pytest.mark.parametrize("text", ["1,2,3\n4,5\n", "1,2\nx,y\n", "1,nan\n", "a\nb\n"])
def test_read_table_refuses_ragged_or_non_numeric_data(tmp_path, text):
    p = tmp_path / "t.csv"
    p.write_text(text)
    with pytest.raises(TableError):
        read_table(p)


def test_readme_numbers_in_the_forms_students_write():
    goal = (0.0, -1.0, -np.pi / 2)
    for text in ("goal (0, -1, -pi/2)", "x = 0 m, y = -1 m, θ = -90°", "final: [0.0, -1.0, -1.5708]",
                 "Tsc_goal = [[0, 1, 0, 0], [-1, 0, 0, -1], [0, 0, 1, 0.025], [0, 0, 0, 1]]"):
        assert find_pose(numbers(text), goal) is not None, text
    assert find_pose(numbers("goal (0, -1.2, -pi/2) and J1..J5"), goal) is None


def test_cube_poses_inferred_from_the_default_csv(default_result):
    facts = infer_csv(default_result.configs)
    assert [s for _, s in facts.events] == [1, 0]
    np.testing.assert_allclose(facts.cube_start[:2], DEFAULT_CUBE_INITIAL[:2], atol=1e-3)
    np.testing.assert_allclose(facts.cube_goal[:2], [0.0, -1.0], atol=1e-3)
    assert abs(facts.release_height_m - 0.025) < 1e-3


# --- bad input and hostile zips ------------------------------------------------------------------


def test_not_a_submission_and_bad_options_exit_2_with_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes.zip").write_text("not a zip")
    for argv in (["grade", str(tmp_path / "nothing")], ["grade", str(tmp_path / "empty")],
                 ["grade", str(tmp_path / "notes.zip")],
                 ["grade", str(RESULTS / "best"), "--tse-initial", "1", "2", "3"],
                 ["grade", str(RESULTS / "best"), "--tse-initial"] + ["2"] * 16,
                 ["grade", str(RESULTS / "best"), "--html", str(tmp_path / "no/such/dir/r.html")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("error: ") and (len(err) == 1 or argv[-1] == "--tse-initial"), err


def test_tse_initial_option_is_used(capsys):
    shifted = "0,0,1,0.3, 0,1,0,0, -1,0,0,0.5"  # {e} 0.3 m further forward
    assert main(["grade", str(RESULTS / "best"), "--no-physics", "--json", "--tse-initial", shifted]) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    ie = next(i for i in d["folders"][0]["items"] if i["name"] == "initial error")
    assert abs(ie["figures"]["position_m"] - 0.4643) > 0.05


def _zip_with(path, members, *, symlink=None, flag_bits=0):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members:
            zf.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink[0])
            info.create_system = 3
            info.external_attr = (0o120777 << 16)
            zf.writestr(info, symlink[1])
    if flag_bits:  # zipfile writes no encrypted members: set the flag in both headers
        data = bytearray(path.read_bytes())
        for sig, offset in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
            at = data.find(sig)
            while at >= 0:
                data[at + offset] |= flag_bits
                at = data.find(sig, at + 4)
        path.write_bytes(bytes(data))
    return path


def _forged_bomb(path, declared, count):
    """``count`` small members whose headers each declare ``declared`` bytes (a 10 GB bomb on paper)."""
    _zip_with(path, [(f"results/best/big{i}.csv", b"0" * 1000) for i in range(count)])
    data = bytearray(path.read_bytes())
    for sig, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = data.find(sig)
        while at >= 0:
            data[at + offset : at + offset + 4] = struct.pack("<I", declared)
            at = data.find(sig, at + 4)
    path.write_bytes(bytes(data))
    return path


def _lying_bomb(path):
    """A member that declares 1,000 bytes and inflates to 64 MiB (deflate segments of zeros)."""
    seg = zlib.compressobj(9, zlib.DEFLATED, -15)
    piece = seg.compress(b"\0" * 2**20) + seg.flush(zlib.Z_FULL_FLUSH)
    stream = piece * 64 + zlib.compressobj(9, zlib.DEFLATED, -15).flush()
    _zip_with(path, [("results/best/big.csv", b"x" * 1000)])
    data = path.read_bytes()
    zf = zipfile.ZipFile(path)
    info = zf.infolist()[0]
    zf.close()
    head = 30 + len(info.filename.encode()) + len(info.extra)
    start = info.header_offset + head
    old = info.compress_size
    out = bytearray(data[:start] + stream + data[start + old :])
    # fix the compressed sizes (local header at 18, central at 20) and the central directory offset
    struct.pack_into("<I", out, info.header_offset + 18, len(stream))
    cd = out.find(b"PK\x01\x02")
    struct.pack_into("<I", out, cd + 20, len(stream))
    eocd = out.rfind(b"PK\x05\x06")
    struct.pack_into("<I", out, eocd + 16, cd)
    path.write_bytes(bytes(out))
    return path


def _bzip2(path):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_BZIP2) as zf:
        zf.writestr("results/best/youbot.csv", b"0" * 10_000)
    return path


def _truncated(src, path):
    data = src.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _corrupt(src, path):
    data = bytearray(src.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 64] = bytes(64)
    path.write_bytes(bytes(data))
    return path


HOSTILE = {
    "dotdot": lambda p, s: _zip_with(p, [("results/best/../../../evil.txt", b"gotcha")]),
    "absolute": lambda p, s: _zip_with(p, [("/tmp/evil.txt", b"gotcha")]),
    "backslash-absolute": lambda p, s: _zip_with(p, [("\\evil.txt", b"gotcha")]),
    "symlink": lambda p, s: _zip_with(p, [("results/best/README.txt", b"hi")], symlink=("results/best/etc", "/etc")),
    "bomb-10GB-forged": lambda p, s: _forged_bomb(p, 3_500_000_000, 3),
    "bomb-lying-header": lambda p, s: _lying_bomb(p),
    "bomb-many-members": lambda p, s: _forged_bomb(p, 150_000_000, 70),  # each under the member limit
    "encrypted": lambda p, s: _zip_with(p, [("results/best/youbot.csv", b"1,2")], flag_bits=0x1),
    "truncated": lambda p, s: _truncated(s, p),
    "bzip2": lambda p, s: _bzip2(p),
    "corrupt": lambda p, s: _corrupt(s, p),
}


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_zips_exit_2_and_write_nothing(kind, tmp_path, submission_zip, monkeypatch, capsys):
    box = tmp_path / "box"  # the archive's folder; nothing may appear beside it
    temp = tmp_path / "temp"  # the temporary folder's parent: empty again afterwards
    work = tmp_path / "work"  # the working directory: stays empty
    for d in (box, temp, work):
        d.mkdir()
    zpath = HOSTILE[kind](box / f"{kind}.zip", submission_zip)
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.chdir(work)
    assert main(["grade", str(zpath), "--json"]) == 2
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {zpath}: "), err
    assert "Traceback" not in cap.err
    assert json.loads(cap.out) == {"error": err[0].removeprefix("error: "), "exit_status": 2}  # --json: exit 2 too
    assert list(temp.iterdir()) == [] and list(work.iterdir()) == []
    assert [p.name for p in box.iterdir()] == [zpath.name]
    assert not list(tmp_path.rglob("evil.txt")) and not os.path.exists("/tmp/evil.txt")


def test_bomb_limits_are_far_below_the_bomb():
    assert 3 * 3_500_000_000 > 20 * MAX_TOTAL_BYTES


# --- the HTML report in headless Chromium --------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROME_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--enable-logging=stderr", "--v=0", "--hide-scrollbars"]


def _screenshot(page, png, profile, size=(1200, 2400)):
    """Chromium's screenshot of ``page``; returns its console messages (lines of its log)."""
    proc = subprocess.run([CHROMIUM, *CHROME_FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
                           f"--screenshot={png}", page.as_uri()], capture_output=True, text=True, timeout=120)
    assert png.exists(), proc.stderr[-2000:]
    return [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it with "
                    "apt-get when it can; here it could not)")
def test_html_report_renders_in_headless_chromium(submission_zip, tmp_path):
    from PIL import Image

    page = tmp_path / "report.html"
    assert main(["grade", str(submission_zip), "--no-physics", "--html", str(page)]) == 0
    html = page.read_text()
    assert html.count("<svg") == 3 and "<script" not in html and "data:application/pdf;base64," in html
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # written atomically
    png = tmp_path / "shot.png"
    console = _screenshot(page, png, tmp_path / "profile")
    assert console == []
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    # The plot region: where the plots' line colours are; it must be neither blank nor flat.
    found = []
    for hexc in COLOURS:
        rgb = np.array([int(hexc[i : i + 2], 16) for i in (1, 3, 5)])
        found.append(np.all(np.abs(img - rgb) <= 12, axis=2))
        assert found[-1].sum() > 100, hexc  # every component's line (and legend entry) is visible
    ys, xs = np.nonzero(np.any(found, axis=0))
    region = img[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    assert region.shape[0] > 150 and region.shape[1] > 300
    assert region.std() > 20  # not blank


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_the_console_check_sees_errors(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<html><body><script>console.error('boom'); missingFunction();</script></body></html>")
    console = _screenshot(page, tmp_path / "bad.png", tmp_path / "profile", size=(400, 300))
    assert any("boom" in line for line in console) and any("missingFunction" in line for line in console)


def test_file_names_cannot_forge_report_lines(copy, capsys):
    os.rename(copy / "results/best/log.txt", os.fsencode(copy / "results/best") + b"/log\nPASS  forged\xff.txt")
    assert main(["grade", str(copy), "--no-physics", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert not any(line.startswith("PASS  forged") for line in out)
    assert "log\\nPASS  forged\\xff.txt" in json.loads(out[-1])["folders"][0]["items"][0]["figures"]["log"]


def test_html_escapes_the_submission_s_strings(copy, tmp_path):
    evil = copy / "results/best/<img src=x onerror=alert(1)>.log"
    shutil.move(copy / "results/best/log.txt", evil)
    r = grade(copy, physics=False)
    html = html_report(r)
    assert "<img src=x" not in html and "&lt;img src=x onerror=alert(1)&gt;" in html
    out = tmp_path / "r.html"
    write_html(out, html)
    assert out.read_text() == html
