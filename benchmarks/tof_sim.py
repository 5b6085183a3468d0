"""Benchmark of the ToF walk simulator (thesis appendix E): simulated SR-3000 frames per second.

Each frame: camera pose, ray casting of 176 × 144 rays in room 125, the sensor model and the
reliability/floor filter. The numba caster and its numpy twin are measured in the same run.
Goal: ≥ 100 frames/s with numba. Run ``python benchmarks/tof_sim.py [--quick] [--json PATH]``.

It also prints the walk profiles (issue 14; poses and odometry only, no frames rendered):
for each room × path of appendix E, seed ``--seed``, the frames, mean step, largest turn per
frame and odometry errors of the ``thesis`` and ``dense`` profiles; and the calibration of
the thesis odometry on table 3.1's odometry row (room 125 CW, seeds 0–99): the common factor
of the turn terms found again by bisection, and the error statistics of the stored model.
``--no-timing`` skips the frame rate.

Issue 19 adds, beside the machine's measured peaks (streaming bandwidth, disk sequential
write): the cost of each stage of a frame (camera pose and rays, ray casting, the sensor model,
the reliability filter; wall and CPU time) on room 126 zz, and the end-to-end writer
``simulate_tof_walk("126", "zz")`` with the appendix-E files, its writer alone, and the writer
it replaced (``scipy.io.savemat(do_compression=True)`` on the same frames) as the peer.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from _common import (
    fmt_bytes,
    load_note,
    machine_info,
    make_parser,
    measure_peaks,
    print_machine,
    print_peaks,
    print_table,
    time_call,
    write_json,
)
from cinav.datasets.tof_walk import write_tof_walk
from cinav.simulate.rooms import HAVE_NUMBA, cast
from cinav.simulate.rooms import room as get_room
from cinav.simulate.tof_walk import (
    TOF_WALK_PROFILES,
    ToFOdometryModel,
    ToFWalkConfig,
    _odometry,
    _to_start_frame,
    _world_poses,
    profile_config,
    simulate_tof_travel,
    simulate_tof_walk,
)
from cinav.tof.camera import measure, pixel_rays
from cinav.tof.reliability import filter_points

GOAL_FPS = 100.0
GOAL_END_TO_END_FPS = 100.0
GOAL_RENDER_FPS = 300.0
TABLE_3_1_ODOMETRY = {"mean_mm": 2585.0, "accumulated_mm": 695602.0, "final_mm": 5255.0}
CALIBRATION_SEEDS = range(100)


def walk_poses(
    room: str, path: str, seed: int, cfg: ToFWalkConfig, odometry: ToFOdometryModel | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World poses, true and odometry poses (start frame) as simulate_tof_travel makes them."""
    ss_path, ss_odo, _ = np.random.SeedSequence(seed).spawn(3)
    w = _world_poses(room, path, np.random.default_rng(ss_path), cfg)
    o = _odometry(w, np.random.default_rng(ss_odo), odometry or cfg.odometry)
    return w, _to_start_frame(w), _to_start_frame(o)


def walk_figures(w: np.ndarray, t: np.ndarray, o: np.ndarray) -> dict[str, float]:
    """Frames, mean step (mm), largest turn per frame (deg), odometry errors (mm)."""
    e = np.linalg.norm(o[:, :2] - t[:, :2], axis=1)
    return {
        "frames": len(w),
        "mean_step_mm": float(np.linalg.norm(np.diff(t[:, :2], axis=0), axis=1).mean()),
        "max_turn_deg": float(np.abs(np.diff(t[:, 2])).max()),
        "odometry_mean_mm": float(e.mean()),
        "odometry_accumulated_mm": float(e.sum()),
        "odometry_final_mm": float(e[-1]),
    }


def profiles(seed: int) -> dict[str, Any]:
    rows, out = [], {}
    for name, cfg in TOF_WALK_PROFILES.items():
        for room in ("125", "126"):
            for path in ("cw", "ccw", "zz"):
                f = walk_figures(*walk_poses(room, path, seed, cfg))
                out[f"{name}/{room}/{path}"] = f
                rows.append([
                    name, room, path, f["frames"], f"{f['mean_step_mm']:.1f}",
                    f"{f['max_turn_deg']:.1f}", f"{f['odometry_mean_mm']:.0f}",
                    f"{f['odometry_final_mm']:.0f}",
                ])  # fmt: skip
    print_table(
        f"ToF walk profiles, seed {seed} (true poses and odometry, no frames)",
        ["profile", "room", "path", "frames", "step mm", "max turn °", "odo mean mm",
         "odo final mm"],
        rows,
        notes=["odometry errors against the simulator's true path, table 3.1's against the "
               "measured nominal path"],
    )  # fmt: skip
    return out


def calibration() -> dict[str, Any]:
    """Table 3.1's odometry row against the thesis odometry, room 125 CW, seeds 0–99."""
    cfg = TOF_WALK_PROFILES["thesis"]
    base = ToFOdometryModel()

    def stats(m: ToFOdometryModel) -> np.ndarray:
        return np.array([
            [walk_figures(w, t, o)[k] for k in ("odometry_mean_mm", "odometry_final_mm",
                                                "odometry_accumulated_mm", "frames")]
            for w, t, o in (walk_poses("125", "cw", s, cfg, m) for s in CALIBRATION_SEEDS)
        ])  # fmt: skip

    def scaled(k: float) -> ToFOdometryModel:
        return replace(base, turn_sd=base.turn_sd * k, slip_sd=base.slip_sd * k)

    lo, hi = 1.0, 10.0  # the one fitted number: mean error = table 3.1's mean error
    for _ in range(30):
        k = (lo + hi) / 2
        lo, hi = (
            (k, hi) if stats(scaled(k))[:, 0].mean() < TABLE_3_1_ODOMETRY["mean_mm"] else (lo, k)
        )
    r = stats(cfg.odometry)
    d = stats(base)
    res = {
        "seeds": [CALIBRATION_SEEDS.start, CALIBRATION_SEEDS.stop - 1],
        "fitted_factor": k,
        "stored": cfg.odometry.to_dict(),
        "frames_mean": float(r[:, 3].mean()),
        "table_3_1": TABLE_3_1_ODOMETRY,
        "thesis": {
            "mean_mm": float(r[:, 0].mean()), "mean_sd_mm": float(r[:, 0].std(ddof=1)),
            "final_mm": float(r[:, 1].mean()), "final_sd_mm": float(r[:, 1].std(ddof=1)),
            "accumulated_mm": float(r[:, 2].mean()),
            "seeds_0_9": {"mean_mm": float(r[:10, 0].mean()), "final_mm": float(r[:10, 1].mean())},
            "median_mean_mm": float(np.median(r[:, 0])),
            "median_final_mm": float(np.median(r[:, 1])),
        },
        "dense": {"mean_mm": float(d[:, 0].mean()), "final_mm": float(d[:, 1].mean())},
    }  # fmt: skip
    th = res["thesis"]
    print_table(
        "Thesis odometry vs table 3.1, room 125 CW, seeds 0–99 (mean ± sd over seeds)",
        ["", "frames", "mean mm", "accumulated mm", "final mm"],
        [
            ["table 3.1", 269, 2585, 695602, 5255],
            ["thesis profile", f"{res['frames_mean']:.1f}",
             f"{th['mean_mm']:.0f} ± {th['mean_sd_mm']:.0f}", f"{th['accumulated_mm']:.0f}",
             f"{th['final_mm']:.0f} ± {th['final_sd_mm']:.0f}"],
            ["  seeds 0–9", "", f"{th['seeds_0_9']['mean_mm']:.0f}", "",
             f"{th['seeds_0_9']['final_mm']:.0f}"],
            ["dense profile", "", f"{res['dense']['mean_mm']:.0f}", "",
             f"{res['dense']['final_mm']:.0f}"],
        ],
        notes=[f"turn terms' factor found again by bisection: {k:.3f} (stored: turn_sd "
               f"{cfg.odometry.turn_sd}, slip_sd {cfg.odometry.slip_sd})"],
    )  # fmt: skip
    return res


def stage_profile(seed: int, frames: int) -> dict[str, Any]:
    """Per-frame wall and CPU time of each stage of a frame, room 126 zz, dense profile."""
    cfg = profile_config("dense")
    world = walk_poses("126", "zz", seed, cfg)[0][:frames]
    cam = cfg.camera
    rays = pixel_rays(cam.width, cam.height, cam.fov_deg)
    table = get_room("126").table()
    stages = ("pose and rays", "cast", "measure", "filter")
    wall = dict.fromkeys(stages, 0.0)
    cpu = dict.fromkeys(stages, 0.0)
    children = np.random.SeedSequence(seed).spawn(len(world))

    def clock(name: str, t0: tuple[float, float]) -> tuple[float, float]:
        now = time.perf_counter(), time.process_time()
        wall[name] += now[0] - t0[0]
        cpu[name] += now[1] - t0[1]
        return now

    for warm in (True, False):
        for i, pose in enumerate(world[:2] if warm else world):
            t = time.perf_counter(), time.process_time()
            R, origin = cfg.mount.camera_pose(pose)
            dirs = rays @ R.T
            t = clock("pose and rays", t)
            hit = cast(origin, dirs, table)
            t = clock("cast", t)
            f = measure(hit.range, hit.cos, hit.reflectivity, np.random.default_rng(children[i]),
                        specular=hit.specular, camera=cam, rays=rays)  # fmt: skip
            t = clock("measure", t)
            filter_points(f.amplitude, f.distance, f.x, f.y, f.z, mount=cfg.mount)
            clock("filter", t)
        if warm:
            wall = dict.fromkeys(stages, 0.0)
            cpu = dict.fromkeys(stages, 0.0)
    n = len(world)
    out = {k: {"wall_ms": 1e3 * wall[k] / n, "cpu_ms": 1e3 * cpu[k] / n} for k in stages}
    total = sum(wall.values()) / n
    out["render"] = {"wall_ms": 1e3 * total, "cpu_ms": 1e3 * sum(cpu.values()) / n,
                     "fps": 1.0 / total, "frames": n}  # fmt: skip
    rows = [[k, f"{v['wall_ms']:.2f}", f"{v['cpu_ms']:.2f}"] for k, v in out.items()]
    print_table(
        f"Where a frame's time goes: room 126 zz, {n} frames (per frame)",
        ["stage", "wall ms", "cpu ms"],
        rows,
        notes=[f"render: {out['render']['fps']:.0f} frames/s (goal ≥ {GOAL_RENDER_FPS:.0f}); "
               "cpu ms > wall ms where a stage runs on both cores"],
    )  # fmt: skip
    return out


def end_to_end(seed: int, frames: int | None, peaks: dict[str, Any]) -> dict[str, Any]:
    """``simulate_tof_walk`` with the files, its writer alone, and the old writer (peer)."""
    import scipy.io

    tmp = Path(tempfile.mkdtemp(prefix="cinav-tof-bench-"))
    try:
        simulate_tof_walk("126", "zz", tmp / "warm", seed, 2)  # compile or load the kernels
        t0 = time.perf_counter()
        folder = simulate_tof_walk("126", "zz", tmp / "walk", seed, frames)
        total = time.perf_counter() - t0
        walk_bytes = sum(f.stat().st_size for f in folder.iterdir())
        mat_bytes = (folder / "secuencia.mat").stat().st_size
        t = simulate_tof_travel("126", "zz", seed, frames)
        n = len(t)
        images = dict(amplitudes=t.amplitudes, distances=t.distances, x=t.x, y=t.y, z=t.z)
        t0 = time.perf_counter()
        write_tof_walk(tmp / "again", **images, odometry=t.odometry, true_poses=t.true_poses,
                       clouds_camera=t.clouds_camera, clouds_robot=t.clouds_robot)  # fmt: skip
        writer = time.perf_counter() - t0

        def cell(seq: Any) -> np.ndarray:
            c = np.empty((len(seq),), dtype=object)
            for k, item in enumerate(seq):
                c[k] = item
            return c.reshape(-1, 1)

        mdict = {
            "imagenesAmp": cell(list(t.amplitudes)), "imagenesDist": cell(list(t.distances)),
            "imagenesX": cell(list(t.x)), "imagenesY": cell(list(t.y)),
            "imagenesZ": cell(list(t.z)), "posiciones": t.odometry,
            "secuenciaPuntos": cell(t.clouds_camera),
            "secuenciaPuntosRobot": cell(t.clouds_robot),
        }  # fmt: skip
        t0 = time.perf_counter()
        scipy.io.savemat(tmp / "scipy.mat", mdict, do_compression=True)
        old_mat = time.perf_counter() - t0
        old_mat_bytes = (tmp / "scipy.mat").stat().st_size
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    disk = peaks.get("disk", {}).get("bytes_per_s")
    res = {
        "frames": n, "total_s": total, "fps": n / total, "walk_bytes": walk_bytes,
        "mat_bytes": mat_bytes, "writer_s": writer, "writer_ms_per_frame": 1e3 * writer / n,
        "old_savemat_s": old_mat, "old_savemat_bytes": old_mat_bytes,
        "writer_bytes_per_s": walk_bytes / writer,
        "writer_fraction_of_disk_peak": (walk_bytes / writer) / disk if disk else None,
    }  # fmt: skip
    frac = res["writer_fraction_of_disk_peak"]
    print_table(
        f"End to end: simulate_tof_walk('126', 'zz') with the appendix-E files, {n} frames",
        ["what", "time", "per frame", "frames/s", "bytes"],
        [
            ["simulate + write", f"{total:.2f} s", f"{1e3 * total / n:.1f} ms",
             f"{n / total:.0f}", fmt_bytes(walk_bytes)],
            ["  writer alone (.dat, .txt, secuencia.mat)", f"{writer:.2f} s",
             f"{1e3 * writer / n:.1f} ms", f"{n / writer:.0f}", fmt_bytes(walk_bytes)],
            ["  peer: scipy savemat, compressed (the old .mat)", f"{old_mat:.2f} s",
             f"{1e3 * old_mat / n:.1f} ms", f"{n / old_mat:.0f}", fmt_bytes(old_mat_bytes)],
        ],
        notes=[f"writer: {walk_bytes / writer / 1e6:.0f} MB/s of files"
               + (f", {100 * frac:.0f} % of the disk's sequential write peak" if frac else ""),
               f"goal ≥ {GOAL_END_TO_END_FPS:.0f} frames/s end to end: "
               + ("PASS" if n / total >= GOAL_END_TO_END_FPS else "MISS")],
    )  # fmt: skip
    return res


def main() -> None:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--no-timing", action="store_true", help="skip the frame rate")
    args = parser.parse_args()
    summary = {"profiles": profiles(args.seed), "calibration": calibration()}
    if args.no_timing:
        if args.json:
            write_json(args.json, {"machine": machine_info(), **summary})
        return
    info = machine_info()
    print_machine(info)
    peaks = measure_peaks(("stream", "disk"), quick=args.quick)
    print_peaks(peaks)
    frames = 40
    repeats = 2 if args.quick else 5
    rows, results = [], {}
    for backend in ("numba", "numpy") if HAVE_NUMBA else ("numpy",):
        cfg = ToFWalkConfig(backend=backend)
        timing, _ = time_call(
            lambda cfg=cfg: simulate_tof_travel("125", "cw", args.seed, frames, cfg),
            repeats=repeats,
        )
        fps = frames / timing.median_s
        results[backend] = {"frames": frames, "fps": fps, "timing": timing.as_dict()}
        rows.append([backend, frames, f"{timing.median_s:.3f} s", f"{fps:.0f}"])
    best = results.get("numba", results["numpy"])["fps"]
    status = "PASS" if best >= GOAL_FPS else "MISS"
    print_table(
        "ToF walk simulation, room 125 cw",
        ["backend", "frames", "median", "frames/s"],
        rows,
        notes=[f"goal ≥ {GOAL_FPS:.0f} frames/s: {status} ({best:.0f})"],
    )
    stages = stage_profile(args.seed, 60 if args.quick else 200)
    e2e = end_to_end(args.seed, 60 if args.quick else None, peaks)
    print(f"\n{load_note(info['load_average_at_start'])}")
    if args.json:
        write_json(
            args.json,
            {
                "machine": info,
                "machine_peaks": peaks,
                **summary,
                "results": results,
                "stages": stages,
                "end_to_end": e2e,
                "goal": {"fps": GOAL_FPS, "measured": best, "status": status},
                "goals": {
                    "end_to_end_fps": {"limit": GOAL_END_TO_END_FPS, "measured": e2e["fps"]},
                    "render_fps": {"limit": GOAL_RENDER_FPS, "measured": stages["render"]["fps"]},
                },
            },
        )


if __name__ == "__main__":
    main()
