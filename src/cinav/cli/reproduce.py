"""``cinav reproduce``: run the thesis's experiments and write results.json and summary.md."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from rich.console import Console

    from cinav.report import ChapterRun, ReproduceResult

__all__ = ["register", "reproduce"]


def reproduce(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (created if missing); results.json and summary.md go here.",
            file_okay=False,
            dir_okay=True,
        ),
    ],
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="Random seed passed to every chapter.")
    ] = 0,
    quick: Annotated[
        bool,
        typer.Option("--quick", help="Small sizes: seconds instead of minutes (smoke test)."),
    ] = False,
    data: Annotated[
        Path | None,
        typer.Option(
            "--data",
            help="Folder of the optional real data (holding places/gardens_point_walking); "
            "default $CINAV_SHARED_DATA or ../shared/data.",
        ),
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option(
            "--only",
            metavar="NAME",
            help="Run only this chapter; repeat or separate with commas for several.",
        ),
    ] = None,
) -> None:
    """Run the thesis's experiments chapter by chapter and save every number.

    Exits 1 if any chapter failed; the others still run and are saved.
    """
    from cinav.report.reproduce import run_reproduce

    if data is not None:
        import os

        from cinav.errors import ConfigError

        if not data.is_dir():
            raise ConfigError(f"--data {data}: no such folder")
        os.environ["CINAV_SHARED_DATA"] = str(data.resolve())  # read by cinav.datasets.shared
    names = None
    if only:
        names = [name.strip() for item in only for name in item.split(",") if name.strip()]
    console = _console()
    result = run_reproduce(
        out, seed=seed, quick=quick, only=names, progress=lambda run: _progress(console, run)
    )
    _print_summary(console, result)
    if result.failed:
        typer.echo(
            f"cinav: error: {len(result.failed)} chapter(s) failed: {', '.join(result.failed)}"
            f" (details in {result.summary_path})",
            err=True,
        )
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add ``reproduce`` to the ``cinav`` app."""
    app.command("reproduce")(reproduce)


def _console() -> Console:
    from rich.console import Console

    return Console(highlight=False)


def _progress(console: Console, run: ChapterRun) -> None:
    from rich.markup import escape

    name = f"[bold]{escape(run.name)}[/bold]"
    if run.status == "running":
        console.print(f"{name}: running ...")
    elif run.status == "ok":
        console.print(f"{name}: [green]ok[/green] ({run.elapsed_s:.1f} s)")
    else:
        console.print(f"{name}: [red]failed[/red]: {escape(run.error or '')}")


def _print_summary(console: Console, result: ReproduceResult) -> None:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"cinav reproduce (seed {result.seed}{', quick' if result.quick else ''})")
    table.add_column("chapter")
    table.add_column("title")
    table.add_column("status")
    table.add_column("seconds", justify="right")
    table.add_column("results", overflow="fold")
    for run in result.chapters.values():
        status = "[green]ok[/green]" if run.status == "ok" else f"[red]{run.status}[/red]"
        seconds = "" if run.elapsed_s is None else f"{run.elapsed_s:.1f}"
        where = "" if run.folder is None else f"{run.name}/results.json"
        table.add_row(escape(run.name), escape(run.title), status, seconds, escape(where))
    console.print(table)
    console.print(f"results: {escape(str(result.results_path))}")
    console.print(f"summary: {escape(str(result.summary_path))}")
