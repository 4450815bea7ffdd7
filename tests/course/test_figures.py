"""The package's plotting functions draw legible figures (``plotstyle.audit`` finds nothing) at the
slider values where notebooks 01 and 03 once printed labels over each other or curves under a legend,
and every signed field is drawn on a colour scale centred on zero (a zero, e.g. a masked marker, is the
neutral colour, never the end of the scale)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from gentlegrasp_min import control, markers, plotstyle
from gentlegrasp_min.fem import GelPad, plot_force_field
from gentlegrasp_min.model import ConfusionMatrix, confusion_matrix, plot_channels, plot_confusion, plot_confusions

GRID = markers.marker_grid()


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def _slider_field(depth_mm=0.8, shear_x_mm=0.2, shear_y_mm=0.0, twist_deg=3.0, stick_ratio=1.0):
    """Notebook 01's ``draw_contact``: the field its sliders give (radius 20 mm)."""
    return markers.combined_field(GRID, depth=max(depth_mm, 0.05) * 1e-3, radius=20e-3,
                                  shear=(shear_x_mm * 1e-3, shear_y_mm * 1e-3),
                                  twist=np.deg2rad(twist_deg), stick_ratio=stick_ratio)


@pytest.mark.parametrize("depth", [0.05, 0.8, 1.10, 1.5])
@pytest.mark.parametrize("twist", [-10.0, 3.0, 10.0])
def test_notebook_01_deformation_figure_is_legible_at_every_depth(depth, twist):
    """At depth 1.10 the 3-D panel's "z (mm, x5)" printed over the heat map's "y (mm)"."""
    fig = markers.plot_deformation(_slider_field(depth, twist_deg=twist), scale=10,
                                   quiver_title="in-plane motion (arrows x10)")
    assert plotstyle.audit(fig) == []
    assert fig.get_figwidth() <= plotstyle.COLUMN_IN
    ax3 = next(ax for ax in fig.axes if hasattr(ax, "zaxis"))
    assert ax3.get_zlabel() == "z (mm, x5)"


def test_plot_deformation_shows_u_z_centred_on_zero_and_rejects_bad_input():
    u = _slider_field(1.1)
    fig = markers.plot_deformation(u, heat="uz")
    im = next(ax for ax in fig.axes if ax.images and ax.get_title() == "$u_z$").images[0]
    assert im.norm(0.0) == pytest.approx(0.5) and im.norm.vmin == -im.norm.vmax
    with pytest.raises(ValueError, match="heat"):
        markers.plot_deformation(u, heat="ux")
    with pytest.raises(ValueError, match="reference"):
        markers.plot_deformation(u, reference=markers.marker_grid(10, 10))


@pytest.mark.parametrize("beta_max", [1.2, 2.0, 2.4, 3.5])
@pytest.mark.parametrize("margin", ["printed", "decreasing"])
def test_notebook_03_loop_figure_is_legible_at_every_beta_max(beta_max, margin):
    """Notebook 03's ``draw_loop`` at beta_max = 2.4 had its curves behind the legend."""
    for preload, noise_mN in ((0.4, 5.0), (1.5, 40.0), (0.1, 0.0)):
        ctrl = control.DemoController(beta_max=beta_max, beta_min=1.2, preload=preload, margin=margin)
        result = control.simulate_toy_loop(ctrl, mu=0.5, mass=0.2, preload=preload, noise=noise_mN * 1e-3,
                                           seed=0)
        ax = control.plot_toy_loop(result)
        assert plotstyle.audit(ax.figure) == [], (preload, noise_mN)
        plt.close(ax.figure)


def test_force_field_is_centred_on_zero_so_a_masked_marker_is_white():
    f = np.zeros((20, 20, 3))
    f[8:12, 8:12, 2] = -0.02                     # pressing: -f_z > 0
    f[9, 9, 2] = 0.004                           # one marker pulling
    ax = plot_force_field(f, GelPad())
    im = ax.images[0]
    assert im.norm.vmin == pytest.approx(-0.02) and im.norm.vmax == pytest.approx(0.02)
    white = np.array(im.cmap(im.norm(0.0)))[:3]
    assert np.all(white > 0.9)                   # RdBu_r's centre: (almost) white
    ax = plot_force_field(f, GelPad(), vmax=0.05)
    assert ax.images[0].norm(0.0) == pytest.approx(0.5) and ax.images[0].norm.vmax == 0.05
    with pytest.raises(ValueError, match="vmax"):
        plot_force_field(f, GelPad(), vmax=-1.0)


def test_heatmap_and_quiver_centre_signed_fields_on_zero():
    u = _slider_field(0.8)
    v = u[..., 2] * 1e3 + 0.4
    assert v.min() < 0 < v.max()
    ax = markers.plot_heatmap(v)                        # both signs: centred automatically
    assert ax.images[0].norm(0.0) == pytest.approx(0.5)
    ax = markers.plot_heatmap(np.abs(u[..., 2]))        # one sign: viridis from the data
    assert ax.images[0].get_cmap().name == "viridis"
    ax = markers.plot_heatmap(u[..., 2], symmetric=True, vmax=2.0)
    assert (ax.images[0].norm.vmin, ax.images[0].norm.vmax) == (-2.0, 2.0)
    ax = markers.plot_quiver(u)
    sc = ax.collections[0]
    assert sc.norm(0.0) == pytest.approx(0.5)


def test_network_input_channels_are_centred_on_zero():
    rng = np.random.default_rng(0)
    coords = GRID + rng.normal(0, 2e-5, GRID.shape)
    forces = np.zeros_like(GRID)
    forces[6:14, 2:18, 2] = -rng.uniform(0.01, 0.06, (8, 16))   # masked zeros around the contact
    fig = plot_channels(coords, forces, offset=GRID, title="frame 0")
    images = [ax.images[0] for ax in fig.axes if ax.images]
    assert len(images) == 6
    for im in images:
        assert im.norm(0.0) == pytest.approx(0.5)
    assert plotstyle.audit(fig) == []
    with pytest.raises(ValueError, match="coords and forces"):
        plot_channels(coords, forces[:5])


def test_confusion_matrices_share_one_colour_bar_and_do_not_collide():
    rng = np.random.default_rng(1)
    true = rng.uniform(0, 8, 400)
    cms = [confusion_matrix(true, true + rng.normal(0, s, 400)) for s in (0.3, 1.5)]
    axes = plot_confusions(cms, ["Dual-CNN: acc", "CoordCNN: acc"])
    fig = axes[0].figure
    assert len(fig.axes) == 3                    # two matrices, one colour bar
    assert plotstyle.audit(fig) == []
    counts = plot_confusions(cms, normalize=False)
    assert counts[0].images[0].norm.vmax == counts[1].images[0].norm.vmax == max(c.counts.max() for c in cms)
    # the notebook's own layout (a colour bar per panel) holds too, under constrained layout
    fig, axes = plotstyle.subplots(1, 2, figsize=(9, 3.8))
    for ax, cm in zip(axes, cms):
        plot_confusion(cm, ax, title="a title as long as the notebook's: MSE 0.0123 N², acc 0.45")
    assert plotstyle.audit(fig) == []
    with pytest.raises(ValueError, match="titles"):
        plot_confusions(cms, ["one"])
    with pytest.raises(TypeError, match="ConfusionMatrix"):
        plot_confusions([np.eye(3)])
    assert isinstance(cms[0], ConfusionMatrix)


@pytest.mark.slow
@pytest.mark.parametrize("object_id, profile", [(12, "ideal"), (10, "tac3d"), (3, "ideal")])
def test_the_grasp_animation_is_column_wide_legible_and_unclipped_in_every_frame(object_id, profile):
    """Notebooks 04 and 07 animate a grasp (``Episode.animate``): it was 690 px wide beside 1,008 px
    figures, with its status text running off the world panel."""
    from gentlegrasp_min.controllers import DemoController
    from gentlegrasp_min.sim import run_episode

    ep = run_episode(object_id, DemoController(), record_frames=False, profile=profile)
    anim = ep.animate()
    fig = anim._fig
    assert 0.95 * plotstyle.COLUMN_IN * plotstyle.DPI <= fig.bbox.width <= plotstyle.COLUMN_PX
    world = fig.axes[0]
    status = next(t for t in world.texts if t.get_text() == "" or "t =" in t.get_text())
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for i in sorted({0, 1, anim._save_count // 2, anim._save_count - 1}):
        anim._func(i)
        assert plotstyle.audit(fig, tight=False) == [], i
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        inside, box = status.get_window_extent(renderer), world.get_window_extent(renderer)
        assert box.x0 <= inside.x0 and inside.x1 <= box.x1 and inside.y1 <= box.y1, \
            f"frame {i}: the status text runs off the world panel"
    assert len(anim.to_jshtml()) <= plotstyle.ANIMATION_MAX_BYTES


def _notebook_cell(notebook: str, marker: str) -> str:
    """The source of the code cell of a course notebook that contains ``marker``."""
    import json

    from gentlegrasp_min.course import notebooks as nbt

    nb = json.loads((nbt.notebook_dir() / notebook).read_text())
    return next("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code" and marker in "".join(c["source"]))


def _run_figure_code(source: str, namespace: dict, monkeypatch):
    """Run a notebook cell's figure code; returns the figures it showed."""
    shown = []
    monkeypatch.setattr(plt, "show", lambda *a, **k: shown.append(plt.gcf()))
    exec(compile(source, "<cell>", "exec"), {"np": np, "plt": plt, "plotstyle": plotstyle, **namespace})
    return shown


def test_the_audit_sees_a_legend_over_arrows():
    fig, ax = plotstyle.subplots(figsize=(6, 2.5))
    x = np.linspace(-5, 5, 11)
    ax.quiver(x, np.zeros_like(x), np.zeros_like(x), np.ones_like(x), angles="xy", scale=3, label="normals")
    ax.set(xlim=(-6, 6), ylim=(-0.5, 1.0))
    ax.legend(loc="upper left")
    assert any("arrow(s) of 'normals'" in p for p in plotstyle.audit(fig))


def test_notebook_03_first_legend_is_off_the_arrows(monkeypatch):
    from gentlegrasp_min import contact

    source = _notebook_cell("03_contact_factor.ipynb", "A cross-section of the indented gel")
    (fig,) = _run_figure_code(source, {"grid": GRID.copy(), "contact": contact, "MM": 1e3}, monkeypatch)
    assert plotstyle.audit(fig) == []


def _colour_bar_gaps(fig) -> list[float]:
    """Horizontal gaps (px) from each colour bar's label and tick labels to the texts of the axes on
    its right."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    out = []
    for cb in (ax for ax in fig.axes if hasattr(ax, "_colorbar")):
        right = max(t.get_window_extent(r).x1 for t in [cb.yaxis.label, *cb.get_yticklabels()] if t.get_text())
        for ax in fig.axes:
            if not hasattr(ax, "_colorbar") and ax.bbox.x0 > cb.bbox.x1:
                lefts = [t.get_window_extent(r).x0 for t in [ax.yaxis.label, *ax.get_yticklabels()] if t.get_text()]
                out += [min(lefts) - right] if lefts else []
    return out


def test_notebook_02_colour_bar_label_keeps_clear_of_the_next_panel(monkeypatch):
    """The stiffness block's colour-bar label "N/m" ran into the force map's "y (mm)"."""
    from types import SimpleNamespace

    from gentlegrasp_min import fem

    source = _notebook_cell("02_fem_force_map.ipynb", "top-left 60 x 60 block of K")
    source = source[source.index("fig, axes ="):]
    g = np.random.default_rng(0)
    f = np.zeros((20, 20, 3))
    f[8:12, 8:12, 2] = -0.01
    stand_in = {"fm": SimpleNamespace(stiffness=g.normal(0, 100, (1200, 1200))), "f_indenter": f,
                "pad": GelPad(), "fem": fem}
    (fig,) = _run_figure_code(source, stand_in, monkeypatch)
    assert plotstyle.audit(fig) == []
    gaps = _colour_bar_gaps(fig)
    assert gaps and min(gaps) >= 15.0, gaps


@pytest.mark.slow
def test_the_ranking_gives_the_data_most_of_the_width():
    """Notebook 08's ranking: the row labels took half the width, the data about 150 px."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from gentlegrasp_min import evaluate as ev
    from gentlegrasp_min.course import playground as pg

    res = ev.compare({"yours (mu prior 0.5)": pg.ContactFactorController, "constant": "constant",
                      "online_friction": "online_friction"}, [8], 1, progress=False)
    ax = pg.plot_ranking(res, highlight=["yours (mu prior 0.5)"])
    fig = ax.figure
    assert plotstyle.audit(fig) == []
    FigureCanvasAgg(fig).draw()
    assert fig.get_figwidth() == plotstyle.COLUMN_IN and ax.bbox.width >= 0.55 * fig.bbox.width
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert all(lab.startswith("#") and "gentle" not in lab for lab in labels)


def test_the_two_sensor_bars_are_all_labelled_and_fill_the_axes():
    """Notebook 07's "two sensors" bars: half of the axes empty, no label where a rate is 0."""
    from gentlegrasp_min import evaluate as ev

    rates = {"ideal": {"success_rate": [1.0, 0.8, 1.0], "gentle_rate": [0.0, 0.0, 0.0]},
             "tac3d": {"success_rate": [0.2, 0.3, 0.1], "gentle_rate": [0.0, 0.1, 0.0]}}
    ax = ev.plot_rates_by_profile(rates, objects=(8, 10, 12))
    assert plotstyle.audit(ax.figure) == []
    labels = [t.get_text() for t in ax.texts]
    assert len(labels) == 4 and labels.count("0%") == 1 and "93% ± 12%" in labels
    assert ax.get_ylim()[1] <= 1.2 and max(ax.get_yticks()) <= 1.0
    low = ev.plot_rates_by_profile({"tac3d": {"success_rate": [0.1, 0.2], "gentle_rate": [0.0, 0.0]}})
    assert low.get_ylim()[1] <= 0.5                      # low rates are not squeezed into the bottom


def test_one_name_per_quantity_in_the_force_curves():
    """The evaluation's force curves name the quantities as the simulator's plot does."""
    from gentlegrasp_min.controllers import ConstantForce
    from gentlegrasp_min.evaluate import result
    from gentlegrasp_min.sim import run_episode

    ep = run_episode(8, ConstantForce(1.0), record_frames=False, sense_lift=False)
    sim_labels = {t.get_text() for t in ep.plot_forces().get_legend().get_texts()}
    _, ax = plotstyle.subplots()
    tr = {"t": ep.t, "phase": ep.phase, "load_force": ep.load_force, "command": ep.command,
          "grasp_force": ep.grasp_force, "f_min": ep.f_min, "mu": ep.mu, "object_id": 8, "trial": 0}
    result._plot_curve(ax, tr, {"success": True, "final_ratio": 1.0})
    eval_labels = {line.get_label() for line in ax.get_lines()}
    assert eval_labels <= sim_labels, eval_labels - sim_labels
