"""Table 3.1 over simulated walks: simulate, run every row, measure, check the thesis's claims.

The run driver shared by ``cinav reproduce`` (chapter 3: the six walks of one seed) and
``benchmarks/table_3_1.py`` (the six walks of seeds 0–2). A :class:`WalkRun` names one walk
(room, path, seed, the recording profile of :data:`~cinav.simulate.tof_walk.TOF_WALK_PROFILES`)
and the rows of :data:`~cinav.egomotion.evaluate.METHOD_ROWS` to run on it;
:func:`evaluate_walks` runs several, in parallel processes when asked (each run is seeded,
so the numbers do not depend on the number of workers), and :func:`merge_runs` joins the
runs of one walk.

:func:`thesis_claims` checks, on one walk, the thesis's three claims for its ES (3.3,
table 3.1, figure 3.8), as the figures of the ES-fidelity issue state them:

* mean error ≤ 1.5 × odometry's and final error ≤ odometry's (thesis: 1.14× and 0.74×);
* mean error below each of the four peers' (the thesis's ranking; its peers ran in full
  3-D, so the ``-3d`` rows when present, else the planar ones);
* the path turns at every corner: heading error ≤ 10° after each corner
  (:func:`~cinav.egomotion.overlap.corner_heading_errors`).

"Heading error after each corner" has two readings, and both are reported. The claim
(``corners_ok``) is the strict one: the path's absolute heading three frames after each
corner, which carries every earlier corner's error (what figure 3.8 shows). Beside it,
``turns_ok`` asks only whether the path turns through each corner as the true one does (the
turn over the corner within 10°), so that one misread corner does not fail every later one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav._checks import check_int
from cinav.errors import ConfigError

__all__ = [
    "PEERS",
    "WalkRun",
    "evaluate_walk",
    "evaluate_walks",
    "merge_runs",
    "run_cost",
    "thesis_claims",
]

#: the thesis's four peers of table 3.1
PEERS = ("besl", "zinsser", "jost", "chow")
#: heading error allowed after a corner (degrees)
CORNER_TOLERANCE_DEG = 10.0


@dataclass(frozen=True)
class WalkRun:
    """One simulated walk and the rows to run on it.

    Attributes
    ----------
    room, path : str
        A room of :mod:`cinav.simulate.rooms` (``"125"``, ``"126"``) and its path
        (``"cw"``, ``"ccw"``, ``"zz"``).
    seed : int
        The walk's and every method's seed.
    rows : tuple of str
        Names of :data:`~cinav.egomotion.evaluate.METHOD_ROWS`.
    profile : str
        The recording profile (``"thesis"``: chapter 3's walks).
    max_frames : int or None
        Only the walk's first frames.
    codebook : int
        Neural Gas codevectors.
    overrides : dict
        Extra :class:`~cinav.egomotion.config.EgomotionConfig` fields for every row.
    """

    room: str
    path: str
    seed: int = 0
    rows: tuple[str, ...] = ("es",)
    profile: str = "thesis"
    max_frames: int | None = None
    codebook: int = 100
    overrides: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        from cinav.egomotion.evaluate import METHOD_ROWS

        check_int("seed", self.seed, low=0)
        unknown = [r for r in self.rows if r not in METHOD_ROWS]
        if unknown or not self.rows:
            raise ConfigError(
                f"rows: expected names from {', '.join(METHOD_ROWS)}, got {list(self.rows)!r}"
            )
        if self.max_frames is not None:
            check_int("max_frames", self.max_frames, low=2)

    @property
    def walk(self) -> str:
        """The walk's name, e.g. ``"125cw"``."""
        return f"{self.room}{self.path}"


def evaluate_walk(run: WalkRun, *, keep_poses: bool = True) -> dict[str, Any]:
    """Simulate ``run``'s walk and measure each of its rows as table 3.1 does.

    Returns
    -------
    dict with ``walk``, ``seed``, ``frames``, ``true`` and ``odometry`` (planar paths, x mm,
    y mm, θ degrees), ``rows`` (row → the errors of
    :func:`~cinav.egomotion.evaluate.evaluate_planar_walk`, with ``corners``: the
    :func:`~cinav.egomotion.overlap.corner_heading_errors` of its path; ``poses`` unless
    ``keep_poses`` is False).
    """
    from cinav.egomotion.evaluate import evaluate_planar_walk
    from cinav.egomotion.overlap import corner_heading_errors
    from cinav.simulate.tof_walk import simulate_tof_travel

    w = simulate_tof_travel(
        run.room, run.path, run.seed, max_frames=run.max_frames, profile=run.profile
    )
    res = evaluate_planar_walk(
        w.clouds_robot,
        w.true_poses,
        w.odometry,
        run.rows,
        codebook=run.codebook,
        seed=run.seed,
        overrides=dict(run.overrides) or None,
    )
    rows: dict[str, Any] = {}
    for name, r in res.items():
        poses = w.odometry if name == "odometry" else r["poses"]
        r = {k: v for k, v in r.items() if k != "poses"}
        r["corners"] = corner_heading_errors(poses, w.true_poses)
        if keep_poses:
            r["poses"] = np.asarray(poses)
        rows[name] = r
    return {
        "walk": run.walk,
        "seed": run.seed,
        "profile": run.profile,
        "frames": len(w),
        "true": np.asarray(w.true_poses),
        "odometry": np.asarray(w.odometry),
        "rows": rows,
    }


def _evaluate(run: WalkRun, keep_poses: bool) -> dict[str, Any]:
    return evaluate_walk(run, keep_poses=keep_poses)


def evaluate_walks(
    runs: Sequence[WalkRun], *, workers: int | None = 1, keep_poses: bool = True
) -> list[dict[str, Any]]:
    """:func:`evaluate_walk` on each run, in order; ``workers`` > 1 runs them in that many
    spawned processes (None: one per available core; :func:`cinav._parallel.run_tasks`).
    Each run is seeded, so the results are the same whatever ``workers`` is; only the
    measured seconds change."""
    from cinav._parallel import run_tasks

    tasks = [(_evaluate, (r, keep_poses)) for r in runs]
    # the longest first, so that the last worker is not left with a long one alone
    order = sorted(range(len(runs)), key=lambda i: -run_cost(runs[i]))
    return run_tasks(tasks, workers=workers, order=order)


#: rough seconds per frame of each row on one core (chapter 3's walks), to order the work
_ROW_COST = {"chow": 0.1, "chow-3d": 0.2, "es-p2pl+odometry": 0.12, "p2pl+odometry+walls": 0.2}


def run_cost(run: WalkRun) -> float:
    """A rough one-core cost of ``run`` in seconds (to start the longest work first)."""
    return sum(_ROW_COST.get(r, 0.05) for r in run.rows) * (run.max_frames or 270)


def merge_runs(results: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Join the results of several runs per walk and seed: ``"<walk>/<seed>"`` → one result
    whose ``rows`` hold every run's rows."""
    merged: dict[str, dict[str, Any]] = {}
    for r in results:
        key = f"{r['walk']}/{r['seed']}"
        if key in merged:
            merged[key]["rows"] |= r["rows"]
        else:
            merged[key] = dict(r) | {"rows": dict(r["rows"])}
    return merged


def thesis_claims(result: dict[str, Any], es_row: str = "es") -> dict[str, Any]:
    """The thesis's claims for its ES on one walk (see the module docstring).

    Returns
    -------
    dict: ``mean_ratio`` (ES mean / odometry mean; claim ≤ 1.5) and ``final_ratio`` (≤ 1),
    ``peers`` (the rows compared), ``best_peer`` and ``below_peers`` (ES mean below every
    peer's), ``worst_corner_deg`` (largest |heading error| after a corner; ≤ 10) and
    ``corners_ok``; each claim's boolean under ``mean_ok``, ``final_ok``, ``below_peers``,
    ``corners_ok``; None where a row is missing. Beside the claims, not one of them:
    ``worst_turn_deg`` (largest |turn error| over one corner) and ``turns_ok`` (≤ 10°), the
    per-corner reading of figure 3.8 (module docstring).
    """
    rows = result["rows"]
    odo, es = rows["odometry"], rows.get(es_row)
    if es is None:
        raise ConfigError(f"thesis_claims: no {es_row!r} row in this result")
    out: dict[str, Any] = {
        "mean_ratio": es["mean_error_m"] / odo["mean_error_m"],
        "final_ratio": es["final_error_m"] / odo["final_error_m"],
    }
    out["mean_ok"] = out["mean_ratio"] <= 1.5
    out["final_ok"] = out["final_ratio"] <= 1.0
    three_d = [f"{p}-3d" for p in PEERS]
    peers = three_d if all(p in rows for p in three_d) else [p for p in PEERS if p in rows]
    out["peers"] = peers
    if len(peers) == len(PEERS):
        best = min(peers, key=lambda p: rows[p]["mean_error_m"])
        out["best_peer"] = best
        out["below_peers"] = es["mean_error_m"] < rows[best]["mean_error_m"]
    else:
        out["best_peer"] = out["below_peers"] = None
    corners = es.get("corners") or []
    worst = max((abs(c["heading_error"]) for c in corners), default=None)
    out["worst_corner_deg"] = worst
    out["corners_ok"] = None if worst is None else worst <= CORNER_TOLERANCE_DEG
    worst_turn = max((abs(c["turn_error"]) for c in corners), default=None)
    out["worst_turn_deg"] = worst_turn
    out["turns_ok"] = None if worst_turn is None else worst_turn <= CORNER_TOLERANCE_DEG
    return out
