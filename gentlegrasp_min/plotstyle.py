"""One figure style for the whole course (figures at most :data:`COLUMN_IN` inches wide, never shrunk
in a notebook column), layout helpers (:func:`subplots`, :func:`grid`, :func:`legend_outside`,
:func:`diverging`, :func:`log_ticks`), and :func:`audit`, which measures whether a drawn figure is
legible (text size, clipping, overlaps, legends over data)."""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

COLUMN_PX = 1008          # the notebook column at 1440 x 900 with the file browser open
DPI = 100                 # what the inline backend draws at
COLUMN_IN = 10.0          # the widest figure (1,000 px at 100 dpi)
MIN_TEXT_PX = 9.0         # smallest legible text on screen
ANIMATION_MAX_BYTES = 1_000_000
BELOW_PT = 34.0           # a legend "below" the axes starts this far under it: tick labels + x label
AUDIT_ENV = "GENTLEGRASP_FIGURE_AUDIT"
PNG_ENV = "GENTLEGRASP_FIGURE_PNG"     # with the audit: also save every figure at its shown size here

RC = {
    "figure.dpi": DPI,
    "savefig.dpi": "figure",
    "figure.figsize": (6.4, 3.8),
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "legend.title_fontsize": 9,
    "figure.titlesize": 11,
    "legend.framealpha": 0.9,
    "axes.grid": False,
    "image.cmap": "viridis",
    "animation.embed_limit": 8.0,   # MB; the course's animations stay far below
    "animation.frame_format": "jpeg",  # to_jshtml frames: a third smaller than PNG
}


def use() -> None:
    """Apply the course's figure style (idempotent; cheap)."""
    import matplotlib as mpl

    mpl.rcParams.update(RC)


def _cap(figsize) -> tuple[float, float]:
    w, h = (float(v) for v in figsize)
    if w > COLUMN_IN:
        h, w = h * COLUMN_IN / w, COLUMN_IN
    return w, h


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """``plt.subplots`` in the course style: the figure is at most the notebook column wide (a wider
    ``figsize`` is scaled down as a whole, so the text stays legible) and uses constrained layout."""
    import matplotlib.pyplot as plt

    use()
    if figsize is None:
        figsize = RC["figure.figsize"]
    kwargs.setdefault("layout", "constrained")
    return plt.subplots(nrows, ncols, figsize=_cap(figsize), **kwargs)


def grid(n: int, *, max_cols: int = 3, panel=(3.2, 2.8), **kwargs):
    """``n`` panels in rows of at most ``max_cols`` (panel size in inches, capped to the column);
    returns ``(fig, axes)`` with ``axes`` a flat list of ``n`` axes (the unused ones removed)."""
    ncols = max(1, min(int(max_cols), int(n)))
    nrows = int(math.ceil(n / ncols))
    fig, axes = subplots(nrows, ncols, figsize=(panel[0] * ncols, panel[1] * nrows), squeeze=False,
                         **kwargs)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.remove()
    return fig, flat[:n]


def legend_outside(ax, *, where: str = "right", source=None, **kwargs):
    """A legend beside (``"right"``) or under (``"below"``) the axes, where it covers no data;
    ``source``: another axes whose labelled artists it lists (default ``ax``'s own)."""
    if where == "right":
        kwargs.setdefault("loc", "upper left")
        kwargs.setdefault("bbox_to_anchor", (1.02, 1.0))
    elif where == "below":   # under the tick labels and the x label, whatever the axes' height
        from matplotlib.transforms import offset_copy

        kwargs.setdefault("loc", "upper center")
        kwargs.setdefault("bbox_to_anchor", (0.5, 0.0))
        kwargs.setdefault("bbox_transform", offset_copy(ax.transAxes, fig=ax.figure, y=-BELOW_PT,
                                                        units="points"))
        kwargs.setdefault("ncol", 3)
    else:
        raise ValueError(f"where must be 'right' or 'below', got {where!r}")
    kwargs.setdefault("borderaxespad", 0.0)
    if source is not None:
        return ax.legend(*source.get_legend_handles_labels(), **kwargs)
    return ax.legend(**kwargs)


def diverging(values=None, *, vmax: float | None = None, cmap: str = "RdBu_r"):
    """``(cmap, norm)`` for a signed field: symmetric about zero, so 0 is the colour map's white.
    ``vmax`` defaults to the largest ``|value|`` (1 for an all-zero field)."""
    import matplotlib as mpl
    from matplotlib.colors import Normalize

    if vmax is None:
        v = np.abs(np.asarray(values, dtype=float)) if values is not None else np.zeros(1)
        vmax = float(np.nanmax(v)) if v.size and np.isfinite(v).any() else 1.0
    vmax = vmax if vmax > 0 else 1.0
    return mpl.colormaps[cmap], Normalize(-vmax, vmax)


def wrap(text: str, ax, *, reserve_in: float = 0.0, fontsize: float | None = None) -> str:
    """``text`` broken at spaces (never mid-word) into lines that fit the width of ``ax`` (less
    ``reserve_in`` inches, e.g. for a legend beside it) at ``fontsize`` (default the title size),
    each word measured as matplotlib draws it: for titles that carry a long verdict.  Existing line
    breaks are kept; a line that fits is left alone."""
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties

    prop = FontProperties(size=fontsize or mpl.rcParams["axes.titlesize"])
    renderer = RendererAgg(10, 10, 72)          # 72 dpi: widths in points

    def width(s: str) -> float:
        return renderer.get_text_width_height_descent(s, prop, ismath="$" in s)[0]

    room = max(ax.get_position().width * ax.figure.get_figwidth() - float(reserve_in), 1.0) * 72.0
    out = []
    for line in str(text).splitlines() or [""]:
        words, cur = line.split(" "), ""
        for w in words:
            trial = f"{cur} {w}" if cur else w
            if cur and width(trial) > room:
                out.append(cur)
                cur = w
            else:
                cur = trial
        out.append(cur)
    return "\n".join(out)


def log_ticks(ax, which: str = "both"):
    """Label the log-scaled axes of ``ax`` (``which``: "x", "y" or "both") with plain numbers that do
    not touch: over less than about two decades the ticks are 1, 2 and 5 of every decade (``0.2``,
    ``0.5``, ``1``, ``2`` ...), over more only the decades (``10^k``); minor ticks stay unlabelled.
    Axes that are not log-scaled are left alone.  Call it after the data are drawn; returns ``ax``."""
    from matplotlib.ticker import FuncFormatter, LogFormatterSciNotation, LogLocator, NullFormatter

    if which not in ("x", "y", "both"):
        raise ValueError(f"which must be 'x', 'y' or 'both', got {which!r}")
    axes = [ax.xaxis, ax.yaxis] if which == "both" else [getattr(ax, f"{which}axis")]
    for axis in axes:
        if axis.get_scale() != "log":
            continue
        lo, hi = sorted(axis.get_view_interval())
        decades = math.log10(hi / lo) if lo > 0 and hi > 0 else math.inf
        if decades <= 2.2:   # 1, 2, 5 per decade (every integer over less than ~half a decade)
            subs = tuple(range(1, 10)) if decades < 0.6 else (1.0, 2.0, 5.0)
            axis.set_major_locator(LogLocator(base=10, subs=subs))
            axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        else:
            axis.set_major_locator(LogLocator(base=10))
            axis.set_major_formatter(LogFormatterSciNotation())
        axis.set_minor_formatter(NullFormatter())
    return ax


def format_force(value: float, digits: int = 2) -> str:
    """A force for printing: ``-0.00`` shows as ``0.00`` and NaN as ``n/a``."""
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    out = f"{float(value):.{digits}f}"
    return out[1:] if out.startswith("-") and float(out) == 0.0 else out


# --------------------------------------------------------------------------------------------------
# the audit


def _texts(fig) -> list[tuple[Any, Any, str]]:
    """Every text that is drawn, as (text, owning axes or None, kind)."""
    out = [(t, None, "figure text") for t in fig.texts]
    if getattr(fig, "_suptitle", None) is not None:
        out.append((fig._suptitle, None, "suptitle"))
    for leg in fig.legends:
        out += [(t, None, "legend") for t in leg.get_texts()]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for t in (ax.title, ax._left_title, ax._right_title):
            out.append((t, ax, "title"))
        out += [(t, ax, "text") for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            out += [(t, ax, "legend") for t in leg.get_texts()]
            if leg.get_title().get_text():
                out.append((leg.get_title(), ax, "legend"))
        if not ax.axison:
            continue
        axes = [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])
        for axis in axes:
            if not axis.get_visible():
                continue
            out.append((axis.label, ax, "axis label"))
            if hasattr(axis, "offsetText"):
                out.append((axis.offsetText, ax, "tick offset"))
            out += [(lab, ax, "tick label") for lab in _tick_labels(axis)]
    return [(t, ax, kind) for t, ax, kind in out if t.get_visible() and t.get_text().strip()]


def _tick_labels(axis) -> list:
    """The tick labels of ``axis`` that are drawn (both sides), major and minor."""
    try:
        ticks = axis._update_ticks()      # the ticks inside the view limits, as drawn
    except Exception:  # pragma: no cover - private API changed
        ticks = axis.get_major_ticks() + axis.get_minor_ticks()
    labels = [lab for tick in ticks for lab in (tick.label1, tick.label2)]
    return [t for t in labels if t.get_visible() and t.get_text().strip()]


def _tick_collisions(fig, renderer, gap_px: float = 1.0) -> list[str]:
    """Tick labels of one axis that overlap or come closer than ``gap_px`` (like ``6x10^2`` and
    ``4x10^2`` on a short log axis)."""
    out = []
    for ax in fig.axes:
        if not (ax.get_visible() and ax.axison):
            continue
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if not axis.get_visible():
                continue
            boxes = []
            for t in _tick_labels(axis):
                bb = t.get_window_extent(renderer)
                if np.isfinite(bb.x0) and bb.width > 0:
                    boxes.append((bb.padded(gap_px / 2.0), " ".join(t.get_text().split())[:20]))
            for i, (a, ta) in enumerate(boxes):
                hit = next((tb for b, tb in boxes[i + 1:] if a.overlaps(b)), None)
                if hit is not None:
                    title = ax.get_title()[:40] or ax.get_ylabel()[:40]
                    out.append(f"{name} tick labels {ta!r} and {hit!r} of axes '{title}' touch")
                    break
    return out


def _covered_by(leg_box, ax, renderer) -> str | None:
    """Which data of ``ax`` (scatter points, arrows, bars, images) lie under the legend box, or None."""
    from matplotlib.collections import PathCollection
    from matplotlib.quiver import Quiver
    from matplotlib.transforms import Bbox

    inner = Bbox.from_extents(leg_box.x0 + 2, leg_box.y0 + 2, leg_box.x1 - 2, leg_box.y1 - 2)
    clip = ax.bbox
    for coll in ax.collections:
        if isinstance(coll, Quiver) and coll.get_visible():   # arrows: a pure scaling about each offset
            offs = coll.get_offset_transform().transform(np.asarray(coll.get_offsets(), dtype=float))
            scaling = coll.get_transform()
            covered = 0
            for off, path in zip(offs, coll.get_paths()):   # a thin arrow: its box is the arrow
                v = scaling.transform(path.vertices) + off
                box = Bbox.intersection(Bbox.from_extents(*v.min(axis=0), *v.max(axis=0)), clip)
                covered += box is not None and Bbox.intersection(box, inner) is not None
            if covered:
                label = coll.get_label()
                return f"{covered} arrow(s) of " + (repr(label) if not label.startswith("_") else "a quiver")
            continue
        if not (coll.get_visible() and isinstance(coll, PathCollection)):
            continue
        offs = np.asarray(coll.get_offsets(), dtype=float)
        if offs.ndim != 2 or not len(offs):
            continue
        pts = coll.get_offset_transform().transform(offs)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        inside = ((pts[:, 0] > inner.x0) & (pts[:, 0] < inner.x1) & (pts[:, 1] > inner.y0)
                  & (pts[:, 1] < inner.y1) & (pts[:, 0] >= clip.x0) & (pts[:, 0] <= clip.x1)
                  & (pts[:, 1] >= clip.y0) & (pts[:, 1] <= clip.y1))
        if inside.any():
            label = coll.get_label()
            return f"{int(inside.sum())} point(s) of " + (repr(label) if not label.startswith("_") else "a scatter")
    for cont in ax.containers:
        for patch in getattr(cont, "patches", []):
            if patch is None or not patch.get_visible():
                continue
            pb = Bbox.intersection(patch.get_window_extent(renderer), clip)
            ov = Bbox.intersection(inner, pb) if pb is not None else None
            if ov is not None and ov.width > 2 and ov.height > 2:
                label = cont.get_label() or ""
                return "a bar" + (f" of {label!r}" if label and not label.startswith("_") else "")
    for im in ax.images:
        if not im.get_visible():
            continue
        ib = Bbox.intersection(im.get_window_extent(renderer), clip)
        ov = Bbox.intersection(inner, ib) if ib is not None else None
        if ov is not None and ov.width > 2 and ov.height > 2:
            return "an image"
    return None


def _name(fig) -> str:
    titles = [t for t in ([getattr(fig, "_suptitle", None)] + [ax.title for ax in fig.axes]) if t is not None]
    first = next((t.get_text() for t in titles if t.get_text().strip()), "")
    return f"figure {fig.number if hasattr(fig, 'number') else '?'}" + (f" '{first[:50]}'" if first else "")


def _line_points(line) -> np.ndarray:
    """Display coordinates along a line, at most 3 px apart (its markers alone if it has no line)."""
    xy = np.asarray(line.get_xydata(), dtype=float)
    if xy.ndim != 2 or len(xy) == 0:
        return np.zeros((0, 2))
    pts = line.get_transform().transform(xy)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if line.get_linestyle() in ("None", "none", "", " ") or len(pts) < 2:
        return pts
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / 3.0)).astype(int)
    n = np.minimum(n, 2000)
    out = [pts[:1]]
    for p, d, k in zip(pts[:-1], seg, n):
        out.append(p + d * (np.arange(1, k + 1)[:, None] / k))
    return np.concatenate(out)


def _draw(fig):
    """Draw ``fig`` and return its renderer (an Agg canvas for a closed figure, e.g. an animation's)."""
    if not hasattr(fig.canvas, "get_renderer"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _shown_scale(fig, *, tight: bool = True) -> float:
    """How much JupyterLab shrinks the drawn figure to fit the column (1 if it fits)."""
    _draw(fig)
    width = fig.get_tightbbox(fig.canvas.get_renderer()).width * fig.dpi + 0.2 * fig.dpi if tight \
        else fig.bbox.width
    return min(1.0, COLUMN_PX / float(width))


def audit(fig, *, shown_width_px: float | None = None, tight: bool = True) -> list[str]:
    """What makes ``fig`` hard to read as JupyterLab shows it (empty list if nothing).

    The figure is drawn; with ``tight`` (the inline backend's ``bbox_inches="tight"``) the shown
    image is its tight bounding box, else the whole canvas (an animation's frames).  A shown image
    wider than :data:`COLUMN_PX` is shrunk to the column.  Reported: text under :data:`MIN_TEXT_PX`
    on screen, text outside the figure (clipped), text printed over another axes' text, and a legend
    inside an axes over one of its lines; tick labels of one axis that touch; a legend over scatter
    points, bars or an image (of its own or another axes, e.g. a twin).
    """
    from matplotlib.transforms import Bbox

    renderer = _draw(fig)
    dpi = fig.dpi
    W, H = fig.bbox.width, fig.bbox.height
    scale = _shown_scale(fig, tight=tight) if shown_width_px is None else shown_width_px / W
    problems = []
    boxes = []
    small = []
    for t, ax, kind in _texts(fig):
        text = " ".join(t.get_text().split())[:40]
        px = t.get_fontsize() * dpi / 72.0 * scale
        if px < MIN_TEXT_PX - 0.05:
            small.append((px, f"{kind} '{text}'"))
        bb = t.get_window_extent(renderer)
        if not (np.isfinite(bb.x0) and np.isfinite(bb.y1)) or bb.width == 0:
            continue
        if not tight and (bb.x0 < -1 or bb.y0 < -1 or bb.x1 > W + 1 or bb.y1 > H + 1):
            problems.append(f"{kind} '{text}' is clipped at the figure's edge")
        boxes.append((bb, ax, kind, text))
    if small:
        small.sort()
        names = ", ".join(name for _, name in small[:4]) + (f" and {len(small) - 4} more" if len(small) > 4 else "")
        problems.append(f"{len(small)} text(s) show below {MIN_TEXT_PX:g} px (smallest {small[0][0]:.1f} px; "
                        f"the figure is shrunk to {scale:.0%} to fit the column): {names}")
    # text of one axes over text of another (a colour bar's label over the next panel's, 3-D labels)
    for i, (a, ax_a, ka, ta) in enumerate(boxes):
        for b, ax_b, kb, tb in boxes[i + 1:]:
            if ax_a is None or ax_b is None or ka == kb == "tick label":
                continue
            if ax_a is ax_b and "text" not in (ka, kb) and (ka == "legend") == (kb == "legend"):
                continue    # an axes' own labels are laid out by mpl (but not a legend placed outside)
            if ax_a is ax_b and ka == kb:                  # texts placed in the data, like labels
                continue
            ov = Bbox.intersection(a, b)
            if ov is not None and ov.width > 2 and ov.height > 2:
                where = "of the same axes" if ax_a is ax_b else "of another axes"
                problems.append(f"{ka} '{ta}' overlaps {kb} '{tb}' {where}")
    # a title or axis label running into another axes (a colour bar, the next panel)
    frames = [a for a in fig.axes if a.get_visible() and a.axison]
    for bb, ax, kind, text in boxes:
        if ax is None or kind not in ("title", "axis label"):
            continue
        for other in frames:
            if other is ax or other.bbox.bounds == ax.bbox.bounds:     # itself or a twin
                continue
            ov = Bbox.intersection(bb, other.bbox)
            if ov is not None and ov.width > 2 and ov.height > 2:
                problems.append(f"{kind} '{text}' runs into another axes (a colour bar or a panel)")
                break
    problems += _tick_collisions(fig, renderer)
    # legends over data: lines of their axes; scatter points, bars and images of every axes they lie on
    # (a twin axes' bars, a neighbour's image)
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or not leg.get_visible():
            continue
        lb = leg.get_window_extent(renderer)
        title = ax.get_title()[:40]
        for other in fig.axes:
            if not other.get_visible() or Bbox.intersection(lb, other.bbox) is None:
                continue
            what = _covered_by(lb, other, renderer)
            if what is not None:
                problems.append(f"the legend of axes '{title}' covers {what}")
                break
        if Bbox.intersection(lb, ax.bbox) is None:
            continue
        x0, y0, x1, y1 = lb.x0 + 2, lb.y0 + 2, lb.x1 - 2, lb.y1 - 2
        for line in ax.lines:
            if not line.get_visible():
                continue
            p = _line_points(line)
            inside = (p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)
            # only the part of the line that is drawn (inside the axes)
            inside &= (p[:, 0] >= ax.bbox.x0) & (p[:, 0] <= ax.bbox.x1) & (p[:, 1] >= ax.bbox.y0) & (
                p[:, 1] <= ax.bbox.y1)
            if inside.sum() >= 2:
                label = line.get_label()
                label = label if not label.startswith("_") else "a line"
                problems.append(f"the legend of axes '{title}' covers {label!r}")
                break
    return problems


def install_audit(path: str | os.PathLike) -> None:
    """In an IPython kernel: after every cell, audit and close every open figure, and audit every
    animation converted with ``to_jshtml``/``to_html5_video``; problems go to ``path`` as JSON lines
    ``{"cell": number of the cell among those run, "figure": ..., "problem": ...}``."""
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from IPython import get_ipython

    ip = get_ipython()
    path = os.fspath(path)
    cells = [0]   # cells run so far: the number of the one running (nbclient runs them in order)

    def before_cell(*_args):
        cells[0] += 1

    def record(fig, problems, kind="figure"):
        if not problems:
            return
        cell = cells[0]
        with open(path, "a", encoding="utf-8") as fh:
            for p in problems:
                fh.write(json.dumps({"cell": cell, "figure": f"{kind} {_name(fig)}", "problem": p}) + "\n")

    png_dir = os.environ.get(PNG_ENV)

    def after_cell(*_args):
        for num in plt.get_fignums():
            fig = plt.figure(num)
            try:
                record(fig, audit(fig))
                if png_dir:  # the figure as JupyterLab shows it, to look at
                    fig.savefig(os.path.join(png_dir, f"cell{cells[0]:02d}-fig{num}.png"),
                                dpi=fig.dpi * _shown_scale(fig), bbox_inches="tight")
            except Exception as exc:  # a figure that cannot be drawn is a problem too
                record(fig, [f"cannot be drawn: {type(exc).__name__}: {exc}"])
        plt.close("all")

    to_jshtml = animation.Animation.to_jshtml

    def audited_jshtml(self, *args, **kwargs):
        fig = self._fig
        html = to_jshtml(self, *args, **kwargs)
        problems = audit(fig, tight=False)
        if len(html) > ANIMATION_MAX_BYTES:
            problems.append(f"the animation adds {len(html) / 1e6:.1f} MB of HTML to the notebook "
                            f"(> {ANIMATION_MAX_BYTES / 1e6:g} MB): fewer frames or a lower dpi")
        record(fig, problems, "animation")
        return html

    animation.Animation.to_jshtml = audited_jshtml
    if ip is not None:
        ip.events.register("pre_execute", before_cell)
        ip.events.register("post_execute", after_cell)


def _install_from_environment() -> None:
    path = os.environ.get(AUDIT_ENV)
    if path:
        install_audit(path)


__all__ = ["COLUMN_PX", "COLUMN_IN", "DPI", "MIN_TEXT_PX", "RC", "use", "subplots", "grid",
           "legend_outside", "diverging", "log_ticks", "wrap", "format_force", "audit", "install_audit", "AUDIT_ENV"]
