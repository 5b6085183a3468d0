"""``cinav places``: topological localisation (thesis chapter 2) on real or simulated data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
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


# --- saved maps and the live localiser (C.4.1) ------------------------------------------

VIDEO_SUFFIXES = (".avi", ".mp4", ".mkv", ".mov", ".m4v", ".mpg", ".mpeg", ".webm")


def _source_frames(source: str, max_frames: int | None):
    """``(frames iterable, travel or None, description)`` of a localisation SOURCE.

    A thesis travel folder (``imagen_####.bmp`` + ``posiciones.txt``), a folder of images,
    a video file (OpenCV), or ``camera:N`` (OpenCV device N).
    """
    import itertools

    from cinav.errors import ConfigError, DatasetError

    limit = (lambda it: itertools.islice(it, max_frames)) if max_frames else (lambda it: it)
    if source.startswith("camera:"):
        dev = source.removeprefix("camera:")
        if not dev.isdigit():
            raise ConfigError(f"SOURCE {source}: expected camera:N with N a device number")
        return limit(_capture_frames(int(dev), source)), None, f"camera {dev}"
    path = Path(source)
    if path.is_dir():
        frames = _frames(path)
        travel = frames if hasattr(frames, "odometry") else None
        return limit(iter(frames)), travel, str(path)
    if path.suffix.lower() in VIDEO_SUFFIXES:
        from cinav.io.files import check_regular_file

        check_regular_file(path, what="a video file")
        return limit(_capture_frames(str(path), source)), None, str(path)
    if not path.exists():
        raise DatasetError(f"{source}: no such file or folder; expected a travel folder, a "
                           "folder of images, a video file or camera:N")  # fmt: skip
    raise DatasetError(
        f"{source}: not a folder or a video ({', '.join(VIDEO_SUFFIXES)}); expected a travel "
        "folder, a folder of images, a video file or camera:N"
    )


def _capture_frames(device, label: str):
    """Gray frames from an OpenCV capture until it ends (a generator)."""
    from cinav.errors import DatasetError

    try:
        import cv2
    except ImportError:  # pragma: no cover - opencv is a dependency
        raise DatasetError(
            f"{label}: reading video needs OpenCV: pip install opencv-python"
        ) from None
    cap = cv2.VideoCapture(device)
    if not cap.isOpened():
        raise DatasetError(f"{label}: OpenCV cannot open it; expected a video or a camera")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    finally:
        cap.release()


@places_app.command("map")
def map_command(
    source: Annotated[
        Path, typer.Argument(help="The map travel: a thesis travel folder or a folder of images.")
    ],
    out: Annotated[Path, typer.Option("--out", help="The map file to write (.npz).")],
    method: Annotated[
        str,
        typer.Option(
            "--method", help="lham, hog, dct, pixels, patchnorm, dct-online, pca, convex."
        ),
    ] = "lham",
    spacing: Annotated[
        float | None,
        typer.Option("--spacing", help="A view every S metres of odometry (travels; thesis 0.6)."),
    ] = None,
    every: Annotated[int | None, typer.Option("--every", help="A view every N-th frame.")] = None,
    unsupervised: Annotated[
        bool,
        typer.Option("--unsupervised", help="LHAM: store a view whenever none recognises it."),
    ] = False,
    tolerance: Annotated[
        float | None, typer.Option("--tolerance", help="LHAM: violating-pixel fraction accepted.")
    ] = None,
    keep_views: Annotated[
        bool, typer.Option("--keep-views", help="Store the views in the map too.")
    ] = False,
) -> None:
    """Build a place map from one travel and save it (C.4.1's map-building program).

    Default spacing: 0.6 m of odometry on a thesis travel (2.3.2), every frame on a folder
    of images; ``dct-online`` picks its own landmarks (2.5).
    """
    from cinav.errors import ConfigError
    from cinav.io.files import check_outputs, input_files
    from cinav.places.localiser import build_map

    check_outputs({"--out": out}, inputs=input_files(source))
    frames = _frames(source)
    odometry = getattr(frames, "odometry", None)
    if spacing is not None and odometry is None:
        raise ConfigError(f"--spacing needs odometry; {source} is a folder of images (use --every)")
    if spacing is None and every is None and not unsupervised and method != "dct-online":
        if odometry is not None:
            spacing = 0.6
    positions = None
    poses = getattr(frames, "true_poses", None)
    poses = odometry if poses is None else poses
    if poses is not None:
        P = np.asarray(poses, dtype=np.float64)
        positions = np.column_stack([P[:, 0] / 1000.0, P[:, 1] / 1000.0, np.radians(P[:, 2])])
    options: dict[str, Any] = {} if tolerance is None else {"tolerance": tolerance}
    place_map = build_map(
        frames,
        method,
        odometry=odometry,
        spacing_m=spacing,
        every=every,
        unsupervised=unsupervised,
        positions=positions,
        keep_views=keep_views,
        source=str(source),
        **options,
    )
    place_map.save(out)
    typer.echo(
        f"{method} map of {place_map.n_places} places from {len(frames)} frames: wrote {out}"
    )


@places_app.command("localise")
def localise_command(
    source: Annotated[
        str,
        typer.Argument(help="A travel folder, a folder of images, a video file or camera:N."),
    ],
    map_file: Annotated[Path, typer.Option("--map", help="A map from cinav places map.")],
    json_lines: Annotated[
        str | None,
        typer.Option("--json-lines", help="One JSON record per frame to this file (- : stdout)."),
    ] = None,
    filter: Annotated[
        str, typer.Option("--filter", help="vote (the voting filter, causal) or none.")
    ] = "none",
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", help="Stop after N frames.")
    ] = None,
) -> None:
    """Localise every frame of SOURCE against a saved map (C.4.1's localisation program).

    Each record: frame, place (−1 none, −2 multiple), raw place before the filter, outcome,
    score, the map frame and pose of the place, and the seconds the step took. A file given
    to ``--json-lines`` appears complete when the stream ends (or on Ctrl-C); ``-`` streams
    the records to stdout as they come.
    """
    import json as _json

    from cinav.errors import ConfigError
    from cinav.io.files import check_outputs, input_files
    from cinav.places.localiser import Localiser
    from cinav.places.map_file import PlaceMap

    if filter not in ("none", "vote"):
        raise ConfigError(f"--filter: expected vote or none, got {filter!r}")
    if max_frames is not None and max_frames < 1:
        raise ConfigError(f"--max-frames: expected an integer ≥ 1, got {max_frames}")
    to_file = json_lines not in (None, "-")
    if to_file:
        check_outputs(
            {"--json-lines": json_lines},
            inputs=input_files(map_file, None if source.startswith("camera:") else source),
        )
    loc = Localiser(PlaceMap.load(map_file), filter=None if filter == "none" else "vote")
    frames, _travel, label = _source_frames(source, max_frames)
    counts = {"one": 0, "multiple": 0, "none": 0}
    seconds, lines = 0.0, []
    try:
        for frame in frames:
            step = loc.step(frame)
            counts[step.outcome] += 1
            seconds += step.seconds
            line = _json.dumps(step.as_dict())
            if json_lines == "-":
                typer.echo(line)
            elif to_file:
                lines.append(line)
    finally:
        if to_file:
            from cinav.io import atomic_write_text

            atomic_write_text(str(json_lines), "".join(f"{x}\n" for x in lines))
    n = sum(counts.values())
    if n == 0:
        raise ConfigError(f"{label}: no frames to localise")
    summary = (
        f"{label}: {n} frames against {map_file} ({loc.method}, {loc.map.n_places} places): "
        + ", ".join(f"{k} {v / n:.1%}" for k, v in counts.items())
        + f", {n / seconds if seconds > 0 else float('inf'):.0f} frames/s"
    )
    typer.echo(summary, err=json_lines == "-")
    if to_file:
        typer.echo(f"wrote {json_lines}")


def register(app: typer.Typer) -> None:
    """Add the ``places`` group to the ``cinav`` app."""
    app.add_typer(places_app, name="places")
