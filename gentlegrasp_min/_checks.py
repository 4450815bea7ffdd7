"""Input validation shared by every module: each helper returns the value converted (floats to
``float``, fields to float64 arrays) or raises a ``TypeError``/``ValueError`` naming the parameter and
the allowed range."""

from __future__ import annotations

import math
import numbers
import os
from typing import Any, Callable

import numpy as np


def real(name: str, value: Any) -> float:
    """A finite real scalar."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        if isinstance(value, np.ndarray) and value.ndim == 0 and np.issubdtype(value.dtype, np.number):
            value = value.item()
        else:
            raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def positive(name: str, value: Any) -> float:
    """A finite real scalar > 0."""
    value = real(name, value)
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value}")
    return value


def non_negative(name: str, value: Any) -> float:
    """A finite real scalar >= 0."""
    value = real(name, value)
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value}")
    return value


def in_range(name: str, value: Any, lo: float, hi: float, *, lo_open: bool = False,
             hi_open: bool = False) -> float:
    """A finite real scalar in the interval [lo, hi] (either end may be open)."""
    value = real(name, value)
    below = value <= lo if lo_open else value < lo
    above = value >= hi if hi_open else value > hi
    if below or above:
        interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
        raise ValueError(f"{name} must lie in {interval}, got {value}")
    return value


def integer(name: str, value: Any, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (not a bool) within optional bounds."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {value}")
    return value


#: bytes that one run, mesh or dataset sized by a user's argument may allocate (2 GiB; a lab laptop has a
#: few times that); ``GENTLEGRASP_MEMORY_LIMIT`` (GiB) overrides it for a bigger machine
MEMORY_LIMIT = 2 * 2 ** 30


def memory_limit() -> int:
    """:data:`MEMORY_LIMIT`, or ``$GENTLEGRASP_MEMORY_LIMIT`` GiB when that is set (a positive number)."""
    text = os.environ.get("GENTLEGRASP_MEMORY_LIMIT")
    if not text:
        return MEMORY_LIMIT
    try:
        gib = float(text)
    except ValueError:
        gib = math.nan
    if not (math.isfinite(gib) and gib > 0):
        raise ValueError(f"GENTLEGRASP_MEMORY_LIMIT must be a positive number of GiB, got {text!r}")
    return int(gib * 2 ** 30)


def memory(what: str, need: float, allowed: Callable[[int], str]) -> None:
    """ValueError, before anything is allocated, when ``what`` would need more than
    :func:`memory_limit` bytes; the message gives the need in GiB and ``allowed(limit)``, the range
    of the user's argument that fits (e.g. ``"rows * cols may be at most 89,478,485"``)."""
    limit = memory_limit()
    if need > limit:
        raise ValueError(f"{what} would need {nbytes_text(need)} of memory; {allowed(limit)} "
                         f"(limit {limit / 2 ** 30:.3g} GiB; set GENTLEGRASP_MEMORY_LIMIT=<GiB> to change it)")


def nbytes_text(n: float) -> str:
    """A number of bytes in GiB (from 1 GiB on) or MiB, one decimal."""
    return f"{n / 2 ** 30:.1f} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.1f} MiB"


def _real_entries(name: str, value: Any) -> None:
    """TypeError for what ``np.asarray(value, float)`` would accept wrongly: complex numbers (their
    imaginary part dropped), strings (``'5'`` read as 5.0), None (read as NaN)."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be a real number or an array of them, got {type(value).__name__}")
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        items = value.ravel() if kind == "O" else ()
    else:
        kind = None
        items = value if isinstance(value, (list, tuple)) else (value,)
    if kind == "c":
        raise TypeError(f"{name} must be real, got a complex array (its imaginary part would be dropped)")
    if kind in ("U", "S", "V", "M", "m"):
        raise TypeError(f"{name} must be an array of real numbers, got dtype {value.dtype}")
    stack = list(items)
    while stack:
        x = stack.pop()
        if isinstance(x, (list, tuple)):
            stack.extend(x)
        elif isinstance(x, np.ndarray):
            _real_entries(name, x)
        elif x is None or isinstance(x, (str, bytes)) or (
                isinstance(x, numbers.Number) and not isinstance(x, numbers.Real)):
            raise TypeError(f"{name} must contain real numbers only, found {x!r} ({type(x).__name__})")


def finite_array(name: str, value: Any, *, ndim: int | None = None,
                 shape_tail: tuple[int | None, ...] | None = None) -> np.ndarray:
    """A float64 array with only finite entries, optionally with a given ndim or trailing shape.

    ``shape_tail`` gives the required trailing dimensions (``None`` for any size), e.g. ``(None, 3)``.
    """
    _real_entries(name, value)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers ({exc})") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    if shape_tail is not None:
        k = len(shape_tail)
        tail = arr.shape[-k:] if arr.ndim >= k else None
        if tail is None or any(want is not None and got != want for got, want in zip(tail, shape_tail)):
            want = "(..., " + ", ".join("any" if w is None else str(w) for w in shape_tail) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values (found NaN or inf)")
    return arr


def field(name: str, value: Any, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    """A marker field of shape ``(..., rows, cols, 3)``, float64 and finite.

    ``rows``/``cols`` of ``None`` accept any grid size.
    """
    arr = finite_array(name, value)
    if arr.ndim < 3 or arr.shape[-1] != 3 or (rows is not None and arr.shape[-3] != rows) or (
            cols is not None and arr.shape[-2] != cols):
        want = f"(..., {rows if rows is not None else 'rows'}, {cols if cols is not None else 'cols'}, 3)"
        raise ValueError(f"{name} must be a marker field of shape {want}, got {arr.shape}")
    return arr


def rng(seed: Any) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a seed (int, SeedSequence) or a Generator passed through."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        raise TypeError("seed must be an int or a numpy.random.Generator (None would not be reproducible)")
    if isinstance(seed, bool) or not isinstance(seed, (numbers.Integral, np.random.SeedSequence)):
        raise TypeError(f"seed must be an int or a numpy.random.Generator, got {type(seed).__name__}")
    if isinstance(seed, numbers.Integral) and seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.default_rng(seed)
