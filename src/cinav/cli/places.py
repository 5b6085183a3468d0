"""``cinav places``: topological localisation (thesis chapter 2) on real or simulated data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["config_path_for", "places_app", "register"]

places_app = typer.Typer(
    name="places",
    help="Visual place recognition and topological localisation (thesis chapter 2).",
    no_args_is_help=True,
)


def _frames(folder: Path):
    """A folder of frames: a thesis travel (imagen_####.bmp) or any sorted image sequence."""
    from cinav.datasets.image_sequence import read_image_sequence
    from cinav.datasets.optical_walk import looks_like_travel, read_travel

    if looks_like_travel(folder):
        return read_travel(folder)
    return read_image_sequence(folder)


def config_path_for(json_out: Path) -> Path:
    """Where the resolved config of a run goes: ``r.json`` → ``r.config.yaml`` beside it."""
    return json_out.with_name(json_out.stem + ".config.yaml")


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
    method: Annotated[
        str | None, typer.Option("--method", help="Recognition method [default: hog].")
    ] = None,
    filter: Annotated[
        str | None, typer.Option("--filter", help="vote, sequence or none (default: none).")
    ] = None,
    tolerance: Annotated[
        int | None,
        typer.Option("--tolerance", help="A query is correct within ±N frames [default: 2]."),
    ] = None,
    protocol: Annotated[
        str | None, typer.Option("--protocol", help="Thesis protocol on WALK_DIR.")
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="YAML/JSON EvaluationConfig (what --json writes as *.config.yaml); "
            "the options above override it.",
        ),
    ] = None,
    json_out: Annotated[
        Path | None,
        typer.Option("--json", help="Write the result here, and its config as *.config.yaml."),
    ] = None,
) -> None:
    """Recall@1 of a method on two frame-aligned traversals, or a thesis protocol on a walk.

    Traversals: ``--reference DIR --query DIR --method NAME [--filter vote|sequence]``.
    Walk: ``WALK_DIR --protocol lham|convex|online`` (train on travel 1, test on the rest).
    ``--config FILE`` gives every parameter (method options, protocol configs) at once.
    """
    import dataclasses

    from cinav.config import load_config, save_config
    from cinav.errors import ConfigError
    from cinav.io import atomic_write_json, to_jsonable
    from cinav.io.files import check_outputs, input_files
    from cinav.places.evaluate import EvaluationConfig, run_evaluation

    overrides = {"method": method, "tolerance": tolerance, "protocol": protocol}
    overrides["filter"] = None if filter == "none" else filter
    if config is not None:
        try:
            cfg = load_config(config, EvaluationConfig, **overrides)
        except ConfigError as exc:  # a class's own check does not name the file: add it
            if str(exc).startswith(str(config)):
                raise
            raise ConfigError(f"{config}: {exc}") from None
    else:
        cfg = EvaluationConfig.from_dict(
            {k: v for k, v in overrides.items() if v is not None}, name="options"
        )
    if filter == "none":
        cfg = dataclasses.replace(cfg, filter=None)
    if json_out is not None:  # before any work: never an input, never lost after the run
        check_outputs(
            {"--json": json_out, "--json (its config)": config_path_for(json_out)},
            inputs=input_files(walk_dir, reference, query, config),
        )
    if walk_dir is not None or protocol is not None:
        if walk_dir is None or cfg.protocol is None:
            raise ConfigError("a walk protocol needs both WALK_DIR and --protocol")
        if reference is not None or query is not None:
            raise ConfigError("give either WALK_DIR --protocol or --reference/--query, not both")
        payload, text = _protocol_output(walk_dir, cfg)
    else:
        if reference is None or query is None:
            raise ConfigError("give --reference DIR and --query DIR (or WALK_DIR --protocol)")
        if cfg.protocol is not None:
            cfg = dataclasses.replace(cfg, protocol=None)  # the traversal pair is what runs
        result = run_evaluation(_frames(reference), _frames(query), cfg)
        payload = result.as_dict() | {"reference": str(reference), "query": str(query)}
        text = (
            f"{cfg.method}{' + ' + cfg.filter if cfg.filter else ''}: recall@1 "
            f"(±{cfg.tolerance}) {result.recall_at_1:.3f} on {result.n_queries} queries, "
            f"{result.ms_per_query:.1f} ms/query"
        )
    typer.echo(text)
    if json_out is not None:
        atomic_write_json(json_out, to_jsonable(payload))
        config_out = save_config(config_path_for(json_out), cfg)
        typer.echo(f"wrote {json_out} and {config_out}")


def _protocol_output(walk_dir: Path, cfg) -> tuple[dict, str]:
    from cinav.datasets.optical_walk import read_walk
    from cinav.places.evaluate import run_protocol

    res = run_protocol(read_walk(walk_dir), cfg)
    d = res.as_dict()
    if cfg.protocol == "lham":
        return d, json.dumps(_drop_long(d), indent=1, default=str)
    return d, res.to_markdown()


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
