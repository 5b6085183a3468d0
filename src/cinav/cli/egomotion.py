"""``cinav egomotion``: ToF / depth egomotion (thesis chapter 3) and trajectory metrics."""

from __future__ import annotations

from collections.abc import Mapping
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
    """Kept for one release: :func:`cinav.io.trajectory.matrices_to_tum`."""
    from cinav.io.trajectory import matrices_to_tum

    return matrices_to_tum(matrices, timestamps)


def _tum_to_matrices(tr):
    """Kept for one release: :func:`cinav.io.trajectory.tum_to_matrices`."""
    from cinav.io.trajectory import tum_to_matrices

    return tum_to_matrices(tr)


_CLI_DEFAULTS = {"method": "p2pl"}  # the command's default method (the library's is the ES)


@egomotion_app.command("run")
def run(
    dataset: Annotated[
        Path, typer.Argument(help="A dataset folder cinav.datasets.open knows.", show_default=False)
    ],
    out: Annotated[Path, typer.Option("--out", help="Write the estimated trajectory (TUM).")],
    config_file: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="A YAML or JSON config (the <out>.config.yaml a run writes repeats it); "
            "options given here override it.",
        ),
    ] = None,
    method: Annotated[
        str | None, typer.Option("--method", help="Registration method. [default: p2pl]")
    ] = None,
    codebook: Annotated[
        int | None, typer.Option("--codebook", help="Neural Gas codevectors. [default: 100]")
    ] = None,
    codebook_kind: Annotated[
        str | None,
        typer.Option(
            "--codebook-kind",
            help="ng (Neural Gas, the thesis's) or som (a Self-Organising Map). [default: ng]",
        ),
    ] = None,
    stride: Annotated[
        int | None, typer.Option("--stride", help="Keep every N-th frame. [default: 1]")
    ] = None,
    grid: Annotated[
        str | None,
        typer.Option("--grid", help="native or sr3000 (depth images). [default: native]"),
    ] = None,
    prior: Annotated[
        str | None,
        typer.Option("--prior", help="auto, none, constant-velocity or odometry. [default: auto]"),
    ] = None,
    walls: Annotated[
        bool | None,
        typer.Option(
            "--walls",
            help="Fuse the heading with the walls' orientation modulo 90° (planar robots in "
            "rectangular rooms; cinav's, not the thesis's).",
            show_default=False,
        ),
    ] = None,
    smooth: Annotated[
        bool | None,
        typer.Option(
            "--smooth",
            help="With --walls: smooth the headings backwards once the run is over (offline).",
            show_default=False,
        ),
    ] = None,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", help="Use only the first N kept frames.")
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Seed of the codebooks and the ES. [default: 0]")
    ] = None,
    save_rrd: Annotated[
        Path | None, typer.Option("--save-rrd", help="Record a rerun .rrd (needs cinav[viz]).")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the run's summary and config here.")
    ] = None,
    frame: Annotated[
        str | None,
        typer.Option(
            "--frame",
            help="Write the robot's or the camera's path: robot, camera. [default: robot]",
        ),
    ] = None,
    reference_out: Annotated[
        Path | None,
        typer.Option("--reference-out", help="Also write the data's reference path (TUM)."),
    ] = None,
) -> None:
    """Estimate the camera's (or robot's) path and write it as a TUM trajectory.

    Both trajectories start at the origin (the first kept frame), in metres; with a reference
    the summary line and the JSON give the errors of ``cinav egomotion evaluate``. The
    resolved config is written beside the estimate (``<out>.config.yaml``); ``--config`` of
    that file repeats the run.
    """
    from rich.progress import Progress

    from cinav.config import read_mapping
    from cinav.egomotion.run import run_dataset

    explicit = {
        "method": method,
        "codebook": codebook,
        "codebook_kind": codebook_kind,
        "prior": prior,
        "seed": seed,
        "manhattan": walls,
        "manhattan_smooth": smooth,
        "grid": grid,
        "stride": stride,
        "max_frames": max_frames,
        "frame": frame,
    }
    layers: list[Mapping[str, object]] = [_CLI_DEFAULTS]
    if config_file is not None:
        layers.append(read_mapping(config_file))
    layers.append({k: v for k, v in explicit.items() if v is not None})
    with Progress(transient=True) as bar:
        task = bar.add_task(f"egomotion on {dataset.name}", total=None)
        run_ = run_dataset(
            dataset,
            layers,
            out,
            reference_out=reference_out,
            summary_out=json_out,
            save_rrd=save_rrd,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )
    s = run_.summary
    line = (
        f"{s['frames']} frames, {s['frames_per_second']:.1f} frames/s, "
        f"{s['degenerate_frames']} degenerate → {run_.trajectory}"
    )
    if run_.errors is not None:
        e = run_.errors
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

    from cinav.datasets.tum import associate
    from cinav.egomotion.metrics import trajectory_errors
    from cinav.errors import ConfigError, DatasetError
    from cinav.geometry import planar_path, relative_to_first
    from cinav.io import atomic_write_json
    from cinav.io.files import check_outputs
    from cinav.io.trajectory import read_tum_trajectory, tum_to_matrices

    if align not in ("rigid", "scale", "none"):
        raise ConfigError(f"--align must be rigid, scale or none, got {align!r}")
    check_outputs({"--json": json_out}, inputs=[reference, estimate])  # before the work
    ref = read_tum_trajectory(reference)
    est = read_tum_trajectory(estimate)
    idx = associate(est.timestamps, ref.timestamps, max_difference)
    keep = idx >= 0
    if keep.sum() < 2:
        raise DatasetError(
            f"{estimate}: fewer than 2 timestamps match {reference} within {max_difference} s"
        )
    E = relative_to_first(tum_to_matrices(est)[keep])
    R = relative_to_first(tum_to_matrices(ref)[idx[keep]])
    if planar:
        errs = trajectory_errors(planar_path(E), planar_path(R), align=align)
    else:
        errs = trajectory_errors(E, R, align=align)
    summary = errs | {"associated_frames": int(keep.sum()), "planar": planar, "align": align}
    if json_out is not None:
        atomic_write_json(json_out, summary)
    typer.echo(
        f"{summary['associated_frames']} frames: ATE {summary['ate_rmse_m']:.4f} m, "
        f"RPE {summary['rpe_trans_m']:.4f} m / {summary['rpe_rot_deg']:.3f}°, "
        f"mean {summary['mean_error_m']:.4f} m, final {summary['final_error_m']:.4f} m"
    )


def register(app: typer.Typer) -> None:
    """Add ``cinav egomotion`` to the root app."""
    app.add_typer(egomotion_app, name="egomotion")
