"""The contact stage's unvalidated fast path: the kernels behind ``analytic_contact`` and ``mer_forces``
(eqs. 1, 9-10), bit-equal to them; the callers guarantee finite float64 fields of matching shapes,
positive loads and radii and a grid from :func:`grid_geometry`."""

from __future__ import annotations

import math

import numpy as np

from .._checks import finite_array
from ..markers import marker_grid

__all__ = ["grid_geometry", "default_geometry", "hertz_sphere_unchecked", "hertz_cylinder_unchecked",
           "contact_model", "contact_fields", "scalar_or_array", "grid_tangent", "normals_and_norm", "mer_sums",
           "mer_forces_unchecked"]


def grid_geometry(grid) -> tuple[np.ndarray, float, float]:
    """``(grid, dx, dy)`` of a regular rectangular marker grid ``(rows, cols, 3)`` (m), validated once
    (ValueError otherwise): the kernels below take its result."""
    g = finite_array("grid", grid, ndim=3, shape_tail=(None, None, 3))
    if g.shape[0] < 2 or g.shape[1] < 2:
        raise ValueError(f"grid needs at least 2 rows and 2 cols, got shape {g.shape}")
    dx = g[0, 1, 0] - g[0, 0, 0]
    dy = g[1, 0, 1] - g[0, 0, 1]
    if dx <= 0 or dy <= 0:
        raise ValueError("grid must have x increasing along cols and y increasing along rows")
    rows, cols = g.shape[:2]
    x0, y0 = g[0, 0, 0], g[0, 0, 1]
    ex = x0 + np.arange(cols) * dx
    ey = y0 + np.arange(rows) * dy
    tol = 1e-6 * min(dx, dy)
    if (np.max(np.abs(g[..., 0] - ex[None, :])) > tol or np.max(np.abs(g[..., 1] - ey[:, None])) > tol):
        raise ValueError("grid must be a regular rectangular marker grid (reference positions)")
    return g, float(dx), float(dy)


_DEFAULT_GEOMETRY: tuple[np.ndarray, float, float] | None = None


def default_geometry() -> tuple[np.ndarray, float, float]:
    """The default 20 x 20 grid and its pitch, validated once (read-only array)."""
    global _DEFAULT_GEOMETRY
    if _DEFAULT_GEOMETRY is None:
        g, dx, dy = grid_geometry(marker_grid(rows=20, cols=20, pitch=1.0e-3))
        g = g.copy()
        g.flags.writeable = False
        _DEFAULT_GEOMETRY = (g, dx, dy)
    return _DEFAULT_GEOMETRY

def hertz_sphere_unchecked(P: float, R: float, E_star: float) -> tuple[float, float]:
    """:func:`~gentlegrasp_min.contact.hertz_sphere` without validating its (already validated) inputs."""
    a = (3.0 * P * R / (4.0 * E_star)) ** (1.0 / 3.0)
    return a, 3.0 * P / (2.0 * math.pi * a * a)

def hertz_cylinder_unchecked(P: float, L: float, R: float, E_star: float) -> tuple[float, float]:
    """:func:`~gentlegrasp_min.contact.hertz_cylinder` without validating its (already validated) inputs."""
    Pl = P / L
    b = math.sqrt(4.0 * Pl * R / (math.pi * E_star))
    return b, 2.0 * Pl / (math.pi * b)

class _Shape:
    """Local-frame pressure ``p`` and stick pressure ``p*`` of one contact (internal)."""

    half_u: float  # half-extents of a rectangle in the object frame (u, v) that contains the contact
    half_v: float

    def p(self, u, v):
        raise NotImplementedError

    def p_star(self, u, v):
        raise NotImplementedError

    def in_contact(self, u, v):
        raise NotImplementedError

    def in_stick(self, u, v):
        raise NotImplementedError


def _sqrt_cap(x):
    return np.sqrt(np.maximum(x, 0.0))      # = np.clip(x, 0, None), without clip's Python overhead


class _Sphere(_Shape):
    def __init__(self, a, p0, c):
        self.a, self.p0, self.c = a, p0, c
        self.half_u = self.half_v = a

    def p(self, u, v):
        return self.p0 * _sqrt_cap(1.0 - (u * u + v * v) / self.a ** 2)

    def p_star(self, u, v):
        if self.c <= 0:
            return np.zeros_like(u)
        return self.p0 * (self.c / self.a) * _sqrt_cap(1.0 - (u * u + v * v) / self.c ** 2)

    def in_contact(self, u, v):
        return u * u + v * v < self.a ** 2

    def in_stick(self, u, v):
        return u * u + v * v < self.c ** 2


class _Cylinder(_Shape):
    # local u across the axis (contact width), v along the axis
    def __init__(self, b, p0, c, L):
        self.b, self.p0, self.c, self.half_L = b, p0, c, L / 2.0
        self.half_u, self.half_v = b, L / 2.0

    def _along(self, v):
        return np.abs(v) <= self.half_L

    def p(self, u, v):
        return self.p0 * _sqrt_cap(1.0 - u * u / self.b ** 2) * self._along(v)

    def p_star(self, u, v):
        if self.c <= 0:
            return np.zeros_like(u)
        return self.p0 * (self.c / self.b) * _sqrt_cap(1.0 - u * u / self.c ** 2) * self._along(v)

    def in_contact(self, u, v):
        return (np.abs(u) < self.b) & self._along(v)

    def in_stick(self, u, v):
        return (np.abs(u) < self.c) & self._along(v)


def _smooth_edge(s, h, w):
    """1 for |s| <= h - w, a C1 smoothstep fall ``1 - 3τ² + 2τ³`` to 0 at |s| = h (integral: 2h - w)."""
    t = np.minimum(np.maximum((np.abs(s) - (h - w)) * (1.0 / w), 0.0), 1.0)   # = np.clip(., 0, 1)
    return 1.0 - t * t * (3.0 - 2.0 * t)


class _Block(_Shape):
    def __init__(self, P, hx, hy, w, s):
        self.hx, self.hy, self.w, self.s = hx, hy, w, s
        self.pc = P / ((2 * hx - w) * (2 * hy - w))
        self.half_u, self.half_v = hx, hy

    def p(self, u, v):
        return self.pc * _smooth_edge(u, self.hx, self.w) * _smooth_edge(v, self.hy, self.w)

    def p_star(self, u, v):
        s = self.s
        if s <= 0:
            return np.zeros_like(u)
        return s * self.pc * _smooth_edge(u / s, self.hx, self.w) * _smooth_edge(v / s, self.hy, self.w)

    def in_contact(self, u, v):
        return (np.abs(u) < self.hx) & (np.abs(v) < self.hy)

    def in_stick(self, u, v):
        return (np.abs(u) < self.s * self.hx) & (np.abs(v) < self.s * self.hy)

def contact_model(shape: str, P: float, Q: float, mu: float, E_star: float, R, L, hx, hy, w):
    """The local pressure model of a validated contact (internal, no input checks).

    Returns ``(model, macro, (stick_ratio, contact_radius, stick_radius), extra_params)``; ``R``
    (radius, sphere/cylinder), ``L`` (cylinder length), ``hx, hy, w`` (block half sides and edge)."""
    ratio = Q / (mu * P)
    macro = ratio >= 1.0
    if shape == "sphere":
        a, p0 = hertz_sphere_unchecked(P, R, E_star)
        c = 0.0 if macro else a * (1.0 - ratio) ** (1.0 / 3.0)
        model: _Shape = _Sphere(a, p0, c)
        return model, macro, ((c / a) ** 2, a, c), dict(radius=R, p0=p0)
    if shape == "cylinder":
        b, p0 = hertz_cylinder_unchecked(P, L, R, E_star)
        c = 0.0 if macro else b * math.sqrt(1.0 - ratio)
        model = _Cylinder(b, p0, c, L)
        return model, macro, (c / b, b, c), dict(radius=R, length=L, p0=p0)
    s = 0.0 if macro else (1.0 - ratio) ** (1.0 / 3.0)
    model = _Block(P, hx, hy, w, s)
    return (model, macro, (s * s, min(hx, hy), s * min(hx, hy)),
            dict(size=(2 * hx, 2 * hy), edge=w, p_c=model.pc))


_OFFSETS: dict = {}
_SEPARABLE: dict = {}


def _separable(g: np.ndarray) -> bool:
    """True when the grid's x is the same down every column and its y along every row (cached for
    read-only grids that own their data, such as the default one)."""
    frozen = g.base is None and not g.flags.writeable
    if frozen:
        hit = _SEPARABLE.get(id(g))
        if hit is not None and hit[0] is g:
            return hit[1]
    ok = bool((g[..., 0] == g[:1, :, 0]).all() and (g[..., 1] == g[:, :1, 1]).all())
    if frozen:
        if len(_SEPARABLE) > 64:
            _SEPARABLE.clear()
        _SEPARABLE[id(g)] = (g, ok)
    return ok


def _sub_offsets(n_sub: int) -> np.ndarray:
    """Midpoint sub-sample offsets ``(k + 0.5)/n_sub - 0.5`` of a cell (cached, read-only)."""
    off = _OFFSETS.get(n_sub)
    if off is None:
        off = (np.arange(n_sub) + 0.5) / n_sub - 0.5
        off.flags.writeable = False
        _OFFSETS[n_sub] = off
    return off


def contact_fields(model: _Shape, g: np.ndarray, dx: float, dy: float, c_xy, d, mu: float, macro: bool,
                    orientation: float, n_sub: int, *, maps: bool = True):
    """Nodal forces (and, with ``maps``, the marker maps) of a validated contact (internal).

    ``g`` is a validated regular grid with pitch ``dx, dy``, ``c_xy`` the centre, ``d`` the unit
    direction (2-vectors; tuples or arrays).  Returns ``(forces, pressure, traction, contact, stick)``
    (the last four None without ``maps``).  For ``orientation == 0`` on a grid whose x (y) is the same
    down every column (row), the sub-samples are evaluated broadcast (one row of x sub-samples, one
    column of y sub-samples): the same numbers as the full 4-D evaluation, elementwise, fewer of them.
    """
    cos_o, sin_o = math.cos(orientation), math.sin(orientation)
    cx, cy = float(c_xy[0]), float(c_xy[1])
    d0, d1 = float(d[0]), float(d[1])

    def local(x, y):  # sensor-frame (x, y) -> object frame (u along (cos, sin), v along (-sin, cos))
        X, Y = x - cx, y - cy
        return X * cos_o + Y * sin_o, -X * sin_o + Y * cos_o

    rows, cols = g.shape[:2]
    xm, ym = g[..., 0], g[..., 1]
    forces = np.zeros((rows, cols, 3))
    if maps:
        pressure = np.zeros((rows, cols))
        traction = np.zeros((rows, cols, 2))
        contact = np.zeros((rows, cols), dtype=bool)
        stick = np.zeros((rows, cols), dtype=bool)
    else:
        pressure = traction = contact = stick = None
    # only the cells that can touch the contact zone (its bounding box) are evaluated
    x0, y0 = g[0, 0, 0], g[0, 0, 1]
    rx = abs(model.half_u * cos_o) + abs(model.half_v * sin_o)
    ry = abs(model.half_u * sin_o) + abs(model.half_v * cos_o)
    j0 = max(0, int(math.floor((cx - rx - x0) / dx + 0.5)) - 1)
    j1 = min(cols, int(math.floor((cx + rx - x0) / dx + 0.5)) + 2)
    i0 = max(0, int(math.floor((cy - ry - y0) / dy + 0.5)) - 1)
    i1 = min(rows, int(math.floor((cy + ry - y0) / dy + 0.5)) + 2)
    if i1 > i0 and j1 > j0:
        box = (slice(i0, i1), slice(j0, j1))
        dvec = np.array((d0, d1))
        xb, yb = xm[box], ym[box]
        if maps:
            um, vm = local(xb, yb)
            pm = model.p(um, vm)
            pressure[box] = pm
            traction[box] = (mu * (pm - (0.0 if macro else model.p_star(um, vm))))[..., None] * dvec
            contact[box] = model.in_contact(um, vm)
            if not macro:
                stick[box] = model.in_stick(um, vm) & contact[box]
        # nodal forces: n_sub x n_sub midpoint sub-samples per cell
        off = _sub_offsets(n_sub)
        if orientation == 0.0 and _separable(g):
            # u = X, v = Y exactly (X*1 + Y*0 = X up to the sign of a zero, which the laws ignore:
            # they only use u², v², |u|, |v|), kept separable: (1, cols, 1, n) and (rows, 1, n, 1)
            us = (xb[:1, :, None, None] + off[None, None, None, :] * dx) - cx
            vs = (yb[:, :1, None, None] + off[None, None, :, None] * dy) - cy
            ps = model.p(us, vs)              # (rows, cols, n, n) already for every law
            full = (i1 - i0, j1 - j0, n_sub, n_sub)
            if ps.shape != full:
                ps = np.broadcast_to(ps, full)
        else:
            xs = xb[:, :, None, None] + off[None, None, None, :] * dx
            ys = yb[:, :, None, None] + off[None, None, :, None] * dy
            us, vs = local(xs, ys)
            ps = model.p(us, vs)
        dA = dx * dy / n_sub ** 2
        sum_p = ps.sum(axis=(-2, -1))
        if macro:
            sum_q = sum_p
        else:
            pst = model.p_star(us, vs)
            if pst.shape != ps.shape:
                pst = np.broadcast_to(pst, ps.shape)
            sum_q = sum_p - pst.sum(axis=(-2, -1))
        forces[box + (2,)] = -sum_p * dA
        forces[box + (slice(0, 2),)] = (mu * dA * sum_q)[..., None] * dvec
    return forces, pressure, traction, contact, stick

def scalar_or_array(x: np.ndarray):
    """A float for a 0-d result, else the float64 array (per-frame results of the measures)."""
    x = np.asarray(x, dtype=np.float64)
    return float(x) if x.ndim == 0 else x

def grid_tangent(p: np.ndarray, axis: int) -> np.ndarray:
    """``np.gradient(p, axis=axis)`` with unit spacing (central inside, one-sided at the borders),
    written out: the per-frame hot path of the simulator calls it twice per frame."""
    t = np.empty_like(p)
    tail = (slice(None),) * (-axis - 1) if axis < 0 else (slice(None),) * (p.ndim - axis - 1)
    head = (Ellipsis,) if axis < 0 else (slice(None),) * axis

    def at(i):  # index i (int or slice) along ``axis``
        return head + (i,) + tail

    t[at(slice(1, -1))] = 0.5 * (p[at(slice(2, None))] - p[at(slice(None, -2))])
    t[at(0)] = p[at(1)] - p[at(0)]
    t[at(-1)] = p[at(-1)] - p[at(-2)]
    return t


def normals_and_norm(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalised normals ``t_x × t_y`` of a validated marker surface and their norms (keepdims)."""
    tx = grid_tangent(p, -2)
    ty = grid_tangent(p, -3)
    n = np.empty_like(p)
    n[..., 0] = tx[..., 1] * ty[..., 2] - tx[..., 2] * ty[..., 1]
    n[..., 1] = tx[..., 2] * ty[..., 0] - tx[..., 0] * ty[..., 2]
    n[..., 2] = tx[..., 0] * ty[..., 1] - tx[..., 1] * ty[..., 0]
    norm = np.sqrt(np.einsum("...i,...i->...", n, n))[..., None]
    return n, norm

def mer_sums(f: np.ndarray, n: np.ndarray):
    """Eqs. 9-10 from validated forces and unit normals (decompose() without re-validating them)."""
    fdotn = np.einsum("...i,...i->...", f, n)
    ft = f - fdotn[..., None] * n
    return (scalar_or_array(np.abs(fdotn).sum(axis=(-2, -1))),
            scalar_or_array(np.sqrt(np.einsum("...i,...i->...", ft, ft)).sum(axis=(-2, -1))))


def mer_forces_unchecked(forces: np.ndarray, points: np.ndarray):
    """:func:`mer_forces` for float64 fields of the same shape, finite, on a non-degenerate surface,
    without checking any of it (internal: the simulator's per-frame path, whose fields the sensor
    built itself).  Same operations, so the same numbers as :func:`mer_forces`."""
    n, norm = normals_and_norm(points)
    return mer_sums(forces, n / norm)
