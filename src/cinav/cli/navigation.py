"""``cinav navigate``: fuse odometry and egomotion, close loops, write paths and the map.

A thin wrapper over :func:`cinav.navigation.run.run_navigation`: it checks the dataset and the
output folder before any work, then writes into ``--out`` the TUM paths (``odometry.tum``,
``egomotion.tum``, ``fused.tum``, ``slam.tum``; ``reference.tum`` when the walk has exact
poses), the map (``map.npz``, :mod:`cinav.places.map_file` format v1), ``navigation.json``
(the figures, the closures and the config), ``config.json`` and ``plan.png`` (the paths and the
places on the plan); ``--save-rrd`` also logs them to a rerun recording.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

__all__ = ["navigate", "register", "write_outputs"]


def navigate(
    dataset: Annotated[Path, typer.Argument(help="A nav walk folder (cinav simulate nav-walk).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the paths and the map.")],
    filter: Annotated[str, typer.Option("--filter", help="ekf or pf.")] = "ekf",
    no_loops: Annotated[bool, typer.Option("--no-loops", help="No loop closures.")] = False,
    no_slam: Annotated[bool, typer.Option("--no-slam", help="Filters only (no GTSAM).")] = False,
    config: Annotated[
        Path | None, typer.Option("--config", help="A NavigationConfig file (YAML/JSON).")
    ] = None,
    save_rrd: Annotated[
        Path | None, typer.Option("--save-rrd", help="Also write a rerun recording.")
    ] = None,
) -> None:
    """Fuse odometry with egomotion (EKF or PF), build the pose graph, write paths and map."""
    from dataclasses import replace

    from cinav import datasets
    from cinav.config import load_config
    from cinav.errors import ConfigError
    from cinav.io.files import check_output
    from cinav.navigation.config import NavigationConfig
    from cinav.navigation.run import run_navigation

    cfg = load_config(config, NavigationConfig) if config else NavigationConfig()
    cfg = replace(cfg, filter=filter, slam=cfg.slam and not no_slam)
    if no_loops:
        cfg = replace(cfg, loop_min_score=1.0, loop_candidates=1)
    check_output(out, option="--out", inputs=[dataset], folder=True)
    if save_rrd is not None:
        check_output(save_rrd, option="--save-rrd", inputs=[dataset])
        _require_rerun()
    if cfg.slam:
        from cinav.navigation.slam import require_gtsam

        require_gtsam()
    from cinav.datasets.nav_walk import looks_like_nav_walk, read_nav_walk

    walk = read_nav_walk(dataset) if looks_like_nav_walk(dataset) else datasets.open(dataset)
    if not hasattr(walk, "cloud") or not hasattr(walk, "image"):
        raise ConfigError(f"{dataset}: navigate needs a nav walk (ToF + optical + odometry)")
    result = run_navigation(walk, cfg)
    summary = write_outputs(result, out, walk, source=str(dataset))
    if save_rrd is not None:
        _log_rerun(result, save_rrd)
    typer.echo(
        f"{len(result.fused)} frames, {len(result.place_frames)} places, "
        f"{summary['loops_accepted']} loop closures accepted of {summary['loops_verified']}; "
        f"written to {out}"
    )


def write_outputs(result, out: Path, walk=None, *, source: str = "") -> dict:
    """Write the paths (TUM), the map, the summary JSON, the config and the plan figure."""
    from cinav.config import save_config
    from cinav.egomotion.metrics import absolute_trajectory_error
    from cinav.geometry import yaw_to_quaternion
    from cinav.io import atomic_write_bytes, atomic_write_json
    from cinav.io.trajectory import write_tum_trajectory
    from cinav.navigation.mapping import navigation_map

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"odometry": result.odometry, "egomotion": result.egomotion, "fused": result.fused}
    if result.slam is not None:
        paths["slam"] = result.slam
    truth = None
    if walk is not None and getattr(walk, "true_poses", None) is not None:
        tp = np.asarray(walk.true_poses)
        truth = np.column_stack([tp[:, 0] / 1e3, tp[:, 1] / 1e3, np.radians(tp[:, 2])])
        paths["reference"] = truth
    t = np.arange(len(result.fused), dtype=np.float64)
    for name, p in paths.items():
        xyz = np.column_stack([p[:, 0], p[:, 1], np.zeros(len(p))])
        write_tum_trajectory(out / f"{name}.tum", t, xyz, yaw_to_quaternion(p[:, 2]))
    nav_map = navigation_map(result, source=source)
    nav_map.save(out / "map.npz")
    summary: dict = {
        "frames": len(result.fused),
        "places": len(result.place_frames),
        "loops_verified": len(result.loops),
        "loops_accepted": sum(lc.accepted for lc in result.loops),
        "seconds": result.seconds,
        "loops": [
            {
                "place_frame": lc.place_frame,
                "frame": lc.frame,
                "score": lc.score,
                "accepted": lc.accepted,
                "reason": lc.reason,
            }
            for lc in result.loops
        ],
    }
    if truth is not None:
        summary["ate_m"] = {
            k: absolute_trajectory_error(v[:, :2], truth[:, :2])
            for k, v in paths.items()
            if k != "reference"
        }
    atomic_write_json(out / "navigation.json", summary)
    save_config(out / "config.json", result.config)
    plan = getattr(walk, "start_pose_in_plan", None) if walk is not None else None
    from cinav.viz.navigation import plan_png

    atomic_write_bytes(out / "plan.png", plan_png(result, paths, plan))
    return summary


def _require_rerun():
    from cinav.errors import ConfigError

    try:
        import rerun  # noqa: F401
    except ImportError:
        raise ConfigError("--save-rrd needs rerun: pip install 'cinav[viz]' (rerun-sdk)") from None


def _log_rerun(result, path: Path) -> None:
    """The paths, the places and the loop edges as a rerun recording."""
    import rerun as rr

    rec = rr.RecordingStream("cinav_navigate")
    for name in ("odometry", "egomotion", "fused", "slam"):
        p = getattr(result, name)
        if p is not None:
            rec.log(f"paths/{name}", rr.LineStrips2D([p[:, :2]]))
    best = result.slam if result.slam is not None else result.fused
    rec.log("places", rr.Points2D(best[result.place_frames, :2]))
    loops = [best[[lc.place_frame, lc.frame], :2] for lc in result.loops if lc.accepted]
    if loops:
        rec.log("loops", rr.LineStrips2D(loops))
    rec.save(str(path))


def register(app: typer.Typer) -> None:
    """Add ``cinav navigate`` to the ``cinav`` app."""
    app.command("navigate")(navigate)
