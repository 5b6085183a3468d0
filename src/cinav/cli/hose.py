"""``cinav hose``: closed-loop episodes of the linked multi-robot hose transport (chapter 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["hose_app", "register", "replay", "simulate", "station"]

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


_STATION_HINT = "install the station's web stack: pip install 'cinav[station]'"


def _station_modules():
    """The station package and its FastAPI front, or a one-line error naming the extra."""
    from cinav.errors import ConfigError

    try:
        from cinav.hose.station import app as station_app
        from cinav.hose.station import core
    except ImportError as exc:
        raise ConfigError(f"cinav hose station needs FastAPI, uvicorn and pydantic ({exc}); "
                          f"{_STATION_HINT}") from None  # fmt: skip
    return core, station_app


def _token(host: str, token: str | None) -> str | None:
    """A token for a non-loopback ``--host`` (printed with the address); None on loopback."""
    import ipaddress
    import secrets

    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = host == "localhost"
    if loopback:
        return token
    return token or secrets.token_urlsafe(24)


@hose_app.command("station")
def station(
    sim: Annotated[
        bool, typer.Option("--sim", help="Run on the simulator with its rendered camera.")
    ] = False,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the simulator (--sim).")] = 0,
    camera: Annotated[
        str | None,
        typer.Option(
            "--camera",
            help="Real global camera: a device index (0), a URL or a video file (OpenCV).",
        ),
    ] = None,
    serial: Annotated[
        str | None,
        typer.Option("--serial", help="The radio's serial port (/dev/ttyUSB0, COM3) or loop://."),
    ] = None,
    host: Annotated[
        str, typer.Option("--host", help="Address to listen on; other than loopback needs a token.")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on.")] = 8765,
    token: Annotated[
        str | None,
        typer.Option("--token", help="Token to require (default: random off loopback)."),
    ] = None,
    config_file: Annotated[
        Path | None, typer.Option("--config", help="EpisodeConfig as YAML or JSON.")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Folder for the recordings (session-<time>/).")
    ] = Path("station"),
    record: Annotated[
        bool, typer.Option("--record", help="Record from the start (MP4 and the JSON-lines log).")
    ] = False,
) -> None:
    """The hose control station (thesis C.4.3, figure C.18): a live local web page.

    ``--sim`` runs the simulator; ``--camera … --serial …`` the real rig (OpenCV camera, SR1
    robots through the C.1 radio protocol). Prints the page's address and serves until Ctrl-C;
    then the robots get a stop command and the recordings are closed.
    """
    from cinav.config import load_config
    from cinav.errors import ConfigError
    from cinav.hose.loop import EpisodeConfig, FrameLoop, HoseLoop, RigLoop

    core, station_app = _station_modules()
    if sim == (camera is not None or serial is not None):
        raise ConfigError("expected either --sim or both --camera and --serial")
    if not sim and (camera is None or serial is None):
        raise ConfigError("the real rig needs both --camera and --serial")
    if seed < 0:
        raise ConfigError(f"--seed: expected an integer >= 0, got {seed}")
    config = load_config(config_file, EpisodeConfig) if config_file else EpisodeConfig()
    key = _token(host, token)
    station_app.check_port(host, port)
    from cinav.io.files import check_output

    check_output(out, option="--out", folder=True)
    loop: FrameLoop
    if sim:
        loop = HoseLoop(config, seed)
        mode = "sim"
    else:
        from cinav.hose.radio import SerialLink
        from cinav.hose.station.sources import open_source

        source = open_source(str(camera))
        try:
            link = SerialLink.open(str(serial))
        except Exception as exc:  # pyserial's errors: a port that is not there, busy, …
            source.close()
            raise ConfigError(f"--serial: cannot open {serial} ({exc})") from None
        loop = RigLoop(source, link, config, monitor=str(serial).startswith("loop://"))
        mode = "rig"
    st = core.Station(loop, mode=mode, out_dir=out, record=("mp4",) if record else None)
    station_app.serve(st, host=host, port=port, token=key, echo=typer.echo)


@hose_app.command("replay")
def replay(
    log: Annotated[Path, typer.Argument(help="A session log (session.jsonl) of the station.")],
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on.")] = 8765,
    token: Annotated[str | None, typer.Option("--token", help="Token to require.")] = None,
) -> None:
    """Play a recorded station session back on the station's page (start, pause, step, reset).

    Frames come from the MP4 beside the log, else they are rendered again from the logged
    simulator state.
    """
    core, station_app = _station_modules()
    from cinav.hose.station.recording import ReplayLoop

    loop = ReplayLoop(log)
    key = _token(host, token)
    station_app.check_port(host, port)
    st = core.Station(loop, mode="replay")
    station_app.serve(st, host=host, port=port, token=key, echo=typer.echo)


def register(app: typer.Typer) -> None:
    """Add the ``hose`` group to the ``cinav`` app."""
    app.add_typer(hose_app, name="hose")
