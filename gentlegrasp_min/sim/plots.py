"""The pictures of an episode (``ep``: a :class:`~gentlegrasp_min.sim.Episode`, read through its
arrays): its force curves, the sensor's view of one frame, the world at one frame and an animation of
the grasp; the Episode's methods call these (notebook 04).  Lengths plotted in mm, forces in N.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks, plotstyle
from ..objects.grasp import SAFETY_FACTOR
from .state import FRAME_RATE

__all__ = ["plot_forces", "plot_frame", "draw", "animate"]


def plot_forces(ep, ax=None, *, title: str | None = None, measured: bool = True,
                legend: str | None = "right"):
    """Grasp force, command, load force, the stability boundary ``F_t/mu``, ``F_min`` and the
    safety boundary ``1.6 F_min`` against time, the lift phase shaded; returns the axes.
    ``legend``: ``"right"`` (beside the axes, off the curves), ``"below"`` or None."""

    if ax is None:
        _, ax = plotstyle.subplots(figsize=(8.5, 3.6))
    t = ep.t
    lift = np.flatnonzero(ep.phase == "lift")
    if len(lift):
        ax.axvspan(t[lift[0]], t[-1], color="0.92", zorder=0, label="lift phase")
    ax.plot(t, ep.stability_boundary, color="tab:blue", lw=1.2, label="stability boundary F_t/μ")
    ax.axhline(ep.f_min, color="tab:blue", ls="--", lw=0.9, label="F_min = mg/(2μ)")
    ax.axhline(ep.safety_boundary, color="tab:red", ls=":", lw=1.2,
               label=f"safety boundary {SAFETY_FACTOR:g} F_min")
    ax.plot(t, ep.load_force, color="tab:gray", lw=1.0, label="load force F_t (per pad)")
    ax.step(t, ep.command, where="post", color="tab:green", alpha=0.7, lw=1.0, label="command")
    ax.plot(t, ep.grasp_force, color="k", lw=1.5, label="grasp force (actual)")
    if measured:
        ax.plot(t, ep.measured_grasp_force, color="tab:orange", lw=0.8, alpha=0.8,
                label="grasp force (sensor, eq. 11)")
    if ep.slip.any():
        ax.plot(t[ep.slip], ep.grasp_force[ep.slip], "rx", ms=4, label="macro slip")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ok = "success" if ep.success else "failure"
    why = str(ep.stop_reason).split(":")[0]        # the reason's first words; the whole is in stop_reason
    # a long verdict goes on two lines rather than over a neighbour's title
    ax.set_title(title or plotstyle.wrap(f"object {ep.object_id}: {ok} ({why}), final "
                                         f"F/F_min = {ep.final_ratio:.2f}", ax,
                                         reserve_in=2.4 if legend == "right" else 0.0))
    if legend is not None:  # outside the axes, where it covers no curve
        plotstyle.legend_outside(ax, where=legend, **({"ncol": 2} if legend == "below" else {}))
    return ax

def plot_frame(ep, k: int, axes=None, *, arrow_scale: float | None = None,
               vmax: float | None = None):
    """The sensor's view of row ``k`` in three panels: the in-plane marker displacements (arrows,
    coloured by ``u_z``), the reconstructed force field (``-f_z`` with tangential arrows), and the
    per-marker friction use ``|f_t| / (mu |f_n|)`` of eq. 4 on the contact region (0 outside; 1 = the marker
    slides: the slip zone grows inward from the edge as the load approaches ``mu P``).
    Needs ``record_frames=True``.  ``arrow_scale``/``vmax`` (N) fix the force panel's scales to
    compare rows.  Returns the three axes."""

    from ..contact import local_friction_ratio
    from ..fem import plot_force_field
    from ..markers import plot_heatmap, plot_quiver

    if ep.coords is None or ep.forces is None:
        raise ValueError("plot_frame: this episode was run with record_frames=False")
    k = range(len(ep))[k]
    new = axes is None
    if new:
        _, axes = plotstyle.subplots(1, 3, figsize=(10, 3.4))
    ref = ep.reference
    plot_quiver(ep.coords[k] - ref, ref, ax=axes[0], colorbar=False,
                title=f"markers, t = {ep.t[k]:.2f} s\n(arrows magnified)")
    plot_force_field(ep.forces[k], ax=axes[1], arrow_scale=arrow_scale, vmax=vmax,
                     title=f"forces: F_MER,n = {ep.f_mer_n[k]:.2f} N,\nF_MER,t = {ep.f_mer_t[k]:.2f} N")
    use = local_friction_ratio(ep.forces[k], ep.coords[k]) / ep.mu
    contact = ep.forces[k][..., 2] != 0
    plot_heatmap(np.where(contact, np.minimum(use, 1.2), 0.0), ax=axes[2], vmin=0.0, vmax=1.2,
                 cmap="magma_r", label="|f_t| / (μ |f_n|)",   # 0 (no contact) light, not black
                 title="friction use,\n" + (f"cf = {ep.contact_factor[k]:.2f}" if np.isfinite(
                     ep.contact_factor[k]) else "no contact: cf undefined"))
    return axes


def draw(ep, k: int = -1, ax=None, *, scale: float = 1e3):
    """Draw the world at row ``k`` (ground, object, pad domes), in mm; returns the axes."""

    if ax is None:
        _, ax = plotstyle.subplots(figsize=(3.6, 4))
    k = range(len(ep))[k]
    _draw_world(ax, ep, k, scale)
    return ax

#: JPEG quality of an animation's embedded frames: at matplotlib's 75 a column-wide frame takes about
#: 70 kB of HTML, at 60 about 55 kB, so the default 14 frames stay under the course's 1 MB budget
JPEG_QUALITY = 60


def _animation_class():
    from matplotlib.animation import FuncAnimation

    class CourseAnimation(FuncAnimation):
        """A ``FuncAnimation`` that saves JPEG frames at :data:`JPEG_QUALITY`."""

        def save(self, *args, savefig_kwargs=None, **kwargs):
            import matplotlib as mpl

            savefig_kwargs = dict(savefig_kwargs or {})
            if str(mpl.rcParams["animation.frame_format"]).lower() in ("jpeg", "jpg"):
                savefig_kwargs.setdefault("pil_kwargs", {"quality": JPEG_QUALITY})
            return super().save(*args, savefig_kwargs=savefig_kwargs, **kwargs)

    return CourseAnimation


def animate(ep, *, step: int | None = None, interval: float | None = None, scale: float = 1e3,
            figsize=(plotstyle.COLUMN_IN, 4.4), with_forces: bool = True, dpi: float | None = None):
    """A matplotlib ``FuncAnimation`` of the world (object, pads, arm rise) next to the force curves.

    ``step`` shows every ``step``-th row (default: about 12 frames in fast mode, 14 otherwise);
    ``interval`` is ms per shown frame (default real time); ``dpi`` of the frames (default the course
    style's, so the animation is as wide as the other figures: ``to_jshtml`` embeds every frame as an
    image shown at its pixel size).  The legend sits under the panels, off the curves.  Show it in a
    notebook with ``HTML(anim.to_jshtml())``.  Returns the animation (its figure is ``anim._fig``).
    """
    import matplotlib.pyplot as plt

    from .. import fast_mode

    n = len(ep)
    if step is None:
        step = max(1, int(math.ceil(n / (12 if fast_mode() else 14))))
    step = _checks.integer("step", step, 1)
    rows = list(range(0, n, step))
    if rows[-1] != n - 1:
        rows.append(n - 1)
    interval = 1000.0 * step / FRAME_RATE if interval is None else _checks.positive("interval", interval)
    dpi = float(plotstyle.DPI) if dpi is None else _checks.positive("dpi", dpi)
    if with_forces:
        fig, (ax, ax2) = plotstyle.subplots(1, 2, figsize=figsize, dpi=dpi,
                                            gridspec_kw=dict(width_ratios=[1, 1.8]))
        plot_forces(ep, ax2, measured=False, legend=None)
        fig.legend(*ax2.get_legend_handles_labels(), loc="outside lower center", ncol=3)
        cursor = ax2.axvline(ep.t[0], color="k", lw=0.8)
    else:
        fig, ax = plotstyle.subplots(figsize=(figsize[1], figsize[1]), dpi=dpi)
        cursor = None
    artists = _draw_world(ax, ep, rows[0], scale)

    def update(i):
        k = rows[i]
        _update_world(artists, ep, k, scale)
        if cursor is not None:
            cursor.set_xdata([ep.t[k], ep.t[k]])
        return list(artists.values()) + ([cursor] if cursor is not None else [])

    anim = _animation_class()(fig, update, frames=len(rows), interval=interval, blit=False)
    plt.close(fig)
    return anim


def _pad_arcs(ep, k: int, scale: float):
    rp = ep.params["pad_radius"]
    a = np.linspace(-0.6, 0.6, 30)
    out = []
    for i, side in ((0, -1.0), (1, 1.0)):
        x0, y0 = ep.pad_positions[k, i]
        cx = x0 + side * rp
        out.append(np.c_[cx - side * rp * np.cos(a), y0 + rp * np.sin(a)] * scale)
    return out


def _draw_world(ax, ep, k: int, scale: float) -> dict:
    w = max(ep.params["width"], ep.params["height"])
    outline = ep.object_outline(k) * scale
    ax.axhspan(-0.1 * w * scale, 0.0, color="0.8", zorder=0)
    (obj_line,) = ax.fill(outline[:, 0], outline[:, 1], color="tab:orange", alpha=0.5)
    arcs = _pad_arcs(ep, k, scale)
    (left,) = ax.plot(arcs[0][:, 0], arcs[0][:, 1], color="tab:blue", lw=2.5)
    (right,) = ax.plot(arcs[1][:, 0], arcs[1][:, 1], color="tab:blue", lw=2.5)
    txt = ax.text(0.03, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    # equal axes that keep the panel's width (the status text fits): the limits below are the data's,
    # which the aspect widens along x or y, not fixed limits it would have to override
    ax.set_aspect("equal", adjustable="datalim")
    span = 0.5 * ep.params["width"] + 0.012
    top = ep.params["height"] + 0.02 + float(np.max(ep.height))
    top += 0.15 * (top + 0.1 * w)                     # room for the status text above the object
    ax.margins(0.0)
    ax.update_datalim(np.array([[-span, -0.1 * w], [span, top]]) * scale)
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    artists = dict(obj=obj_line, left=left, right=right, text=txt)
    _update_world(artists, ep, k, scale)
    return artists


def _update_world(artists: dict, ep, k: int, scale: float) -> None:
    artists["obj"].set_xy(ep.object_outline(k) * scale)
    arcs = _pad_arcs(ep, k, scale)
    artists["left"].set_data(arcs[0][:, 0], arcs[0][:, 1])
    artists["right"].set_data(arcs[1][:, 0], arcs[1][:, 1])
    slip = " SLIP" if ep.slip[k] else ""
    artists["text"].set_text(f"t = {ep.t[k]:.2f} s  {ep.phase[k]}{slip}\nF = {ep.grasp_force[k]:.2f} N, "
                             f"h = {ep.height[k] * 1e3:.1f} mm")
