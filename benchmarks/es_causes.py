"""Why the thesis's ES loses the turns of the simulated walks: per-step errors by cause (issue 14).

On room 125's clockwise walk (seed 0), each row changes one thing of the baseline (the thesis's
ES on Neural Gas codebooks with cinav's defaults: every frame's NG fitted from scratch, σ =
(10 mm, 10 mm, 0.5°), 100 generations, the camera 0.10 m ahead of and 0.15 m right of the
rotation axis) and measures every step's error against the true step, split into straight
frames (true turn ≤ 5°) and turn frames:

* ``NG warm start`` — each codebook started from the previous one (λ annealed from k/2 over
  3 epochs; before issue 14 λ started at 1 % of k and the ES read the null motion);
* ``frames ×2 / ×4`` — the walk captured every ½ or ¼ of the spacing (more overlap at the
  turns); the estimated path is read at the baseline's frames, so the steps compared are the
  same travel;
* ``blind steps excluded`` — the baseline's run, with the steps whose clouds have fewer than
  2000 points (a far wall beyond the 7.5 m range: wrapped, dim, filtered) left out of the table;
* ``NG-400`` and ``dense target`` (the next frame's whole filtered cloud instead of its
  codebook: cinav's ``es-dense``) — quantisation;
* ``σ ×3, 300 generations`` — the search's initial spread and generation cap;
* ``mount at the axis`` — the walk simulated with the camera on the rotation axis;
* ``es-dense, frames ×2`` — cinav's ES with denser capture (two candidates at once).

The "share" columns give how much of the baseline's median error (translation, heading) the row
removes: ``1 − row / baseline``. Walks are simulated once and cached in the temporary folder.

Run ``python benchmarks/es_causes.py [--quick] [--json PATH] [--seed N]``; ``--quick`` takes the
first 40 frames (one corner) and skips the ×4 walk.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import print_table, standard_main
from cinav.egomotion.config import EgomotionConfig
from cinav.egomotion.odometry import Egomotion
from cinav.geometry import planar_mm_deg_to_matrices
from cinav.simulate.tof_walk import ToFWalkConfig, simulate_tof_travel
from cinav.tof.mount import Mount

SPACING_M = 0.1163
TURN_DEG = 5.0
BLIND_POINTS = 2000
BASELINE = {"method": "es"}
WIDE_SEARCH = {"es_sigma_mm": 30.0, "es_sigma_deg": 1.5, "es_max_generations": 300}
CACHE = Path(tempfile.gettempdir()) / "cinav_es_causes"


def _walk(key: str, n: int, seed: int, config: ToFWalkConfig) -> tuple[list, np.ndarray]:
    """Robot-frame clouds and true poses of the first ``n`` frames, or of the whole walk
    when it has fewer (cached as npz)."""
    f = CACHE / f"{key}_{seed}_{n}.npz"
    if not f.exists():
        t = simulate_tof_travel("125", "cw", seed, max_frames=n, config=config)
        CACHE.mkdir(parents=True, exist_ok=True)
        tmp = f.with_suffix(".tmp.npz")
        np.savez(tmp, true=t.true_poses, **{f"c{i}": c for i, c in enumerate(t.clouds_robot)})
        tmp.rename(f)
    d = np.load(f)
    true = d["true"]
    return [d[f"c{i}"] for i in range(len(true))], true


def _steps(poses: np.ndarray, stride: int) -> np.ndarray:
    """Steps ``P_{k}⁻¹ P_{k+stride}`` (mm) of (n, 4, 4) poses read every ``stride`` frames."""
    p = poses[::stride]
    return np.linalg.inv(p[:-1]) @ p[1:]


def _errors(est: np.ndarray, true: np.ndarray, keep: np.ndarray) -> dict:
    """Per-step translation (mm) and heading (deg) errors on straight and turn steps."""
    th_t = np.degrees(np.arctan2(true[:, 1, 0], true[:, 0, 0]))
    th_e = np.degrees(np.arctan2(est[:, 1, 0], est[:, 0, 0]))
    et = np.linalg.norm(est[:, :2, 3] - true[:, :2, 3], axis=1)
    eh = np.abs((th_e - th_t + 180.0) % 360.0 - 180.0)
    turn = np.abs(th_t) > TURN_DEG
    out: dict = {}
    for name, m in (("straight", ~turn & keep), ("turn", turn & keep)):
        out[name] = {
            "n": int(m.sum()),
            "t_median_mm": float(np.median(et[m])) if m.any() else float("nan"),
            "t_mean_mm": float(et[m].mean()) if m.any() else float("nan"),
            "h_median_deg": float(np.median(eh[m])) if m.any() else float("nan"),
            "h_mean_deg": float(eh[m].mean()) if m.any() else float("nan"),
        }
    out["turn_true_deg"] = th_t[turn & keep].round(1).tolist()
    out["turn_est_deg"] = th_e[turn & keep].round(1).tolist()
    out["est_step_median_mm"] = float(np.median(np.linalg.norm(est[:, :2, 3], axis=1)))
    return out


def _run(clouds: list, true_mm_deg: np.ndarray, fields: dict, stride: int, seed: int) -> dict:
    cfg = EgomotionConfig(**({"seed": seed} | BASELINE | fields))
    t0 = time.perf_counter()
    ego = Egomotion(cfg)
    for c in clouds:
        ego.register_frame(c)
    sec = time.perf_counter() - t0
    true = planar_mm_deg_to_matrices(true_mm_deg)
    true[:, :3, 3] *= 1000.0  # metres → mm, the clouds' unit
    est, tru = _steps(np.asarray(ego.poses_mm), stride), _steps(true, stride)
    npts = np.asarray(ego.n_points)[::stride]
    return {"clouds_points": npts, "est": est, "true": tru, "seconds": sec}


def run(quick: bool, seed: int) -> dict:
    base = _walk("base", 40 if quick else 269, seed, ToFWalkConfig())
    n = len(base[1])
    walks = {
        "base": base,
        "x2": _walk("x2", 2 * n - 1, seed, ToFWalkConfig(frame_spacing_m=SPACING_M / 2)),
        "mount0": _walk("mount0", n, seed, ToFWalkConfig(mount=Mount(forward_m=0.0, right_m=0.0))),
    }
    if not quick:
        walks["x4"] = _walk("x4", 4 * n - 3, seed, ToFWalkConfig(frame_spacing_m=SPACING_M / 4))
    rows: list[tuple[str, str, dict, int]] = [
        ("baseline: thesis ES (cold NG)", "base", {}, 1),
        ("NG warm start (λ from k/2)", "base", {"ng_warm_start": True}, 1),
        ("frames ×2 (overlap at turns)", "x2", {}, 2),
    ]
    if not quick:
        rows.append(("frames ×4 (overlap at turns)", "x4", {}, 4))
    rows += [
        ("blind steps excluded", "base", {}, 1),
        ("NG-400 (quantisation)", "base", {"codebook": 400}, 1),
        ("dense target cloud (es-dense)", "base", {"method": "es-dense"}, 1),
        ("σ ×3, 300 generations", "base", WIDE_SEARCH, 1),
        ("mount at the rotation axis", "mount0", {}, 1),
        ("es-dense, frames ×2", "x2", {"method": "es-dense"}, 2),
    ]
    cache: dict[tuple, dict] = {}
    results: dict[str, dict] = {}
    for label, walk, fields, stride in rows:
        key = (walk, tuple(sorted(fields.items())), stride)
        if key not in cache:
            cache[key] = _run(*walks[walk], fields, stride, seed)
            print(f"  {label}: {cache[key]['seconds']:.1f} s", file=sys.stderr, flush=True)
        r = cache[key]
        pts = r["clouds_points"]
        keep = np.ones(len(r["est"]), dtype=bool)
        if label.startswith("blind"):
            keep = (pts[:-1] >= BLIND_POINTS) & (pts[1:] >= BLIND_POINTS)
        results[label] = _errors(r["est"], r["true"], keep) | {"seconds": r["seconds"]}
    ref = results[rows[0][0]]

    def share(row: dict, kind: str, key: str) -> str:
        b = ref[kind][key]
        return f"{1 - row[kind][key] / b:+.0%}" if b > 0 else "-"

    table = []
    for label, r in results.items():
        s, t = r["straight"], r["turn"]
        table.append([
            label, f"{s['n']}/{t['n']}",
            f"{s['t_median_mm']:.0f}", f"{s['t_mean_mm']:.0f}", f"{s['h_median_deg']:.2f}",
            f"{t['t_median_mm']:.0f}", f"{t['t_mean_mm']:.0f}", f"{t['h_median_deg']:.1f}",
            f"{t['h_mean_deg']:.1f}", share(r, "straight", "t_median_mm"),
            share(r, "turn", "h_median_deg"), f"{r['est_step_median_mm']:.0f}",
        ])  # fmt: skip
    print_table(
        f"ES per-step errors by cause, room 125 CW seed {seed}, {n} frames",
        ["row", "n str/turn", "str t med", "str t mean", "str h med", "turn t med",
         "turn t mean", "turn h med", "turn h mean", "share str t", "share turn h", "step med"],
        table,
        notes=[
            "t: translation error of a step (mm), h: heading error (deg); med/mean over steps",
            f"turn steps: true |Δθ| > {TURN_DEG}°; step med: median estimated step length (mm)",
            "share: 1 − row/baseline of the median error (positive: the row removes error)",
        ],
    )  # fmt: skip
    for label, r in results.items():
        print(f"{label}: turns true {r['turn_true_deg']}\n    est {r['turn_est_deg']}")
    return {"quick": quick, "seed": seed, "frames": n, "rows": results}


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
