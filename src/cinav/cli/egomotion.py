"""``cinav egomotion``: ToF / depth egomotion (thesis chapter 3) and trajectory metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["egomotion_app", "register"]

egomotion_app = typer.Typer(
    name="egomotion",
    help="Egomotion from depth frames (thesis chapter 3) and trajectory evaluation.",
    no_args_is_help=True,
)


def _matrices_to_tum(matrices, timestamps):
    import numpy as np

    from cinav.io.trajectory import TumTrajectory, rotation_to_quaternion

    m = np.asarray(matrices, dtype=np.float64)
    q = rotation_to_quaternion(m[:, :3, :3]).reshape(-1, 4)
    return TumTrajectory(np.asarray(timestamps, dtype=np.float64), m[:, :3, 3].copy(), q)


def _tum_to_matrices(tr):
    import numpy as np

    from cinav.io.trajectory import quaternion_to_rotation

    M = np.tile(np.eye(4), (len(tr), 1, 1))
    M[:, :3, :3] = quaternion_to_rotation(tr.quaternions)
    M[:, :3, 3] = tr.positions
    return M


@egomotion_app.command("run")
def run(
    dataset: Annotated[
        Path, typer.Argument(help="A dataset folder cinav.datasets.open knows.", show_default=False)
    ],
    out: Annotated[Path, typer.Option("--out", help="Write the estimated trajectory (TUM).")],
    method: Annotated[str, typer.Option("--method", help="Registration method.")] = "p2pl",
    codebook: Annotated[int, typer.Option("--codebook", help="Neural Gas codevectors.")] = 100,
    stride: Annotated[int, typer.Option("--stride", help="Keep every N-th frame.")] = 1,
    grid: Annotated[str, typer.Option("--grid", help="native or sr3000 (depth images).")] = (
        "native"
    ),
    prior: Annotated[
        str, typer.Option("--prior", help="auto, none, constant-velocity or odometry.")
    ] = "auto",
    walls: Annotated[
        bool,
        typer.Option(
            "--walls",
            help="Fuse the heading with the walls' orientation modulo 90° (planar robots in "
            "rectangular rooms; cinav's, not the thesis's).",
        ),
    ] = False,
    smooth: Annotated[
        bool,
        typer.Option(
            "--smooth",
            help="With --walls: smooth the headings backwards once the run is over (offline).",
        ),
    ] = False,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", help="Use only the first N kept frames.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the codebooks and the ES.")] = 0,
    save_rrd: Annotated[
        Path | None, typer.Option("--save-rrd", help="Record a rerun .rrd (needs cinav[viz]).")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the run's summary and config here.")
    ] = None,
    frame: Annotated[
        str, typer.Option("--frame", help="Write the robot's or the camera's path: robot, camera.")
    ] = "robot",
    reference_out: Annotated[
        Path | None,
        typer.Option("--reference-out", help="Also write the data's reference path (TUM)."),
    ] = None,
) -> None:
    """Estimate the camera's (or robot's) path and write it as a TUM trajectory.

    Both trajectories start at the origin (the first kept frame), in metres; with a reference
    the summary line and the JSON give the errors of ``cinav egomotion evaluate``.
    """
    import numpy as np
    from rich.progress import Progress

    from cinav.datasets.depth_sequence import as_depth_sequence
    from cinav.egomotion.metrics import trajectory_errors
    from cinav.egomotion.pipeline import default_config, run_egomotion
    from cinav.errors import ConfigError
    from cinav.io import atomic_write_json, to_jsonable
    from cinav.io.trajectory import write_tum_trajectory

    if frame not in ("robot", "camera"):
        raise ConfigError(f"--frame must be robot or camera, got {frame!r}")
    if max_frames is not None and max_frames < 2:
        raise ConfigError(f"--max-frames must be ≥ 2, got {max_frames}")
    seq = as_depth_sequence(dataset, grid=grid, stride=stride)
    if smooth and not walls:
        raise ConfigError("--smooth: smooths the wall heading; give --walls too")
    if walls and not seq.planar:
        raise ConfigError(f"--walls: needs a planar robot's sequence; {dataset} is 6-DoF")
    cfg = default_config(
        seq.planar,
        method=method,
        codebook=codebook,
        prior=prior,
        seed=seed,
        manhattan=walls,
        manhattan_smooth=smooth,
    )
    n = len(seq) if max_frames is None else min(max_frames, len(seq))
    clouds = (seq.clouds[i] for i in range(n))
    odo = None if seq.odometry is None else seq.odometry[:n]
    rec = None
    if save_rrd is not None:
        from cinav.viz.rerun_log import EgomotionRecording

        rec = EgomotionRecording(save_rrd, name=f"cinav egomotion {seq.name}")
        clouds = rec.tee(clouds)
    with Progress(transient=True) as bar:
        task = bar.add_task(f"{method} on {seq.name}", total=n)
        res = run_egomotion(
            clouds,
            cfg,
            odometry=odo,
            planar=seq.planar,
            progress=lambda i: bar.update(task, completed=i + 1),
        )
    ts = seq.timestamps[:n]
    written = res.camera_matrices() if frame == "camera" else res.matrices
    path = write_tum_trajectory(
        out,
        ts,
        written[:, :3, 3],
        _matrices_to_tum(written, ts).quaternions,
        header=f"cinav egomotion run {seq.name} --method {method} --frame {frame} (estimate)",
    )
    summary = {
        "dataset": str(dataset),
        "frames": n,
        "method": method,
        "prior": res.prior,
        "walls": walls,
        "smooth": smooth,
        "dof": res.dof,
        "frames_per_second": res.frames_per_second,
        "degenerate_frames": int(res.degenerate.sum()),
        "trajectory": str(path),
    }
    if seq.reference is not None and np.isfinite(seq.reference[:n]).all():
        ref = np.linalg.inv(seq.reference[0]) @ seq.reference[:n]
        summary["errors"] = trajectory_errors(res.matrices, ref)
        if reference_out is not None:
            rq = _matrices_to_tum(ref, ts)
            write_tum_trajectory(
                reference_out,
                ts,
                rq.positions,
                rq.quaternions,
                header=f"reference of {seq.name} (first frame = origin)",
            )
    elif reference_out is not None:
        raise ConfigError(f"--reference-out: {dataset} has no reference trajectory")
    if rec is not None:
        rec.trajectory(res.matrices, seq.reference[:n] if seq.reference is not None else None)
        rec.close()
    if json_out is not None:
        atomic_write_json(json_out, to_jsonable(summary | {"config": res.as_dict()["config"]}))
    line = (
        f"{n} frames, {res.frames_per_second:.1f} frames/s, "
        f"{summary['degenerate_frames']} degenerate → {path}"
    )
    if "errors" in summary:
        e = summary["errors"]
        line += f"; ATE {e['ate_rmse_m'] * 1000:.1f} mm, final error {e['final_error_m']:.3f} m"
    typer.echo(line)


@egomotion_app.command("evaluate")
def evaluate(
    reference: Annotated[Path, typer.Option("--reference", help="Reference TUM trajectory.")],
    estimate: Annotated[Path, typer.Option("--estimate", help="Estimated TUM trajectory.")],
    planar: Annotated[
        bool, typer.Option("--planar", help="Compare x, y, yaw only (robot on the floor).")
    ] = False,
    align: Annotated[str, typer.Option("--align", help="ATE alignment: rigid, scale, none.")] = (
        "rigid"
    ),
    max_difference: Annotated[
        float, typer.Option("--max-difference", help="Timestamp association tolerance (s).")
    ] = 0.02,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the metrics here.")] = (
        None
    ),
) -> None:
    """ATE, RPE and the thesis's table-3.1 errors of an estimate against a reference.

    Frames are associated by timestamp; both trajectories are expressed relative to their
    first associated frame before the unaligned table-3.1 errors (mean, accumulated, final).
    """
    import numpy as np

    from cinav.datasets.tum import associate
    from cinav.egomotion.metrics import trajectory_errors
    from cinav.errors import ConfigError, DatasetError
    from cinav.io import atomic_write_json
    from cinav.io.trajectory import read_tum_trajectory

    if align not in ("rigid", "scale", "none"):
        raise ConfigError(f"--align must be rigid, scale or none, got {align!r}")
    ref = read_tum_trajectory(reference)
    est = read_tum_trajectory(estimate)
    idx = associate(est.timestamps, ref.timestamps, max_difference)
    keep = idx >= 0
    if keep.sum() < 2:
        raise DatasetError(
            f"{estimate}: fewer than 2 timestamps match {reference} within {max_difference} s"
        )
    E = _tum_to_matrices(est)[keep]
    R = _tum_to_matrices(ref)[idx[keep]]
    E = np.linalg.inv(E[0]) @ E
    R = np.linalg.inv(R[0]) @ R
    if planar:

        def flat(M):
            yaw = np.unwrap(np.arctan2(M[:, 1, 0], M[:, 0, 0]))
            return np.column_stack([M[:, 0, 3], M[:, 1, 3], yaw])

        errs = trajectory_errors(flat(E), flat(R), align=align)
    else:
        errs = trajectory_errors(E, R, align=align)
    errs = errs | {"associated_frames": int(keep.sum()), "planar": planar, "align": align}
    if json_out is not None:
        atomic_write_json(json_out, errs)
    typer.echo(
        f"{errs['associated_frames']} frames: ATE {errs['ate_rmse_m']:.4f} m, "
        f"RPE {errs['rpe_trans_m']:.4f} m / {errs['rpe_rot_deg']:.3f}°, "
        f"mean {errs['mean_error_m']:.4f} m, final {errs['final_error_m']:.4f} m"
    )


def register(app: typer.Typer) -> None:
    """Add ``cinav egomotion`` to the root app."""
    app.add_typer(egomotion_app, name="egomotion")
