"""The optional compiled kernels' switch: numba when installed, the numpy reference otherwise.

The kernels live in ``elastic/_kernels_*.py`` modules, which import numba and are imported only
when a kernel is first needed (importing numba costs about 0.35 s); their functions are compiled
on first call and cached on disk (``cache=True``, in ``__pycache__``). Every kernel has a numpy
reference in the module that calls it, which runs when numba is absent (``pip install -e .``
without the ``fast`` extra), when ``ELASTIC_KERNELS=numpy`` is set in the environment, or inside
:func:`reference_only` (the tests run both paths and compare their answers).
"""

from __future__ import annotations

import importlib.util
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import NDArray

_ENV = "ELASTIC_KERNELS"
_AVAILABLE = importlib.util.find_spec("numba") is not None
_enabled = _AVAILABLE and os.environ.get(_ENV, "").strip().lower() != "numpy"


def compiled() -> bool:
    """True when the compiled kernels are used (numba installed and not switched off)."""
    return _enabled


def available() -> bool:
    """True when numba is installed (whether or not the kernels are switched off)."""
    return _AVAILABLE


@contextmanager
def reference_only() -> Iterator[None]:
    """Within the block, every caller takes its numpy reference path."""
    global _enabled
    before = _enabled
    _enabled = False
    try:
        yield
    finally:
        _enabled = before


_WARM_UPS: list[Callable[[], None]] = []
_warm_lock = threading.RLock()  # a warm-up may build objects that call warm_up


def register_warm_up(fn: Callable[[], None]) -> None:
    """Add ``fn`` (compiles one module's kernels at the specialisations the control loop calls)
    to what :func:`warm_up` runs; each kernel-owning module registers its own on import, guarded
    so that a second call returns at once."""
    if fn not in _WARM_UPS:
        _WARM_UPS.append(fn)


def warm_up() -> None:
    """Compile (or load from the disk cache) every registered kernel now, once per process: the
    grid search's, the clearance's and the strip's (``import elastic`` loads them all), each at
    the one specialisation the control loop calls (``tests/test_kernel_warm_up.py``). A no-op on
    the numpy path."""
    if not _enabled:
        return
    with _warm_lock:
        for fn in list(_WARM_UPS):
            fn()  # each returns at once when its kernels are loaded


def kernel_array(a: Any, dtype: Any = float) -> NDArray:
    """``a`` as a C-contiguous, writable array of ``dtype`` (copied only when it is not one).

    numba specialises a kernel per argument type, and a read-only or non-contiguous array is
    another type: one type per argument keeps every kernel at the one specialisation
    :func:`warm_up` compiles. (A scene's packed arrays are read-only where it was built and
    writable once unpickled in a plan worker: passed as they were, the worker's first plan met a
    second specialisation of the clearance kernels and loaded it from the disk cache, 27-57 ms
    where the next plans took 1.3-3 ms.)
    """
    want = np.dtype(dtype)
    if type(a) is np.ndarray and a.dtype == want:  # the control loop's case: no np.require
        flags = a.flags
        if flags.c_contiguous and flags.writeable:
            return a
        return a.copy()  # read-only or strided: a writable C-contiguous copy
    return np.require(a, dtype=dtype, requirements=("C", "W"))
