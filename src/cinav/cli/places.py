"""``cinav places``: topological localisation (thesis chapter 2) on real or simulated data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["places_app", "register"]

places_app = typer.Typer(
    name="places",
    help="Visual place recognition and topological localisation (thesis chapter 2).",
    no_args_is_help=True,
)

PROTOCOLS = ("lham", "convex", "online")


def _frames(folder: Path):
    """A folder of frames: a thesis travel (imagen_####.bmp) or any sorted image sequence."""
    from cinav.datasets.image_sequence import read_image_sequence
    from cinav.datasets.optical_walk import looks_like_travel, read_travel

    if looks_like_travel(folder):
        return read_travel(folder)
    return read_image_sequence(folder)


@places_app.command("evaluate")
def evaluate(
    walk_dir: Annotated[
        Path | None,
        typer.Argument(help="A walk folder (travels 01..06) for --protocol.", show_default=False),
    ] = None,
    reference: Annotated[
        Path | None, typer.Option("--reference", help="Reference (map) traversal folder.")
    ] = None,
    query: Annotated[
        Path | None, typer.Option("--query", help="Query traversal folder, frame-aligned.")
    ] = None,
    method: Annotated[str, typer.Option("--method", help="Recognition method.")] = "hog",
    filter: Annotated[
        str | None, typer.Option("--filter", help="vote or sequence (default: none).")
    ] = None,
    tolerance: Annotated[
        int, typer.Option("--tolerance", help="A query is correct within ±N frames.")
    ] = 2,
    protocol: Annotated[
        str | None, typer.Option("--protocol", help="Thesis protocol on WALK_DIR.")
    ] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the result here.")] = None,
) -> None:
    """Recall@1 of a method on two frame-aligned traversals, or a thesis protocol on a walk.

    Traversals: ``--reference DIR --query DIR --method NAME [--filter vote|sequence]``.
    Walk: ``WALK_DIR --protocol lham|convex|online`` (train on travel 1, test on the rest).
    """
    from cinav.errors import ConfigError
    from cinav.io import atomic_write_json, to_jsonable

    if walk_dir is not None or protocol is not None:
        if walk_dir is None or protocol is None:
            raise ConfigError("a walk protocol needs both WALK_DIR and --protocol")
        if reference is not None or query is not None:
            raise ConfigError("give either WALK_DIR --protocol or --reference/--query, not both")
        if protocol not in PROTOCOLS:
            raise ConfigError(f"--protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
        payload, text = _run_protocol(walk_dir, protocol)
    else:
        if reference is None or query is None:
            raise ConfigError("give --reference DIR and --query DIR (or WALK_DIR --protocol)")
        from cinav.places.evaluate import evaluate_traversals

        result = evaluate_traversals(
            _frames(reference), _frames(query), method=method, filter=filter, tolerance=tolerance
        )
        payload = result.as_dict() | {"reference": str(reference), "query": str(query)}
        text = (
            f"{method}{' + ' + filter if filter else ''}: recall@1 (±{tolerance}) "
            f"{result.recall_at_1:.3f} on {result.n_queries} queries, "
            f"{result.ms_per_query:.1f} ms/query"
        )
    typer.echo(text)
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(json_out, to_jsonable(payload))
        typer.echo(f"wrote {json_out}")


def _run_protocol(walk_dir: Path, protocol: str) -> tuple[dict, str]:
    from cinav.datasets.optical_walk import read_walk

    walk = read_walk(walk_dir)
    if protocol == "lham":
        from cinav.places.protocol_lham import run_lham_protocol

        res = run_lham_protocol(walk)
        d = res.as_dict()
        return d, json.dumps(_drop_long(d), indent=1, default=str)
    if protocol == "convex":
        from cinav.places.protocol_convex import run_convex_protocol

        res = run_convex_protocol(walk)
    else:
        from cinav.places.protocol_online import run_online_protocol

        res = run_online_protocol(walk)
    return res.as_dict(), res.to_markdown()


def _drop_long(d):
    """The result without per-frame sequences (for printing)."""
    if isinstance(d, dict):
        return {k: _drop_long(v) for k, v in d.items() if not (isinstance(v, list) and len(v) > 20)}
    if isinstance(d, list):
        return [_drop_long(v) for v in d]
    return d


def register(app: typer.Typer) -> None:
    """Add the ``places`` group to the ``cinav`` app."""
    app.add_typer(places_app, name="places")
