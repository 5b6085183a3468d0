"""Table 3.1 on any walk: every method's path errors against the reference, beside odometry.

Pure arrays in, numbers out: used by ``cinav reproduce`` (chapter 3) and
``benchmarks/egomotion.py`` so that the report and the benchmark measure the same thing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from cinav.egomotion.metrics import trajectory_errors
from cinav.egomotion.pipeline import (
    CodebookCache,
    EgomotionConfig,
    default_config,
    run_egomotion,
)
from cinav.geometry import planar_mm_deg_to_matrices as planar_to_matrices

__all__ = ["METHOD_ROWS", "evaluate_planar_walk"]

METHOD_ROWS: dict[str, dict] = {
    "es": {"method": "es"},
    "es-mean": {"method": "es-mean"},
    "besl": {"method": "besl"},
    "zinsser": {"method": "zinsser"},
    "jost": {"method": "jost"},
    "chow": {"method": "chow"},
    "besl-3d": {"method": "besl", "dof": "6dof"},
    "zinsser-3d": {"method": "zinsser", "dof": "6dof"},
    "jost-3d": {"method": "jost", "dof": "6dof"},
    "chow-3d": {"method": "chow", "dof": "6dof"},
    "p2pl": {"method": "p2pl", "prior": "constant-velocity"},
    "p2pl+odometry": {"method": "p2pl", "prior": "odometry"},
    "es-dense": {"method": "es-dense"},
    "es+odometry": {"method": "es", "prior": "odometry"},
    "es-p2pl": {"method": "es-p2pl", "prior": "none"},
    "es-p2pl+odometry": {"method": "es-p2pl", "prior": "odometry"},
    "p2pl+odometry+walls": {
        "method": "p2pl",
        "prior": "odometry",
        "manhattan": True,
        "manhattan_smooth": True,
    },
}
"""Row name → :class:`EgomotionConfig` fields. The first six are the thesis's table 3.1
(its ES with median and mean fitness and its four peers, all on Neural Gas codebooks), with
the peers planar (Δx, Δy, Δθ on the codebooks' floor projection, as the ES); the ``-3d``
rows run the peers as the thesis ran them, in full 3-D (6 DoF on 3-D codebooks: "as those
algorithms perform full 3D registration, they are very sensitive to small variations of the
camera position", 3.3), and their paths are projected on the floor. The
others are cinav's (not in the thesis): ``es-dense`` is the thesis's ES with its fitness
scored against the next frame's dense filtered cloud instead of its codebook;
``es+odometry`` is the thesis's ES with its initial population mutated from the odometry's
step instead of the null hypothesis (its frames without a codebook take that step);
``p2pl+odometry+walls`` adds the walls' heading
(:mod:`cinav.egomotion.manhattan`), smoothed backwards over the whole walk (offline, as
table 3.1 is computed; the causal filter alone: ``manhattan_smooth=False``)."""


def _row(errors: dict, seconds: float, n: int, degenerate: int, codebook: float = 0.0) -> dict:
    return {
        "mean_error_m": errors["mean_error_m"],
        "accumulated_error_m": errors["accumulated_error_m"],
        "final_error_m": errors["final_error_m"],
        "ate_rmse_m": errors["ate_rmse_m"],
        "rpe_trans_m": errors["rpe_trans_m"],
        "rpe_rot_deg": errors["rpe_rot_deg"],
        "seconds": seconds,
        "codebook_seconds": codebook,
        "frames_per_second": n / seconds if seconds > 0 else None,
        "degenerate_frames": degenerate,
    }


def evaluate_planar_walk(
    clouds: Sequence[np.ndarray],
    true_poses: np.ndarray,
    odometry: np.ndarray,
    rows: Sequence[str] = tuple(METHOD_ROWS),
    *,
    codebook: int = 100,
    seed: int = 0,
    overrides: dict | None = None,
) -> dict[str, dict]:
    """Run each row's method on a planar walk and measure it as table 3.1 does.

    Parameters
    ----------
    clouds : sequence of (k, 3) robot-frame clouds, mm
    true_poses, odometry : (n, 3) x mm, y mm, θ deg, in the walk's start frame
    rows : names of :data:`METHOD_ROWS`
    codebook, seed : Neural Gas codevectors, seed of every method
    overrides : extra :class:`EgomotionConfig` fields for every row

    Returns
    -------
    dict row → errors (m, unaligned, from the first frame, as table 3.1: ``mean_error_m``,
    ``accumulated_error_m``, ``final_error_m``; plus ``ate_rmse_m`` after a rigid alignment and
    the RPE), ``seconds``, ``codebook_seconds``, ``frames_per_second``,
    ``degenerate_frames``. The row ``"odometry"`` is always first.

    Notes
    -----
    The rows share one :class:`~cinav.egomotion.odometry.CodebookCache`: every row with the
    same codebook settings registers the same codebooks, fitted once (the thesis applied all
    its methods "to the same codebooks"). ``seconds`` is still each row's time as if it had
    run alone: its registrations plus the fit time of every codebook it used
    (``codebook_seconds``).
    """
    true = np.asarray(true_poses, dtype=np.float64)
    odo = np.asarray(odometry, dtype=np.float64)
    to_m = np.array([1000.0, 1000.0, 1.0])
    n = len(clouds)
    out = {"odometry": _row(trajectory_errors(odo / to_m, true / to_m, degrees=True), 0.0, n, 0)}
    odo_m = planar_to_matrices(odo)
    cache = CodebookCache()
    frames = list(clouds)
    for name in rows:
        fields = METHOD_ROWS[name] | {"codebook": codebook, "seed": seed} | (overrides or {})
        cfg: EgomotionConfig = default_config(True, **fields)
        t0 = time.perf_counter()
        res = run_egomotion(frames, cfg, odometry=odo_m, planar=True, codebook_cache=cache)
        sec = time.perf_counter() - t0 + res.reused_codebook_seconds
        err = trajectory_errors(res.poses / to_m, true / to_m, degrees=True)
        out[name] = _row(err, sec, n, int(res.degenerate.sum()), res.codebook_seconds)
        out[name]["poses"] = res.poses
    return out
