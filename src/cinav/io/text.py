"""Whitespace-separated numeric text tables (pose files, trajectories), validated per line."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from cinav.errors import DatasetError
from cinav.io.files import read_text

__all__ = ["read_numeric_rows"]


def read_numeric_rows(
    path: str | os.PathLike[str],
    n_fields: int,
    expected: str,
    *,
    comments: tuple[str, ...] = ("#",),
) -> tuple[np.ndarray, list[int]]:
    """Read a text table of ``n_fields`` finite numbers per line.

    Blank lines and lines starting with one of ``comments`` are skipped; commas count as
    spaces; a UTF-8 BOM is accepted.

    Returns
    -------
    rows : ndarray, shape (n, n_fields)
    line_numbers : list of int
        The 1-based line of each row (for messages of later checks).

    Raises
    ------
    DatasetError
        Naming the file (and line): missing, unreadable, a row with another field count
        (``expected`` describes the row), non-numeric or non-finite values.
    """
    p = Path(path)
    try:
        os.lstat(p)
    except FileNotFoundError:
        raise DatasetError(f"{p}: no such file ({expected})") from None
    except OSError:
        pass  # a name too long, a loop: read_text names the reason
    text = read_text(p, what=f"a text table ({expected})")
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith(comments):
            continue
        fields = s.replace(",", " ").split()
        if len(fields) != n_fields:
            raise DatasetError(f"{p}, line {lineno}: {expected}, got {len(fields)} fields")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise DatasetError(f"{p}, line {lineno}: not numbers: {s[:80]!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise DatasetError(f"{p}, line {lineno}: non-finite value")
        rows.append(values)
        lines.append(lineno)
    return np.asarray(rows, dtype=np.float64).reshape(-1, n_fields), lines
