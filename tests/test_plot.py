"""The X_err plot: Xerr.png holds the pixels matplotlib draws, the grid is where the ticks are, and
the plot drawn by ``run``'s second process (plot_process) is the same file as drawn in one."""

import io
import os
import pickle
import shutil
import signal

import numpy as np
import pytest
from PIL import Image

from conftest import RESULTS
from youbot_capstone import outputs, plot
from youbot_capstone.plot_process import PlotProcess


def test_png_is_the_figure_matplotlib_draws_as_rgb(default_result):
    fig = plot.error_plot(default_result, "results/best: feedforward + PI")
    png = Image.open(io.BytesIO(plot.figure_bytes(fig, "png")))
    mpl = io.BytesIO()
    fig.savefig(mpl, format="png", dpi=outputs.PLOT_DPI)
    reference = Image.open(mpl)
    assert png.mode == "RGB" and png.size == reference.size == (720, 640)
    assert png.info["Creator"].startswith("youbot-capstone") and round(png.info["dpi"][0]) == outputs.PLOT_DPI
    rgba = np.asarray(reference)
    assert np.all(rgba[..., 3] == 255)  # opaque: RGB loses nothing
    np.testing.assert_array_equal(np.asarray(png), rgba[..., :3])


def test_grid_lines_are_at_the_ticks_drawn_and_only_inside_the_view(default_result):
    fig = plot.error_plot(default_result)
    fig.savefig(io.BytesIO(), format="png", dpi=20)
    for ax in fig.axes:
        grids = [c for c in ax.collections if c.get_zorder() == 1.5]
        assert len(grids) == 2  # one for the x grid, one for the y grid
        for axis, grid, k in ((ax.xaxis, grids[0], 0), (ax.yaxis, grids[1], 1)):
            lo, hi = sorted(axis.get_view_interval())
            ticks = axis.get_majorticklocs()
            assert len(ticks) >= 3 and all(lo <= t <= hi for t in ticks)  # none made outside the view
            at = sorted(segment[0][k] for segment in grid.get_segments())
            np.testing.assert_allclose(at, sorted(ticks), rtol=0, atol=0)
    # the segment and gripper marks: one collection a panel, at the plan's lines
    plan = default_result.plan
    lines = [plan.line_ranges()[0][1], *plan.event_lines("close"), *plan.event_lines("open")]
    for ax in fig.axes:
        marks = [c for c in ax.collections if c.get_zorder() == 2]
        assert len(marks) == 1
        np.testing.assert_allclose([s[0][0] for s in marks[0].get_segments()], np.array(lines) * 0.01, atol=1e-12)


def test_a_y_label_that_would_be_cut_off_widens_the_left_margin(default_result):
    """Tick labels of three decimals (a linear error within ±2 cm) push "linear error [m]" past the
    fixed left margin: the PNG's draw sees it and widens the margin, for the PNG and then the PDF."""
    import dataclasses

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot.error_plot(default_result)
    plot.figure_bytes(fig, "png")
    assert fig.subplotpars.left == plot._MARGINS["left"]  # the committed plots keep their margins
    xerr = default_result.xerr.copy()
    xerr[:, 3:] = xerr[:, 3:] * 0.03 - 0.0125
    narrow = plot.error_plot(dataclasses.replace(default_result, xerr=xerr))
    canvas = FigureCanvasAgg(narrow)
    canvas.draw()
    assert min(ax.yaxis.label.get_window_extent(canvas.get_renderer()).x0 for ax in narrow.axes) < 0  # cut off
    plot.figure_bytes(narrow, "png")
    assert narrow.subplotpars.left > plot._MARGINS["left"]
    for dpi in (72, outputs.PLOT_DPI):  # the PDF's points and the PNG's pixels
        narrow.dpi = dpi
        canvas = FigureCanvasAgg(narrow)
        canvas.draw()
        assert min(ax.yaxis.label.get_window_extent(canvas.get_renderer()).x0 for ax in narrow.axes) > 0


def test_outputs_still_gives_the_plot_functions(default_result):
    assert outputs.error_plot is plot.error_plot and outputs.figure_bytes is plot.figure_bytes
    data = outputs.plot_data(default_result, "t")
    assert data.title == "t" and data.xerr is default_result.xerr and len(data.marks) == 3


def _reaped(pid: int) -> bool:
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def test_the_plot_process_draws_the_same_files_and_is_reaped(default_result):
    assert PlotProcess.start() is None  # matplotlib is imported here: a second process would not pay
    data = outputs.plot_data(default_result, "results/best: feedforward + P")
    process = PlotProcess.start(force=True)
    pid = process.pid
    files = process.plot_files(data)
    assert files == plot.plot_files(data) and set(files) == {"Xerr.pdf", "Xerr.png"}
    assert process.pid is None and _reaped(pid)
    assert process.plot_files(data) is None  # one plot a process


def test_a_failed_or_unused_plot_process_gives_none_and_leaves_no_child(default_result):
    with PlotProcess.start(force=True) as process:  # the child cannot draw this: it says nothing
        pid = process.pid
        assert process.plot_files("not plot data") is None
    assert _reaped(pid)
    process = PlotProcess.start(force=True)  # killed before it answers
    pid = process.pid
    os.kill(pid, signal.SIGKILL)
    assert process.plot_files(outputs.plot_data(default_result)) is None and _reaped(pid)
    with PlotProcess.start(force=True) as process:  # never asked (the run failed first)
        pid = process.pid
    assert _reaped(pid)


def test_a_plot_process_that_hangs_is_given_up_at_the_deadline(default_result, monkeypatch):
    """A child that never reads (stopped here, as a deadlock would leave it): the parent's write of
    the request, larger than a pipe holds, gives up at the deadline instead of blocking forever."""
    from youbot_capstone import plot_process

    monkeypatch.setattr(plot_process, "TIMEOUT", 1.0)
    process = PlotProcess.start(force=True)
    pid = process.pid
    os.kill(pid, signal.SIGSTOP)
    data = outputs.plot_data(default_result)
    assert len(pickle.dumps(data)) > 1 << 16  # more than a pipe buffer
    assert process.plot_files(data) is None and _reaped(pid)


def _run_files(tmp_path, monkeypatch, name, start):
    from youbot_capstone.cli import main

    folder = tmp_path / name / "results" / "best"
    folder.mkdir(parents=True)
    shutil.copyfile(RESULTS / "best" / "task.toml", folder / "task.toml")
    monkeypatch.chdir(tmp_path / name)
    monkeypatch.setattr(PlotProcess, "start", start)
    assert main(["run", "results/best", "--quiet"]) == 0
    return {f.name: f.read_bytes() for f in folder.iterdir()}


def _started(pids: list[int], kill: bool = False):
    """A ``PlotProcess.start`` that forks here too (matplotlib is imported in the test process),
    records the child and, with ``kill``, kills it at once."""
    original = PlotProcess.start

    def start(force=False):
        process = original(force=True)
        pids.append(process.pid)
        if kill:
            os.kill(process.pid, signal.SIGKILL)
        return process

    return start


def test_run_writes_the_same_files_with_and_without_the_plot_process(tmp_path, monkeypatch):
    pids, answered = [], []
    original_files = PlotProcess.plot_files

    def spy(self, data):
        files = original_files(self, data)
        answered.append(files is not None)
        return files

    monkeypatch.setattr(PlotProcess, "plot_files", spy)
    two = _run_files(tmp_path, monkeypatch, "two", _started(pids))
    assert answered == [True] and _reaped(pids[0])  # the child drew the plot
    one = _run_files(tmp_path, monkeypatch, "one", lambda force=False: None)
    assert two == one and {"Xerr.pdf", "Xerr.png", "youbot.csv", "log.txt"} <= set(one)
    for name in ("youbot.csv", "Xerr.csv", "README.txt"):
        assert one[name] == (RESULTS / "best" / name).read_bytes(), name


def test_a_run_whose_plot_process_dies_draws_the_plot_itself(tmp_path, monkeypatch):
    pids = []
    killed = _run_files(tmp_path, monkeypatch, "killed", _started(pids, kill=True))
    one = _run_files(tmp_path, monkeypatch, "one", lambda force=False: None)
    assert killed == one and _reaped(pids[0])


def test_a_run_that_fails_stops_its_plot_process(tmp_path, monkeypatch, capsys):
    from youbot_capstone import simulation
    from youbot_capstone.cli import main
    from youbot_capstone.errors import PlanningError

    started = []

    def refuse(task):
        raise PlanningError("cube.goal", "out of the arm's reach (a test)")

    folder = tmp_path / "results" / "best"
    folder.mkdir(parents=True)
    shutil.copyfile(RESULTS / "best" / "task.toml", folder / "task.toml")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(PlotProcess, "start", _started(started))
    monkeypatch.setattr(simulation, "simulate", refuse)
    assert main(["run", "results/best"]) == PlanningError.exit_status
    assert capsys.readouterr().err.strip().startswith("error: cube.goal:")
    assert len(started) == 1 and _reaped(started[0])
    assert sorted(f.name for f in folder.iterdir()) == ["task.toml"]  # nothing written


def test_a_fresh_run_process_leaves_matplotlib_to_the_plot_process(tmp_path):
    """As users run it (a new process): the process that simulates never imports matplotlib, and
    the files are those of a run that draws the plot itself."""
    import subprocess
    import sys

    from youbot_capstone.plot_process import ENV

    probe = ("import sys; from youbot_capstone.cli import main; rc = main(['run', 'results/best', '--quiet']); "
             "print(rc, 'matplotlib' in sys.modules)")
    outputs_of = {}
    for name, value in (("two", None), ("one", "0")):
        folder = tmp_path / name / "results" / "best"
        folder.mkdir(parents=True)
        shutil.copyfile(RESULTS / "best" / "task.toml", folder / "task.toml")
        env = {k: v for k, v in os.environ.items() if k != ENV} | ({ENV: value} if value else {})
        done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path / name, env=env, capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        outputs_of[name] = (done.stdout.split(), {f.name: f.read_bytes() for f in folder.iterdir()})
    assert outputs_of["two"][0] == ["0", "False"] and outputs_of["one"][0] == ["0", "True"]
    assert outputs_of["two"][1] == outputs_of["one"][1]


@pytest.mark.parametrize("value", ["0", "false", "No", " off "])
def test_the_environment_turns_the_plot_process_off(monkeypatch, value):
    import sys

    from youbot_capstone.plot_process import ENV

    monkeypatch.setattr(sys, "modules", {k: v for k, v in sys.modules.items() if not k.startswith("matplotlib")})
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv(ENV, value)
    assert PlotProcess.start() is None


# --- the committed figures, re-drawn and looked at --------------------------------------------------


def _pixels(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


def _looks_like(drawn: bytes, committed_path) -> None:
    """The re-drawn PNG is not blank and is the committed one (same size; pixels within a few levels,
    so a matplotlib release that moves antialiasing does not fail it, a changed figure does)."""
    new, old = _pixels(drawn), _pixels(committed_path.read_bytes())
    assert new.std() > 20 and (new < 128).mean() > 0.005, "blank"
    assert new.shape == old.shape, (new.shape, old.shape)
    diff = np.abs(new - old).max(axis=2)
    assert (diff > 64).mean() < 0.002, f"{committed_path}: {(diff > 64).mean():.2%} of the pixels differ"


def _inside(lo: float, hi: float, view: tuple[float, float]) -> bool:
    a, b = sorted(view)
    return a <= lo and hi <= b


@pytest.mark.parametrize("name", ["best", "overshoot", "newTask", "throw", "obstacles"])
def test_committed_error_plot_is_what_the_run_draws_and_shows_every_value(name):
    if name == "obstacles":
        pytest.importorskip("ompl")
    from youbot_capstone.check import check_csv
    from youbot_capstone.simulation import simulate
    from youbot_capstone.task import load_task

    folder = RESULTS / name
    task = load_task(folder)
    result = simulate(task)
    files = outputs.render_outputs(result, check_csv(task, result.configs), command="run", folder=f"results/{name}")
    _looks_like(files["Xerr.png"], folder / "Xerr.png")
    fig = plot.error_plot(result, f"results/{name}")
    assert len(fig.axes) == 3
    E = result.xerr
    norm = np.linalg.norm(E, axis=1)
    assert _inside(E[:, :3].min(), E[:, :3].max(), fig.axes[0].get_ylim())
    assert _inside(E[:, 3:].min(), E[:, 3:].max(), fig.axes[1].get_ylim())
    assert _inside(norm.min(), norm.max(), fig.axes[2].get_ylim())  # every phase, however small
    assert _inside(result.times[0], result.times[-1], fig.axes[2].get_xlim())


def test_log_limits_hold_every_positive_value_and_an_all_zero_series():
    assert plot.log_limits([1.0, 3e-11, 1e-4]) == (1e-11, 3.0)
    lo, hi = plot.log_limits([0.0, 2e-14, 0.5])
    assert lo <= 2e-14 and hi >= 0.5
    assert plot.log_limits([0.0, 0.0]) == (plot.LOG_FLOOR, 1.0)


@pytest.fixture(scope="module")
def variants():
    import runpy

    from youbot_capstone.simulation import simulate
    from youbot_capstone.task import load_task

    module = runpy.run_path(str(RESULTS.parent / "code" / "run_variants.py"), run_name="variants")
    results = [simulate(load_task(RESULTS / "variants" / folder)) for folder, *_ in module["VARIANTS"]]
    fig = module["variants_figure"](results, [name for _, name, *_ in module["VARIANTS"]])
    return module, results, fig


def test_committed_variants_figure_is_what_the_runscript_draws(variants):
    _, _, fig = variants
    _looks_like(plot.figure_bytes(fig, "png"), RESULTS / "variants" / "Xerr_variants.png")


def test_variants_figure_one_colour_a_controller_neutral_marks_legend_outside_nothing_clipped(variants):
    from matplotlib.colors import to_rgb

    module, results, fig = variants
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    curves = ax.get_lines()[: len(results)]
    colours = [to_rgb(c.get_color()) for c in curves]
    assert len(set(colours)) == len(results)  # one colour a controller
    marks = [line for line in ax.get_lines()[len(results):]]
    assert marks and all(to_rgb(m.get_color()) not in colours for m in marks)  # neutral event marks
    for line, result in zip(curves, results):  # every curve inside the view (its first value, if 0, excepted)
        y = np.asarray(line.get_ydata())
        assert _inside(y.min(), y.max(), ax.get_ylim()), line.get_label()
        assert len(y) >= len(result.times) - 1
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    legend = ax.get_legend().get_window_extent(renderer)
    axes_box = ax.get_window_extent(renderer)
    assert legend.x0 >= axes_box.x1  # outside the curves
    figure_box = fig.bbox
    for artist in [ax.get_legend(), ax.title, ax.xaxis.label, ax.yaxis.label, fig._suptitle]:
        box = artist.get_window_extent(renderer)
        assert figure_box.x0 <= box.x0 and box.x1 <= figure_box.x1 and box.y1 <= figure_box.y1, artist


def test_committed_top_view_is_what_the_runscript_draws(tmp_path):
    pytest.importorskip("ompl")
    import runpy

    from youbot_capstone.csv_io import read_csv
    from youbot_capstone.obstacles.figure import top_view_figure
    from youbot_capstone.planning import plan_task
    from youbot_capstone.task import load_task

    module = runpy.run_path(str(RESULTS.parent / "code" / "run_obstacles.py"), run_name="obstacles")
    shutil.copy(RESULTS / "obstacles" / "youbot.csv", tmp_path / "youbot.csv")
    path = module["write_top_view"](RESULTS / "obstacles", tmp_path)
    _looks_like(path.read_bytes(), RESULTS / "obstacles" / "top_view.png")
    task = load_task(RESULTS / "obstacles")
    configs = read_csv(RESULTS / "obstacles" / "youbot.csv")
    fig = top_view_figure(task, configs, plan_task(task))
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert _inside(configs[:, 1].min(), configs[:, 1].max(), ax.get_xlim())
    assert _inside(configs[:, 2].min(), configs[:, 2].max(), ax.get_ylim())
    texts = [t.get_text() for t in ax.texts]
    assert all(f"obstacle {i + 1}" in "\n".join(texts) for i in range(len(task.obstacles)))  # words, not codes
    assert not any(t.strip().replace("/", "").isdigit() for t in texts)
    legend = fig.legends[0]
    # every legend entry has the colour it has in the drawing: the outlines grey, the planned paths theirs
    drawn = {to for to in (p.get_edgecolor()[:3] for p in ax.patches)}
    for handle, text in zip(legend.legend_handles, legend.get_texts()):
        if "outline" in text.get_text():
            assert tuple(handle.get_edgecolor()[:3]) in drawn
