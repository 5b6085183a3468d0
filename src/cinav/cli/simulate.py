"""``cinav simulate``: write simulated datasets (the optical walks of thesis appendix D)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from cinav.simulate.optical_walk import TravelSummary

__all__ = ["optical_walk", "register", "simulate_app"]

simulate_app = typer.Typer(
    name="simulate",
    help="Write simulated datasets with exact ground truth.",
    no_args_is_help=True,
)


@simulate_app.command("optical-walk")
def optical_walk(
    walk: Annotated[int, typer.Option("--walk", "-w", help="Walk of thesis D.3: 1..5.")],
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Walk folder (created if missing): travels 01, 02, … and walk.json.",
            file_okay=False,
            dir_okay=True,
        ),
    ],
    travels: Annotated[int, typer.Option("--travels", help="Number of travels: 1..6.")] = 6,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the travels (≥ 0).")] = 0,
    max_frames: Annotated[
        int | None,
        typer.Option("--max-frames", help="Keep only the first N frames of each travel."),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace existing travel folders.")
    ] = False,
) -> None:
    """Simulate a walk of the thesis's optical datasets and write it in their format.

    Each travel folder holds imagen_0001.bmp … (628×242, 8-bit grey), posiciones.txt (the
    odometry) and poses_true.txt (the exact poses), both in the travel's start frame.
    """
    from cinav.simulate.optical_walk import simulate_walk

    # simulate_walk checks its arguments before it writes anything
    result = simulate_walk(
        walk,
        out,
        travels=travels,
        seed=seed,
        max_frames=max_frames,
        overwrite=overwrite,
        progress=_progress,
    )
    typer.echo(
        f"walk {result.walk:02d} ({result.name}), seed {result.seed}: "
        f"{len(result.travels)} travels, {result.total_frames} frames in {result.out_dir}"
    )
    typer.echo(f"metadata: {result.metadata_path}")


def _progress(t: TravelSummary) -> None:
    typer.echo(
        f"  {t.folder.name}: {t.frames} frames, {t.length_m:.1f} m, odometry off by "
        f"{t.final_odometry_error_mm / 1000:.2f} m at the end ({t.seconds:.1f} s)"
    )


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` group to the ``cinav`` app."""
    app.add_typer(simulate_app, name="simulate")


@simulate_app.command("tof-walk")
def tof_walk(
    room: Annotated[str, typer.Option("--room", help="Room of thesis E.1: 125, 126 or empty.")],
    path: Annotated[str, typer.Option("--path", help="Walk of E.1: cw, ccw or zz.")],
    out: Annotated[
        Path,
        typer.Option("--out", "-o", help="Walk folder to write (format of E.2 + walk.json)."),
    ],
    seed: Annotated[int, typer.Option("--seed", help="Seed of the walk (≥ 0).")] = 0,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", help="Keep only the first N frames.")
    ] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace the folder.")] = False,
    profile: Annotated[
        str,
        typer.Option(
            "--profile",
            help="thesis: frames and odometry as the thesis recorded them (chapter 3's walks); "
            "dense: a frame every 116 mm of path, the walks before the profiles.",
        ),
    ] = "dense",
) -> None:
    """Simulate a ToF walk of appendix E (SR-3000 on the Pioneer) and write it."""
    from cinav.errors import ConfigError
    from cinav.simulate.tof_walk import simulate_tof_walk

    if seed < 0:
        raise ConfigError(f"--seed must be ≥ 0, got {seed}")
    if max_frames is not None and max_frames < 1:
        raise ConfigError(f"--max-frames must be ≥ 1, got {max_frames}")
    folder = simulate_tof_walk(
        room, path, out, seed, max_frames, overwrite=overwrite, profile=profile
    )
    typer.echo(f"room {room}, path {path}, seed {seed}, profile {profile}: written to {folder}")


@simulate_app.command("nav-walk")
def nav_walk(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Folder: tof/ (E.2), optical/ (D.2), nav_walk.json.")
    ],
    floor: Annotated[int, typer.Option("--floor", help="Floor of the building: 3.")] = 3,
    route: Annotated[
        str, typer.Option("--route", help="loop, figure8 or out-and-back (they revisit places).")
    ] = "loop",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the walk (≥ 0).")] = 0,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", help="Keep only the first N frames.")
    ] = None,
    spacing: Annotated[
        float, typer.Option("--spacing", help="Travel between frames (m).")
    ] = 0.1163,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace the folder.")] = False,
) -> None:
    """Simulate a joint walk (C.4.2): ToF frame, optical image and odometry at every frame."""
    from cinav.simulate.nav_walk import NavWalkConfig, simulate_nav_walk

    cfg = NavWalkConfig(frame_spacing_m=spacing)
    folder = simulate_nav_walk(out, floor, route, seed, max_frames, overwrite, cfg)
    typer.echo(f"floor {floor}, route {route}, seed {seed}: written to {folder}")
