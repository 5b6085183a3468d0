"""``cinav reproduce``: run the thesis's experiments; write results.json, summary.md, index.html.

While the chapters run, a :mod:`rich` progress bar (spinner, the chapters running, a bar
over the chapters, elapsed time) sits under one ``ok``/``failed`` line per finished chapter.
When stdout is not a terminal (a log file, a pipe, a test) the bar is not drawn; a
``running`` line per chapter takes its place, so the log still says which chapter hung.

The command resolves the data root (``--data``, else
:func:`cinav.datasets.shared.default_data_dir`) and passes it down; nothing below it reads
the environment. Ctrl-C and SIGTERM (which :func:`cinav.cli.main` turns into an exception)
stop the run: the running chapters unwind and the finished ones stay on disk.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress, TaskID

    from cinav.report import ChapterRun, ReproduceResult

__all__ = ["register", "reproduce"]


def reproduce(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (created if missing); results.json, summary.md and "
            "index.html go here.",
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
            help="Folder of the optional real data (holding places/gardens_point_walking, "
            "tof/...); default $CINAV_SHARED_DATA, else ../shared/data if it exists. "
            "Recorded in results.json.",
            file_okay=False,
            dir_okay=True,
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs",
            "-j",
            min=1,
            help="Chapters to run at once, each in its own process (default: the number of "
            "CPU cores); 1 runs them one after another in this process.",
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
    from cinav.datasets.shared import default_data_dir
    from cinav.errors import ConfigError
    from cinav.io.files import check_output
    from cinav.report.reproduce import run_reproduce

    if data is None:
        data = default_data_dir()
    elif not os.path.isdir(data):  # isdir never raises; a name too long is no folder either
        raise ConfigError(f"--data {data}: no such folder")
    check_output(out, option="--out", folder=True)  # before any chapter runs
    if out.is_dir():
        for name in ("results.json", "summary.md", "index.html"):
            check_output(out / name, option="--out")
    names = None
    if only:
        names = [name.strip() for item in only for name in item.split(",") if name.strip()]
    console = _console()
    with _ChapterProgress(console, total=_count_selected(names)) as progress:
        result = run_reproduce(
            out,
            seed=seed,
            quick=quick,
            data_dir=data,
            jobs=jobs if jobs is not None else (os.cpu_count() or 1),
            only=names,
            progress=progress,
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


def _count_selected(names: list[str] | None) -> int | None:
    """How many chapters the run will take (``None`` if unknown: the bar then pulses)."""
    from cinav.report import reproduce as reproduce_mod

    if names is None:
        return len(reproduce_mod.CHAPTERS)
    # Unknown names make run_reproduce raise before the first chapter, so no bar is drawn.
    return len(dict.fromkeys(names)) or None


class _ChapterProgress:
    """The ``progress`` callback of :func:`~cinav.report.run_reproduce`, drawn with rich.

    Parameters
    ----------
    console : rich.console.Console
        Where the bar and the per-chapter lines go (stdout).
    total : int or None
        Number of chapters, for the bar.
    """

    def __init__(self, console: Console, *, total: int | None) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
        )

        self.console = console
        self.progress: Progress = Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=console,
            transient=True,  # the bar goes when the run ends; the ok/failed lines stay
        )
        self.task: TaskID = self.progress.add_task("starting", total=total)
        self.running: list[str] = []  # several at once with --jobs

    def __enter__(self) -> _ChapterProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.progress.live.is_started:
            self.progress.stop()

    def __call__(self, run: ChapterRun) -> None:
        from rich.markup import escape

        name = f"[bold]{escape(run.name)}[/bold]"
        if run.status == "running":
            self.running.append(run.name)
            live = self.progress.live.is_started
            self.progress.update(self.task, description=self._running_text(), refresh=live)
            if not self.console.is_terminal:
                # No live display in a file or pipe (rich would only add blank lines there).
                self.console.print(f"{name}: running ...")
            elif not self.progress.live.is_started:
                # Started on the first chapter, so a run refused up front draws nothing.
                self.progress.start()
            return
        if run.status == "ok":
            self.console.print(f"{name}: [green]ok[/green] ({run.elapsed_s:.1f} s)")
        else:
            self.console.print(f"{name}: [red]failed[/red]: {escape(run.error or '')}")
        if run.name in self.running:
            self.running.remove(run.name)
        # redrawn now, not at the next tick: a chapter of milliseconds still shows on the bar
        self.progress.update(
            self.task,
            advance=1,
            description=self._running_text() if self.running else f"{name}: {run.status}",
            refresh=self.progress.live.is_started,
        )

    def _running_text(self) -> str:
        from rich.markup import escape

        return ", ".join(f"[bold]{escape(n)}[/bold]" for n in self.running) + ": running"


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
    console.print(f"report:  {escape(str(result.index_path))}")
