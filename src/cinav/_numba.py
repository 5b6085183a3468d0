"""numba's ``njit`` with an on-disk cache that never stops a command (private).

numba's ``cache=True`` needs a writable folder: the package's ``__pycache__`` or the user's
cache (``$NUMBA_CACHE_DIR``, ``~/.cache``). When neither is writable, numba raises
``RuntimeError: cannot cache function …`` at import time, and every command failed. Here the
kernel is then compiled without the cache (the same machine code, compiled once per process)
and one warning says so; cinav does not set ``NUMBA_CACHE_DIR`` itself, since a library must
not change the process's environment.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["njit"]

_warned = False


def njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(**options)``; with ``cache=True``, fall back to no cache if none is writable."""
    import numba

    def decorate(fn: Callable[..., Any]) -> Any:
        try:
            return numba.njit(**options)(fn)
        except RuntimeError as exc:
            if not options.get("cache") or "cannot cache" not in str(exc):
                raise
            _warn_once(str(exc))
            return numba.njit(**{**options, "cache": False})(fn)

    return decorate


def _warn_once(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"cinav: numba has no writable cache folder ({reason}); compiling without a cache "
            "(set NUMBA_CACHE_DIR to a writable folder to keep compiled kernels)",
            RuntimeWarning,
            stacklevel=3,
        )
