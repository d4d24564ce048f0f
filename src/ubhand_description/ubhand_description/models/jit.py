"""numba when it is installed (it is pinned), the same Python functions when it is not or
when ``NUMBA_DISABLE_JIT=1``: the compiled models and their fallback give the same numbers
(tests run both)."""
from __future__ import annotations

try:
    from numba import njit
except ImportError:                                   # pragma: no cover - fallback path
    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda function: function

__all__ = ["njit"]
