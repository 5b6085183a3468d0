"""Checks and the keyword shim shared by the places protocols (private).

One home for what the three protocol modules and their ``match_traversals`` repeat: the
``(width, height)`` working size, the ``position_source`` of a walk's ground truth, a choice
among names, and the renamed selector keyword of ``match_traversals`` (``mode=`` of the
LHAM matcher and ``feature=`` of the feature matcher are now ``method=``, as in
:mod:`cinav.places.protocol_convex` and :func:`cinav.places.evaluate.evaluate_traversals`).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from typing import Any, cast

from cinav._checks import check_int
from cinav.errors import ConfigError

#: ground-truth poses of a walk (:meth:`cinav.datasets.optical_walk.OpticalWalk.positions`)
POSITION_SOURCES = ("best", "true", "odometry")


def check_choice(name: str, value: object, choices: tuple) -> Any:
    """Return ``value`` when it is one of ``choices``, else a :class:`ConfigError`."""
    if value not in choices:
        raise ConfigError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def check_size(name: str, size: object) -> tuple[int, int]:
    """A ``(width, height)`` pair of integers ≥ 1, as a tuple."""
    if isinstance(size, (str, bytes)) or not hasattr(size, "__len__") or len(size) != 2:
        raise ConfigError(f"{name}: expected (width, height), got {size!r}")
    w, h = cast("Iterable[object]", size)  # sized, as checked; unpacked as before
    return (check_int(f"{name}[0]", w, low=1), check_int(f"{name}[1]", h, low=1))


def check_int_tuple(name: str, values: object, *, low: int = 1) -> tuple[int, ...]:
    """A non-empty sequence of integers ≥ ``low``, as a tuple."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ConfigError(f"{name}: expected a list of integers, got {values!r}")
    out = tuple(check_int(f"{name}[{i}]", v, low=low) for i, v in enumerate(values))
    if not out:
        raise ConfigError(f"{name}: expected at least one integer, got {values!r}")
    return out


def renamed_method(
    func: str, method: Any, default: Any, old: str, deprecated: Mapping[str, Any]
) -> Any:
    """``method``, or the value of the deprecated keyword ``old`` (with a DeprecationWarning).

    ``deprecated`` holds the extra keywords ``match_traversals`` was called with; anything
    other than ``old`` is a :class:`TypeError`, as Python would raise for it.
    """
    extra = sorted(k for k in deprecated if k != old)
    if extra:
        raise TypeError(f"{func}() got an unexpected keyword argument {extra[0]!r}")
    if old not in deprecated:
        return method
    if method != default:
        raise ConfigError(f"{func}: give method= only ({old}= is its deprecated name)")
    warnings.warn(
        f"{func}: the keyword {old}= is deprecated, use method= (same values); "
        f"{old}= will be removed in the next release",
        DeprecationWarning,
        stacklevel=3,
    )
    return deprecated[old]
