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

# libgomp's threads (numba's "omp" threading layer) spin for a while after each parallel region
# by default; on a machine shared with other processes the spinning takes the cores the others
# need, and the next region waits for a thread that was descheduled. On this 2-core machine at
# load 6 the ToF render ran at 27 frames/s spinning, 50 with OMP_WAIT_POLICY=PASSIVE, 69 on
# numba's workqueue layer. The benchmarks run passive unless the caller chose; machine_info
# records the setting. (libgomp reads it when numba first loads it, at the first parallel call.)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__all__ = [
    "REPO",
    "Timing",
    "cpu_info",
    "fmt_bytes",
    "fmt_time",
    "goal",
    "interleaved",
    "load_note",
    "machine_info",
    "make_parser",
    "measure_peaks",
    "peak_add_max",
    "peak_disk_write",
    "peak_memory",
    "peak_stream",
    "print_machine",
    "print_peaks",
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


def goal(
    name: str, measured: float, limit: float, unit: str = "s", *, at_least: bool = False
) -> dict[str, Any]:
    """A goal ``measured ≤ limit`` (``measured ≥ limit`` with ``at_least``), PASS or MISS."""
    ok = measured >= limit if at_least else measured <= limit
    return {
        "goal": name,
        "measured": measured,
        "limit": limit,
        "unit": unit,
        "at_least": at_least,
        "status": "PASS" if ok else "MISS",
    }


def interleaved(fns: dict[str, Callable[[], Any]], rounds: int) -> dict[str, list[float]]:
    """Times of each of ``fns`` over ``rounds`` rounds, one call of each per round.

    On a shared machine the load changes within seconds; calling a kernel and its peak in turn
    exposes both to the same load, so the ratio of their best times is steadier than either.
    Every function is called once first (warm-up, compilation).
    """
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(max(1, rounds)):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    return times


# --- the machine's measured peaks -----------------------------------------------------------
#
# A kernel's time alone says little on a shared 2-core machine; the same machine's limit for the
# same kind of work, measured in the same run, turns it into a fraction. The peaks are numba
# loops with no numpy or BLAS in them, run on all of numba's threads:
#
# * add+max: ``acc = max(acc, s + b[j])`` over a vector that stays in L1, reduced in registers
#   (LLVM keeps several vector accumulators) — the most add+max pairs per second the cores can
#   do, the ceiling of the lattice products and of any max/min-plus kernel;
# * stream: ``out[i] = max(a[i] + s, b[i])`` over arrays far larger than the caches — the
#   memory bandwidth a streaming kernel (a renderer writing frames) can reach;
# * disk: sequential writes of 4 MB blocks, then fsync — the ceiling of a dataset writer.

try:
    import numba as _numba

    from cinav._numba import float_max_min as _float_max_min
    from cinav._numba import njit as _njit

    _pfmax, _ = _float_max_min()

    @_njit(parallel=True, cache=True, fastmath=True)
    def _add_max_registers(buf, reps):  # pragma: no cover - compiled
        nt = buf.shape[0]
        n = buf.shape[2]
        total = 0.0
        for t in _numba.prange(nt):
            b = buf[t, 1]
            s0 = buf[t, 0]
            acc = b[0]
            for r in range(reps):
                s = s0[r % n]
                for j in range(n):
                    acc = _pfmax(acc, s + b[j])
            total += acc
        return total

    @_njit(parallel=True, cache=True, fastmath=True)
    def _add_max_stream(a, b, out, s):  # pragma: no cover - compiled
        for i in _numba.prange(a.size):
            out[i] = _pfmax(a[i] + s, b[i])

    HAVE_PEAK = True
except ImportError:  # pragma: no cover - numba is needed for the peaks
    HAVE_PEAK = False

_L1_VALUES = 1024  # 8 kB of float64: well inside L1


def _best_of(fn: Callable[[], Any], tries: int) -> float:
    fn()  # compile or load the cache, warm the data
    best = math.inf
    for _ in range(tries):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def peak_add_max(dtype: Any = np.float64, *, pairs: float = 230e6, tries: int = 5) -> dict:
    """The machine's add+max throughput (pairs per second) for ``dtype``, all numba threads.

    ``pairs`` sets the work of one try (the lattice product 1000×230·230×1000 is 230 M pairs);
    the best of ``tries`` counts. Returns ``{"dtype", "pairs_per_s", "threads", "s_for_pairs"}``
    (``s_for_pairs``: the time ``pairs`` take at this peak), or ``{}`` without numba.
    """
    if not HAVE_PEAK:
        return {}
    dt = np.dtype(dtype)
    threads = _numba.get_num_threads()
    buf = np.random.default_rng(0).normal(size=(threads, 2, _L1_VALUES)).astype(dt)
    reps = max(1, int(pairs // (threads * _L1_VALUES)))
    best = _best_of(lambda: _add_max_registers(buf, reps), tries)
    rate = threads * reps * _L1_VALUES / best
    return {"dtype": dt.name, "pairs_per_s": rate, "threads": threads, "s_for_pairs": pairs / rate}


def peak_stream(nbytes: int = 64 * 2**20, *, tries: int = 5) -> dict:
    """Memory bandwidth (bytes per second read + written) of an add+max over 3 big arrays."""
    if not HAVE_PEAK:
        return {}
    n = nbytes // 8
    a = np.ones(n)
    b = np.zeros(n)
    out = np.empty(n)
    best = _best_of(lambda: _add_max_stream(a, b, out, 0.5), tries)
    return {"bytes_per_s": 3 * n * 8 / best, "array_bytes": n * 8}


def peak_disk_write(folder: Path | str | None = None, nbytes: int = 256 * 2**20) -> dict:
    """Sequential write speed (bytes per second, fsync included) in ``folder`` (a temp dir)."""
    import tempfile

    block = np.random.default_rng(0).integers(0, 256, 4 * 2**20, dtype=np.uint8).tobytes()
    count = max(1, nbytes // len(block))
    with tempfile.TemporaryDirectory(dir=folder, prefix="cinav-disk-peak-") as tmp:
        path = Path(tmp) / "peak.bin"
        t0 = time.perf_counter()
        with open(path, "wb") as fh:
            for _ in range(count):
                fh.write(block)
            fh.flush()
            os.fsync(fh.fileno())
        elapsed = time.perf_counter() - t0
    return {"bytes_per_s": count * len(block) / elapsed, "bytes": count * len(block)}


def measure_peaks(
    kinds: Sequence[str], *, quick: bool = False, disk_folder: Path | str | None = None
) -> dict[str, Any]:
    """The peaks named in ``kinds`` (``"add_max64"``, ``"add_max32"``, ``"stream"``, ``"disk"``)."""
    tries = 3 if quick else 7
    out: dict[str, Any] = {}
    for kind in kinds:
        if kind == "add_max64":
            out[kind] = peak_add_max(np.float64, tries=tries)
        elif kind == "add_max32":
            out[kind] = peak_add_max(np.float32, tries=tries)
        elif kind == "stream":
            out[kind] = peak_stream(tries=tries)
        elif kind == "disk":
            out[kind] = peak_disk_write(disk_folder, (64 if quick else 256) * 2**20)
        else:
            raise ValueError(f"unknown peak kind {kind!r}")
    return out


def print_peaks(peaks: dict[str, Any]) -> None:
    """One line per measured peak."""
    for kind, p in peaks.items():
        if not p:
            print(f"machine peak {kind}: not measured (needs numba)")
        elif kind.startswith("add_max"):
            print(
                f"machine peak {kind}: {p['pairs_per_s'] / 1e9:.1f} G add+max/s "
                f"({p['dtype']}, {p['threads']} threads; "
                f"230 M pairs in {fmt_time(p['s_for_pairs'])})"
            )
        elif kind == "stream":
            print(f"machine peak stream: {p['bytes_per_s'] / 1e9:.1f} GB/s (read + write)")
        elif kind == "disk":
            print(
                f"machine peak disk: {p['bytes_per_s'] / 1e6:.0f} MB/s sequential write "
                f"({fmt_bytes(p['bytes'])}, fsync)"
            )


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
        **cpu_info(),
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
        info["omp_wait_policy"] = os.environ.get("OMP_WAIT_POLICY")
    except ImportError:
        info["numba_threads"] = None
    return info


def cpu_info() -> dict[str, Any]:
    """CPU model and flags (``/proc/cpuinfo`` on Linux), and the SIMD sets among the flags."""
    model: str | None = platform.processor() or None
    flags: list[str] = []
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key = key.strip()
                if key == "model name" and model in (None, "", platform.machine()):
                    model = value.strip()
                elif key == "flags" and not flags:
                    flags = value.split()
                if model and flags and key == "":
                    break
    except OSError:  # not Linux
        pass
    simd = [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512vl") if f in flags]
    return {"cpu_model": model, "cpu_simd": simd, "cpu_flags": flags}


def print_machine(info: dict[str, Any]) -> None:
    git = info.get("git") or {}
    commit = (git.get("commit") or "?")[:10] + (" (dirty)" if git.get("dirty") else "")
    print(
        f"machine: {info['platform']}, {info['cpus_usable']}/{info['cpu_count']} CPUs usable, "
        f"numba threads {info.get('numba_threads')}"
    )
    print(
        f"cpu: {info.get('cpu_model')}, SIMD {' '.join(info.get('cpu_simd') or []) or '—'}; "
        f"numba layer {info.get('numba_threading_layer')}, "
        f"OMP_WAIT_POLICY {info.get('omp_wait_policy')}"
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
    """Write ``payload`` to ``path`` atomically (cinav's own writer: temporary file, rename);
    non-finite numbers (a cell that has no value) become null, as ``atomic_write_json``
    writes them."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plain = json.loads(json.dumps(payload, default=_jsonable))
    atomic_write_json(path, plain, sort_keys=False)
    print(f"\nwrote {path}", file=sys.stderr)


def standard_main(doc: str, run: Callable[[bool, int], dict[str, Any]], argv=None) -> int:
    """``--quick/--seed/--json`` handling shared by the benchmark scripts."""
    args = make_parser(doc.splitlines()[0]).parse_args(argv)
    payload = run(args.quick, args.seed)
    if args.json:
        write_json(args.json, payload)
    return 0
