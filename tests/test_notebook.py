"""The notebook runs where Jupyter runs it (its own folder) and teaches: the page's values, a figure a
milestone, the 6×9 Jacobian, the verdicts in words, links to the docs."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import ROOT

NOTEBOOK = ROOT / "code" / "notebooks" / "capstone.ipynb"


@pytest.fixture(scope="module")
def executed():
    """The notebook executed with code/notebooks as the working folder (Jupyter's default)."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()  # raises CellExecutionError on any error
    return nb


def _text(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)


def test_the_notebook_finds_the_results_from_its_own_folder(executed):
    assert "results/best: found" in _text(executed)


def test_each_milestone_shows_the_page_s_test_values(executed):
    text = _text(executed)
    # milestone 1: 0.475 m forward and sideways, 1.234 rad spin, half with the 5 rad/s limit
    assert re.search(r"forward .* 0\.000 +0\.475 +0\.000 +0\.000, 0\.237, 0\.000", text)
    assert re.search(r"sideways .* 0\.000 +0\.000 +0\.475", text)
    assert re.search(r"spin .* 1\.234 +0\.000 +0\.000 +0\.617", text)
    # milestone 2: eight named segments
    assert len(re.findall(r"segment \d: ", text)) == 8
    # milestone 3: X_err, the two twists, the controls, within the page's rounding
    for label, page, atol in (("X_err          =", [0, 0.171, 0, 0.080, 0, 0.107], 5e-4),
                              ("V, Kp = Ki = 0 =", [0, 0, 0, 21.409, 0, 6.455], 5e-4),
                              ("V, Kp = I      =", [0, 0.171, 0, 21.488, 0, 6.562], 5e-4),
                              ("controls (u1..u4, θ̇1..θ̇5) =",
                               [157.5] * 4 + [0, -654.3, 1400.9, -746.8, 0], 0.05)):
        np.testing.assert_allclose(_printed(text, label), page, atol=atol, err_msg=label)


def _printed(text: str, label: str) -> np.ndarray:
    """The numbers of the array printed after ``label``."""
    inside = text.split(label, 1)[1].split("[", 1)[1].split("]", 1)[0]
    return np.array([float(v) for v in inside.split()])


def test_the_jacobian_is_printed_as_a_6_by_9_matrix(executed):
    text = _text(executed)
    block = text.split("J_e (6×9)")[1].split("controls")[0]
    rows = [line for line in block.splitlines() if line.strip().startswith("[")]
    assert len(rows) == 6
    assert all(len(re.findall(r"-?\d+\.\d+|-?\d+\.(?!\d)|\b0\b", r)) == 9 for r in rows), rows


def test_a_figure_per_milestone_and_for_the_error(executed):
    images = [o for c in executed.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) == 3  # the three drives, the reference (x/y/z and 3D), X_err (with its log panel)
    sources = "\n".join(c.source for c in executed.cells if c.cell_type == "code")
    assert "semilogy" in sources and 'projection="3d"' in sources and "[rad]" in sources and "[m]" in sources


def test_the_verdicts_are_said_in_words(executed):
    text = _text(executed)
    assert "In words: the CSV is right by every rule." in text
    pytest.importorskip("mujoco")
    assert re.search(r"In words: the cube was picked up, carried and put down; it rests at .* mm and .*° from "
                     r"the goal\.", text)


def test_the_notebook_links_the_docs_pages_relative_to_itself():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    links = re.findall(r"\]\(([^)]+\.md)\)", "\n".join(c.source for c in nb.cells if c.cell_type == "markdown"))
    assert {"../../docs/how-it-works.md", "../../docs/physics.md", "../../docs/grading.md"} <= set(links)
