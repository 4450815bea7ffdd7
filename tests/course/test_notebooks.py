"""Every course notebook runs top to bottom on a real Jupyter kernel, in fast mode (one line each),
and every figure it draws is legible as JupyterLab shows it in a 1,008 px column: the kernel runs with
:func:`gentlegrasp_min.plotstyle.install_audit`, which measures each figure after its cell (and each
animation converted to HTML) and the test fails naming the notebook, cell, figure and text."""

from __future__ import annotations

import json

import nbformat
import pytest

from gentlegrasp_min.course import notebooks as nbt
from gentlegrasp_min.course.notebooks import notebook_dir

pytestmark = pytest.mark.notebook


@pytest.fixture
def run(notebook_runs):
    """Run a notebook with the figure audit installed in its kernel (an IPython startup file), then
    fail on any illegible figure.  The runs come from the session's pool (tests/notebook_pool.py),
    fast mode unless --full."""

    def go(name):
        nb = notebook_runs.result("master", name)
        problems = figure_problems(nb, notebook_runs.report(name))
        assert not problems, f"{name}: {len(problems)} figure problem(s):\n" + "\n".join(problems)
        return nb

    return go


def figure_problems(nb, report) -> list[str]:
    """The audit's findings, each naming the cell (its number and first line) and the figure."""
    if not report.exists():
        return []
    code = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]  # the cells nbclient runs
    out = []
    for line in report.read_text().splitlines():
        rec = json.loads(line)
        k = rec["cell"]
        first = code[k - 1].source.strip().splitlines()[0][:60] if k and 0 < k <= len(code) else "?"
        out.append(f"  cell {k} ({first!r}), {rec['figure']}: {rec['problem']}")
    return out


def test_the_audit_runs_in_the_kernel(run, tmp_path):
    """The hook is live: a deliberately bad figure is reported (else every notebook would 'pass')."""
    nb = nbt.read(notebook_dir() / "00_overview.ipynb")
    nb.cells = [next(c for c in nb.cells if c.cell_type == "code"), nbformat.v4.new_code_cell(
        "fig, ax = plt.subplots(figsize=(20, 2))\nax.plot([0, 1], [0, 1], label='x')\n"
        "ax.legend(loc='center')\nax.set_title('tiny', fontsize=5)")]
    path = nbt.write(nb, tmp_path / "bad.ipynb")
    with pytest.raises(AssertionError, match=r"(?s)below 9 px.*title 'tiny'.*covers 'x'"):
        run(str(path))             # notebook_dir() / an absolute path is that path


def test_00_overview(run): run("00_overview.ipynb")
def test_01_marker_deformation(run): run("01_marker_deformation.ipynb")
def test_02_fem_force_map(run): run("02_fem_force_map.ipynb")
def test_03_contact_factor(run): run("03_contact_factor.ipynb")
def test_04_tactile_simulator(run): run("04_tactile_simulator.ipynb")
def test_05_demonstrations(run): run("05_demonstrations.ipynb")
def test_06_dual_cnn(run): run("06_dual_cnn.ipynb")
def test_07_closed_loop(run): run("07_closed_loop.ipynb")
def test_08_playground(run): run("08_playground.ipynb")
