"""cinav._numba.njit: a kernel still compiles when no cache folder is writable."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from cinav import _numba  # noqa: E402


def test_falls_back_to_no_cache_with_one_warning(monkeypatch):
    real_njit = numba.njit
    seen = []

    def njit_without_locator(*args, **options):
        if args:  # numba's own lazy imports decorate functions directly
            return real_njit(*args, **options)
        seen.append(options.get("cache"))
        if options.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file 'x.py'")
        return real_njit(**options)

    monkeypatch.setattr(numba, "njit", njit_without_locator)
    monkeypatch.setattr(_numba, "_warned", False)
    with pytest.warns(RuntimeWarning, match="no writable cache folder"):
        f = _numba.njit(cache=True)(lambda x: x + 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the second kernel does not warn again
        g = _numba.njit(cache=True, fastmath=True)(lambda x: x * 2.0)
    assert f(np.float64(1.0)) == 2.0 and g(np.float64(3.0)) == 6.0
    assert seen == [True, False, True, False]


def test_other_errors_are_not_hidden(monkeypatch):
    def broken(**options):
        raise RuntimeError("something else")

    monkeypatch.setattr(numba, "njit", broken)
    with pytest.raises(RuntimeError, match="something else"):
        _numba.njit(cache=True)(lambda x: x)
