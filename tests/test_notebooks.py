"""Every course notebook runs top to bottom on a real Jupyter kernel, in fast mode (one line each)."""

from __future__ import annotations

import pytest

from gentlegrasp_min.notebooks import notebook_dir, run_notebook

pytestmark = pytest.mark.notebook


@pytest.fixture
def run(request):
    full = request.config.getoption("--full")
    return lambda name: run_notebook(notebook_dir() / name, fast=not full)


def test_00_overview(run): run("00_overview.ipynb")
def test_01_marker_deformation(run): run("01_marker_deformation.ipynb")
def test_02_fem_force_map(run): run("02_fem_force_map.ipynb")
def test_03_contact_factor(run): run("03_contact_factor.ipynb")
def test_04_tactile_simulator(run): run("04_tactile_simulator.ipynb")
def test_05_demonstrations(run): run("05_demonstrations.ipynb")
def test_06_dual_cnn(run): run("06_dual_cnn.ipynb")
def test_07_closed_loop(run): run("07_closed_loop.ipynb")
def test_08_playground(run): run("08_playground.ipynb")
