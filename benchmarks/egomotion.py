"""Benchmark of chapter 3's egomotion: speed, simulated walks (table 3.1), real depth with peers.

1. Speed: the thesis's pipeline (reliability/floor filter + Neural Gas 100 + ES) on raw
   simulated SR-3000 frames, frames per second (goal ≥ 25, the camera's rate); cinav's
   point-to-plane refinement beside it.
2. Simulated walks (rooms 125/126, CW/CCW/ZZ): table 3.1's errors of odometry, the thesis's
   ES (median, mean) and peers on codebooks, and cinav's methods. Goal: the ES's final error
   ≤ 0.5 × odometry's and its mean error below odometry's.
3. Real depth (``../shared/data/tof/7scenes_tsdf1000_seg0000_0699``, skipped when absent):
   every 3rd frame resampled to the SR-3000 grid; APE (rigid alignment) and ms/frame of
   cinav's methods and, in the same run, today's peers where installed (``cinav[anchors]``:
   small_gicp GICP, Open3D point-to-plane and point-to-point ICP, KISS-ICP) and the "static"
   (no motion) baseline. Goal: cinav's best APE ≤ 36 mm at ≤ 19 ms/frame.

Run ``python benchmarks/egomotion.py [--quick] [--json PATH] [--seed N]``.
"""

from __future__ import annotations

import time

import numpy as np

from _common import load_note, machine_info, print_machine, print_table, standard_main
from cinav.egomotion import (
    EgomotionConfig,
    absolute_trajectory_error,
    default_config,
    run_egomotion,
)
from cinav.egomotion.evaluate import METHOD_ROWS, evaluate_planar_walk
from cinav.geometry import m_to_mm, mm_to_m, planar_mm_deg_to_matrices, relative_to_first
from cinav.simulate.tof_walk import simulate_tof_travel

SKIP_SPEED = False
GOAL_FPS = 25.0
GOAL_APE_MM = 36.0
GOAL_MS = 19.0
WALKS = [("125", "cw"), ("125", "ccw"), ("125", "zz"), ("126", "cw"), ("126", "ccw"), ("126", "zz")]


def speed(quick: bool, seed: int) -> dict:
    n = 20 if quick else 60
    t = simulate_tof_travel("125", "cw", seed, max_frames=n)
    raw = [(t.amplitudes[i], t.distances[i], t.x[i], t.y[i], t.z[i]) for i in range(n)]
    rows, out = [], {}
    odo = planar_mm_deg_to_matrices(t.odometry)
    for name, cfg in [
        ("thesis: filter + NG-100 + ES", EgomotionConfig(method="es", codebook=100, seed=seed)),
        ("thesis: filter + NG-400 + ES", EgomotionConfig(method="es", codebook=400, seed=seed)),
        (
            "cinav: filter + p2pl + odometry",
            EgomotionConfig(method="p2pl", prior="odometry", seed=seed),
        ),
        ("cinav: filter + NG-100 + ES + p2pl", EgomotionConfig(method="es-p2pl", seed=seed)),
    ]:
        run_egomotion(raw[:3], cfg, odometry=odo[:3])  # warm-up (numba compilation)
        t0 = time.perf_counter()
        r = run_egomotion(raw, cfg, odometry=odo)
        sec = time.perf_counter() - t0
        out[name] = {"frames": n, "seconds": sec, "frames_per_second": n / sec}
        rows.append([name, n, f"{1000 * sec / n:.1f}", f"{n / sec:.1f}"])
        del r
    fps = out["thesis: filter + NG-100 + ES"]["frames_per_second"]
    status = "PASS" if fps >= GOAL_FPS else "MISS"
    print_table(
        "Speed on simulated SR-3000 frames (room 125 cw)",
        ["pipeline", "frames", "ms/frame", "frames/s"],
        rows,
        notes=[f"goal: thesis pipeline ≥ {GOAL_FPS:.0f} frames/s: {status} ({fps:.1f})"],
    )
    return {"results": out, "goal": {"fps": GOAL_FPS, "measured": fps, "status": status}}


def walks(quick: bool, seed: int) -> dict:
    if quick:
        todo = [("125", "cw")]
        rows_ = (
            "es",
            "es-dense",
            "besl",
            "p2pl+odometry",
            "es-p2pl+odometry",
            "p2pl+odometry+walls",
        )
        max_frames = 120
    else:
        todo = WALKS
        rows_ = tuple(METHOD_ROWS)
        max_frames = None
    out, goals = {}, {}
    for room, path in todo:
        t = simulate_tof_travel(room, path, seed, max_frames=max_frames)
        res = evaluate_planar_walk(t.clouds_robot, t.true_poses, t.odometry, rows_, seed=seed)
        for r in res.values():
            r.pop("poses", None)
        key = f"{room}{path}"
        out[key] = res
        odo = res["odometry"]
        table = []
        for name, r in res.items():
            ok = ""
            if name != "odometry":
                passed = (
                    r["final_error_m"] <= 0.5 * odo["final_error_m"]
                    and r["mean_error_m"] < odo["mean_error_m"]
                )
                goals.setdefault(name, []).append(passed)
                ok = "PASS" if passed else "miss"
            table.append(
                [
                    name,
                    f"{r['mean_error_m']:.3f}",
                    f"{r['final_error_m']:.3f}",
                    f"{r['ate_rmse_m']:.3f}",
                    f"{r['frames_per_second']:.1f}" if r["frames_per_second"] else "",
                    r["degenerate_frames"],
                    ok,
                ]
            )
        print_table(
            f"Room {room} {path.upper()} ({len(t)} frames): table 3.1 errors (m, unaligned)",
            ["method", "mean", "final", "ATE", "frames/s", "degenerate", "goal"],
            table,
            notes=[
                "goal: final ≤ 0.5 × odometry's and mean < odometry's",
                "thesis (room 125 CW, its robot): odometry mean 2.585 final 5.255; "
                "ES median mean 2.952 final 3.881",
            ],
        )
    summary = {k: {"walks": len(v), "passed": int(sum(v))} for k, v in goals.items()}
    return {"results": out, "goal": summary}


def _load_7scenes(quick: bool):
    from cinav.datasets.shared import shared_data

    folder = shared_data("tof", "7scenes_tsdf1000_seg0000_0699")
    if folder is None:
        return None
    from cinav.datasets.sevenscenes import read_sevenscenes

    seq = read_sevenscenes(folder)
    idx = list(range(0, min(len(seq), 300) if quick else len(seq), 3))
    clouds = []
    for i in idx:
        g = seq.sr3000(i)
        ok = g.distance > 0
        clouds.append(mm_to_m(np.column_stack([g.x[ok], g.y[ok], g.z[ok]]).astype(np.float64)))
    return clouds, seq.poses[idx]


def _ape_mm(rel_poses: np.ndarray, gt: np.ndarray) -> float:
    P = gt[0] @ rel_poses
    return 1000.0 * absolute_trajectory_error(P[:, :3, 3], gt[:, :3, 3], align="rigid")


def _peer_small_gicp(clouds, resolution: float = 0.025):
    import small_gicp

    W, last = [np.eye(4)], np.eye(4)
    prev = None
    t0 = time.perf_counter()
    for c in clouds:
        pcd, tree = small_gicp.preprocess_points(c, downsampling_resolution=resolution)
        if prev is not None:
            r = small_gicp.align(
                prev[0],
                pcd,
                prev[1],
                init_T_target_source=last,
                registration_type="GICP",
                max_correspondence_distance=0.1,
            )
            last = r.T_target_source
            W.append(W[-1] @ last)
        prev = (pcd, tree)
    return np.asarray(W), time.perf_counter() - t0


def _peer_open3d(clouds, point_to_plane: bool):
    import open3d as o3d

    reg = o3d.pipelines.registration
    est = (
        reg.TransformationEstimationPointToPlane()
        if point_to_plane
        else reg.TransformationEstimationPointToPoint()
    )
    W, last, prev = [np.eye(4)], np.eye(4), None
    t0 = time.perf_counter()
    for c in clouds:
        p = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(c)).voxel_down_sample(0.03)
        if point_to_plane:
            p.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.1, max_nn=30))
        if prev is not None:
            r = reg.registration_icp(
                p, prev, 0.05, last, est, reg.ICPConvergenceCriteria(max_iteration=30)
            )
            last = np.asarray(r.transformation)
            W.append(W[-1] @ last)
        prev = p
    return np.asarray(W), time.perf_counter() - t0


def _peer_kiss(clouds):
    from kiss_icp.config import KISSConfig
    from kiss_icp.kiss_icp import KissICP

    cfg = KISSConfig()
    cfg.data.max_range = 8.0
    cfg.data.min_range = 0.1
    cfg.data.deskew = False
    cfg.mapping.voxel_size = 0.05
    odo = KissICP(cfg)
    W = []
    t0 = time.perf_counter()
    for c in clouds:
        odo.register_frame(c, np.zeros(len(c)))
        W.append(odo.last_pose.copy())
    W = np.asarray(W)
    return relative_to_first(W), time.perf_counter() - t0


def real_depth(quick: bool, seed: int) -> dict:
    data = _load_7scenes(quick)
    if data is None:
        print("\n7-Scenes: ../shared/data not found, skipped")
        return {"skipped": "../shared/data/tof/7scenes_tsdf1000_seg0000_0699 not found"}
    clouds, gt = data
    n = len(clouds)
    mm = [m_to_mm(c) for c in clouds]
    out: dict[str, dict] = {}
    ws = gt[0:1] @ np.tile(np.eye(4), (n, 1, 1))
    out["static (no motion)"] = {
        "ape_mm": _ape_mm(relative_to_first(ws), gt),
        "ms_per_frame": 0.0,
    }
    cinav = [
        (
            "cinav p2pl (keyframes, constant velocity)",
            default_config(False, method="p2pl", prior="constant-velocity", seed=seed),
        )
    ]
    cinav.append(
        (
            "thesis ES-6DoF on NG-100 codebooks",
            default_config(False, method="es", codebook=100, seed=seed),
        )
    )
    for name, cfg in cinav:
        try:
            run_egomotion(mm[:3], cfg, planar=False)  # warm-up
            t0 = time.perf_counter()
            r = run_egomotion(mm, cfg, planar=False)
            sec = time.perf_counter() - t0
        except (TypeError, ValueError) as exc:  # e.g. an ES without 6-DoF support
            out[name] = {"error": str(exc)}
            continue
        out[name] = {"ape_mm": _ape_mm(r.matrices, gt), "ms_per_frame": 1000 * sec / n}
    peers = [
        ("small_gicp GICP (2.5 cm voxels)", _peer_small_gicp),
        ("small_gicp GICP (5 cm voxels)", lambda c: _peer_small_gicp(c, 0.05)),
        ("Open3D point-to-plane", lambda c: _peer_open3d(c, True)),
        ("Open3D point-to-point", lambda c: _peer_open3d(c, False)),
        ("KISS-ICP", _peer_kiss),
    ]
    for name, fn in peers:
        try:
            W, sec = fn(clouds)
        except ImportError as exc:
            out[name] = {"error": f"not installed ({exc.name}): pip install 'cinav[anchors]'"}
            continue
        out[name] = {"ape_mm": _ape_mm(W, gt), "ms_per_frame": 1000 * sec / n}
    rows = [
        [
            k,
            f"{v['ape_mm']:.1f}" if "ape_mm" in v else v["error"][:40],
            f"{v['ms_per_frame']:.1f}" if "ms_per_frame" in v else "",
        ]
        for k, v in out.items()
    ]
    best = out["cinav p2pl (keyframes, constant velocity)"]
    status = (
        "PASS"
        if best.get("ape_mm", 1e9) <= GOAL_APE_MM and best.get("ms_per_frame", 1e9) <= GOAL_MS
        else "MISS"
    )
    print_table(
        f"7-Scenes seq, SR-3000 grid, every 3rd frame ({n} frames): APE and time",
        ["method", "APE mm", "ms/frame"],
        rows,
        notes=[
            f"goal: cinav's best APE ≤ {GOAL_APE_MM:.0f} mm at ≤ {GOAL_MS:.0f} ms/frame: {status}",
            "issue's prototype figures: small_gicp 36.3 mm at 19 ms, Open3D "
            "p2pl 40.3 mm at 44 ms, KISS-ICP 53.3 mm at 74 ms, Open3D p2p 193.5 mm",
        ],
    )
    return {"frames": n, "results": out, "goal": {"status": status, **best}}


def run(quick: bool, seed: int) -> dict:
    info = machine_info()
    print_machine(info)
    start = info.get("load_average_at_start")
    payload = {
        "machine": info,
        "quick": quick,
        "seed": seed,
        "speed": speed(quick, seed) if not SKIP_SPEED else {},
        "walks": walks(quick, seed),
        "real_depth": real_depth(quick, seed),
    }
    note = load_note(start)
    if note:
        print(note)
    return payload


if __name__ == "__main__":
    raise SystemExit(standard_main(__doc__, run))
