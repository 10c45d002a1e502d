"""numba compilation of the flight software's per-period numeric kernels, when available.

``jit(func)`` compiles func with ``numba.njit(cache=True)`` (the machine code is cached next to
the module, so only the first run on a machine pays the compilation); without numba, or with
NUMBA_DISABLE_JIT=1, the same function runs as plain Python and gives the same numbers up to
float rounding. The kernels are written as scalar loops over small arrays so that both ways
read the same.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

try:  # numba is optional: the same code runs as plain Python without it
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    _numba = None

#: True when the kernels run compiled (numba importable and NUMBA_DISABLE_JIT not set).
JIT_ENABLED = _numba is not None and not _numba.config.DISABLE_JIT

_F = TypeVar('_F', bound=Callable)


def jit(func: _F) -> _F:
    """func compiled with numba.njit(cache=True) when numba is importable; else func."""
    if _numba is None:  # pragma: no cover
        return func
    return _numba.njit(cache=True, nogil=True)(func)
