"""The X_err plot: Xerr.png holds the pixels matplotlib draws, and the grid is where the ticks are."""

import io

import numpy as np
from PIL import Image

from youbot_capstone import outputs


def test_png_is_the_figure_matplotlib_draws_as_rgb(default_result):
    fig = outputs.error_plot(default_result, "results/best: feedforward + PI")
    png = Image.open(io.BytesIO(outputs._figure_bytes(fig, "png")))
    mpl = io.BytesIO()
    fig.savefig(mpl, format="png", dpi=outputs.PLOT_DPI)
    reference = Image.open(mpl)
    assert png.mode == "RGB" and png.size == reference.size == (720, 640)
    assert png.info["Creator"].startswith("youbot-capstone") and round(png.info["dpi"][0]) == outputs.PLOT_DPI
    rgba = np.asarray(reference)
    assert np.all(rgba[..., 3] == 255)  # opaque: RGB loses nothing
    np.testing.assert_array_equal(np.asarray(png), rgba[..., :3])


def test_grid_lines_are_at_the_ticks_drawn_and_only_inside_the_view(default_result):
    fig = outputs.error_plot(default_result)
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

    fig = outputs.error_plot(default_result)
    outputs._figure_bytes(fig, "png")
    assert fig.subplotpars.left == outputs._MARGINS["left"]  # the committed plots keep their margins
    xerr = default_result.xerr.copy()
    xerr[:, 3:] = xerr[:, 3:] * 0.03 - 0.0125
    narrow = outputs.error_plot(dataclasses.replace(default_result, xerr=xerr))
    canvas = FigureCanvasAgg(narrow)
    canvas.draw()
    assert min(ax.yaxis.label.get_window_extent(canvas.get_renderer()).x0 for ax in narrow.axes) < 0  # cut off
    outputs._figure_bytes(narrow, "png")
    assert narrow.subplotpars.left > outputs._MARGINS["left"]
    for dpi in (72, outputs.PLOT_DPI):  # the PDF's points and the PNG's pixels
        narrow.dpi = dpi
        canvas = FigureCanvasAgg(narrow)
        canvas.draw()
        assert min(ax.yaxis.label.get_window_extent(canvas.get_renderer()).x0 for ax in narrow.axes) > 0
