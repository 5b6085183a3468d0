"""``cinav sweep``: grids over the thesis's parameters on Dask distributed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register", "sweep"]


def sweep(
    spec: Annotated[
        Path,
        typer.Argument(
            help="Sweep spec (YAML: experiment, grid, fixed, quick); OUT/spec.yaml of a run "
            "is one and repeats it."
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out", "-o", help="Output folder (created if missing): results.csv, spec.yaml."
        ),
    ],
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="Address of a running Dask scheduler (tcp://HOST:PORT)."),
    ] = None,
    workers: Annotated[
        int,
        typer.Option("--workers", "-n", help="Local workers (1 thread each) without --scheduler."),
    ] = 2,
    wait: Annotated[
        float,
        typer.Option(
            "--wait", help="Seconds to wait for the scheduler to answer and a worker to join."
        ),
    ] = 30.0,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="YAML/JSON mapping of experiment parameters, merged under the spec's "
            "fixed: values (the spec's grid and fixed win).",
        ),
    ] = None,
) -> None:
    """Run every cell of SPEC not yet in OUT/results.csv (failed cells are retried).

    Rows are written as cells finish; an interrupted run keeps every finished cell, and
    running the same command again does the rest. OUT/spec.yaml is the resolved spec (every
    parameter's value, the --config values among the fixed ones): ``cinav sweep
    OUT/spec.yaml --out OUT2`` repeats the run.
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    from cinav.sweep import load_spec, run_sweep

    loaded = load_spec(spec, config=config)
    with Progress(
        TextColumn("cells"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[last]}"),
        transient=False,
    ) as bar:
        task = bar.add_task("cells", total=None, last="")

        def progress(done: int, total: int, row) -> None:
            if row is None:
                bar.update(task, total=total, completed=0)
                return
            last = f"{row['key'][:8]} {row['status']} in {row['elapsed_s']:.1f} s"
            bar.update(task, completed=done, last=last)

        res = run_sweep(
            loaded,
            out,
            scheduler=scheduler,
            n_workers=workers,
            progress=progress,
            wait_s=wait,
            inputs=[p for p in (spec, config) if p is not None],
        )
    typer.echo(
        f"{res.cells} cells of {loaded.experiment}: {res.executed} run now "
        f"({res.failed} failed), {res.skipped} already done; "
        f"{len(res.workers)} worker(s), {res.seconds:.1f} s"
    )
    typer.echo(f"wrote {res.table_path} and {res.spec_path}")
    if res.failed:
        typer.echo(
            f"cinav: {res.failed} cell(s) failed (see the 'error' column); "
            "run the same command again to retry them",
            err=True,
        )
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to the ``cinav`` app."""
    app.command("sweep")(sweep)
