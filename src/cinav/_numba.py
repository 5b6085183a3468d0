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

__all__ = ["float_max_min", "njit"]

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


_minmax: tuple[Any, Any] | None = None


def float_max_min() -> tuple[Any, Any]:
    """numba intrinsics ``fmax(x, y)`` / ``fmin(x, y)`` lowered to ``llvm.maxnum`` / ``minnum``.

    For two floats of the same type they return the larger / smaller, like ``max`` / ``min``.
    numba lowers the builtin ``max(row[j], s)`` to a compare and branch; when the result is
    stored back into ``row[j]`` LLVM turns the loop into a masked store (``vmaskmovpd``),
    which is microcoded on AMD Zen and made the lattice products three times slower than
    ``vmaxpd``. The intrinsics vectorise to ``vmaxpd`` / ``vminpd`` (``vmaxps`` in single
    precision). With NaN operands their result differs from numpy's, so callers must reject
    NaN first, as every cinav entry point does.
    """
    global _minmax
    if _minmax is None:
        from llvmlite import ir
        from numba import types
        from numba.extending import intrinsic

        def make(name: str) -> Any:
            def impl(typingctx: Any, x: Any, y: Any) -> Any:
                if not (isinstance(x, types.Float) and x == y):
                    return None

                def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                    lty = context.get_value_type(signature.return_type)
                    fnty = ir.FunctionType(lty, [lty, lty])
                    fn = builder.module.declare_intrinsic(f"llvm.{name}", [lty], fnty)
                    return builder.call(fn, args)

                return x(x, y), codegen

            impl.__name__ = f"f{name[:3]}"
            return intrinsic(impl)

        _minmax = (make("maxnum"), make("minnum"))
    return _minmax
