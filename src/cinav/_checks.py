"""Argument checks shared by every part of cinav (private): one home for them.

Arrays (:func:`as_real_array`), scalars (:func:`check_real`, :func:`check_int`,
:func:`check_positive`) and random state (:func:`check_random_state`). Each raises the
:class:`~cinav.errors.CinavError` family with the argument's name and what was expected.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from cinav.errors import ConfigError, InputError

__all__ = [
    "as_real_array",
    "check_int",
    "check_positive",
    "check_random_state",
    "check_real",
]


def as_real_array(
    name: str,
    value: object,
    ndim: int | tuple[int, ...],
    *,
    allow_empty: bool = False,
) -> np.ndarray:
    """Return ``value`` as a finite real ndarray of the given dimensionality.

    Booleans and integers are accepted and converted to ``float64``; ``float32`` is kept
    so that single-precision callers keep their speed; everything else becomes ``float64``.

    Raises
    ------
    InputError
        Naming ``name``, the shape and what was expected, when the value is not numeric
        (complex, object, strings), has the wrong number of dimensions, is empty, or holds
        NaN or infinity.
    """
    dims = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if hasattr(value, "tocsr") or type(value).__module__.startswith("scipy.sparse"):
        raise InputError(f"{name}: sparse input is not supported; convert it with .toarray() first")
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged nested lists and the like
        raise InputError(f"{name}: cannot be read as an array ({exc})") from None
    if arr.dtype.kind not in "biuf":
        extra = " (Complex data not supported)" if arr.dtype.kind == "c" else ""
        raise InputError(
            f"{name}: expected a real numeric array, got dtype {arr.dtype} with shape "
            f"{arr.shape}{extra}"
        )
    if arr.ndim not in dims:
        want = " or ".join(f"{d}-D" for d in dims)
        hint = ""
        if arr.ndim == 1 and 2 in dims:
            hint = "; Reshape your data with x.reshape(1, -1) for a single sample"
        raise InputError(f"{name}: expected a {want} array, got shape {arr.shape}{hint}")
    if arr.size == 0 and not allow_empty:
        detail = ""
        if arr.ndim == 2 and arr.shape[1] == 0:
            detail = f": 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required."
        elif arr.ndim >= 1 and arr.shape[0] == 0:
            detail = f": 0 sample(s) (shape={arr.shape}) while a minimum of 1 is required."
        raise InputError(f"{name}: expected a non-empty array, got shape {arr.shape}{detail}")
    if arr.dtype != np.float32:
        arr = arr.astype(np.float64, copy=False)
    if not np.isfinite(arr).all():
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise InputError(
            f"{name}: expected finite values, got {bad} NaN or infinite entries "
            f"in shape {arr.shape}"
        )
    return arr


def check_positive(name: str, value: object, *, allow_zero: bool = True) -> float:
    """Return ``value`` as a float, checking that it is a finite non-negative number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name}: expected a finite number {bound}, got {value!r}")
    return v


def check_real(name: str, value: object, *, low: float = 0.0, high: float = math.inf) -> float:
    """Return ``value`` as a float, checking that it is a finite number in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise ConfigError(f"{name}: expected a finite number in [{low}, {high}], got {value!r}")
    return v


def check_int(name: str, value: object, *, low: int = 0) -> int:
    """Return ``value`` as an int, checking that it is an integer ``>= low`` (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ConfigError(f"{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


def check_random_state(random_state: object, name: str = "random_state") -> np.random.Generator:
    """Build a :class:`numpy.random.Generator` from ``None``, a seed or a Generator.

    A seed is a non-negative int or a sequence of them (numpy's ``SeedSequence`` entropy);
    a bool is refused.
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, bool) or (
        isinstance(random_state, numbers.Integral) and random_state < 0
    ):
        raise ConfigError(
            f"{name}: expected None, an int >= 0 or a numpy.random.Generator, got {random_state!r}"
        )
    if random_state is None or isinstance(random_state, numbers.Integral):
        return np.random.default_rng(None if random_state is None else int(random_state))
    if isinstance(random_state, (list, tuple)) and all(
        isinstance(v, numbers.Integral) and not isinstance(v, bool) and int(v) >= 0
        for v in random_state
    ):
        return np.random.default_rng([int(v) for v in random_state])
    raise ConfigError(
        f"{name}: expected None, an int >= 0 or a numpy.random.Generator, got {random_state!r}"
    )
