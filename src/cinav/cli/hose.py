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


@hose_app.command("simulate")
def simulate(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (created if missing): summary.json, episodes.json, config.yaml.",
        ),
    ],
    episodes: Annotated[int, typer.Option("--episodes", "-n", help="Episodes (≥ 1).")] = 10,
    seed: Annotated[int, typer.Option("--seed", help="Base seed (≥ 0).")] = 0,
    config_file: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="EpisodeConfig as YAML or JSON (e.g. a run's config.yaml); the options below "
            "override its fields.",
        ),
    ] = None,
    video: Annotated[
        bool, typer.Option("--video", help="Also write episode_000.gif with the overlays.")
    ] = False,
    physics: Annotated[
        str | None, typer.Option("--physics", help="Field physics: default or mujoco.")
    ] = None,
    renderer: Annotated[
        str | None, typer.Option("--renderer", help="Field renderer: default or mujoco.")
    ] = None,
    loss: Annotated[
        float | None, typer.Option("--loss", help="Field loss: radio packet loss in [0, 1].")
    ] = None,
    time_limit: Annotated[
        float | None,
        typer.Option("--time-limit", help="Field time_limit_s: simulated seconds per episode."),
    ] = None,
) -> None:
    """Run episodes from random starts (4.2.1) and write their metrics and a summary.

    Episode k runs with seed (SEED, k): ``run_episode(config, (seed, k))`` repeats it. The
    resolved config is written as config.yaml; ``--config OUT/config.yaml`` with the same
    ``--episodes`` and ``--seed`` repeats the run.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from cinav.config import load_config, save_config
    from cinav.errors import ConfigError
    from cinav.hose.episode import EpisodeConfig, check_episode_budget, run_episodes
    from cinav.io import atomic_write_bytes, atomic_write_json, to_jsonable
    from cinav.viz.hose import episode_gif

    fields = {"physics": physics, "renderer": renderer, "loss": loss, "time_limit_s": time_limit}
    overrides = {k: v for k, v in fields.items() if v is not None}
    if config_file is not None:
        config = load_config(config_file, EpisodeConfig, **overrides)
    else:
        config = EpisodeConfig.from_dict(overrides, name="options")
    if isinstance(episodes, bool) or episodes < 1:
        raise ConfigError(f"--episodes: expected an integer >= 1, got {episodes}")
    if seed < 0:
        raise ConfigError(f"--seed: expected an integer >= 0, got {seed}")
    check_episode_budget(episodes, config.time_limit_s)
    _check_out(out, config_file, video)

    with Progress(
        TextColumn("episodes"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}")
    ) as bar:
        task = bar.add_task("episodes", total=max(episodes, 0), last="")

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
    out.mkdir(parents=True, exist_ok=True)
    recorded = summary.pop("recorded", {})
    records = summary.pop("records")
    config_path = save_config(out / "config.yaml", config)
    atomic_write_json(out / "episodes.json", to_jsonable({"seed": seed, "episodes": records}))
    atomic_write_json(out / "summary.json", to_jsonable(summary))
    typer.echo(
        f"{summary['episodes']} episodes, seed {seed}: "
        f"goal reached {summary['goal_reached_rate']:.0%}"
        f", loops in {summary['loops']}, curvature error {summary['curvature_error_mean']:.4f}"
        f", {summary['realtime_factor']:.1f}× real time"
    )
    typer.echo(f"wrote {out / 'summary.json'}, {out / 'episodes.json'} and {config_path}")
    if video:
        path = atomic_write_bytes(out / "episode_000.gif", episode_gif(recorded[0]))
        typer.echo(f"wrote {path}")


OUTPUT_FILES = ("config.yaml", "episodes.json", "summary.json")


def _check_out(out: Path, config_file: Path | None, video: bool) -> None:
    """The output folder and the files written in it, checked before any episode runs.

    The folder may exist (it is created if missing, its parent must be writable); none of
    the files written there may be a folder or the ``--config`` input.
    """
    from cinav.io.files import check_output

    check_output(out, option="--out", folder=True)
    inputs = [config_file] if config_file is not None else []
    names = OUTPUT_FILES + (("episode_000.gif",) if video else ())
    if out.is_dir():  # a new folder holds no input and no folder of those names
        for name in names:
            check_output(out / name, option="--out", inputs=inputs)


def register(app: typer.Typer) -> None:
    """Add the ``hose`` group to the ``cinav`` app."""
    app.add_typer(hose_app, name="hose")
