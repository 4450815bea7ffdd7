"""One tactile frame (:class:`Frame`, SI units), its resultants and the Tac3D SDK's layout and order."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from .. import _checks
from .grid import COLS, ROWS, _default_grid


#: Keys of one frame as the Tac3D SDK delivers it.
TAC3D_KEYS = ("3D_Positions", "3D_Displacements", "3D_Forces", "3D_ResultantForce", "3D_ResultantMoment")
#: Serial number written into simulated frames (the SDK's ``"SN"`` field).
SIM_SERIAL = "SIM-GENTLEGRASP"


def resultant_force(forces: Any) -> np.ndarray:
    """Sum of the nodal forces over the markers, ``(..., rows, cols, 3) -> (..., 3)``, N (pressing: ``f_z < 0``)."""
    f = _checks.field("forces", forces)
    return f.sum(axis=(-3, -2))


def resultant_moment(forces: Any, positions: Any) -> np.ndarray:
    """Moment ``sum_m p_m x f_m`` (N m) of the nodal forces about the sensor origin, ``(..., 3)``;
    ``forces`` (N) and ``positions`` (m, deformed) are fields with broadcastable batch shapes."""
    f = _checks.field("forces", forces)
    p = _checks.field("positions", positions)
    if f.shape[-3:] != p.shape[-3:]:
        raise ValueError(f"forces and positions must be fields of the same grid, got {f.shape} and {p.shape}")
    try:
        np.broadcast_shapes(f.shape, p.shape)
    except ValueError:
        raise ValueError(f"forces {f.shape} and positions {p.shape} batch shapes do not broadcast") from None
    return _moment_sum(f, p)


def _moment_sum(f: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``sum_m p_m x f_m`` over the (rows, cols) axes, written out (faster than ``np.cross``)."""
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    return np.stack([(py * fz - pz * fy).sum(axis=(-2, -1)), (pz * fx - px * fz).sum(axis=(-2, -1)),
                     (px * fy - py * fx).sum(axis=(-2, -1))], axis=-1)



def sdk_to_grid(points: Any, rows: int = ROWS, cols: int = COLS) -> np.ndarray:
    """SDK-ordered marker data ``(..., rows*cols, C)`` -> the package's grid ``(..., rows, cols, C)``.

    The SDK's marker ``m`` is at row ``m // cols``, column ``m % cols`` of a grid running towards -y and
    -x; the package's runs towards +y and +x, so both axes are reversed (a relabelling, not a change of
    coordinates).
    """
    rows = _checks.integer("rows", rows, minimum=1)
    cols = _checks.integer("cols", cols, minimum=1)
    arr = np.asarray(points)
    if arr.ndim < 2 or arr.shape[-2] != rows * cols:
        raise ValueError(f"points must have shape (..., {rows * cols}, C) for a {rows} x {cols} sensor, "
                         f"got {arr.shape}")
    grid = arr.reshape(arr.shape[:-2] + (rows, cols, arr.shape[-1]))
    return np.ascontiguousarray(grid[..., ::-1, ::-1, :])


def grid_to_sdk(grid: Any) -> np.ndarray:
    """The inverse of :func:`sdk_to_grid`: ``(..., rows, cols, C)`` -> ``(..., rows*cols, C)`` in SDK order."""
    arr = np.asarray(grid)
    if arr.ndim < 3:
        raise ValueError(f"grid must have shape (..., rows, cols, C), got {arr.shape}")
    flipped = arr[..., ::-1, ::-1, :]
    return np.ascontiguousarray(flipped.reshape(arr.shape[:-3] + (arr.shape[-3] * arr.shape[-2], arr.shape[-1])))


_UNITS = ("SI", "sdk")


def _units(units: str) -> float:
    if units not in _UNITS:
        raise ValueError(f"units must be one of {_UNITS}, got {units!r}")
    return 1.0e3 if units == "sdk" else 1.0


def _frozen_copy(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Frame:
    """One tactile frame in SI units: ``index`` (30 Hz frame number), ``time`` (s), ``positions``
    (deformed, m), ``displacements`` (m) and ``forces`` (by the object on the gel, N) as ``(rows, cols, 3)``,
    ``resultant_force`` (N) and ``resultant_moment`` (N m, about the origin) as ``(3,)``.

    Arrays are copied read-only.  Build with :meth:`from_fields`; :meth:`to_tac3d_dict` /
    :meth:`from_tac3d_dict` convert to and from the Tac3D SDK's dictionary.
    """

    index: int
    time: float
    positions: np.ndarray
    displacements: np.ndarray
    forces: np.ndarray
    resultant_force: np.ndarray
    resultant_moment: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", _checks.integer("index", self.index, minimum=0))
        object.__setattr__(self, "time", _checks.non_negative("time", self.time))
        shape = None
        for name in ("positions", "displacements", "forces"):
            arr = _checks.field(name, getattr(self, name))
            if arr.ndim != 3:
                raise ValueError(f"{name} must be one frame's field (rows, cols, 3), got shape {arr.shape}")
            if shape is not None and arr.shape != shape:
                raise ValueError(f"{name} must have the shape of positions {shape}, got {arr.shape}")
            shape = arr.shape
            object.__setattr__(self, name, _frozen_copy(arr))
        for name in ("resultant_force", "resultant_moment"):
            arr = _checks.finite_array(name, getattr(self, name))
            if arr.shape != (3,):
                raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
            object.__setattr__(self, name, _frozen_copy(arr))

    @property
    def rows(self) -> int:
        return self.positions.shape[0]

    @property
    def cols(self) -> int:
        return self.positions.shape[1]

    @property
    def reference(self) -> np.ndarray:
        """Undeformed marker positions ``positions - displacements``, (rows, cols, 3) in m."""
        return self.positions - self.displacements

    @classmethod
    def from_fields(cls, displacements: Any, forces: Any, *, reference: Any = None, time: float = 0.0,
                    index: int = 0) -> "Frame":
        """A frame from a displacement field (m) and a force field (N), both ``(rows, cols, 3)``;
        ``reference`` defaults to :func:`marker_grid`, positions are ``reference + displacements`` and the
        resultants are computed at the deformed positions."""
        u = _checks.field("displacements", displacements)
        if u.ndim != 3:
            raise ValueError(f"displacements must be one frame's field (rows, cols, 3), got shape {u.shape}")
        f = _checks.field("forces", forces)
        if f.shape != u.shape:
            raise ValueError(f"forces must have the shape of displacements {u.shape}, got {f.shape}")
        ref = _default_grid(u.shape[0], u.shape[1]) if reference is None else _checks.field("reference", reference)
        if ref.shape != u.shape:
            raise ValueError(f"reference must have the shape of displacements {u.shape}, got {ref.shape}")
        pos = ref + u
        return cls(index=index, time=time, positions=pos, displacements=u, forces=f,
                   resultant_force=f.sum(axis=(0, 1)), resultant_moment=_moment_sum(f, pos))

    def to_tac3d_dict(self, units: str = "SI") -> dict[str, Any]:
        """This frame as the Tac3D SDK's frame dictionary (fresh arrays).

        ``"3D_Positions"`` (deformed), ``"3D_Displacements"``, ``"3D_Forces"`` ``(rows*cols, 3)``,
        ``"3D_ResultantForce"``, ``"3D_ResultantMoment"`` ``(1, 3)``, and ``"index"``, ``"SN"``
        (:data:`SIM_SERIAL`), ``"sendTimestamp"`` (s).  ``units="SI"``: m, N, N m, package marker order
        (``m = row*cols + col``); ``units="sdk"``: mm, N, N mm, the SDK's order (:func:`grid_to_sdk`).
        """
        k = _units(units)
        n = self.rows * self.cols
        flat = grid_to_sdk if units == "sdk" else (lambda a: np.array(a).reshape(n, 3))
        return {
            "SN": SIM_SERIAL,
            "index": self.index,
            "sendTimestamp": self.time,
            "3D_Positions": flat(self.positions * k),
            "3D_Displacements": flat(self.displacements * k),
            "3D_Forces": flat(self.forces),
            "3D_ResultantForce": np.array(self.resultant_force).reshape(1, 3),
            "3D_ResultantMoment": (self.resultant_moment * k).reshape(1, 3),
        }

    @classmethod
    def from_tac3d_dict(cls, d: dict[str, Any], *, rows: int = ROWS, cols: int = COLS,
                        units: str = "SI") -> "Frame":
        """The inverse of :meth:`to_tac3d_dict`: needs the five ``3D_*`` keys (``"index"``,
        ``"sendTimestamp"`` optional); ``rows``/``cols`` give the grid, ``units`` is ``"SI"`` or ``"sdk"``.
        Resultants are taken as given."""
        if not isinstance(d, dict):
            raise TypeError(f"d must be a dict with the Tac3D keys, got {type(d).__name__}")
        missing = [key for key in TAC3D_KEYS if key not in d]
        if missing:
            raise ValueError(f"d is missing the Tac3D keys {missing}")
        rows = _checks.integer("rows", rows, minimum=1)
        cols = _checks.integer("cols", cols, minimum=1)
        k = _units(units)
        n = rows * cols
        arrays = {}
        for key in TAC3D_KEYS[:3]:
            arr = _checks.finite_array(key, d[key])
            if arr.shape != (n, 3):
                raise ValueError(f"{key} must have shape ({n}, 3) for a {rows} x {cols} grid, got {arr.shape}")
            arrays[key] = sdk_to_grid(arr, rows, cols) if units == "sdk" else arr.reshape(rows, cols, 3)
        resultants = {}
        for key in TAC3D_KEYS[3:]:
            arr = _checks.finite_array(key, d[key])
            if arr.size != 3:
                raise ValueError(f"{key} must have 3 components (shape (1, 3)), got shape {arr.shape}")
            resultants[key] = arr.reshape(3)
        index = d.get("index", 0)
        index = int(index) if isinstance(index, np.integer) else index
        return cls(index=index, time=d.get("sendTimestamp", 0.0),
                   positions=arrays["3D_Positions"] / k, displacements=arrays["3D_Displacements"] / k,
                   forces=arrays["3D_Forces"], resultant_force=resultants["3D_ResultantForce"],
                   resultant_moment=resultants["3D_ResultantMoment"] / k)


def stack_frames(frames: Iterable[Frame]) -> dict[str, np.ndarray]:
    """Batch frames of one grid: ``{"index", "time": (T,), "positions", "displacements", "forces":
    (T, rows, cols, 3), "resultant_force", "resultant_moment": (T, 3)}``."""
    frames = list(frames)
    if not frames:
        raise ValueError("frames must contain at least one Frame")
    for i, fr in enumerate(frames):
        if not isinstance(fr, Frame):
            raise TypeError(f"frames[{i}] must be a Frame, got {type(fr).__name__}")
        if fr.positions.shape != frames[0].positions.shape:
            raise ValueError(f"frames[{i}] has grid {fr.positions.shape[:2]}, expected "
                             f"{frames[0].positions.shape[:2]}")
    out: dict[str, np.ndarray] = {
        "index": np.array([fr.index for fr in frames], dtype=np.int64),
        "time": np.array([fr.time for fr in frames], dtype=np.float64),
    }
    for name in ("positions", "displacements", "forces", "resultant_force", "resultant_moment"):
        out[name] = np.stack([getattr(fr, name) for fr in frames])
    return out
