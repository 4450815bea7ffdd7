"""Pictures of marker fields: arrows, 3-D surface, heat map (axes in mm); notebook 01."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .. import plotstyle
from .grid import marker_grid


def _one_field(name: str, value: Any) -> np.ndarray:
    arr = _checks.field(name, value)
    if arr.ndim != 3:
        raise ValueError(f"{name} must be one field (rows, cols, 3) to draw, got shape {arr.shape}")
    return arr


def _field_and_reference(field: Any, reference: Any) -> tuple[np.ndarray, np.ndarray]:
    """One validated field and its reference grid (default :func:`marker_grid` of its size)."""
    u = _one_field("field", field)
    ref = marker_grid(u.shape[0], u.shape[1]) if reference is None else _one_field("reference", reference)
    if ref.shape != u.shape:
        raise ValueError(f"reference must have the shape of field {u.shape}, got {ref.shape}")
    return u, ref


def plot_quiver(field: Any, reference: Any = None, ax: Any = None, scale: float | None = None,
                title: str | None = None, colorbar: bool = True):
    """Draw a displacement field ``(rows, cols, 3)`` (m): in-plane arrows at the reference markers,
    coloured by ``u_z`` (mm); axes in mm.  ``scale`` magnifies the arrows (default: the longest is 1.5
    pitches; shown in the title).  Returns the axes."""

    u, ref = _field_and_reference(field, reference)
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(5, 4.5))
    x, y = ref[..., 0] * 1e3, ref[..., 1] * 1e3
    ux, uy, uz = u[..., 0] * 1e3, u[..., 1] * 1e3, u[..., 2] * 1e3
    longest = float(np.max(np.hypot(ux, uy)))
    if scale is None:
        span = max(np.ptp(x), np.ptp(y))
        pitch = span / max(max(u.shape[0], u.shape[1]) - 1, 1) if span > 0 else 1.0
        scale = 1.5 * pitch / longest if longest > 0 else 1.0
    scale = _checks.positive("scale", scale)
    cmap, norm = plotstyle.diverging(uz, vmax=float(np.max(np.abs(uz))) or 1e-9)   # u_z = 0 is white
    sc = ax.scatter(x, y, c=uz, cmap=cmap, norm=norm, s=14, zorder=2)
    ax.quiver(x, y, ux * scale, uy * scale, angles="xy", scale_units="xy", scale=1.0, width=0.004,
              color="k", zorder=3)
    if colorbar:
        ax.figure.colorbar(sc, ax=ax, label="$u_z$ (mm)", shrink=0.85)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    # broken at spaces to the panel's width (its colour bar has taken its share), not run under the bar
    ax.set_title(plotstyle.wrap(title if title is not None else f"in-plane displacement (arrows x{scale:.3g})",
                                ax))
    return ax


def plot_surface(positions: Any, ax: Any = None, title: str | None = None, z_exaggeration: float = 1.0):
    """3-D surface of marker positions ``(rows, cols, 3)`` (m) in mm, z stretched by ``z_exaggeration``;
    ``ax`` must be a 3-D axes (one is made if omitted).  Returns the axes."""
    import matplotlib.pyplot as plt

    p = _one_field("positions", positions)
    k = _checks.positive("z_exaggeration", z_exaggeration)
    if ax is None:
        plotstyle.use()
        fig = plt.figure(figsize=(5.5, 4.5))
        ax = fig.add_subplot(projection="3d")
    elif not hasattr(ax, "plot_surface"):
        raise TypeError("ax must be a 3D axes (created with projection='3d')")
    x, y, z = p[..., 0] * 1e3, p[..., 1] * 1e3, p[..., 2] * 1e3 * k
    ax.plot_surface(x, y, z, cmap="viridis", linewidth=0.2, edgecolor="k", antialiased=True)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)" if k == 1.0 else f"z (mm, x{k:g})")
    if title is not None:
        ax.set_title(title)
    return ax


def plot_deformation(field: Any, reference: Any = None, *, scale: float | None = None,
                     z_exaggeration: float = 5.0, heat: str = "norm", title: str | None = None,
                     quiver_title: str | None = None):
    """Three views of one displacement field ``(rows, cols, 3)`` (m) in one notebook-wide figure:
    :func:`plot_quiver`, :func:`plot_surface` of the deformed grid, and :func:`plot_heatmap` of ``|u|``
    (``heat="norm"``) or ``u_z`` (``heat="uz"``) in mm.  Fixed layout, so a slider's redraws do not
    overlap.  Returns the figure."""
    import matplotlib.pyplot as plt

    u, ref = _field_and_reference(field, reference)
    if heat not in ("norm", "uz"):
        raise ValueError(f"heat must be 'norm' or 'uz', got {heat!r}")
    plotstyle.use()
    fig = plt.figure(figsize=(plotstyle.COLUMN_IN, 3.5), layout="constrained")
    fig.get_layout_engine().set(w_pad=0.1, wspace=0.12)
    gs = fig.add_gridspec(1, 3, width_ratios=(1.0, 1.25, 1.0))
    plot_quiver(u, ref, ax=fig.add_subplot(gs[0]), scale=scale, title=quiver_title)
    ax3 = fig.add_subplot(gs[1], projection="3d")
    plot_surface(ref + u, ax=ax3, title=title, z_exaggeration=z_exaggeration)
    # fixed pads, so the labels keep their place whatever the tick labels of this field are
    ax3.xaxis.labelpad = ax3.yaxis.labelpad = 2
    ax3.zaxis.labelpad = 6
    ax3.tick_params(pad=1)
    ax3.set_box_aspect(None, zoom=0.82)    # room for the z label inside the panel
    if heat == "norm":
        plot_heatmap(np.linalg.norm(u, axis=-1) * 1e3, reference=ref, ax=fig.add_subplot(gs[2]), title="|u|",
                     label="mm", vmin=0.0)
    else:
        plot_heatmap(u[..., 2] * 1e3, reference=ref, ax=fig.add_subplot(gs[2]), title="$u_z$", label="mm",
                     symmetric=True)
    return fig


def plot_heatmap(values: Any, ax: Any = None, title: str | None = None, reference: Any = None,
                 label: str | None = None, cmap: str | None = None, symmetric: bool | None = None,
                 vmin: float | None = None, vmax: float | None = None):
    """Heat map of one value per marker, ``values`` ``(rows, cols)``, on the pad in mm (row 0 at the bottom).

    ``reference`` sets the extent (default :func:`marker_grid`); ``label`` names the colour bar;
    ``symmetric`` centres the scale on 0 (default: for a field of both signs without ``vmin``/``vmax``;
    then only ``vmax`` counts); ``cmap`` defaults to ``"RdBu_r"`` / ``"viridis"``.  Returns the axes.
    """

    v = _checks.finite_array("values", values, ndim=2)
    rows, cols = v.shape
    ref = marker_grid(rows, cols) if reference is None else _one_field("reference", reference)
    if ref.shape[:2] != v.shape:
        raise ValueError(f"reference must be a ({rows}, {cols}, 3) grid, got {ref.shape}")
    if ax is None:
        _, ax = plotstyle.subplots(figsize=(5, 4.5))
    x, y = ref[..., 0] * 1e3, ref[..., 1] * 1e3
    dx = (x[0, -1] - x[0, 0]) / max(cols - 1, 1) if cols > 1 else 1.0
    dy = (y[-1, 0] - y[0, 0]) / max(rows - 1, 1) if rows > 1 else 1.0
    extent = (x[0, 0] - dx / 2, x[0, -1] + dx / 2, y[0, 0] - dy / 2, y[-1, 0] + dy / 2)
    if symmetric is None:
        symmetric = vmin is None and vmax is None and float(v.min()) < 0.0 < float(v.max())
    kw = {}
    if symmetric:
        lim = _checks.positive("vmax", vmax) if vmax is not None else float(np.max(np.abs(v))) or 1e-12
        cmap, kw["norm"] = plotstyle.diverging(vmax=lim, cmap=cmap or "RdBu_r")
    else:
        cmap = cmap or "viridis"
        if vmin is not None:
            kw["vmin"] = _checks.real("vmin", vmin)
        if vmax is not None:
            kw["vmax"] = _checks.real("vmax", vmax)
    im = ax.imshow(v, origin="lower", extent=extent, cmap=cmap, interpolation="nearest", **kw)
    ax.figure.colorbar(im, ax=ax, label=label or "", shrink=0.85)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is not None:
        ax.set_title(title)
    return ax
