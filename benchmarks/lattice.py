"""Benchmark of cinav.lattice (thesis appendix A): products, EIHA, online EIHA, unmixing.

Each measurement is compared with a peer measured in the same run (STYLE.md habit 11):

* ``max_product`` / ``min_product`` 1000×230 ⊞ 230×1000, numba kernel vs the pure-numpy twin,
  plus the peak memory of the twin (tracemalloc) and the cold numba compilation time (in a
  subprocess with an empty numba cache); the kernel is also timed in turn with the machine's
  add+max peak (``_common.peak_add_max``, the same 230 M pairs in registers, both cores), and
  its fraction of that peak is a goal;
* ``EIHA`` on a 1000×230 linear mixture (8 endmembers, Dirichlet(0.3) abundances, noise) at
  α = 2, 3 and the default, ``recall="interval"`` vs the literal ``recall="memory"``;
* ``OnlineEIHA`` on a 1000-step smooth random walk in 100-d, one ``fit`` vs 1000 single-sample
  ``partial_fit`` calls;
* ``unmix`` of 1000 samples on 15 endmembers, each method, vs scipy's NNLS on the full
  230×15 matrix per sample (and, for ``"ls"``, the normal equations of eq. A.5);
* ``laam_endmembers`` on 1000×230 with 15 endmembers.

Run ``python benchmarks/lattice.py [--quick] [--json PATH] [--seed N]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
from scipy.optimize import nnls

from _common import (
    fmt_bytes,
    fmt_time,
    goal,
    interleaved,
    load_note,
    machine_info,
    peak_add_max,
    peak_memory,
    print_machine,
    print_peaks,
    print_table,
    standard_main,
    time_call,
)
from cinav.errors import CinavError
from cinav.lattice import (
    EIHA,
    METHODS,
    OnlineEIHA,
    laam_endmembers,
    lattice_memories,
    max_product,
    min_product,
    unmix,
)

N_SAMPLES = 1000
N_FEATURES = 230  # the thesis's number of PCA coefficients
ONLINE_FEATURES = 100  # 10×10 DCT block
ONLINE_ALPHA = 1.0
N_STARTS = 5  # random first endmembers for the EIHA count spread
# α = 3 (the default) gives ≈ 8 endmembers on the mixture below; the thesis's α = 5 gives 1
EIHA_ALPHAS = tuple(sorted({2.0, 3.0, 5.0, EIHA().alpha}))

GOAL_EIHA_S = 0.100
GOAL_MAX_PRODUCT_S = 0.015
GOAL_PEAK_FRACTION = 0.5  # of the measured add+max peak, both cores
GOAL_PEAK_BYTES = 200e6


def linear_mixture(
    rng: np.random.Generator, n: int, d: int, m: int, *, concentration: float = 0.3
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``X = A S + w`` like image PCA coefficients: m endmembers 10·N(0, 1) in d dimensions,
    Dirichlet abundances, 0.1·N(0, 1) noise. Returns X, the endmembers S and abundances A."""
    S = 10.0 * rng.normal(size=(m, d))
    A = rng.dirichlet(np.full(m, concentration), size=n)
    X = A @ S + 0.1 * rng.normal(size=(n, d))
    return X, S, A


def smooth_walk(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """A sequence of slowly changing feature vectors: the cumulative sum of small steps."""
    return np.cumsum(0.1 * rng.normal(size=(n, d)), axis=0)


def _record(group: str, case: str, impl: str, timing, **extra: Any) -> dict[str, Any]:
    return {"group": group, "case": case, "impl": impl, **timing.as_dict(), **extra}


# --- products -----------------------------------------------------------------------------

_COLD_COMPILE = r"""
import json, sys, time
import numpy as np
from cinav.lattice import max_product, min_product
rng = np.random.default_rng(0)
a = rng.normal(size=(64, 32)); b = rng.normal(size=(32, 64))
out = {}
for name, fn, x, y in (
    ("max_product float64", max_product, a, b),
    ("min_product float64", min_product, a, b),
    ("max_product float32", max_product, a.astype(np.float32), b.astype(np.float32)),
):
    t0 = time.perf_counter(); fn(x, y, backend="numba"); out[name] = time.perf_counter() - t0
json.dump(out, sys.stdout)
"""


def cold_compile_times() -> dict[str, float] | None:
    """Numba compilation from scratch: a fresh interpreter with an empty numba cache dir."""
    with tempfile.TemporaryDirectory(prefix="cinav-numba-cache-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        try:
            res = subprocess.run(
                [sys.executable, "-c", _COLD_COMPILE],
                env=env,
                capture_output=True,
                text=True,
                timeout=300,
                check=True,
            )
        except (OSError, subprocess.SubprocessError) as exc:
            print(f"cold compilation could not be measured: {exc}", file=sys.stderr)
            return None
    return json.loads(res.stdout)


def bench_products(rng: np.random.Generator, repeats: int) -> tuple[list[dict], dict]:
    m, k, n = N_SAMPLES, N_FEATURES, N_SAMPLES
    A = rng.normal(size=(m, k))
    B = rng.normal(size=(k, n))
    A32, B32 = A.astype(np.float32), B.astype(np.float32)
    case = f"{m}×{k} · {k}×{n}"
    recs = []
    cases = (
        ("max_product", "float64", "numba", lambda: max_product(A, B, backend="numba")),
        ("max_product", "float64", "numpy", lambda: max_product(A, B, backend="numpy")),
        ("max_product", "float64", "auto", lambda: max_product(A, B)),
        ("min_product", "float64", "numba", lambda: min_product(A, B, backend="numba")),
        ("min_product", "float64", "numpy", lambda: min_product(A, B, backend="numpy")),
        ("max_product", "float32", "numba", lambda: max_product(A32, B32, backend="numba")),
        ("max_product", "float32", "numpy", lambda: max_product(A32, B32, backend="numpy")),
        ("min_product", "float32", "numba", lambda: min_product(A32, B32, backend="numba")),
        ("min_product", "float32", "numpy", lambda: min_product(A32, B32, backend="numpy")),
    )
    results = {}
    for fname, dtype, backend, fn in cases:
        timing, out = time_call(fn, repeats=repeats)
        results[(fname, dtype, backend)] = out
        recs.append(_record(fname, f"{dtype} {case}", backend, timing, dtype=dtype))
    # the twins must agree, or the ratio means nothing
    for fname, dtype in (
        ("max_product", "float64"),
        ("min_product", "float64"),
        ("max_product", "float32"),
        ("min_product", "float32"),
    ):
        diff = float(
            np.abs(results[(fname, dtype, "numba")] - results[(fname, dtype, "numpy")]).max()
        )
        for r in recs:
            if r["group"] == fname and r["dtype"] == dtype:
                r["max_abs_diff_numba_numpy"] = diff
    diff32 = np.abs(
        results[("max_product", "float32", "numba")].astype(np.float64)
        - results[("max_product", "float64", "numba")]
    ).max()
    for r in recs:
        if r["dtype"] == "float32" and r["group"] == "max_product":
            r["max_abs_diff_vs_float64"] = float(diff32)

    peak_numpy, _ = peak_memory(lambda: max_product(A, B, backend="numpy"))
    peak_numba, _ = peak_memory(lambda: max_product(A, B, backend="numba"))
    memory = {
        "numpy_twin_peak_bytes": peak_numpy,
        "numba_peak_bytes_python_visible": peak_numba,
        "output_bytes": m * n * 8,
        "broadcast_bytes": m * k * n * 8,  # what A[:, :, None] + B[None] would allocate
    }
    return recs, memory


def bench_roofline(rng: np.random.Generator, rounds: int) -> list[dict]:
    """The numba kernel timed in turn with the add+max peak on the same 230 M pairs."""
    m, k, n = N_SAMPLES, N_FEATURES, N_SAMPLES
    A = rng.normal(size=(m, k))
    B = rng.normal(size=(k, n))
    out = []
    for dtype in (np.float64, np.float32):
        a, b = A.astype(dtype), B.astype(dtype)
        peaks: list[float] = []  # one per call: the warm-up, then one per round

        def peak(dtype=dtype, peaks=peaks) -> None:
            peaks.append(peak_add_max(dtype, pairs=m * k * n, tries=1)["pairs_per_s"])

        fns = {
            "peak": peak,
            "max_product": lambda a=a, b=b: max_product(a, b, backend="numba"),
            "min_product": lambda a=a, b=b: min_product(a, b, backend="numba"),
        }
        times = interleaved(fns, rounds)
        best_peak = max(peaks)
        for name in ("max_product", "min_product"):
            best = min(times[name])
            rate = m * k * n / best
            ratios = [(m * k * n / t) / p for t, p in zip(times[name], peaks[1:], strict=True)]
            out.append(
                {
                    "group": name,
                    "dtype": np.dtype(dtype).name,
                    "best_s": best,
                    "median_s": float(np.median(times[name])),
                    "pairs_per_s": rate,
                    "peak_pairs_per_s": best_peak,
                    "peak_s_for_pairs": m * k * n / best_peak,
                    "fraction_of_peak": rate / best_peak,
                    "median_round_fraction": float(np.median(ratios)),
                    "rounds": len(times[name]),
                }
            )
    return out


def print_roofline(recs: list[dict]) -> None:
    rows = [
        [
            r["group"],
            r["dtype"],
            fmt_time(r["best_s"]),
            fmt_time(r["median_s"]),
            f"{r['pairs_per_s'] / 1e9:.1f} G/s",
            f"{r['peak_pairs_per_s'] / 1e9:.1f} G/s ({fmt_time(r['peak_s_for_pairs'])})",
            f"{100 * r['fraction_of_peak']:.0f} %",
            f"{100 * r['median_round_fraction']:.0f} %",
        ]
        for r in recs
    ]
    print_table(
        "Products against the machine's add+max peak (230 M pairs, numba, both cores)",
        ["product", "dtype", "best", "median", "add+max", "peak (time)", "best/peak", "median"],
        rows,
        align="llrrrrrr",
        notes=[
            "peak: acc = max(acc, s + b[j]) on an L1-resident vector, in registers, all threads;",
            "kernel and peak are called in turn, so both see the same load; 'median' is the",
            "median over rounds of (kernel rate / peak rate of the same round)",
        ],
    )


def print_products(recs: list[dict], memory: dict, cold: dict[str, float] | None) -> None:
    d32 = "max_abs_diff_vs_float64"
    by = {(r["group"], r["dtype"], r["impl"]): r for r in recs}
    rows = []
    for r in recs:
        peer = by.get((r["group"], r["dtype"], "numpy"))
        ratio = peer["median_s"] / r["median_s"] if r["impl"] != "numpy" and peer else None
        rows.append(
            [
                r["group"],
                r["case"],
                r["impl"],
                fmt_time(r["first_s"]),
                fmt_time(r["median_s"]),
                fmt_time(r["min_s"]),
                str(r["repeats"]),
                f"{ratio:.1f}×" if ratio else "(peer)",
            ]
        )
    notes = [
        f"numpy twin peak memory (tracemalloc): {fmt_bytes(memory['numpy_twin_peak_bytes'])}"
        f" (output {fmt_bytes(memory['output_bytes'])}; a broadcast would need "
        f"{fmt_bytes(memory['broadcast_bytes'])})",
        "numba path peak seen by tracemalloc: "
        f"{fmt_bytes(memory['numba_peak_bytes_python_visible'])} (the output array)",
        "max |numba − numpy|: "
        + ", ".join(
            f"{r['group']} {r['max_abs_diff_numba_numpy']:.1e}"
            for r in recs
            if r["impl"] == "numba" and "max_abs_diff_numba_numpy" in r
        )
        + "; float32 vs float64 max |Δ|: "
        + f"{next(r[d32] for r in recs if d32 in r):.1e}",
        "first call = warm-up call in this process (numba: loads its on-disk cache or compiles)",
    ]
    if cold:
        notes.append(
            "cold numba compilation (fresh process, empty cache): "
            + ", ".join(f"{k} {fmt_time(v)}" for k, v in cold.items())
        )
    print_table(
        "Max / min products (numba kernel vs pure-numpy twin)",
        ["product", "case", "backend", "first call", "median", "min", "reps", "speed-up"],
        rows,
        align="lllrrrrr",
        notes=notes,
    )


# --- EIHA ---------------------------------------------------------------------------------


def bench_eiha(rng: np.random.Generator, seed: int, repeats: int, budget: float) -> list[dict]:
    X, _, _ = linear_mixture(rng, N_SAMPLES, N_FEATURES, 8)
    recs = []
    for alpha in EIHA_ALPHAS:
        for recall in ("interval", "memory"):
            est = EIHA(alpha=alpha, recall=recall, random_state=seed)
            timing, fitted = time_call(lambda est=est: est.fit(X), repeats=repeats, budget_s=budget)
            # the count depends on the random first endmember: show its spread (cheap runs only)
            spread = None
            if recall == "interval":
                spread = [
                    int(EIHA(alpha=alpha, random_state=seed + i).fit(X).n_endmembers_)
                    for i in range(N_STARTS)
                ]
            recs.append(
                _record(
                    "EIHA",
                    f"α={alpha:g}",
                    recall,
                    timing,
                    alpha=alpha,
                    recall=recall,
                    n_endmembers=int(fitted.n_endmembers_),
                    n_endmembers_over_starts=spread,
                    true_endmembers=8,
                )
            )
    return recs


def _spread(counts: list[int] | None) -> str:
    if not counts:
        return ""
    return f"{np.mean(counts):.1f} ({min(counts)}–{max(counts)})"


def print_eiha(recs: list[dict]) -> None:
    by = {(r["alpha"], r["recall"]): r for r in recs}
    rows = []
    for r in recs:
        if r["recall"] == "interval":
            peer = by[(r["alpha"], "memory")]
            ratio = f"{peer['median_s'] / r['median_s']:.1f}×"
            verdict = "PASS" if r["median_s"] <= GOAL_EIHA_S else "MISS"
        else:
            ratio, verdict = "(peer)", ""
        rows.append(
            [
                r["case"],
                r["recall"],
                str(r["n_endmembers"]),
                _spread(r["n_endmembers_over_starts"]),
                fmt_time(r["first_s"]),
                fmt_time(r["median_s"]),
                fmt_time(r["min_s"]),
                str(r["repeats"]),
                ratio,
                verdict,
            ]
        )
    print_table(
        f"EIHA on {N_SAMPLES}×{N_FEATURES} (mixture of 8 endmembers, Dirichlet(0.3), noise 0.1)",
        [
            "alpha",
            "recall",
            "endmembers",
            f"over {N_STARTS} starts",
            "first call",
            "median",
            "min",
            "reps",
            "speed-up",
            f"≤ {fmt_time(GOAL_EIHA_S)}",
        ],
        rows,
        align="llrrrrrrrr",
        notes=[
            f"default α = {EIHA().alpha:g}; recall='memory' is the literal reading of "
            "algorithm A.1 (shared LAAMs), the peer",
        ],
    )


# --- online EIHA --------------------------------------------------------------------------


def bench_online(rng: np.random.Generator, repeats: int, budget: float) -> list[dict]:
    W = smooth_walk(rng, N_SAMPLES, ONLINE_FEATURES)

    def stream(recall: str = "interval") -> OnlineEIHA:
        est = OnlineEIHA(alpha=ONLINE_ALPHA, recall=recall)
        for w in W:
            est.partial_fit(w)
        return est

    recs = []
    cases = (
        ("fit (one call)", "interval", lambda: OnlineEIHA(alpha=ONLINE_ALPHA).fit(W)),
        ("partial_fit ×1000", "interval", stream),
        (
            "fit (one call)",
            "memory",
            lambda: OnlineEIHA(alpha=ONLINE_ALPHA, recall="memory").fit(W),
        ),
        ("partial_fit ×1000", "memory", lambda: stream("memory")),
    )
    for case, recall, fn in cases:
        timing, est = time_call(fn, repeats=repeats, budget_s=budget)
        recs.append(
            _record(
                "OnlineEIHA",
                case,
                recall,
                timing,
                alpha=ONLINE_ALPHA,
                n_endmembers=int(est.n_endmembers_),
                indices=est.indices_.tolist(),
                per_sample_s=timing.median_s / N_SAMPLES,
            )
        )
    return recs


def print_online(recs: list[dict]) -> None:
    by = {(r["case"], r["impl"]): r for r in recs}
    rows = []
    for r in recs:
        base = by[("fit (one call)", r["impl"])]
        rel = "(peer)" if r is base else f"{r['median_s'] / base['median_s']:.1f}× slower"
        rows.append(
            [
                r["case"],
                r["impl"],
                str(r["n_endmembers"]),
                fmt_time(r["median_s"]),
                fmt_time(r["per_sample_s"]),
                fmt_time(r["min_s"]),
                str(r["repeats"]),
                rel,
            ]
        )
    same = all(r["indices"] == recs[0]["indices"] for r in recs if r["impl"] == "interval")
    print_table(
        f"OnlineEIHA on a {N_SAMPLES}-step smooth random walk in {ONLINE_FEATURES}-d "
        f"(α = {ONLINE_ALPHA:g}, noise='rms')",
        ["feeding", "recall", "endmembers", "median", "per sample", "min", "reps", "vs fit"],
        rows,
        align="llrrrrrr",
        notes=[f"fit and partial_fit select the same endmembers (interval): {same}"],
    )


# --- unmixing and LAAM endmembers ---------------------------------------------------------


def bench_unmix(rng: np.random.Generator, repeats: int, budget: float) -> list[dict]:
    X, S, A_true = linear_mixture(rng, N_SAMPLES, N_FEATURES, 15)
    recs = []
    outs = {}
    for method in METHODS:
        timing, A = time_call(
            lambda method=method: unmix(X, S, method=method), repeats=repeats, budget_s=budget
        )
        outs[method] = A
        recs.append(
            _record(
                "unmix",
                method,
                "cinav",
                timing,
                method=method,
                max_abs_err_vs_true=float(np.abs(A - A_true).max()),
            )
        )
    St = np.ascontiguousarray(S.T)

    def naive_nnls() -> np.ndarray:
        return np.stack([nnls(St, x)[0] for x in X])

    def normal_equations() -> np.ndarray:
        return np.linalg.solve(St.T @ St, St.T @ X.T).T

    for method, impl, fn in (
        ("nonneg", "scipy nnls on 230×15", naive_nnls),
        ("ls", "numpy normal equations", normal_equations),
    ):
        timing, A = time_call(fn, repeats=repeats, budget_s=budget)
        recs.append(
            _record(
                "unmix",
                method,
                impl,
                timing,
                method=method,
                peer=True,
                max_abs_err_vs_true=float(np.abs(A - A_true).max()),
                max_abs_diff_vs_cinav=float(np.abs(A - outs[method]).max()),
            )
        )
    return recs


def bench_laam(rng: np.random.Generator, repeats: int, budget: float) -> list[dict]:
    X, _, _ = linear_mixture(rng, N_SAMPLES, N_FEATURES, 8)
    recs = []
    try:
        timing, (E, idx) = time_call(
            lambda: laam_endmembers(X, 15, return_indices=True), repeats=repeats, budget_s=budget
        )
    except CinavError as exc:  # e.g. fewer lattice independent LAAM columns than asked for
        print(f"laam_endmembers failed: {exc}", file=sys.stderr)
        recs.append({"group": "laam_endmembers", "impl": "cinav", "error": str(exc)})
    else:
        recs.append(
            _record(
                "laam_endmembers",
                "15 of 230 candidates",
                "cinav",
                timing,
                shape=list(E.shape),
                indices=idx.tolist(),
            )
        )
    # its first step alone (the two LAAMs of the data), to show where the time goes
    timing, _ = time_call(lambda: lattice_memories(X), repeats=repeats, budget_s=budget)
    recs.append(_record("laam_endmembers", "its LAAM step", "lattice_memories", timing))
    return recs


def print_unmix(recs: list[dict], laam: list[dict]) -> None:
    ours = {r["method"]: r for r in recs if not r.get("peer")}
    rows = []
    for r in recs:
        if r.get("peer"):
            ratio = r["median_s"] / ours[r["method"]]["median_s"]
            rel = f"cinav {ratio:.1f}× faster" if ratio >= 1 else f"cinav {1 / ratio:.1f}× slower"
            agree = f"{r['max_abs_diff_vs_cinav']:.1e}"
        else:
            rel, agree = "", ""
        rows.append(
            [
                r["method"],
                r["impl"],
                fmt_time(r["first_s"]),
                fmt_time(r["median_s"]),
                fmt_time(r["min_s"]),
                str(r["repeats"]),
                f"{r['max_abs_err_vs_true']:.1e}",
                agree,
                rel,
            ]
        )
    for r in laam:
        if "error" in r:
            rows.append(["laam_endmembers", "cinav", "—", "—", "—", "0", "", "", r["error"][:40]])
            continue
        rows.append(
            [
                "laam_endmembers" if r["impl"] == "cinav" else "  (LAAM step)",
                r["impl"],
                fmt_time(r["first_s"]),
                fmt_time(r["median_s"]),
                fmt_time(r["min_s"]),
                str(r["repeats"]),
                "",
                "",
                f"→ {r['shape'][0]}×{r['shape'][1]}" if "shape" in r else "",
            ]
        )
    print_table(
        f"unmix: {N_SAMPLES} samples ({N_FEATURES}-d) on 15 endmembers; laam_endmembers on "
        f"{N_SAMPLES}×{N_FEATURES}",
        [
            "method",
            "implementation",
            "first call",
            "median",
            "min",
            "reps",
            "max|a−a*|",
            "max|Δ| vs cinav",
            "vs peer",
        ],
        rows,
        align="llrrrrrrr",
        notes=["a* = the true abundances of the simulated mixture (noise 0.1)"],
    )


# --- driver -------------------------------------------------------------------------------


def run(quick: bool, seed: int) -> dict[str, Any]:
    repeats = 3 if quick else 15
    budget = 1.0 if quick else 5.0  # seconds of repeats per case, slow peers stop early
    t0 = time.perf_counter()
    info = machine_info()
    print_machine(info)
    print(f"mode: {'quick' if quick else 'full'}, seed {seed}, up to {repeats} repeats per case")

    rng = np.random.default_rng(seed)
    peaks = {
        "add_max64": peak_add_max(np.float64, tries=3 if quick else 7),
        "add_max32": peak_add_max(np.float32, tries=3 if quick else 7),
    }
    print_peaks(peaks)
    products, memory = bench_products(rng, repeats)
    cold = cold_compile_times()
    print_products(products, memory, cold)
    roofline = bench_roofline(np.random.default_rng(seed + 5), 5 if quick else 15)
    print_roofline(roofline)
    eiha = bench_eiha(np.random.default_rng(seed + 1), seed, repeats, budget)
    print_eiha(eiha)
    online = bench_online(np.random.default_rng(seed + 2), repeats, budget)
    print_online(online)
    unmixing = bench_unmix(np.random.default_rng(seed + 3), repeats, budget)
    laam = bench_laam(np.random.default_rng(seed + 4), repeats, budget)
    print_unmix(unmixing, laam)

    mp = next(
        r
        for r in products
        if r["group"] == "max_product" and r["dtype"] == "float64" and r["impl"] == "numba"
    )
    e3 = next(r for r in eiha if r["alpha"] == 3.0 and r["recall"] == "interval")
    roof = next(r for r in roofline if r["group"] == "max_product" and r["dtype"] == "float64")
    goals = [
        goal("EIHA (α=3, interval) on 1000×230", e3["median_s"], GOAL_EIHA_S),
        goal(
            "max_product 1000×230·230×1000 float64 numba",
            mp["median_s"],
            GOAL_MAX_PRODUCT_S,
        ),
        goal(
            "max_product float64, fraction of the add+max peak",
            roof["fraction_of_peak"],
            GOAL_PEAK_FRACTION,
            "fraction",
            at_least=True,
        ),
        goal("numpy twin peak memory", memory["numpy_twin_peak_bytes"], GOAL_PEAK_BYTES, "B"),
    ]
    rows = []
    for g in goals:
        if g["unit"] == "fraction":
            shown = f"{100 * g['measured']:.0f} %", f"≥ {100 * g['limit']:.0f} %"
        else:
            show = fmt_bytes if g["unit"] == "B" else fmt_time
            shown = show(g["measured"]), "≤ " + show(g["limit"])
        rows.append([g["goal"], *shown, g["status"]])
    print_table("Goals", ["goal", "measured", "limit", "status"], rows, align="lrrr")
    elapsed = time.perf_counter() - t0
    load = load_note(info["load_average_at_start"])
    print(f"\nbenchmark wall time: {elapsed:.1f} s; {load}")
    return {
        "benchmark": "lattice",
        "quick": quick,
        "seed": seed,
        "machine": info,
        "machine_peaks": peaks,
        "products": products,
        "products_vs_peak": roofline,
        "product_memory": memory,
        "numba_cold_compile_s": cold,
        "eiha": eiha,
        "online_eiha": online,
        "unmix": unmixing,
        "laam_endmembers": laam,
        "goals": goals,
        "wall_time_s": elapsed,
        "load_note": load,
    }


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
