"""Benchmark of cinav.simulate (thesis appendix D): frames rendered per second at 628×242.

Cases, each the numba kernel against its pure-numpy twin measured in the same run
(STYLE.md habit 11):

* ``floor 3, constant light``: the first frames of walk 02, travel 1 (lab, corridor);
* ``floor 3, hall 1 to corridor 2``: frames 380–679 of walk 02 (furniture: more lower hits);
* ``floor 1, sunlight``: walk 04, travel 1 (columns, sun patches and shadows);
* ``write``: ``simulate_walk`` of one travel of 120 frames, BMP files included (numba only).

Times are medians of repeated batches after one warm-up batch; the first call in this
process (numba's on-disk cache loaded, or compiled) and a cold compilation in a fresh
interpreter with an empty numba cache are reported separately. Scene compilation (textures,
sun light maps) is timed too but is not part of the frame rate. Goal: ≥ 200 frames/s with
numba on each rendering case.

Run ``python benchmarks/optical_sim.py [--quick] [--json PATH] [--seed N]``.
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

from _common import (
    load_note,
    machine_info,
    print_machine,
    print_table,
    standard_main,
    time_call,
)
from cinav.simulate.optical_walk import simulate_travel, simulate_walk
from cinav.simulate.render import HAVE_NUMBA, Scene

GOAL_FPS = 200.0

_COLD_COMPILE = r"""
import json, sys, time
from cinav.simulate.optical_walk import simulate_travel
t = simulate_travel(2, 1, seed=0, max_frames=2)
scene = t.frames.scene
t0 = time.perf_counter(); scene.render(t.world_poses[1], backend="numba")
json.dump({"render": time.perf_counter() - t0}, sys.stdout)
"""


def cold_compile_time() -> float | None:
    """Seconds of the first numba render in a fresh interpreter with an empty numba cache."""
    with tempfile.TemporaryDirectory(prefix="cinav-numba-cache-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        try:
            res = subprocess.run(
                [sys.executable, "-c", _COLD_COMPILE],
                env=env,
                capture_output=True,
                text=True,
                timeout=600,
                check=True,
            )
        except (OSError, subprocess.SubprocessError) as exc:
            print(f"cold compilation could not be measured: {exc}", file=sys.stderr)
            return None
    return float(json.loads(res.stdout)["render"])


def _case(name: str, walk: int, seed: int, start: int, batch: int):
    """A scene and ``batch`` consecutive poses (with their noise seeds and light factors)."""
    t0 = time.perf_counter()
    travel = simulate_travel(walk, 1, seed=seed)
    frames = travel.frames
    scene = frames.scene
    compile_s = time.perf_counter() - t0
    idx = range(start, start + batch)
    jobs = [
        (travel.world_poses[i], frames.noise_seed(i), frames.sun_scale[i], frames.exposure_scale[i])
        for i in idx
    ]
    return {"name": name, "scene": scene, "jobs": jobs, "compile_s": compile_s}


def _render_batch(scene: Scene, jobs, backend: str, n: int | None = None) -> np.ndarray:
    out = np.empty((scene.camera.height, scene.camera.width), np.uint8)
    acc = 0
    for pose, noise, sun, exposure in jobs[:n]:
        scene.render(
            pose, noise_seed=noise, sun_scale=sun, exposure_scale=exposure, backend=backend,
            out=out,
        )  # fmt: skip
        acc += int(out[121, 314])
    return acc


def bench_render(seed: int, quick: bool) -> tuple[list[dict], float | None]:
    batch = 100 if quick else 300
    numpy_batch = 5 if quick else 20
    repeats = 3 if quick else 7
    cases = [
        _case("floor 3, constant light", 2, seed, 0, batch),
        _case("floor 3, hall 1 to corridor 2", 2, seed, 380, batch),
        _case("floor 1, sunlight", 4, seed, 0, batch),
    ]
    records: list[dict] = []
    first_call = None
    for case in cases:
        scene, jobs = case["scene"], case["jobs"]
        impls = [("numba", batch)] if HAVE_NUMBA else []
        impls.append(("numpy", numpy_batch))
        for impl, n in impls:
            if impl == "numba" and first_call is None:
                t0 = time.perf_counter()
                scene.render(jobs[0][0], backend="numba")
                first_call = time.perf_counter() - t0
            timing, _ = time_call(
                lambda s=scene, j=jobs, b=impl, k=n: _render_batch(s, j, b, k),
                repeats=repeats,
                budget_s=2.0 if impl == "numpy" else None,
            )
            fps = n / timing.median_s
            records.append(
                {
                    "case": case["name"],
                    "impl": impl,
                    "frames_per_batch": n,
                    "frames_per_s": fps,
                    "ms_per_frame": 1e3 * timing.median_s / n,
                    "scene_compile_s": case["compile_s"],
                    "segments_full": scene.n_full,
                    "segments_lower": scene.n_part,
                    **timing.as_dict(),
                }
            )
    return records, first_call


def bench_write(seed: int, quick: bool) -> dict[str, Any]:
    n = 60 if quick else 120
    with tempfile.TemporaryDirectory(prefix="cinav-sim-") as tmp:
        t0 = time.perf_counter()
        simulate_walk(2, tmp, travels=1, seed=seed, max_frames=n, overwrite=True)
        elapsed = time.perf_counter() - t0
    return {"case": f"simulate_walk, 1 travel of {n} frames", "frames": n, "seconds": elapsed,
            "frames_per_s": n / elapsed}  # fmt: skip


def run(quick: bool, seed: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    info = machine_info()
    print_machine(info)
    print(f"mode: {'quick' if quick else 'full'}, seed {seed}; 628×242 frames")
    records, first_call = bench_render(seed, quick)
    cold = cold_compile_time() if HAVE_NUMBA else None
    write = bench_write(seed, quick)

    rows = []
    by_case: dict[str, dict[str, dict]] = {}
    for r in records:
        by_case.setdefault(r["case"], {})[r["impl"]] = r
    for case, impls in by_case.items():
        ratio = (
            f"{impls['numba']['frames_per_s'] / impls['numpy']['frames_per_s']:.1f}×"
            if "numba" in impls
            else "—"
        )
        for impl, r in impls.items():
            rows.append(
                [case, impl, f"{r['frames_per_s']:.1f}", f"{r['ms_per_frame']:.2f}",
                 f"{r['scene_compile_s']:.2f}", ratio if impl == "numba" else ""]
            )  # fmt: skip
    print_table(
        "Rendering (frames per second, median of batches)",
        ["case", "impl", "frames/s", "ms/frame", "scene s", "numba/numpy"],
        rows,
        align="llrrrr",
        notes=[
            "scene s: building + scene compilation (textures, sun light map), once per travel",
            f"first numba call in this process: {first_call:.2f} s (cache load or compile)"
            if first_call is not None
            else "numba not installed: numpy twin only",
            f"cold numba compilation (empty cache, fresh interpreter): {cold:.1f} s"
            if cold is not None
            else "cold numba compilation: not measured",
        ],
    )
    print(f"\n{write['case']}: {write['frames_per_s']:.1f} frames/s (BMP files, atomic folder)")

    goals = []
    for case, impls in by_case.items():
        if "numba" not in impls:
            continue
        fps = impls["numba"]["frames_per_s"]
        goals.append(
            {
                "goal": f"numba {case}",
                "measured": fps,
                "limit": GOAL_FPS,
                "unit": "frames/s",
                "status": "PASS" if fps >= GOAL_FPS else "MISS",
            }
        )
    print_table(
        "Goals",
        ["goal", "measured", "limit", "status"],
        [
            [g["goal"], f"{g['measured']:.0f} frames/s", f"≥ {g['limit']:.0f}", g["status"]]
            for g in goals
        ],
        align="lrrr",
    )
    elapsed = time.perf_counter() - t0
    load = load_note(info["load_average_at_start"])
    print(f"\nbenchmark wall time: {elapsed:.1f} s; {load}")
    return {
        "benchmark": "optical_sim",
        "quick": quick,
        "seed": seed,
        "machine": info,
        "render": records,
        "numba_first_call_s": first_call,
        "numba_cold_compile_s": cold,
        "write": write,
        "goals": goals,
        "wall_time_s": elapsed,
        "load_note": load,
    }


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
