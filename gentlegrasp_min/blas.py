"""numpy's OpenBLAS held at one thread (:data:`ONE_BLAS_THREAD`) while the sensor's small float32
products run, so their rounding does not change with the core count; the library is found with ctypes."""

from __future__ import annotations

import ctypes
import glob
import os
import threading

import numpy as np

__all__ = ["OneBlasThread", "ONE_BLAS_THREAD"]


class OneBlasThread:
    """Context: numpy's OpenBLAS at one thread while the sensor's small float32 products run, so a
    frame's numbers do not depend on the core count or ``OPENBLAS_NUM_THREADS`` (only on the CPU's
    OpenBLAS kernel) and no BLAS threads busy-wait between frames.

    Process-wide and reference-counted under a lock: the first thread to enter sets one BLAS thread,
    the last to leave restores the previous count.  A no-op when numpy's OpenBLAS cannot be found.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._saved = None
        self._get = self._set = self._core = None
        self._loaded = False

    def kernel(self) -> str | None:
        """The OpenBLAS kernel numpy runs (``"SkylakeX"``, ``"Haswell"``, ...; it follows the CPU, or
        ``OPENBLAS_CORETYPE``), or None when numpy's OpenBLAS cannot be found."""
        with self._lock:
            if not self._loaded:
                self._load()
        return None if self._core is None else self._core().decode()

    def num_threads(self) -> int | None:
        """The number of threads numpy's OpenBLAS uses now, or None when it cannot be found."""
        with self._lock:
            if not self._loaded:
                self._load()
        return None if self._get is None else int(self._get())

    def _load(self) -> None:
        self._loaded = True
        try:
            base = os.path.dirname(os.path.dirname(np.__file__))
            cands = []
            for d in (os.path.join(base, "numpy.libs"), os.path.join(os.path.dirname(np.__file__), ".dylibs")):
                cands += sorted(glob.glob(os.path.join(d, "*openblas*")))
            for path in cands:
                lib = ctypes.CDLL(path)
                for prefix in ("scipy_openblas", "openblas"):
                    for suffix in ("64_", ""):
                        get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                        set_ = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                        if get is not None and set_ is not None:
                            get.restype, set_.argtypes = ctypes.c_int, [ctypes.c_int]
                            self._get, self._set = get, set_
                            core = getattr(lib, f"{prefix}_get_corename{suffix}", None)
                            if core is not None:
                                core.restype = ctypes.c_char_p
                                self._core = core
                            return
        except (OSError, AttributeError):  # pragma: no cover - another BLAS: leave it alone
            self._get = self._set = None

    def __enter__(self):
        with self._lock:
            if not self._loaded:
                self._load()
            if self._depth == 0 and self._set is not None:
                self._saved = int(self._get())
                if self._saved != 1:
                    self._set(1)
            self._depth += 1
        return self

    def __exit__(self, *exc):
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._set is not None and self._saved not in (None, 1):
                self._set(self._saved)
        return False


#: the process-wide guard (``with ONE_BLAS_THREAD: ...``)
ONE_BLAS_THREAD = OneBlasThread()
