"""Shared helpers of the benchmarks: command line, timing, peak memory, tables and JSON.

Benchmarks are not part of the test run (STYLE.md habit 11). Every script takes
``--quick`` (fewer repeats, same sizes), ``--json PATH`` (written atomically) and ``--seed N``.
Times are medians of repeated :func:`time.perf_counter` measurements taken after one warm-up
call; the warm-up call's own time is reported separately as the "first call" (it includes
numba compilation or the load of numba's on-disk cache).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cinav.io import atomic_write_json

REPO = Path(__file__).resolve().parent.parent

__all__ = [
    "REPO",
    "Timing",
    "fmt_bytes",
    "fmt_time",
    "goal",
    "load_note",
    "machine_info",
    "make_parser",
    "peak_memory",
    "print_machine",
    "print_table",
    "time_call",
    "write_json",
]


# --- command line -------------------------------------------------------------------------


def make_parser(description: str) -> argparse.ArgumentParser:
    """The options every benchmark shares: ``--quick``, ``--json PATH`` and ``--seed N``."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="fewer repeats (same sizes)")
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    p.add_argument("--seed", type=int, default=0, help="seed of the data and of the algorithms")
    return p


# --- timing and memory --------------------------------------------------------------------


@dataclass
class Timing:
    """Times (seconds) of one benchmarked call: the warm-up call and the repeats after it."""

    first_s: float
    median_s: float
    min_s: float
    max_s: float
    repeats: int
    times_s: list[float]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def time_call(
    fn: Callable[[], Any], *, repeats: int, budget_s: float | None = None
) -> tuple[Timing, Any]:
    """Call ``fn`` once to warm up, then ``repeats`` times; return the timing and the result.

    The result is the warm-up call's, so callers can report e.g. an endmember count without
    an extra call. With ``budget_s`` the repeats stop early (after at least 3) once their
    total exceeds the budget, so slow peers do not dominate the run time.
    """
    t0 = time.perf_counter()
    result = fn()
    first = time.perf_counter() - t0
    times: list[float] = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        if budget_s is not None and len(times) >= 3 and sum(times) > budget_s:
            break
    timing = Timing(
        first_s=first,
        median_s=statistics.median(times),
        min_s=min(times),
        max_s=max(times),
        repeats=len(times),
        times_s=times,
    )
    return timing, result


def peak_memory(fn: Callable[[], Any]) -> tuple[int, Any]:
    """Peak bytes allocated (Python and numpy, via :mod:`tracemalloc`) while ``fn`` runs.

    Only allocations made during the call count: the inputs built before it do not. Memory
    that numba's compiled code allocates inside a kernel is invisible to tracemalloc; arrays
    the Python wrapper allocates (the output) are seen.
    """
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    try:
        result = fn()
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        if not was_tracing:
            tracemalloc.stop()
    return int(peak), result


# --- formatting ---------------------------------------------------------------------------


def fmt_time(seconds: float | None) -> str:
    """``12.3 ms``, ``1.23 s``, ``45.6 µs``."""
    if seconds is None or (isinstance(seconds, float) and math.isnan(seconds)):
        return "—"
    if seconds >= 1.0:
        return f"{seconds:.3g} s" if seconds < 100 else f"{seconds:.0f} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds * 1e6:.3g} µs"


def fmt_bytes(n: float) -> str:
    """``16.0 MB`` (decimal units, as in the goals)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def print_table(
    title: str,
    headers: Sequence[str],
    rows: Sequence[Sequence[object]],
    *,
    align: str | None = None,
    notes: Sequence[str] = (),
) -> None:
    """Print a plain-text table. ``align`` has one ``l``/``r`` per column (default: first
    column left, the others right)."""
    cells = [[str(c) for c in r] for r in rows]
    ncol = len(headers)
    align = align or "l" + "r" * (ncol - 1)
    widths = [max([len(headers[i])] + [len(r[i]) for r in cells]) for i in range(ncol)]

    def line(values: Sequence[str]) -> str:
        out = []
        for i, v in enumerate(values):
            out.append(v.ljust(widths[i]) if align[i] == "l" else v.rjust(widths[i]))
        return "  ".join(out).rstrip()

    rule = "-" * len(line(list(headers)))
    print()
    print(title)
    print(rule)
    print(line(list(headers)))
    print(rule)
    for r in cells:
        print(line(r))
    print(rule)
    for n in notes:
        print(f"  {n}")


def goal(name: str, measured: float, limit: float, unit: str = "s") -> dict[str, Any]:
    """A goal ``measured ≤ limit`` with its PASS / MISS verdict."""
    return {
        "goal": name,
        "measured": measured,
        "limit": limit,
        "unit": unit,
        "status": "PASS" if measured <= limit else "MISS",
    }


# --- machine and results ------------------------------------------------------------------


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return getattr(mod, "__version__", "unknown")


def _git_state() -> dict[str, Any]:
    def git(*args: str) -> str | None:
        try:
            res = subprocess.run(
                ["git", *args], cwd=REPO, capture_output=True, text=True, timeout=10, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return res.stdout.strip()

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def _load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # not available on this platform
        return None


def load_note(start: list[float] | None) -> str:
    """A line saying how busy the machine was: timings on a shared machine are noisy."""
    end = _load_average()
    if start is None or end is None:
        return "load average: unavailable"
    cpus = os.cpu_count() or 1
    busy = max(start[0], end[0]) > 0.5
    warn = (
        f" — other processes were running on these {cpus} CPUs; timings are noisy" if busy else ""
    )
    return f"load average (1, 5, 15 min): at start {start}, at end {end}{warn}"


def machine_info() -> dict[str, Any]:
    """Where the numbers come from: CPUs, library versions, platform and git state."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "numpy": np.__version__,
        "scipy": _version("scipy"),
        "numba": _version("numba"),
        "sklearn": _version("sklearn"),
        "pillow": _version("PIL"),
        "cinav": _version("cinav"),
        "git": _git_state(),
        "load_average_at_start": _load_average(),
    }
    try:
        import numba

        info["numba_threads"] = numba.get_num_threads()
        info["numba_threading_layer"] = numba.config.THREADING_LAYER
    except ImportError:
        info["numba_threads"] = None
    return info


def print_machine(info: dict[str, Any]) -> None:
    git = info.get("git") or {}
    commit = (git.get("commit") or "?")[:10] + (" (dirty)" if git.get("dirty") else "")
    print(
        f"machine: {info['platform']}, {info['cpus_usable']}/{info['cpu_count']} CPUs usable, "
        f"numba threads {info.get('numba_threads')}"
    )
    print(
        f"python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
        f"numba {info['numba']}, scikit-learn {info['sklearn']}; cinav {info['cinav']} "
        f"at {commit}"
    )


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, Timing):
        return obj.as_dict()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` atomically (cinav's own writer: temporary file, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plain = json.loads(json.dumps(payload, default=_jsonable, allow_nan=False))
    atomic_write_json(path, plain, sort_keys=False)
    print(f"\nwrote {path}", file=sys.stderr)


def standard_main(doc: str, run: Callable[[bool, int], dict[str, Any]], argv=None) -> int:
    """``--quick/--seed/--json`` handling shared by the benchmark scripts."""
    args = make_parser(doc.splitlines()[0]).parse_args(argv)
    payload = run(args.quick, args.seed)
    if args.json:
        write_json(args.json, payload)
    return 0
