"""Sweep specifications: a YAML file naming an experiment and the grid of its parameters.

The thesis's parameter studies (α of EIHA in tables 2.1–2.5, the number of LAAM endmembers of
table 2.6, k of the k-NN, the codebook size and the ES's fitness of tables 3.1–3.2, the walks
and rooms of appendices D–E) are grids; a spec says which::

    experiment: eiha-count        # a name of cinav.sweep.experiments.EXPERIMENTS
    quick: true                   # smaller data defaults (optional, default false)
    grid:                         # parameter → list of values; the cells are their product
      alpha: [1, 2, 3, 4, 5, 6]
      seed: [0, 1, 2]
    fixed:                        # parameters set for every cell (optional)
      n_samples: 400

Every cell's parameters are complete (grid and fixed values over the experiment's
defaults) and typed, and its key is a hash of the experiment's name and those parameters:
the same cell has the same key in every run, which is how a rerun finds what is done.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cinav.errors import ConfigError
from cinav.sweep.experiments import EXPERIMENTS, ParamValue, coerce_value, resolve_params

__all__ = ["Cell", "SweepSpec", "cell_key", "load_spec", "parse_spec"]

TOP_LEVEL_KEYS = ("experiment", "quick", "grid", "fixed")


def cell_key(experiment: str, params: Mapping[str, ParamValue]) -> str:
    """Stable key of a cell: 16 hex digits of SHA-256 over its experiment and parameters.

    The parameters are serialised as sorted JSON, so neither their order nor the run, the
    machine or the Python version changes the key.

    Examples
    --------
    >>> cell_key("eiha-count", {"alpha": 3.0, "seed": 0}) == cell_key(
    ...     "eiha-count", {"seed": 0, "alpha": 3.0})
    True
    """
    text = json.dumps({"experiment": experiment, "params": dict(params)}, sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Cell:
    """One point of the grid: the experiment, all its parameters and its key."""

    experiment: str
    params: dict[str, ParamValue]
    key: str


@dataclass
class SweepSpec:
    """A validated spec (see the module docstring).

    Attributes
    ----------
    experiment : str
    grid : dict of str to list
        Coerced values, in the file's order.
    fixed : dict
    quick : bool
    source : str
        Where the spec came from (a file name), for messages.
    """

    experiment: str
    grid: dict[str, list[ParamValue]]
    fixed: dict[str, ParamValue] = field(default_factory=dict)
    quick: bool = False
    source: str = "<spec>"

    def cells(self) -> list[Cell]:
        """The Cartesian product of the grid, in row-major order of the grid's keys."""
        exp = EXPERIMENTS[self.experiment]
        names = list(self.grid)
        out = []
        for combo in itertools.product(*(self.grid[n] for n in names)):
            values = {**self.fixed, **dict(zip(names, combo, strict=True))}
            params = resolve_params(exp, values, quick=self.quick)
            out.append(Cell(self.experiment, params, cell_key(self.experiment, params)))
        return out

    def resolved(self) -> dict[str, Any]:
        """The spec as written to ``DIR/spec.yaml``: grid, fixed, and every default used."""
        exp = EXPERIMENTS[self.experiment]
        defaults = resolve_params(exp, {}, quick=self.quick)
        return {
            "experiment": self.experiment,
            "quick": self.quick,
            "grid": {k: list(v) for k, v in self.grid.items()},
            "fixed": dict(self.fixed),
            "defaults": {k: v for k, v in defaults.items() if k not in self.grid | self.fixed},
            "cells": len(self.cells()),
        }


def _fail(source: str, where: str, message: str) -> ConfigError:
    return ConfigError(f"{source}: {where}: {message}")


def parse_spec(data: object, source: str = "<spec>") -> SweepSpec:
    """Validate a spec given as plain data (what YAML gives).

    Parameters
    ----------
    data : object
        A mapping with the keys of the module docstring.
    source : str
        Names the spec in error messages (the file's path).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigError
        Naming ``source`` and the key at fault: not a mapping, an unknown key, an unknown
        experiment or parameter, an empty grid or list of values, a value of the wrong type
        or out of range, a parameter both in ``grid`` and ``fixed``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{source}: a sweep spec must be a mapping with 'experiment' and 'grid', "
            f"got {type(data).__name__}"
        )
    unknown = [str(k) for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise _fail(source, unknown[0], f"unknown key (allowed: {', '.join(TOP_LEVEL_KEYS)})")
    if "experiment" not in data:
        raise _fail(source, "experiment", "missing (one of " + ", ".join(EXPERIMENTS) + ")")
    name = data["experiment"]
    if not isinstance(name, str) or name not in EXPERIMENTS:
        raise _fail(
            source,
            "experiment",
            f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})",
        )
    exp = EXPERIMENTS[name]
    quick = data.get("quick", False)
    if not isinstance(quick, bool):
        raise _fail(source, "quick", f"expected true or false, got {quick!r}")

    def param_of(section: str, key: object):
        if not isinstance(key, str) or key not in exp.param_names:
            raise _fail(
                source,
                f"{section}.{key}",
                f"unknown parameter of {name} (known: {', '.join(exp.param_names)})",
            )
        return exp.param(key)

    def value_of(where: str, param, value: object) -> ParamValue:
        try:
            return coerce_value(param, value)
        except ConfigError as exc:
            raise _fail(source, where, str(exc)) from None

    grid_raw = data.get("grid")
    if grid_raw is None or (isinstance(grid_raw, Mapping) and not grid_raw):
        raise _fail(source, "grid", "empty: give at least one parameter and its values")
    if not isinstance(grid_raw, Mapping):
        raise _fail(source, "grid", f"expected a mapping parameter → [values], got {grid_raw!r}")
    grid: dict[str, list[ParamValue]] = {}
    for key, values in grid_raw.items():
        param = param_of("grid", key)
        if not isinstance(values, list):
            raise _fail(source, f"grid.{key}", f"expected a list of values, got {values!r}")
        if not values:
            raise _fail(source, f"grid.{key}", "empty list of values")
        coerced = [value_of(f"grid.{key}[{i}]", param, v) for i, v in enumerate(values)]
        if len(set(coerced)) != len(coerced):
            raise _fail(source, f"grid.{key}", f"repeated values in {values!r}")
        grid[key] = coerced

    fixed_raw = data.get("fixed") or {}
    if not isinstance(fixed_raw, Mapping):
        raise _fail(source, "fixed", f"expected a mapping parameter → value, got {fixed_raw!r}")
    fixed: dict[str, ParamValue] = {}
    for key, value in fixed_raw.items():
        param = param_of("fixed", key)
        if key in grid:
            raise _fail(source, f"fixed.{key}", "also in grid; give it in one place")
        fixed[key] = value_of(f"fixed.{key}", param, value)
    return SweepSpec(experiment=name, grid=grid, fixed=fixed, quick=quick, source=source)


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a YAML spec file.

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML, or fails :func:`parse_spec` (the message
        starts with the file's path).
    """
    try:
        import yaml
    except ImportError as exc:  # pragma: no cover - the sweep extra is missing
        raise ConfigError("cinav sweep needs PyYAML and Dask: pip install 'cinav[sweep]'") from exc
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such sweep spec") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the sweep spec ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "YAML"
        raise ConfigError(
            f"{p}: {where}: not valid YAML ({getattr(exc, 'problem', exc)})"
        ) from None
    return parse_spec(data, source=str(p))
