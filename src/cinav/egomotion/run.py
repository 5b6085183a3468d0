"""The egomotion driver over a dataset: open it, run, write every result file (chapter 3).

:func:`run_dataset` is what ``cinav egomotion run`` does, as a library function (kiss-icp's
``OdometryPipeline.run()``): it opens a depth dataset (:func:`cinav.datasets.open`, through
:func:`cinav.datasets.depth_sequence.as_depth_sequence`), runs
:func:`cinav.egomotion.pipeline.run_egomotion` on it, and writes, each atomically, the
estimated path (TUM), the reference path (TUM, optional), a JSON summary (optional) and the
resolved :class:`RunConfig` (YAML or JSON) beside the estimate; that file, fed back as
``config``, repeats the run. Every output is checked before any work starts.

This is the one egomotion module that touches files; the algorithm modules take arrays.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cinav.config import Config, read_mapping
from cinav.egomotion.config import EgomotionConfig, default_config
from cinav.egomotion.pipeline import EgomotionResult, run_egomotion
from cinav.errors import ConfigError

__all__ = ["FRAMES", "EgomotionRun", "RunConfig", "resolve_run_config", "run_dataset"]

FRAMES = ("robot", "camera")
"""Whose path the estimate file holds: the robot's (planar runs) or the camera's."""

_GRIDS = ("native", "sr3000")


@dataclass(frozen=True)
class RunConfig(Config):
    """Everything that decides an egomotion run over a dataset: the algorithm and the data.

    Attributes
    ----------
    egomotion : EgomotionConfig
        The algorithm's parameters.
    grid : str
        Depth images on their own pixels (``"native"``) or the SR-3000's 176 × 144 rays
        (``"sr3000"``).
    stride : int
        Keep every ``stride``-th frame.
    max_frames : int or None
        Use only the first ``max_frames`` kept frames (at least 2).
    frame : str
        Write the robot's or the camera's path (:data:`FRAMES`).
    """

    egomotion: EgomotionConfig = field(default_factory=EgomotionConfig)
    grid: str = "native"
    stride: int = 1
    max_frames: int | None = None
    frame: str = "robot"

    def __post_init__(self) -> None:
        from cinav._checks import check_int

        if not isinstance(self.egomotion, EgomotionConfig):
            raise ConfigError(f"egomotion: expected an EgomotionConfig, got {self.egomotion!r}")
        if self.grid not in _GRIDS:
            raise ConfigError(f"grid: expected one of {', '.join(_GRIDS)}, got {self.grid!r}")
        check_int("stride", self.stride, low=1)
        if self.max_frames is not None:
            check_int("max_frames", self.max_frames, low=2)
        if self.frame not in FRAMES:
            raise ConfigError(f"frame: expected robot or camera, got {self.frame!r}")
        if self.egomotion.manhattan_smooth and not self.egomotion.manhattan:
            raise ConfigError(
                "manhattan_smooth: smooths the wall heading; set manhattan (--walls) too"
            )


@dataclass
class EgomotionRun:
    """What :func:`run_dataset` did.

    Attributes
    ----------
    result : EgomotionResult
        The estimated path.
    config : RunConfig
        The resolved configuration (as written to :attr:`config_path`).
    summary : dict
        Frames, method, prior, speed, degenerate frames and, with a reference, the errors of
        :func:`cinav.egomotion.metrics.trajectory_errors` (metres).
    trajectory, reference, summary_path, config_path : Path or None
        The files written (None: not asked for).
    written : ndarray (n, 4, 4)
        The poses in the estimate file (the robot's or the camera's; metres).
    """

    result: EgomotionResult
    config: RunConfig
    summary: dict[str, Any]
    trajectory: Path | None
    reference: Path | None
    summary_path: Path | None
    config_path: Path | None
    written: np.ndarray

    @property
    def errors(self) -> dict[str, float] | None:
        """The path errors against the reference, or None without one."""
        return self.summary.get("errors")


_RUN_FIELDS = tuple(f.name for f in dataclasses.fields(RunConfig) if f.name != "egomotion")


def _split(layer: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A layer's run fields and egomotion fields; flat egomotion keys are accepted too."""
    run = {k: v for k, v in layer.items() if k in _RUN_FIELDS}
    ego = {k: v for k, v in layer.items() if k not in _RUN_FIELDS and k != "egomotion"}
    nested = layer.get("egomotion")
    if nested is not None:
        if not isinstance(nested, Mapping):
            raise ConfigError(f"egomotion: expected a mapping, got {type(nested).__name__}")
        ego |= dict(nested)
    return run, ego


def resolve_run_config(
    planar: bool, layers: Sequence[Mapping[str, Any]], *, name: str = "config"
) -> RunConfig:
    """Merge ``layers`` (lowest first) over the defaults for robot or hand-held data.

    Each layer is a :meth:`RunConfig.to_dict` mapping or a subset of one; the
    :class:`EgomotionConfig` fields may also sit at the top level (a saved
    ``EgomotionConfig``). The base is :func:`~cinav.egomotion.config.default_config`.
    """
    run: dict[str, Any] = {}
    ego = default_config(planar).to_dict()
    for layer in layers:
        r, e = _split(layer)
        run |= r
        ego |= e
    return RunConfig.from_dict({**run, "egomotion": ego}, name=name)


def _as_layers(config) -> list[Mapping[str, Any]]:
    if config is None:
        return []
    if isinstance(config, RunConfig):
        return [config.to_dict()]
    if isinstance(config, EgomotionConfig):
        return [{"egomotion": config.to_dict()}]
    if isinstance(config, str | os.PathLike):
        return [read_mapping(config)]
    if isinstance(config, Mapping):
        return [config]
    if isinstance(config, Sequence):
        return [layer for c in config for layer in _as_layers(c)]
    raise ConfigError(
        f"config: expected a RunConfig, an EgomotionConfig, a mapping, a file or a list of "
        f"them, got {type(config).__name__}"
    )


def check_outputs(
    dataset: str | os.PathLike[str], **outputs: str | os.PathLike[str] | None
) -> None:
    """Refuse outputs that cannot be written, before any work starts.

    Each output's folder must exist and be writable; the output must not be a folder, one of
    the dataset's files, or another output (:func:`cinav.io.files.check_outputs`). The
    keywords are :func:`run_dataset`'s parameter names; the messages name the CLI's options.

    Raises
    ------
    ConfigError
        Naming the output and what is wrong.
    """
    from cinav.io.files import check_outputs as check_all
    from cinav.io.files import input_files

    options = {_OPTION.get(name, name): out for name, out in outputs.items()}
    check_all(options, inputs=input_files(dataset))


#: run_dataset's output parameters → the ``cinav egomotion run`` options that set them
_OPTION = {
    "out": "--out",
    "reference_out": "--reference-out",
    "summary_out": "--json",
    "config_out": "config file",
    "save_rrd": "--save-rrd",
}


def _write_tum(path: str | os.PathLike[str], matrices: np.ndarray, ts: np.ndarray, header: str):
    """Write (n, 4, 4) poses in metres as a TUM trajectory, atomically."""
    from cinav.io.trajectory import matrices_to_tum, write_tum_trajectory

    tr = matrices_to_tum(matrices, ts)
    return write_tum_trajectory(path, ts, tr.positions, tr.quaternions, header=header)


def default_config_path(out: str | os.PathLike[str]) -> Path:
    """Where the resolved config goes beside an estimate: ``est.tum`` → ``est.config.yaml``."""
    p = Path(out)
    return p.with_name(f"{p.stem}.config.yaml")


def run_dataset(
    path: str | os.PathLike[str],
    config=None,
    out: str | os.PathLike[str] | None = None,
    *,
    reference_out: str | os.PathLike[str] | None = None,
    summary_out: str | os.PathLike[str] | None = None,
    config_out: str | os.PathLike[str] | bool | None = True,
    save_rrd: str | os.PathLike[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> EgomotionRun:
    """Estimate a dataset's path and write the result files (``cinav egomotion run``).

    Parameters
    ----------
    path : path
        A dataset :func:`cinav.datasets.open` knows (ToF walk, 7-Scenes, TUM RGB-D, ROS bag).
    config : RunConfig, EgomotionConfig, mapping, YAML/JSON file, or a list of them
        A list is merged in order over the defaults for the data (robot or hand-held,
        :func:`resolve_run_config`); None: the defaults.
    out : path or None
        The estimated path, a TUM trajectory (metres; the first kept frame is the origin).
        None: no estimate file (the report and the benchmarks take the result in memory);
        the config is then written only to an explicit ``config_out`` path.
    reference_out : path, optional
        Also write the data's reference path (TUM, first frame = origin).
    summary_out : path, optional
        The JSON summary (:attr:`EgomotionRun.summary` and the config).
    config_out : path, True or None
        The resolved config: True (default) writes it beside ``out``
        (:func:`default_config_path`); ``.json`` for JSON, else YAML; None or False: not
        written.
    save_rrd : path, optional
        A rerun recording of the clouds and paths (needs ``cinav[viz]``).
    progress : callable, optional
        Called with ``(frames done, frames)`` after each frame.

    Raises
    ------
    ConfigError
        A bad config or output (checked before any work starts), or ``reference_out`` for
        data without a reference.
    DatasetError
        A dataset that cannot be read.
    """
    from cinav.datasets.depth_sequence import as_depth_sequence
    from cinav.egomotion.metrics import trajectory_errors
    from cinav.geometry import relative_to_first
    from cinav.io import atomic_write_json, to_jsonable

    if config_out is True:
        config_out = None if out is None else default_config_path(out)
    config_out = config_out or None
    check_outputs(
        path,
        out=out,
        reference_out=reference_out,
        summary_out=summary_out,
        config_out=config_out,
        save_rrd=save_rrd,
    )
    layers = _as_layers(config)
    name = str(config) if isinstance(config, str | os.PathLike) else "config"
    first = resolve_run_config(True, layers, name=name)  # the data options, to open the data
    seq = as_depth_sequence(path, grid=first.grid, stride=first.stride)
    cfg = resolve_run_config(seq.planar, layers, name=name)
    if reference_out is not None and seq.reference is None:
        raise ConfigError(f"reference_out: {path} has no reference trajectory")
    n = len(seq) if cfg.max_frames is None else min(cfg.max_frames, len(seq))
    complete_reference = seq.reference is not None and bool(np.isfinite(seq.reference[:n]).all())
    if reference_out is not None and not complete_reference:  # before any work or file
        raise ConfigError(f"reference_out: {path} has no complete reference trajectory")
    ego = cfg.egomotion
    if ego.manhattan and not seq.planar:
        raise ConfigError(f"manhattan (--walls): needs a planar robot's sequence; {path} is 6-DoF")
    clouds: Iterator[np.ndarray] = (seq.clouds[i] for i in range(n))
    rec = None
    if save_rrd is not None:
        from cinav.viz.rerun_log import EgomotionRecording

        rec = EgomotionRecording(save_rrd, name=f"cinav egomotion {seq.name}")
        clouds = rec.tee(clouds)
    res = run_egomotion(
        clouds,
        ego,
        odometry=None if seq.odometry is None else seq.odometry[:n],
        planar=seq.planar,
        progress=None if progress is None else (lambda i: progress(i + 1, n)),
    )
    ts = seq.timestamps[:n]
    written = res.camera_matrices() if cfg.frame == "camera" else res.matrices
    trajectory = None
    if out is not None:
        trajectory = _write_tum(
            out,
            written,
            ts,
            f"cinav egomotion run {seq.name} --method {ego.method} --frame {cfg.frame} (estimate)",
        )
    summary: dict[str, Any] = {
        "dataset": str(path),
        "frames": n,
        "method": ego.method,
        "prior": res.prior,
        "walls": ego.manhattan,
        "smooth": ego.manhattan_smooth,
        "dof": res.dof,
        "frames_per_second": res.frames_per_second,
        "degenerate_frames": int(res.degenerate.sum()),
        "trajectory": None if trajectory is None else str(trajectory),
    }
    reference = None
    if complete_reference and seq.reference is not None:
        ref = relative_to_first(seq.reference[:n])
        summary["errors"] = trajectory_errors(res.matrices, ref)
        if reference_out is not None:
            reference = _write_tum(
                reference_out, ref, ts, f"reference of {seq.name} (first frame = origin)"
            )
    if rec is not None:
        rec.trajectory(res.matrices, seq.reference[:n] if seq.reference is not None else None)
        rec.close()
    config_path = None
    if config_out is not None:
        from cinav.config import save_config

        config_path = save_config(config_out, cfg)
        summary["config_file"] = str(config_path)
    summary_path = None
    if summary_out is not None:
        data_options = {k: v for k, v in cfg.to_dict().items() if k != "egomotion"}
        payload = summary | {"config": ego.to_dict(), "run": data_options}
        summary_path = atomic_write_json(summary_out, to_jsonable(payload))
    return EgomotionRun(
        res, cfg, summary, trajectory, reference, summary_path, config_path, written
    )
