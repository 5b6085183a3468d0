"""``cinav reproduce`` chapter 3: egomotion from ToF frames (tables 3.1, 3.2; figures 3.2–3.11).

The thesis's walk (269 frames, wall following in the 88 m² room 125, its Pioneer's odometry)
is not available; :mod:`cinav.simulate.tof_walk` renders the same kind of walk with exact
ground truth and a Pioneer-like odometry. Table 3.1 compares odometry, the thesis's ES (median
and mean fitness) and its four peers on Neural Gas codebooks, plus cinav's methods (not in the
thesis): point-to-plane refinement with a constant-velocity or an odometry prior (the thesis's
"next step", fusing with odometry), the ES as the starting guess of that refinement, and the
fused refinement with the walls' orientation as an absolute heading
(:mod:`cinav.egomotion.manhattan`). With ``--data`` holding the real 7-Scenes sequence, its
APE on the SR-3000 grid is added.
Table 3.2 gives the times, with 100 and 400 codevectors and the ES with and without a kd-tree.
The data differ (simulated rooms vs the thesis's recorded walk): the thesis's numbers are shown
for scale, not as a target.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from cinav.egomotion.evaluate import evaluate_planar_walk
from cinav.errors import DatasetError
from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table
from cinav.simulate.tof_walk import simulate_tof_travel

__all__ = ["THESIS_TABLE_3_1", "THESIS_TABLE_3_2", "run_egomotion_chapter"]

#: thesis table 3.1, mm: mean, accumulated, final error (269-frame walk, room 125 CW)
THESIS_TABLE_3_1 = {
    "odometry": (2585, 695602, 5255),
    "es": (2952, 794266, 3881),
    "zinsser": (12711, 3419386, 10291),
    "besl": (9300, 2501695, 3017),
    "chow": (6893, 1854391, 2999),
    "jost": (8738, 2350702, 8478),
}
#: thesis table 3.2, seconds for the 269 frames: (100 codevectors, 400 codevectors)
THESIS_TABLE_3_2 = {
    "besl": (84, 394),
    "chow": (5224, 14936),
    "es (no kd-tree)": (9564, None),
    "es": (277, 964),
    "jost": (63, 257),
    "zinsser": (50, 389),
}
THESIS_FRAMES = 269
LABELS = {
    "es": "ES (median fitness)",
    "es-mean": "ES (mean fitness)",
    "besl-3d": "Besl–McKay ICP, full 3-D (the thesis's)",
    "zinsser-3d": "Zinsser ICP, full 3-D (the thesis's)",
    "jost-3d": "Jost multi-resolution ICP, full 3-D (the thesis's)",
    "chow-3d": "Chow dynamic GA, full 3-D (the thesis's)",
    "besl": "Besl–McKay ICP, planar (cinav's)",
    "zinsser": "Zinsser ICP, planar (cinav's)",
    "jost": "Jost multi-resolution ICP, planar (cinav's)",
    "chow": "Chow dynamic GA, planar (cinav's)",
    "es-dense": "cinav: ES, fitness on the dense next cloud",
    "p2pl": "cinav: point-to-plane, constant velocity",
    "p2pl+odometry": "cinav: point-to-plane + odometry (MAP)",
    "es-p2pl": "cinav: ES → point-to-plane",
    "es-p2pl+odometry": "cinav: ES → point-to-plane + odometry",
    "es+odometry": "cinav: ES started from the odometry's step",
    "p2pl+odometry+walls": "cinav: point-to-plane + odometry + wall heading (smoothed)",
}
PEERS_3D = ("zinsser-3d", "besl-3d", "chow-3d", "jost-3d")
PLANAR_PEERS = ("zinsser", "besl", "chow", "jost")
THESIS_ROWS = ("es", "es-mean", *PEERS_3D)
CINAV_ROWS = ("es-dense", "p2pl", "p2pl+odometry", "es-p2pl+odometry", "p2pl+odometry+walls")
MAIN_ROWS = (*THESIS_ROWS, *PLANAR_PEERS, *CINAV_ROWS)
#: the rows of the other five walks: the thesis's (its ES and its peers in 3-D)
OTHER_ROWS = ("es", "es-mean", *PEERS_3D)
OTHER_WALKS = (("125", "ccw"), ("125", "zz"), ("126", "cw"), ("126", "ccw"), ("126", "zz"))
TIMING_ROWS = ("es", "zinsser-3d", "besl-3d", "chow-3d", "jost-3d")
QUICK_FRAMES = 50


SEVENSCENES = ("tof", "7scenes_tsdf1000_seg0000_0699")
#: The walks are recorded as the thesis recorded them (:data:`~cinav.simulate.tof_walk.
#: TOF_WALK_PROFILES`): a frame on the operator's key press, after 0.12 m of travel or 17° of
#: turn (≥ 50 % overlap, 3.3), and odometry calibrated on table 3.1's odometry row.
WALK_PROFILE = "thesis"


def _real_depth(seed: int, quick: bool, data_dir: Path | None) -> dict[str, Any] | None:
    """APE on the real 7-Scenes sequence (SR-3000 grid, every 3rd frame), if it is present.

    ``<data_dir>/tof/7scenes_tsdf1000_seg0000_0699`` (``--data``): real Kinect
    depth resampled to the SR-3000's 176 × 144 rays, hand-held 6-DoF motion, ground-truth
    poses. Quick: its first 100 kept frames. APE after a rigid alignment, as
    ``benchmarks/egomotion.py`` measures it (with today's peers there).
    """
    from cinav.datasets.depth_sequence import as_depth_sequence
    from cinav.datasets.shared import data_path
    from cinav.egomotion import default_config, run_dataset

    folder = data_path(data_dir, *SEVENSCENES)
    if folder is None:
        return None
    seq = as_depth_sequence(folder, grid="sr3000", stride=3)
    n = min(len(seq), 100) if quick else len(seq)
    if seq.reference is None:
        raise DatasetError(f"{folder}: no ground-truth poses (expected 7-Scenes pose files)")
    gt = np.asarray(seq.reference[:n])
    rows = []
    static = np.tile(gt[:1], (n, 1, 1))
    rows.append({"method": "static (no motion)", "ape": 1000 * _ape(static, gt), "ms": None})
    for label, cfg in (
        (
            "cinav: point-to-plane, constant velocity",
            default_config(False, method="p2pl", prior="constant-velocity", seed=seed),
        ),
        ("ES-6DoF on NG-100 codebooks", default_config(False, method="es", seed=seed)),
    ):
        # the same driver as ``cinav egomotion run`` (in memory: no files written)
        layers = {"grid": "sr3000", "stride": 3, "max_frames": n, "egomotion": cfg.to_dict()}
        t0 = time.perf_counter()
        res = run_dataset(folder, layers, None, config_out=None).result
        ms = 1000 * (time.perf_counter() - t0) / n
        rows.append({"method": label, "ape": 1000 * _ape(gt[0] @ res.matrices, gt), "ms": ms})
    return {"sequence": "/".join(SEVENSCENES), "frames": n, "stride": 3, "rows": rows}


def _ape(poses: np.ndarray, gt: np.ndarray) -> float:
    """APE (rigid alignment) of a path against the ground truth, in the poses' unit."""
    from cinav.egomotion.metrics import absolute_trajectory_error

    return absolute_trajectory_error(poses[:, :3, 3], gt[:, :3, 3], align="rigid")


def _sensor_figures(walk: Any, seed: int) -> dict[str, Any]:
    """Figures 3.2–3.6 on one frame of the simulated walk.

    The frame is the one of the first 40 (among those keeping ≥ 2000 points, enough for the
    codebooks) whose reliability threshold (eq. 3.1) removes the largest share of returns:
    the thesis's figure 3.2 shows a door whose far side reads "very low … due an ambiguous
    reading". Before the filter: every pixel with a return; after: the
    cloud the pipeline registers (reliability and floor filters, Algorithm 3.1 steps 2–3). The
    SOM has the thesis's 20 × 20 grid (figure 3.5) and the Neural Gas its 200 codevectors
    (figure 3.6).
    """
    from cinav.egomotion.neural_gas import NeuralGas
    from cinav.egomotion.som import SOM
    from cinav.tof.mount import RAW_TO_UPRIGHT
    from cinav.tof.reliability import reliability_mask
    from cinav.viz.egomotion import cloud_figure, codebook_figure, sensor_images_figure

    def unreliable(i: int) -> float:
        returns = walk.distances[i] > 0
        kept = reliability_mask(walk.amplitudes[i], walk.distances[i])
        return float((returns & ~kept).sum() / max(int(returns.sum()), 1))

    usable = [i for i in range(min(40, len(walk))) if len(walk.clouds_camera[i]) >= 2000]
    k = max(usable or [0], key=unreliable)
    raw = np.stack([walk.x[k], walk.y[k], walk.z[k]], axis=-1).reshape(-1, 3).astype(float)
    before = raw[walk.distances[k].reshape(-1) > 0] @ RAW_TO_UPRIGHT.T
    after = walk.clouds_camera[k]
    som = SOM((20, 20), random_state=seed).fit(after)
    ng = NeuralGas(200, random_state=seed).fit(after)
    return {
        "figure_3_2_intensity_distance.png": sensor_images_figure(
            walk.amplitudes[k], walk.distances[k], title=f"Fig. 3.2: frame {k} of the walk"
        ),
        "figure_3_3_3_4_cloud_filtering.png": cloud_figure(
            [
                (f"Fig. 3.3: every return ({len(before)} points)", before),
                (f"Fig. 3.4: after the reliability and floor filters ({len(after)} pts)", after),
            ]
        ),
        "figure_3_5_3_6_som_neural_gas.png": codebook_figure(
            after, som.codebook_, (20, 20), ng.codebook_
        ),
    }


OVERLAP_STRIDES = (1, 2, 3, 4, 5, 6)
#: the capture model's turn increments of the turn experiment (degrees; the thesis profile: 17)
TURN_INCREMENTS = (5.0, 10.0, 17.0, 25.0, 35.0, 45.0)
QUICK_TURN_INCREMENTS = (10.0, 17.0, 35.0)


def _med(a: np.ndarray) -> float | None:
    return float(np.median(a)) if len(a) else None


def _overlap_task(seed: int, frames: int | None) -> tuple[list[dict[str, Any]], dict]:
    """The failure mode of 3.3 as an experiment: the thesis's ES (median fitness, NG-100) on
    every ``s``-th frame of room 125's clockwise walk, ``s`` in :data:`OVERLAP_STRIDES`; per
    step, the share of the next frame's points the previous one saw
    (:func:`~cinav.egomotion.overlap.frame_overlap`, true motion) and the step's errors. Turn
    steps: a true turn of more than 5°. ``frames``: use only the walk's first frames (the
    quick run: 36, the first corner included). Returns the table's rows and the figure's
    points."""
    from cinav.egomotion.overlap import frame_overlap, step_errors, true_steps

    walk = simulate_tof_travel("125", "cw", seed, max_frames=frames, profile=WALK_PROFILE)
    rows: list[dict[str, Any]] = []
    points = {}
    for s in OVERLAP_STRIDES:
        idx = np.arange(0, len(walk), s)
        if len(idx) < 3:
            continue
        clouds = [walk.clouds_robot[i] for i in idx]
        true = walk.true_poses[idx]
        est = evaluate_planar_walk(clouds, true, walk.odometry[idx], ("es",), seed=seed)["es"]
        trans, head = step_errors(est["poses"], true)
        steps = true_steps(true)
        ov = np.array(
            [frame_overlap(clouds[k], clouds[k + 1], steps[k]) for k in range(len(steps))]
        )
        turn = np.abs(steps[:, 2]) > 5.0
        rows.append(
            {
                "stride": s,
                "steps": len(steps),
                "step_mm": _med(np.hypot(steps[:, 0], steps[:, 1])),
                "max_turn": float(np.abs(steps[:, 2]).max()),
                "overlap": _med(100 * ov),
                "overlap_turn": _med(100 * ov[turn]),
                "below_50": float(100 * np.mean(ov < 0.5)),
                "trans_straight": _med(trans[~turn]),
                "trans_turn": _med(trans[turn]),
                "head_straight": _med(np.abs(head[~turn])),
                "head_turn": _med(np.abs(head[turn])),
                "mean_error": 1000 * est["mean_error_m"],
            }
        )
        points[f"every {s}"] = (ov, trans, np.abs(head))
    return rows, points


def _turn_task(seed: int, increments: tuple[float, ...]) -> tuple[list[dict[str, Any]], dict]:
    """The failure mode of 3.3 against the turn increment: room 125's clockwise walk recorded
    with the ``thesis`` profile but a frame after ``T`` degrees of turn (``T`` in
    :data:`TURN_INCREMENTS`; the profile's 17° keeps ≥ 50 % overlap), up to three frames
    after its first corner, and the thesis's ES on it. Per ``T``: the overlap and the ES's
    heading error on the corner's steps, and the corner's turn error (estimated minus true
    turn over the corner)."""
    from dataclasses import replace

    from cinav.egomotion.overlap import corner_spans, frame_overlap, step_errors, true_steps
    from cinav.simulate.tof_walk import TOF_WALK_PROFILES, CaptureModel

    base = TOF_WALK_PROFILES[WALK_PROFILE]
    rows: list[dict[str, Any]] = []
    points = {}
    for T in increments:
        cfg = replace(base, capture=replace(base.capture or CaptureModel(), max_turn_deg=T))
        walk = simulate_tof_travel("125", "cw", seed, max_frames=60, config=cfg)
        spans = corner_spans(walk.true_poses)
        if not spans:
            continue
        a, b = spans[0]
        n = min(b + 5, len(walk))  # frames up to three after the corner's last turning step
        clouds = walk.clouds_robot[:n]
        true = walk.true_poses[:n]
        est = evaluate_planar_walk(clouds, true, walk.odometry[:n], ("es",), seed=seed)["es"]
        trans, head = step_errors(est["poses"], true)
        steps = true_steps(true)
        ov = np.array(
            [frame_overlap(clouds[k], clouds[k + 1], steps[k]) for k in range(len(steps))]
        )
        corner = slice(a, b + 1)
        est_steps = true_steps(est["poses"])
        rows.append(
            {
                "increment": T,
                "corner_steps": b - a + 1,
                "max_turn": float(np.abs(steps[corner, 2]).max()),
                "overlap_turn": _med(100 * ov[corner]),
                "min_overlap": float(100 * ov[corner].min()),
                "head_turn": _med(np.abs(head[corner])),
                "trans_turn": _med(trans[corner]),
                "true_turn": float(steps[corner, 2].sum()),
                "turn_error": float(est_steps[corner, 2].sum() - steps[corner, 2].sum()),
            }
        )
        points[f"turn ≤ {T:g}°"] = (ov[corner], trans[corner], np.abs(head[corner]))
    return rows, points


def _codebook_task(seed: int, n400: int, n_brute: int) -> dict[str, Any]:
    """Table 3.2's other columns: the thesis's rows with 400 codevectors on the walk's first
    ``n400`` frames, and the ES without and with a kd-tree on its first ``n_brute``."""
    walk = simulate_tof_travel(
        "125", "cw", seed, max_frames=max(n400, n_brute), profile=WALK_PROFILE
    )
    sub = slice(0, n400)
    res400 = evaluate_planar_walk(
        walk.clouds_robot[sub],
        walk.true_poses[sub],
        walk.odometry[sub],
        TIMING_ROWS,
        codebook=400,
        seed=seed,
    )
    backends = {}
    for label, backend in (("es (no kd-tree)", "bruteforce"), ("es (kd-tree)", "numpy")):
        b = evaluate_planar_walk(
            walk.clouds_robot[:n_brute],
            walk.true_poses[:n_brute],
            walk.odometry[:n_brute],
            ("es",),
            seed=seed,
            overrides={"es_backend": backend},
        )["es"]
        backends[label] = (b["seconds"] - b["codebook_seconds"]) / n_brute
    return {"res400": res400, "backends": backends}


def _errors_along(poses: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.asarray(poses)[:, :2] - true[:, :2], axis=1) / 1000.0


def _claim_rows(merged: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    from cinav.egomotion.walks import thesis_claims

    out = []
    for key, res in merged.items():
        c = thesis_claims(res)
        rows = res["rows"]

        def mark(ok: bool | None) -> str:
            return "–" if ok is None else ("✓" if ok else "✗")

        out.append(
            {
                "walk": key.split("/")[0],
                "frames": res["frames"],
                "odo_mean": 1000 * rows["odometry"]["mean_error_m"],
                "es_mean": 1000 * rows["es"]["mean_error_m"],
                "mean_ratio": f"{c['mean_ratio']:.2f} {mark(c['mean_ok'])}",
                "final_ratio": f"{c['final_ratio']:.2f} {mark(c['final_ok'])}",
                "best_peer": (
                    None
                    if c["best_peer"] is None
                    else f"{LABELS[c['best_peer']].split(',')[0]} "
                    f"{1000 * rows[c['best_peer']]['mean_error_m']:.0f}"
                ),
                "below_peers": mark(c["below_peers"]),
                "worst_corner": (
                    None
                    if c["worst_corner_deg"] is None
                    else f"{c['worst_corner_deg']:.0f}° {mark(c['corners_ok'])}"
                ),
                "worst_turn": (
                    None
                    if c["worst_turn_deg"] is None
                    else f"{c['worst_turn_deg']:.0f}° {mark(c['turns_ok'])}"
                ),
                "claims": c,
            }
        )
    return out


def _walk_runs(seed: int, quick: bool) -> list[Any]:
    """The walks of table 3.1 as :class:`~cinav.egomotion.walks.WalkRun` pieces of work:
    room 125 clockwise with every row (in three pieces, so that two cores share them), the
    other five walks with the thesis's rows (ES, 3-D peers)."""
    from cinav.egomotion.walks import WalkRun

    if quick:
        return [WalkRun("125", "cw", seed, MAIN_ROWS, max_frames=QUICK_FRAMES)]
    runs = [
        WalkRun("125", "cw", seed, THESIS_ROWS[:2] + PLANAR_PEERS + ("es-dense",)),
        WalkRun("125", "cw", seed, PEERS_3D),
        WalkRun("125", "cw", seed, tuple(r for r in CINAV_ROWS if r != "es-dense")),
    ]
    for room, path in OTHER_WALKS:
        runs.append(WalkRun(room, path, seed, OTHER_ROWS[:2]))
        runs.append(WalkRun(room, path, seed, OTHER_ROWS[2:]))
    return runs


def run_egomotion_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Simulate the walks, run every method, and regenerate tables 3.1, 3.2 and figures
    3.2–3.6 and 3.8–3.11, the thesis's claims on the six walks, and the experiments of
    3.3's failure mode. ``quick``: the first 50 frames of room 125 CW, 400 codevectors on
    6 frames and the brute-force ES on 10, no other walks. ``data_dir``: the real-data root
    (``--data``); with the 7-Scenes sequence under it, its APE on the SR-3000 grid is added.

    The independent pieces (the walks, the experiments) run in one spawned process per
    core (:func:`cinav._parallel.run_tasks`); each is seeded, so the numbers do not depend
    on the number of cores, only the times do.
    """
    from cinav._parallel import run_tasks
    from cinav.egomotion.walks import evaluate_walk, merge_runs, run_cost
    from cinav.viz import png_bytes
    from cinav.viz.egomotion import error_figure, overlap_figure, path_figure

    t0 = time.perf_counter()
    n400 = 6 if quick else 30
    n_brute = 10 if quick else 20
    runs = _walk_runs(seed, quick)
    tasks: list[tuple[Any, tuple]] = [(evaluate_walk, (r,)) for r in runs]
    costs = [run_cost(r) for r in runs]
    tasks += [
        (_overlap_task, (seed, 36 if quick else None)),
        (_turn_task, (seed, QUICK_TURN_INCREMENTS if quick else TURN_INCREMENTS)),
        (_codebook_task, (seed, n400, n_brute)),
    ]
    costs += [40.0, 25.0, 40.0]
    order = sorted(range(len(tasks)), key=lambda i: -costs[i])
    out = run_tasks(tasks, workers=1 if quick else None, order=order)
    walks = merge_runs(out[: len(runs)])
    (overlap_rows, overlap_pts), (turn_rows, turn_pts), cb = out[len(runs) :]
    main_key = f"125cw/{seed}"
    main = walks[main_key]["rows"]
    true, odo = walks[main_key]["true"], walks[main_key]["odometry"]
    n = walks[main_key]["frames"]

    # table 3.1
    t31 = []
    for name in ("odometry", *MAIN_ROWS):
        r = main[name]
        corners = r["corners"]
        row = {
            "method": LABELS.get(name, name),
            "mean": 1000 * r["mean_error_m"],
            "acc": 1000 * r["accumulated_error_m"],
            "final": 1000 * r["final_error_m"],
            "ate": 1000 * r["ate_rmse_m"],
            "corner": max((abs(c["heading_error"]) for c in corners), default=None),
            "degenerate": r["degenerate_frames"],
        }
        thesis_name = name.removesuffix("-3d") if name in PEERS_3D else name
        if name not in PLANAR_PEERS and thesis_name in THESIS_TABLE_3_1:
            row["t_mean"], row["t_acc"], row["t_final"] = THESIS_TABLE_3_1[thesis_name]
        t31.append(row)
    claims = _claim_rows(walks)

    # table 3.2: registration times (the thesis's exclude the codebooks), and the codebooks
    res400, backends = cb["res400"], cb["backends"]

    def reg(r: dict[str, Any], frames: int) -> float:
        return (r["seconds"] - r["codebook_seconds"]) / frames

    t32 = []
    for name in ("besl", "chow", "es (no kd-tree)", "es (kd-tree)", "es", "jost", "zinsser"):
        if name in backends:
            per100, per400 = backends[name], None
        else:
            row_name = name if name == "es" else f"{name}-3d"
            per100 = reg(main[row_name], n)
            per400 = reg(res400[row_name], n400)
        th = THESIS_TABLE_3_2.get("es" if name == "es (kd-tree)" else name, (None, None))
        if name == "es":
            th = (None, None)
        t32.append(
            {
                "method": {"es": "es (cinav's numba grid search)"}.get(
                    name, name if name.startswith("es") else f"{name} (3-D)"
                ),
                "s100": per100 * THESIS_FRAMES,
                "s400": None if per400 is None else per400 * THESIS_FRAMES,
                "t100": th[0],
                "t400": th[1],
                "ms100": 1000 * per100,
            }
        )
    ng100 = main["es"]["codebook_seconds"] / n
    ng400 = res400["es"]["codebook_seconds"] / n400
    t32.append(
        {
            "method": "Neural Gas codebook of one frame (floor projection; not in the thesis's)",
            "s100": ng100 * THESIS_FRAMES,
            "s400": ng400 * THESIS_FRAMES,
            "ms100": 1000 * ng100,
        }
    )
    for name in CINAV_ROWS:
        t32.append(
            {
                "method": LABELS[name],
                "s100": main[name]["seconds"] / n * THESIS_FRAMES,
                "ms100": 1000 * main[name]["seconds"] / n,
            }
        )

    # figures 3.8-3.11 (and cinav's paths)
    P = {k: v["poses"] for k, v in main.items() if "poses" in v}
    sub = slice(0, n400)
    figs = {
        "figure_3_8_es_median_mean.png": path_figure(
            [
                (
                    "Fig. 3.8: ES with median and mean fitness",
                    {"true": true, "odometry": odo, "ES median": P["es"], "ES mean": P["es-mean"]},
                )
            ]
        ),
        "figure_3_9_codebook_100_400.png": path_figure(
            [
                (
                    f"Fig. 3.9: ES with 100 and 400 codevectors (first {n400} frames)",
                    {"true": true[sub], "ES 100": P["es"][sub], "ES 400": res400["es"]["poses"]},
                )
            ]
        ),
        "figure_3_10_es_vs_peers.png": path_figure(
            [
                (
                    "Fig. 3.10: ES and the thesis's peers (full 3-D)",
                    {"true": true, "ES": P["es"]}
                    | {LABELS[k].split(",")[0]: P[k] for k in PEERS_3D},
                )
            ]
        ),
        "figure_3_11_error_along_path.png": error_figure(
            "Fig. 3.11: position error along the path",
            {"odometry": _errors_along(odo, true)}
            | {LABELS[k]: _errors_along(P[k], true) for k in ("es", *PEERS_3D, *CINAV_ROWS)},
        ),
        "cinav_paths.png": path_figure(
            [
                (
                    "cinav's methods",
                    {"true": true, "odometry": odo} | {LABELS[k]: P[k] for k in CINAV_ROWS},
                )
            ]
        ),
        "es_error_vs_overlap.png": overlap_figure(overlap_pts),
        "es_error_vs_turn_increment.png": overlap_figure(turn_pts),
    }
    sensor_walk = simulate_tof_travel("125", "cw", seed, max_frames=40, profile=WALK_PROFILE)
    figs |= _sensor_figures(sensor_walk, seed)
    figures = {k: png_bytes(f) for k, f in figs.items()}
    real = _real_depth(seed, quick, data_dir)

    others: dict[str, Any] = {}
    for key, res in walks.items():
        if key != main_key:
            others[res["walk"]] = {
                k: {kk: vv for kk, vv in v.items() if kk != "poses"} for k, v in res["rows"].items()
            }
    results: dict[str, Any] = {
        "walk": {"room": "125", "path": "cw", "frames": n, "seed": seed, "profile": WALK_PROFILE},
        "table_3_1": t31,
        "table_3_2": t32,
        "claims": [{k: v for k, v in c.items()} for c in claims],
        "paths": {k: v.tolist() for k, v in P.items()}
        | {"true": true.tolist(), "odometry": odo.tolist()},
        "other_walks": others,
        "overlap": overlap_rows,
        "turn_increment": turn_rows,
        "real_depth": real,
        "seconds": time.perf_counter() - t0,
    }
    lines = [
        "## Egomotion from ToF frames (thesis chapter 3)",
        "",
        f"Simulated room 125, clockwise wall following, {n} frames (seed {seed}), recorded as "
        "the thesis recorded its walks (the `thesis` profile: a frame after 0.12 m of travel "
        "or 17° of turn, whichever first, so that consecutive frames keep the ≥ 50 % overlap "
        "of 3.3; odometry calibrated on table 3.1's odometry row over 100 seeds, so the "
        "odometry row matches the thesis by construction on average, and one seed's walk "
        "may differ from it by ±1.9 m in mean error). Errors in mm against the true path, "
        "unaligned, from the first frame (table 3.1's definitions; the thesis measured "
        "against its nominal path); ATE after a rigid alignment; corner: the largest heading "
        "error three frames after a corner (figure 3.8: does the path turn?). Thesis: its "
        "own recorded 269-frame walk in the real room 125 — different data, shown for scale. "
        "Every method registers the same Neural Gas codebooks (fitted once per frame). The "
        "peers run in full 3-D (6 DoF on 3-D codebooks) as the thesis ran them, which it "
        "gives as the cause of their divergence (3.3: tilts of the camera mount or of the "
        "robot when it accelerates); the simulated camera is mounted exactly and never "
        "tilts, so that cause is absent here. The planar rows (Δx, Δy, Δθ on the codebooks' "
        "floor projection, as the ES) are cinav's, not the thesis's.",
        "",
        "### Table 3.1: path errors (mm)",
        "",
        table(
            t31,
            [
                ("method", "method"),
                ("mean", "mean"),
                ("acc", "accumulated"),
                ("final", "final"),
                ("ate", "ATE"),
                ("corner", "worst corner (°)"),
                ("degenerate", "degenerate frames"),
                ("t_mean", "thesis mean"),
                ("t_acc", "thesis acc."),
                ("t_final", "thesis final"),
            ],
        ),
        "",
        "### The thesis's claims for its ES, walk by walk",
        "",
        "3.3 and table 3.1: the ES ends closer than odometry (thesis: final 0.74 × "
        "odometry's) with a mean error near odometry's (1.14 ×), beats every peer, and "
        "figure 3.8's path keeps the shape of the true one. Checked here as: ES mean ≤ 1.5 × "
        "odometry's, final ≤ odometry's, mean below the best of the four 3-D peers, heading "
        "error ≤ 10° after each corner. `benchmarks/table_3_1.py` runs the same check on "
        "seeds 0–2 (benchmarks/NOTES.md). The corner claim reads the absolute heading, "
        "which carries every earlier corner's error; beside it, the worst turn is the largest "
        "error of the turn over a single corner (does the path turn at each corner?). The "
        "ES's initial population is mutated from the null hypothesis with σ_0 = half the "
        "capture step (60 mm, 8.5°; the thesis gives no width): with the generations' 0.5° "
        "it stopped short of most 17° steps. Where a corner is still lost, it is mostly at "
        "the steps into and out of blind frames, where the far wall is beyond the 7.5 m range "
        "and only the floor's returns are left: the turn made there is not in the frames "
        '(`benchmarks/es_corners.py`, benchmarks/NOTES.md "ES at the corners").',
        "",
        table(
            claims,
            [
                ("walk", "walk"),
                ("frames", "frames"),
                ("odo_mean", "odometry mean"),
                ("es_mean", "ES mean"),
                ("mean_ratio", "ES / odometry mean (≤ 1.5)"),
                ("final_ratio", "ES / odometry final (≤ 1)"),
                ("best_peer", "best 3-D peer (mean)"),
                ("below_peers", "ES below peers"),
                ("worst_corner", "worst corner (≤ 10°)"),
                ("worst_turn", "worst turn (≤ 10°)"),
            ],
        ),
        "",
        f"### Table 3.2: times (s) for {THESIS_FRAMES} frames",
        "",
        f"Ours: the registrations, measured per frame on {n} frames (400 codevectors: {n400} "
        f"frames; the ES with scipy's kd-tree and without one (brute-force nearest "
        f"neighbours): {n_brute} frames) and scaled to {THESIS_FRAMES} frames. Like the "
        "thesis's Matlab times they exclude the Neural Gas fits, given on their own row; "
        "cinav's rows include everything.",
        "",
        table(
            t32,
            [
                ("method", "method"),
                ("ms100", "ours ms/frame (100)"),
                ("s100", "ours 100 cv"),
                ("s400", "ours 400 cv"),
                ("t100", "thesis 100 cv"),
                ("t400", "thesis 400 cv"),
            ],
        ),
        "",
    ]
    if others:
        rows_o = []
        for key, res in others.items():
            for name, r in res.items():
                rows_o.append(
                    {
                        "walk": key,
                        "method": LABELS.get(name, name),
                        "mean": 1000 * r["mean_error_m"],
                        "final": 1000 * r["final_error_m"],
                        "ate": 1000 * r["ate_rmse_m"],
                        "corner": max(
                            (abs(c["heading_error"]) for c in r["corners"]), default=None
                        ),
                    }
                )
        lines += [
            "### The other simulated walks (mm)",
            "",
            table(
                rows_o,
                [
                    ("walk", "walk"),
                    ("method", "method"),
                    ("mean", "mean"),
                    ("final", "final"),
                    ("ate", "ATE"),
                    ("corner", "worst corner (°)"),
                ],
            ),
            "",
        ]
    if real is not None:
        lines += [
            "### Real depth: 7-Scenes on the SR-3000's grid (mm)",
            "",
            f"`{real['sequence']}` (under `--data`): real hand-held depth resampled to the "
            f"SR-3000's 176 × 144 rays, every {real['stride']}rd frame, {real['frames']} "
            "frames, 6-DoF; APE after a rigid alignment against the ground truth. Not in the "
            "thesis (its walks are not available); `benchmarks/egomotion.py` runs today's "
            "peers on the same frames. The time per frame includes reading and resampling "
            "the depth image (the run goes through the same driver as `cinav egomotion run`).",
            "",
            table(real["rows"], [("method", "method"), ("ape", "APE"), ("ms", "ms/frame")]),
            "",
        ]
    lines += [
        "### The failure mode of 3.3: the ES's per-step error against the overlap",
        "",
        'The thesis: "If the overlapping areas of the consecutive frames cover less than 50% '
        "of the points in the set, the algorithm will be unable to achieve an optimal "
        "solution\" (3.3). The thesis's ES (median fitness, NG-100) on every s-th frame of "
        "the walk above; overlap: the share of a frame's points that the previous frame saw "
        "(under the true motion, within 50 mm); medians per step, turn steps: a true turn "
        "over 5°. Not a thesis table (its data are not available).",
        "",
        table(
            overlap_rows,
            [
                ("stride", "every s-th frame"),
                ("steps", "steps"),
                ("step_mm", "step (mm)"),
                ("max_turn", "largest turn (°)"),
                ("overlap", "overlap (%)"),
                ("overlap_turn", "overlap at turns (%)"),
                ("below_50", "steps < 50 % (%)"),
                ("trans_straight", "trans. err. straight (mm)"),
                ("trans_turn", "trans. err. turns (mm)"),
                ("head_straight", "heading err. straight (°)"),
                ("head_turn", "heading err. turns (°)"),
                ("mean_error", "path mean error (mm)"),
            ],
        ),
        "",
        "The same against the capture's turn increment: the walk recorded with a frame after "
        "T degrees of turn (the `thesis` profile: 17°) up to three frames after its first "
        "corner; the ES's errors on the corner's steps, and the corner's turn error (the "
        "estimated turn over the corner minus the true one).",
        "",
        table(
            turn_rows,
            [
                ("increment", "turn increment T (°)"),
                ("corner_steps", "corner steps"),
                ("max_turn", "largest turn (°)"),
                ("overlap_turn", "overlap at turns (%)"),
                ("min_overlap", "least overlap (%)"),
                ("trans_turn", "trans. err. turns (mm)"),
                ("head_turn", "heading err. turns (°)"),
                ("true_turn", "true corner turn (°)"),
                ("turn_error", "corner turn error (°)"),
            ],
        ),
        "",
        "Figures 3.2–3.6 are drawn on one frame of the simulated walk (the frame whose "
        "reliability threshold removes most returns: a far wall read wrapped inside the 7.5 m "
        "ambiguity range, as beyond the door of the thesis's figure 3.2). Figure 3.1, the "
        "optical camera's view, has no counterpart: the ToF rooms have no optical camera.",
        "",
    ]
    lines += [f"![{k}]({k})" for k in figures] + [""]
    return ChapterResult(
        name="egomotion",
        title="Egomotion from ToF frames (chapter 3)",
        results=results,
        summary_md="\n".join(lines),
        config={
            "seed": seed,
            "quick": quick,
            "walk_profile": WALK_PROFILE,
            "frames": n,
            "codebook": 100,
            "frames_400": n400,
            "other_walks": [f"{r}{p}" for r, p in OTHER_WALKS] if not quick else [],
        },
        figures=figures,
        data_note=(
            "simulated rooms 125/126 recorded with the thesis's capture rule and an odometry "
            "calibrated on table 3.1's odometry row, not the thesis's recorded walk; errors "
            "against the true path (the thesis: its nominal path)"
        ),
    )
