"""``cinav hose``: closed-loop episodes of the linked multi-robot hose transport (chapter 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["hose_app", "register", "simulate"]

hose_app = typer.Typer(
    name="hose",
    help="Vision-controlled linked multi-robot hose transport (thesis chapter 4).",
    no_args_is_help=True,
)

BACKENDS = ("default", "mujoco")


@hose_app.command("simulate")
def simulate(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (created if missing): summary.json, episodes.json.",
        ),
    ],
    episodes: Annotated[int, typer.Option("--episodes", "-n", help="Episodes (≥ 1).")] = 10,
    seed: Annotated[int, typer.Option("--seed", help="Base seed (≥ 0).")] = 0,
    video: Annotated[
        bool, typer.Option("--video", help="Also write episode_000.gif with the overlays.")
    ] = False,
    physics: Annotated[str, typer.Option("--physics", help="default or mujoco.")] = "default",
    renderer: Annotated[str, typer.Option("--renderer", help="default or mujoco.")] = "default",
    loss: Annotated[float, typer.Option("--loss", help="Radio packet loss in [0, 1].")] = 0.0,
    time_limit: Annotated[
        float, typer.Option("--time-limit", help="Seconds of simulated time per episode.")
    ] = 180.0,
) -> None:
    """Run episodes from random starts (4.2.1) and write their metrics and a summary.

    Episode k runs with seed (SEED, k): ``run_episode(config, (seed, k))`` repeats it.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from cinav.errors import ConfigError
    from cinav.hose.episode import EpisodeConfig, episode_gif, run_episodes
    from cinav.io import atomic_write_bytes, atomic_write_json, to_jsonable

    if episodes < 1:
        raise ConfigError(f"--episodes must be ≥ 1, got {episodes}")
    if seed < 0:
        raise ConfigError(f"--seed must be ≥ 0, got {seed}")
    for name, value in (("--physics", physics), ("--renderer", renderer)):
        if value not in BACKENDS:
            raise ConfigError(f"{name} must be one of {', '.join(BACKENDS)}, got {value!r}")
    if not 0.0 <= loss <= 1.0:
        raise ConfigError(f"--loss must be a probability in [0, 1], got {loss}")
    if not time_limit > 0:
        raise ConfigError(f"--time-limit must be > 0 s, got {time_limit}")
    config = EpisodeConfig(physics=physics, renderer=renderer, loss=loss, time_limit_s=time_limit)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)

    with Progress(
        TextColumn("episodes"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}")
    ) as bar:
        task = bar.add_task("episodes", total=episodes, last="")

        def progress(k: int, res) -> None:
            bar.update(
                task,
                advance=1,
                last=f"#{k}: {res.end_reason} at {res.sim_time_s:.1f} s"
                + (", loop" if res.loops else ""),
            )

        summary = run_episodes(
            config, episodes, seed, progress=progress, record=(0,) if video else ()
        )
    recorded = summary.pop("recorded", {})
    records = summary.pop("records")
    atomic_write_json(out / "episodes.json", to_jsonable({"seed": seed, "episodes": records}))
    atomic_write_json(out / "summary.json", to_jsonable(summary))
    typer.echo(
        f"{summary['episodes']} episodes, seed {seed}: "
        f"goal reached {summary['goal_reached_rate']:.0%}"
        f", loops in {summary['loops']}, curvature error {summary['curvature_error_mean']:.4f}"
        f", {summary['realtime_factor']:.1f}× real time"
    )
    typer.echo(f"wrote {out / 'summary.json'} and {out / 'episodes.json'}")
    if video:
        path = atomic_write_bytes(out / "episode_000.gif", episode_gif(recorded[0]))
        typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    """Add the ``hose`` group to the ``cinav`` app."""
    app.add_typer(hose_app, name="hose")
