"""The gel pad (:class:`GelPad`), its structured hex8 mesh (bottom bonded, sides free) and the force map
``f = K u`` (:class:`ForceMap`): the hex8 stiffness condensed onto the 3M marker DOFs (marker-major,
index ``3 m + axis``), in N/m, cached on disk keyed by every parameter."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from .. import io
from ..markers import marker_grid
from .. import _checks, plotstyle
from .._checks import field, finite_array, in_range, integer, positive
from .assembly import assemble, condense, condense_planes, solve_linear
from .hex8 import box_coords, hex8_stiffness

#: Version of the FEM model; part of the cache key.  Bump it whenever a change alters the matrices.
FEM_MODEL_VERSION = "fem-hex8-1"
#: ``kind`` of a cached force map file (see :func:`gentlegrasp_min.io.save_arrays`).
CACHE_KIND = "gentlegrasp_min.fem.ForceMap"
#: Element types: full 2 x 2 x 2 integration (default) or the mean-dilatation B-bar hex8.
ELEMENTS = ("hex8", "hex8_bbar")
#: bytes per hex8 element that a pad's mesh and its assembled sparse stiffness take at most (peak)
MESH_BYTES_PER_ELEMENT = 20_000
#: (n, n) float64 blocks that the dense condensation onto the n top-surface DOFs holds at most (peak)
CONDENSATION_BLOCKS = 6


@dataclass(frozen=True)
class GelPad:
    """The elastomer pad of a Tac3D-like sensor (SI units), validated on construction.

    ``rows`` x ``cols`` markers (20 x 20, paper Sec. II-A) at ``pitch`` (1 mm, assumed); ``thickness`` (2 mm,
    assumed) in ``layers`` element layers, each element split into ``refine**3``; ``E`` (0.3 MPa) and ``nu``
    (0.45), assumed within the range of soft silicone; ``element`` ``"hex8"`` or ``"hex8_bbar"``.  The pad
    spans the markers, so the outer markers sit on its free edges (docs/design/sensor-and-fem.md).
    """

    rows: int = 20
    cols: int = 20
    pitch: float = 1.0e-3
    thickness: float = 2.0e-3
    layers: int = 4
    E: float = 0.3e6
    nu: float = 0.45
    refine: int = 1
    element: str = "hex8"

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen dataclass)
        set_("rows", integer("rows", self.rows, minimum=2))
        set_("cols", integer("cols", self.cols, minimum=2))
        set_("pitch", positive("pitch", self.pitch))
        set_("thickness", positive("thickness", self.thickness))
        set_("layers", integer("layers", self.layers, minimum=1))
        set_("E", positive("E", self.E))
        set_("nu", in_range("nu", self.nu, -1.0, 0.5, lo_open=True, hi_open=True))
        set_("refine", integer("refine", self.refine, minimum=1))
        if self.element not in ELEMENTS:
            raise ValueError(f"element must be one of {ELEMENTS}, got {self.element!r}")
        n_el = (self.cols - 1) * (self.rows - 1) * self.layers * self.refine ** 3
        _checks.memory(f"{self!r}: its mesh of {n_el:,} elements", n_el * MESH_BYTES_PER_ELEMENT,
                       lambda limit: f"(rows - 1) * (cols - 1) * layers * refine**3 may be at most "
                                     f"{limit // MESH_BYTES_PER_ELEMENT:,}")

    @property
    def n_markers(self) -> int:
        return self.rows * self.cols

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) in Pa."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def oedometric_modulus(self) -> float:
        """Constrained modulus E (1 - nu) / ((1 + nu)(1 - 2 nu)) in Pa (a laterally confined layer)."""
        return self.E * (1 - self.nu) / ((1 + self.nu) * (1 - 2 * self.nu))

    def marker_positions(self) -> np.ndarray:
        """Undeformed marker positions (rows, cols, 3) in m: z = 0, centred, x along cols, y along rows."""
        return marker_grid(self.rows, self.cols, self.pitch)

    def params(self) -> dict[str, Any]:
        """All parameters as a JSON-friendly dict."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PadMesh:
    """Structured hex8 mesh of a :class:`GelPad`.

    ``nodes`` (N, 3) m with node ``n = (k * ny + j) * nx + i``: plane k = 0 is the top surface z = 0,
    k = nz - 1 the bonded bottom.  ``elements`` (n_el, 8) in the order of ``HEX8_NODES``.
    ``marker_nodes`` (rows * cols,) the node of marker m (marker-major order).
    """

    pad: GelPad
    nodes: np.ndarray
    elements: np.ndarray
    shape: tuple[int, int, int]  # (nz, ny, nx) nodes
    marker_nodes: np.ndarray

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def plane_nodes(self, k: int) -> np.ndarray:
        nz, ny, nx = self.shape
        return k * ny * nx + np.arange(ny * nx)

    @property
    def top_nodes(self) -> np.ndarray:
        return self.plane_nodes(0)

    @property
    def bottom_nodes(self) -> np.ndarray:
        return self.plane_nodes(self.shape[0] - 1)

    def lateral_nodes(self) -> np.ndarray:
        """Nodes on the four side faces (excluding none: edges and corners included)."""
        nz, ny, nx = self.shape
        k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
        side = (i == 0) | (i == nx - 1) | (j == 0) | (j == ny - 1)
        return np.flatnonzero(side.ravel())

    def dofs(self, nodes: np.ndarray, axes=(0, 1, 2)) -> np.ndarray:
        """Global DOFs ``3 * node + axis`` (node-major) of ``nodes`` for the given ``axes``."""
        return (np.asarray(nodes)[:, None] * 3 + np.asarray(axes)[None, :]).ravel()

    @property
    def marker_dofs(self) -> np.ndarray:
        """The 3M marker DOFs in marker-major order (index ``3 m + axis`` of the force map)."""
        return self.dofs(self.marker_nodes)

    @property
    def bottom_dofs(self) -> np.ndarray:
        return self.dofs(self.bottom_nodes)


def pad_mesh(pad: GelPad) -> PadMesh:
    """The structured hex8 mesh of ``pad`` (see :class:`PadMesh`)."""
    _pad(pad)
    r = pad.refine
    nx, ny, nz = (pad.cols - 1) * r + 1, (pad.rows - 1) * r + 1, pad.layers * r + 1
    x = (np.arange(nx) / r - (pad.cols - 1) / 2.0) * pad.pitch
    y = (np.arange(ny) / r - (pad.rows - 1) / 2.0) * pad.pitch
    z = -np.arange(nz) * pad.thickness / (nz - 1)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    nodes = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    k, j, i = np.meshgrid(np.arange(nz - 1), np.arange(ny - 1), np.arange(nx - 1), indexing="ij")
    n = lambda kk, jj, ii: ((kk * ny + jj) * nx + ii).ravel()  # noqa: E731
    # zeta = -1 face is the lower plane k + 1, zeta = +1 the upper plane k
    elements = np.stack([n(k + 1, j, i), n(k + 1, j, i + 1), n(k + 1, j + 1, i + 1), n(k + 1, j + 1, i),
                         n(k, j, i), n(k, j, i + 1), n(k, j + 1, i + 1), n(k, j + 1, i)], axis=1)
    rr, cc = np.meshgrid(np.arange(pad.rows) * r, np.arange(pad.cols) * r, indexing="ij")
    marker_nodes = (rr * nx + cc).ravel()
    return PadMesh(pad, nodes, elements, (nz, ny, nx), marker_nodes)


def _pad(pad: Any) -> GelPad:
    if not isinstance(pad, GelPad):
        raise TypeError(f"pad must be a GelPad, got {type(pad).__name__}")
    return pad


def element_matrix(pad: GelPad) -> np.ndarray:
    """The (24, 24) stiffness shared by every element of the pad's mesh (all are identical boxes)."""
    r = pad.refine
    Ke = box_coords(pad.pitch / r, pad.pitch / r, pad.thickness / (pad.layers * r))
    return hex8_stiffness(Ke, pad.E, pad.nu, bbar=pad.element == "hex8_bbar")


def pad_stiffness(pad: GelPad, mesh: PadMesh | None = None):
    """Global stiffness (3N x 3N, scipy.sparse CSR) of the unconstrained pad mesh."""
    mesh = pad_mesh(pad) if mesh is None else mesh
    return assemble(element_matrix(pad), mesh.elements, mesh.n_nodes, 3)


@dataclass(frozen=True)
class PadSolution:
    """A full FEM solution: ``displacements`` and support ``reactions`` (N, 3) at every mesh node."""

    mesh: PadMesh
    loads: np.ndarray          # (N, 3) applied nodal forces, N
    displacements: np.ndarray  # (N, 3) m
    reactions: np.ndarray      # (N, 3) N, non-zero only on fixed DOFs

    @property
    def marker_displacements(self) -> np.ndarray:
        """Displacements of the markers (rows, cols, 3) in m."""
        pad = self.mesh.pad
        return self.displacements[self.mesh.marker_nodes].reshape(pad.rows, pad.cols, 3)

    def grid(self, values: np.ndarray | None = None) -> np.ndarray:
        """Node values reshaped to the mesh grid (nz, ny, nx, 3) (plane 0 = top surface)."""
        v = self.displacements if values is None else values
        return np.asarray(v).reshape(self.mesh.shape + (3,))


def solve(pad: GelPad, loads: np.ndarray, *, lateral_fixed=()) -> PadSolution:
    """Solve the full pad for applied forces, bottom bonded.

    ``loads`` is either a marker force field (rows, cols, 3) in N, applied at the marker nodes, or
    nodal forces (N, 3) for every mesh node (e.g. from :func:`surface_loads`).  ``lateral_fixed``: the
    displacement axes (0 = x, 1 = y, 2 = z) held at zero on the four side faces (lateral rollers, used
    for the bonded-layer analytic solutions); by default the sides are free.
    """
    _pad(pad)
    mesh = pad_mesh(pad)
    loads = np.asarray(loads, dtype=float)
    if loads.ndim == 3:
        f = field("loads", loads, pad.rows, pad.cols)
        nodal = np.zeros((mesh.n_nodes, 3))
        nodal[mesh.marker_nodes] = f.reshape(-1, 3)
    else:
        nodal = finite_array("loads", loads, ndim=2, shape_tail=(mesh.n_nodes, 3))
    axes = tuple(integer("lateral_fixed axis", a, 0, 2) for a in lateral_fixed)
    fixed = mesh.bottom_dofs
    if axes:
        fixed = np.union1d(fixed, mesh.dofs(mesh.lateral_nodes(), axes))
    u, r = solve_linear(pad_stiffness(pad, mesh), nodal.ravel(), fixed)
    return PadSolution(mesh, nodal, u.reshape(-1, 3), r.reshape(-1, 3))


def surface_loads(pad: GelPad, traction) -> np.ndarray:
    """Consistent nodal forces (N, 3) in N of a traction on the top surface z = 0.

    ``traction`` is a constant 3-vector (Pa) or a function ``t(x, y) -> (..., 3)`` of the in-plane
    position (arrays, m) giving the traction (Pa) the object applies (pressing: t_z < 0).  Integrated
    with 2 x 2 Gauss points per top-face quad.
    """
    mesh = pad_mesh(_pad(pad))
    nz, ny, nx = mesh.shape
    top = mesh.nodes[mesh.top_nodes].reshape(ny, nx, 3)
    x0, y0 = top[0, :-1, 0], top[:-1, 0, 1]
    hx, hy = top[0, 1, 0] - top[0, 0, 0], top[1, 0, 1] - top[0, 0, 1]
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    f = np.zeros((ny, nx, 3))
    for gx in g:
        for gy in g:
            X = x0[None, :] + hx * (1 + gx) / 2 + 0 * y0[:, None]
            Y = y0[:, None] + hy * (1 + gy) / 2 + 0 * x0[None, :]
            if callable(traction):
                t = np.broadcast_to(np.asarray(traction(X, Y), dtype=float), X.shape + (3,))
            else:
                t = np.broadcast_to(finite_array("traction", traction, shape_tail=(3,)), X.shape + (3,))
            w = t * (hx * hy / 4.0)
            for (a, sa), (b, sb) in [((0, -1), (0, -1)), ((1, 1), (0, -1)), ((1, 1), (1, 1)), ((0, -1), (1, 1))]:
                N = (1 + sa * gx) * (1 + sb * gy) / 4.0
                f[b:ny - 1 + b, a:nx - 1 + a] += N * w
    if not np.all(np.isfinite(f)):
        raise ValueError("traction must be finite everywhere on the pad")
    nodal = np.zeros((mesh.n_nodes, 3))
    nodal[mesh.top_nodes] = f.reshape(-1, 3)
    return nodal


class ForceMap:
    """The linear map between marker displacements (m) and marker forces (N) of a :class:`GelPad`.

    ``stiffness`` (3M, 3M) N/m, marker-major (index ``3 m + axis``), symmetric positive definite;
    ``compliance`` its inverse (m/N).  :meth:`forces` and :meth:`displacements` take fields
    ``(..., rows, cols, 3)`` of any batch shape.  Built by :func:`build_force_map`.
    """

    def __init__(self, pad: GelPad, stiffness: np.ndarray, *, build_time: float = float("nan"),
                 source: str = "built", cache_path: Path | None = None):
        self.pad = _pad(pad)
        K = np.array(stiffness, dtype=np.float64)
        n = 3 * pad.n_markers
        if K.shape != (n, n):
            raise ValueError(f"stiffness must have shape ({n}, {n}) for this pad, got {K.shape}")
        K.flags.writeable = False
        self.stiffness = K
        self.build_time = build_time
        self.source = source
        self.cache_path = cache_path
        self._compliance: np.ndarray | None = None

    @property
    def compliance(self) -> np.ndarray:
        """Inverse of the stiffness (3M, 3M) in m/N (Cholesky, computed once)."""
        if self._compliance is None:
            c = scipy.linalg.cho_factor(self.stiffness)
            C = scipy.linalg.cho_solve(c, np.eye(len(self.stiffness)))
            C = 0.5 * (C + C.T)
            C.flags.writeable = False
            self._compliance = C
        return self._compliance

    def _apply(self, name: str, values: Any, matrix: np.ndarray) -> np.ndarray:
        v = field(name, values, self.pad.rows, self.pad.cols)
        flat = v.reshape(-1, matrix.shape[0])
        return (flat @ matrix.T).reshape(v.shape)

    def forces(self, displacements: Any) -> np.ndarray:
        """Marker forces (..., rows, cols, 3) in N from marker displacements (..., rows, cols, 3) in m."""
        return self._apply("displacements", displacements, self.stiffness)

    def displacements(self, forces: Any) -> np.ndarray:
        """Marker displacements (..., rows, cols, 3) in m from marker forces (..., rows, cols, 3) in N."""
        return self._apply("forces", forces, self.compliance)

    def __repr__(self) -> str:
        return (f"ForceMap({self.pad!r}, {self.stiffness.shape[0]} DOFs, source={self.source!r})")


def _condensed_stiffness(pad: GelPad, method: str = "planes") -> np.ndarray:
    """Condensed marker stiffness: ``method="planes"`` eliminates the mesh planes bottom-up with dense
    blocks (fast); ``"sparse"`` is the general sparse-LU Schur complement (:func:`condense`)."""
    mesh = pad_mesh(pad)
    K = pad_stiffness(pad, mesh)
    if method == "sparse":
        return condense(K, mesh.marker_dofs, mesh.bottom_dofs)
    if method != "planes":
        raise ValueError(f"method must be 'planes' or 'sparse', got {method!r}")
    nz = mesh.shape[0]
    top = mesh.dofs(mesh.top_nodes)
    S = condense_planes(K, [top] + [mesh.dofs(mesh.plane_nodes(k)) for k in range(1, nz - 1)])
    if pad.refine == 1:
        return S  # the top plane is exactly the markers, in marker order
    # condense the traction-free top nodes between the markers (dense Schur complement)
    pos = np.full(3 * mesh.n_nodes, -1)
    pos[top] = np.arange(top.size)
    keep = pos[mesh.marker_dofs]
    other = np.setdiff1d(np.arange(top.size), keep)
    L = np.linalg.cholesky(S[np.ix_(other, other)])
    Y = scipy.linalg.solve_triangular(L, S[np.ix_(other, keep)], lower=True, check_finite=False)
    Kc = S[np.ix_(keep, keep)] - Y.T @ Y
    return 0.5 * (Kc + Kc.T)


def cache_key(pad: GelPad) -> str:
    """Hash of every GelPad parameter and the FEM model version (hex, 20 characters)."""
    text = json.dumps({"model": FEM_MODEL_VERSION, "pad": _pad(pad).params()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cache_path(pad: GelPad) -> Path:
    """Where the force map of ``pad`` is cached: ``io.cache_dir() / forcemap-<key>.npz``."""
    return io.cache_dir() / f"forcemap-{cache_key(pad)}.npz"


_MEMO: dict[str, ForceMap] = {}


def clear_memo() -> None:
    """Forget the in-process memo of force maps (the disk cache stays)."""
    _MEMO.clear()


def _check_force_map_memory(pad: GelPad) -> None:
    """ValueError, before anything is built, when the dense condensation onto the pad's top surface
    would not fit the memory limit (:func:`gentlegrasp_min._checks.memory`)."""
    top = ((pad.cols - 1) * pad.refine + 1) * ((pad.rows - 1) * pad.refine + 1)
    _checks.memory(f"the force map of {pad!r} ({3 * top:,} top-surface DOFs condensed)",
                   CONDENSATION_BLOCKS * 8 * (3 * top) ** 2,
                   lambda limit: f"the top surface, ((cols - 1) * refine + 1) * ((rows - 1) * refine + 1) "
                                 f"nodes, may have at most {int((limit / (CONDENSATION_BLOCKS * 8)) ** 0.5 / 3):,}")


def build_force_map(pad: GelPad | None = None, *, cache: bool = True) -> ForceMap:
    """The force map of ``pad`` (default ``GelPad()``): static condensation of the hex8 model onto
    the markers.

    ``cache=True``: return the in-process memo if present, else load ``cache_path(pad)`` (validated by
    :func:`gentlegrasp_min.io.load_arrays`; a missing, corrupt or mismatching file is rebuilt and
    rewritten), else build and save.  ``cache=False`` always builds from scratch and touches no cache.
    ``ForceMap.source`` says which happened: ``"built"``, ``"disk"`` or ``"memory"``.
    """
    pad = GelPad() if pad is None else _pad(pad)
    _check_force_map_memory(pad)
    if not cache:
        t0 = time.perf_counter()
        K = _condensed_stiffness(pad)
        return ForceMap(pad, K, build_time=time.perf_counter() - t0, source="built")
    key = cache_key(pad)
    if key in _MEMO:
        fm = _MEMO[key]
        out = ForceMap(pad, fm.stiffness, build_time=fm.build_time, source="memory", cache_path=fm.cache_path)
        out._compliance = fm._compliance
        return out
    path = cache_path(pad)
    fm = None
    if path.exists():
        try:
            t0 = time.perf_counter()
            arrays, meta = io.load_arrays(path, CACHE_KIND)
            m = meta.get("metadata")
            if isinstance(m, dict) and m.get("model") == FEM_MODEL_VERSION and m.get("pad") == pad.params() and "stiffness" in arrays:
                fm = ForceMap(pad, arrays["stiffness"], build_time=time.perf_counter() - t0, source="disk",
                              cache_path=path)
        except (ValueError, OSError):
            fm = None  # corrupt or foreign file: rebuild below, never trust it
    if fm is None:
        t0 = time.perf_counter()
        K = _condensed_stiffness(pad)
        build = time.perf_counter() - t0
        try:
            io.save_arrays(path, CACHE_KIND, {"stiffness": K},
                           {"model": FEM_MODEL_VERSION, "pad": pad.params(), "build_time_s": build})
        except OSError:
            path = None  # read-only cache folder: still return the map
        fm = ForceMap(pad, K, build_time=build, source="built", cache_path=path)
    _MEMO[key] = fm
    return fm


def plot_section(solution: PadSolution, *, row: int | None = None, scale: float = 1.0, ax=None,
                 color: str = "C0"):
    """Draw the deformed mesh in the vertical x-z section through marker row ``row`` (default centre),
    displacements magnified by ``scale``; axes in mm.  Returns the axes."""
    from matplotlib.collections import LineCollection

    if ax is None:
        _, ax = plotstyle.subplots()
    mesh = solution.mesh
    pad = mesh.pad
    row = pad.rows // 2 if row is None else integer("row", row, 0, pad.rows - 1)
    j = row * pad.refine
    P = (mesh.nodes + scale * solution.displacements).reshape(mesh.shape + (3,))[:, j, :, :][..., [0, 2]] * 1e3
    segs = [P[k] for k in range(P.shape[0])] + [P[:, i] for i in range(P.shape[1])]
    ax.add_collection(LineCollection(segs, colors=color, linewidths=0.6))
    ax.plot(P[0, ::pad.refine, 0], P[0, ::pad.refine, 1], "o", ms=2.5, color="k", label="markers")
    ax.set_xlim(P[..., 0].min() - 0.5, P[..., 0].max() + 0.5)
    ax.set_ylim(P[..., 1].min() - 0.3, P[..., 1].max() + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    return ax
