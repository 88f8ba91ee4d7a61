"""numba's ``njit`` and ``prange`` where numba is installed; where it is not (the car's
runtime install), ``njit`` returns the function unchanged and ``prange`` is ``range``, so the
expert's compiled loops run as plain Python with the same arithmetic. Runs on Python >= 3.8."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    import numba
except ImportError:  # the car's install: numpy only
    numba = None

HAVE_NUMBA = numba is not None


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit`` (same arguments), or the identity decorator without numba."""
    if numba is not None:
        return numba.njit(*args, **kwargs)
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]

    def identity(function: Callable) -> Callable:
        return function

    return identity


prange = numba.prange if numba is not None else range


def pool_size() -> int:
    """Threads the compiled loops may use (1 without numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if numba is not None else 1


def get_num_threads() -> int:
    return int(numba.get_num_threads()) if numba is not None else 1


def set_num_threads(count: int) -> None:
    if numba is not None:
        numba.set_num_threads(int(count))
