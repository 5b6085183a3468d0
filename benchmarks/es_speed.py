"""Benchmark of the thesis's egomotion pipeline (chapter 3): Neural Gas codebooks and the ES.

Each measurement is compared with a peer measured in the same run (STYLE.md habit 11):

* ``NeuralGas(k, mode="batch", n_epochs=10)`` for k = 100, 200, 400 on a simulated SR-3000
  frame (about 15,000 filtered points, the xy columns as in the pipeline): the numba path
  with its default subsample (20 samples per codevector), the numpy twin on the same
  subsample, a warm start from the previous frame's codebook (3 epochs, λ k/2 → 0.01, the
  pipeline's since issue 14), and the implementation before this change (numpy, every
  sample, full ranks; kept verbatim below as ``_old_batch``). The quantisation error is
  always measured on the whole cloud;
* ``es_register`` 100 vs 100 codevectors and 100 codevectors vs a dense 5000-point target
  cloud: ``backend="numba"`` (grid search), ``"numpy"`` (scipy kd-tree, the thesis's
  "ES kd-trees") and ``"bruteforce"`` (no search structure, the thesis's plain "ES");
* the whole per-frame pipeline (reliability filter, NG-100 batch on xy, ES of the previous
  codebook onto the current one) over 30 simulated frames of walk 125, new defaults vs the
  old NG + numpy-ES path, in frames per second.

Run ``python benchmarks/es_speed.py [--quick] [--json PATH] [--seed N]``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from _common import (
    Timing,
    fmt_time,
    goal,
    load_note,
    machine_info,
    print_machine,
    print_table,
    standard_main,
    time_call,
)
from cinav._checks import check_random_state
from cinav.egomotion.evolution_strategy import apply_transform, es_register
from cinav.egomotion.neural_gas import NeuralGas, quantization_error

GOAL_FPS = 25.0
GOAL_NG_S = 0.012
GOAL_ES_S = 0.020
N_FRAMES = 30


def _old_batch(x, w, n_epochs, lam, chunk=4096):
    """The batch Neural Gas as it was before this change (numpy, full ranks), verbatim."""
    k = len(w)
    lams = lam[0] * (lam[1] / lam[0]) ** (np.arange(n_epochs) / max(n_epochs - 1, 1))
    for l_e in lams:
        num = np.zeros_like(w)
        den = np.zeros(k)
        for s in range(0, x.shape[0], chunk):
            xc = x[s : s + chunk]
            d2 = (xc**2).sum(1)[:, None] - 2 * xc @ w.T + (w**2).sum(1)[None, :]
            ranks = np.empty(d2.shape)
            np.put_along_axis(
                ranks, np.argsort(d2, axis=1), np.arange(k, dtype=float)[None, :], axis=1
            )
            h = np.exp(-ranks / l_e)
            num += h.T @ xc
            den += h.sum(0)
        live = den > 1e-300
        w = np.where(live[:, None], num / np.where(live, den, 1.0)[:, None], w)
    return w


def old_neural_gas(x: np.ndarray, k: int, seed: int, n_epochs: int = 10) -> np.ndarray:
    """``NeuralGas(k, mode="batch")`` before this change: every sample, random-sample init."""
    rng = check_random_state(seed)
    w = x[rng.choice(x.shape[0], k, replace=False)].astype(np.float64)
    return _old_batch(x, w, n_epochs, (k / 2, 0.01))


def _once(fn):
    """One timed call (no warm-up): for slow numpy peers in quick mode."""
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    return Timing(first_s=dt, median_s=dt, min_s=dt, max_s=dt, repeats=1, times_s=[dt]), out


def _frames(seed: int):
    from cinav.simulate.tof_walk import simulate_tof_travel

    return simulate_tof_travel("125", "cw", seed, max_frames=N_FRAMES)


def bench_ng(travel, seed: int, repeats: int, budget: float, quick: bool) -> list[dict]:
    i = N_FRAMES // 2
    x = travel.clouds_robot[i][:, :2]
    prev = travel.clouds_robot[i - 1][:, :2]
    recs = []
    for k in (100, 200, 400):
        warm = NeuralGas(k, mode="batch", n_epochs=10, random_state=seed).fit(prev).codebook_

        def fit(k=k, **kw):
            return NeuralGas(k, mode="batch", random_state=seed, **kw).fit(x).codebook_

        cases = (
            (f"numba, {20 * k} samples", lambda fit=fit: fit(n_epochs=10, backend="numba")),
            (f"numpy twin, {20 * k} samples", lambda fit=fit: fit(n_epochs=10, backend="numpy")),
            ("numba, warm start, 3 epochs", lambda fit=fit, warm=warm, k=k: fit(
                n_epochs=3, lam=(k / 2.0, 0.01), init=warm, backend="numba")),
            ("before (numpy, all samples)", lambda k=k: old_neural_gas(x, k, seed)),
        )  # fmt: skip
        for impl, fn in cases:
            slow = impl.startswith("before") or "twin" in impl
            if quick and slow:
                timing, cb = _once(fn)
            else:
                timing, cb = time_call(fn, repeats=repeats, budget_s=budget)
            recs.append({"k": k, "impl": impl, "n_points": len(x), **timing.as_dict(),
                         "quantization_error_mm": quantization_error(x, cb)})  # fmt: skip
    return recs


def bench_es(seed: int, repeats: int, budget: float, quick: bool) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed)
    true = np.array([40.0, -25.0, np.deg2rad(2.0)])
    # an L of walls seen by the robot (mm), as codebooks: 100 points, noisy
    a = np.c_[rng.uniform(0, 3000, 60), np.full(60, 2500.0)]
    b = np.c_[np.full(40, 3000.0), rng.uniform(500, 2500, 40)]
    src = np.r_[a, b] + rng.normal(0, 5, (100, 2))
    tgt = apply_transform(src, true) + rng.normal(0, 5, src.shape)
    a = np.c_[rng.uniform(0, 3000, 3000), np.full(3000, 2500.0)]
    b = np.c_[np.full(2000, 3000.0), rng.uniform(500, 2500, 2000)]
    dense = apply_transform(np.r_[a, b] + rng.normal(0, 5, (5000, 2)), true)
    recs = []
    for case, cloud in (("100 vs 100", None), ("100 vs dense 5000", dense)):
        for backend in ("numba", "numpy", "bruteforce"):
            reps, bud, gens = repeats, budget, 300
            if backend == "bruteforce" and cloud is not None:
                # seconds per call: one repeat; in quick mode 30 generations, scaled × 10
                reps, bud, gens = 1, 0.0, 30 if quick else 300

            def fn(backend=backend, cloud=cloud, gens=gens):
                return es_register(src, tgt, rng=seed, target_cloud=cloud, backend=backend,
                                   max_generations=gens)  # fmt: skip

            if quick and backend == "bruteforce":
                timing, res = _once(fn)
            else:
                timing, res = time_call(fn, repeats=reps, budget_s=bud)
            td = timing.as_dict()
            if gens != 300:
                for key in ("first_s", "median_s", "min_s", "max_s"):
                    td[key] *= 300 / gens
                td["scaled_from_generations"] = gens
            err = np.abs(res.transform - true)
            recs.append({"case": case, "backend": backend, **td,
                         "fitness": res.fitness, "generations": res.generations,
                         "err_xy_mm": float(err[:2].max()),
                         "err_theta_deg": float(np.rad2deg(err[2]))})  # fmt: skip
    return recs


def pipeline_rate(travel, seed: int, *, new: bool, frames: int = N_FRAMES) -> dict[str, Any]:
    """Seconds per frame of filter + NG-100 + ES (the xy columns), over the walk's frames."""
    from cinav.tof.reliability import filter_points

    t0 = time.perf_counter()
    previous = None
    rng = np.random.default_rng(seed)
    n = min(frames, len(travel.amplitudes))
    for i in range(n):
        _, robot = filter_points(
            travel.amplitudes[i], travel.distances[i], travel.x[i], travel.y[i], travel.z[i]
        )
        xy = robot[:, :2]
        if len(xy) < 100:
            continue
        if new:
            code = NeuralGas(100, mode="batch", n_epochs=10, random_state=seed + i).fit(xy)
            code = code.codebook_
        else:
            code = old_neural_gas(xy, 100, seed + i)
        if previous is not None:
            es_register(previous, code, rng=rng, backend="numba" if new else "numpy")
        previous = code
    sec = time.perf_counter() - t0
    return {"impl": "new (numba)" if new else "before (numpy)", "frames": n, "seconds": sec,
            "frames_per_second": n / sec}  # fmt: skip


def run(quick: bool, seed: int) -> dict[str, Any]:
    repeats = 3 if quick else 10
    budget = 1.0 if quick else 4.0
    t0 = time.perf_counter()
    info = machine_info()
    print_machine(info)
    print(f"mode: {'quick' if quick else 'full'}, seed {seed}, up to {repeats} repeats per case")
    travel = _frames(seed)

    ng = bench_ng(travel, seed, repeats, budget, quick)
    rows = []
    for r in ng:
        ref = next(q for q in ng if q["k"] == r["k"] and q["impl"].startswith("before"))
        qe, qe_ref = r["quantization_error_mm"], ref["quantization_error_mm"]
        rows.append([r["k"], r["impl"], fmt_time(r["median_s"]),
                     f"{ref['median_s'] / r['median_s']:.1f}×", f"{qe:.2f}",
                     f"{qe / qe_ref:.3f}"])  # fmt: skip
    print_table(
        f"Neural Gas batch, 10 epochs, on {ng[0]['n_points']} points (xy, mm)",
        ["k", "implementation", "median", "speed-up", "QE mm", "QE / before"], rows,
        align="rlrrrr", notes=["QE: mean distance from every point of the cloud to its nearest "
                               "codevector"],
    )  # fmt: skip

    es = bench_es(seed, repeats, budget, quick)
    rows = []
    for r in es:
        ref = next(q for q in es if q["case"] == r["case"] and q["backend"] == "numpy")
        rows.append([r["case"], r["backend"], fmt_time(r["median_s"]),
                     f"{ref['median_s'] / r['median_s']:.2f}×", f"{r['err_xy_mm']:.2f}",
                     f"{r['err_theta_deg']:.3f}", r["generations"]])  # fmt: skip
    print_table(
        "es_register (planar, 300 generations, λ = 20)",
        ["case", "backend", "median", "vs kd-tree", "err mm", "err °", "gens"], rows,
        align="llrrrrr", notes=["numpy = scipy kd-tree (thesis 'ES kd-trees'); bruteforce = no "
                                "search structure (thesis 'ES'); numba = grid, candidate lists "
                                "+ ring search", "quick mode: bruteforce vs dense runs 30 "
                                "generations, its time scaled × 10"],
    )  # fmt: skip

    frames = 8 if quick else N_FRAMES
    pipeline_rate(travel, seed, new=True, frames=2)  # warm the caches
    pipe = [pipeline_rate(travel, seed, new=True, frames=frames),
            pipeline_rate(travel, seed, new=False, frames=frames)]  # fmt: skip
    print_table(
        f"Per-frame pipeline: filter + NG-100 + ES, {frames} simulated SR-3000 frames",
        ["implementation", "seconds", "frames/s"],
        [[p["impl"], f"{p['seconds']:.2f}", f"{p['frames_per_second']:.1f}"] for p in pipe],
    )

    ng100 = next(r for r in ng if r["k"] == 100 and r["impl"].startswith("numba"))
    es100 = next(r for r in es if r["case"] == "100 vs 100" and r["backend"] == "numba")
    goals = [
        goal("pipeline frames/s (as s/frame)", 1.0 / pipe[0]["frames_per_second"], 1 / GOAL_FPS),
        goal("NG-100 batch fit", ng100["median_s"], GOAL_NG_S),
        goal("ES 100 vs 100", es100["median_s"], GOAL_ES_S),
    ]
    print_table("Goals", ["goal", "measured", "limit", "status"],
                [[g["goal"], fmt_time(g["measured"]), "≤ " + fmt_time(g["limit"]), g["status"]]
                 for g in goals], align="lrrr")  # fmt: skip
    elapsed = time.perf_counter() - t0
    load = load_note(info["load_average_at_start"])
    print(f"\nbenchmark wall time: {elapsed:.1f} s; {load}")
    return {
        "benchmark": "es_speed",
        "quick": quick,
        "seed": seed,
        "machine": info,
        "neural_gas": ng,
        "es_register": es,
        "pipeline": pipe,
        "goals": goals,
        "wall_time_s": elapsed,
        "load_note": load,
    }


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
