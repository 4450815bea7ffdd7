"""Value equality of nested results (dicts, lists, tuples, numpy arrays, floats with NaN).

>>> import math, numpy as np
>>> deep_equal({"a": [1.0, math.nan], "b": np.arange(3)}, {"a": [1.0, float("nan")], "b": np.arange(3)})
True
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np


def deep_equal(a, b) -> bool:
    """True when ``a`` and ``b`` hold the same values: arrays of the same shape and dtype, element by
    element with NaN equal to NaN at the same places; mappings with the same keys; sequences of the
    same length and kind; real numbers equal (NaN equals NaN); anything else by ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        if a.shape != b.shape or a.dtype != b.dtype:
            return False
        nan_ok = a.dtype.kind in "fc"
        return bool(np.array_equal(a, b, equal_nan=nan_ok))
    if isinstance(a, Mapping) or isinstance(b, Mapping):
        return (isinstance(a, Mapping) and isinstance(b, Mapping) and a.keys() == b.keys()
                and all(deep_equal(a[k], b[k]) for k in a))
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return (type(a) is type(b) and len(a) == len(b)
                and all(deep_equal(x, y) for x, y in zip(a, b)))
    if isinstance(a, numbers.Real) and isinstance(b, numbers.Real) and not isinstance(a, bool) \
            and not isinstance(b, bool):
        if isinstance(a, float) or isinstance(b, float) or isinstance(a, np.floating) or \
                isinstance(b, np.floating):
            fa, fb = float(a), float(b)
            return fa == fb or (math.isnan(fa) and math.isnan(fb))
    return bool(a == b)
