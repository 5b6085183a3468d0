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

**The resolved spec.** A run writes ``DIR/spec.yaml``: the spec with two more keys,
``defaults`` (the value of every parameter neither in ``grid`` nor in ``fixed``) and
``cells`` (their number). It is a spec itself: read back, ``defaults`` pins those values
(as ``fixed`` does, so a later change of an experiment's defaults does not change the
run) and ``cells`` is checked, so ``cinav sweep DIR/spec.yaml --out DIR2`` repeats the run
cell for cell, with the same keys, and writes the same ``spec.yaml``.

**A config of fixed values.** ``cinav sweep SPEC --config FILE`` (:func:`load_spec` with
``config=``) reads a YAML or JSON mapping of the experiment's parameters, e.g. the walk and
frame count shared by several specs, and merges it *under* the spec: a parameter that the
spec names in ``grid``, ``fixed`` or ``defaults`` keeps the spec's values, the others
become ``fixed`` values (and so appear in the resolved spec, which then repeats the run
without the config file).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cinav.config import Config, read_mapping, safe_yaml_load
from cinav.errors import ConfigError, DatasetError
from cinav.io.files import read_text
from cinav.sweep.experiments import EXPERIMENTS, ParamValue, coerce_value, resolve_params

__all__ = ["MAX_CELLS", "Cell", "SweepSpec", "cell_key", "load_spec", "parse_spec"]

#: The most cells a spec's grid may have (the product of its lists' lengths): the thesis's
#: largest study (tables 3.1–3.2: methods × fitness × walks × seeds) has a few hundred; a
#: grid beyond this is refused before any cell is built.
MAX_CELLS = 100_000

#: The largest spec file read (bytes).
MAX_SPEC_BYTES = 1 << 20

TOP_LEVEL_KEYS = ("experiment", "quick", "grid", "fixed", "defaults", "cells")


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


@dataclass(frozen=True)
class SweepSpec(Config):
    """A validated spec (see the module docstring); frozen, and its own config.

    :meth:`to_dict` gives the spec as a spec file holds it and :meth:`from_dict` validates
    one (it is :func:`parse_spec`), so ``SweepSpec.from_dict(spec.to_dict()) == spec``.

    Attributes
    ----------
    experiment : str
        A name of :data:`cinav.sweep.experiments.EXPERIMENTS`.
    grid : dict of str to list
        Parameter → its coerced values, in the file's order; the cells are their product.
    fixed : dict
        Parameter → the value every cell takes.
    defaults : dict
        Parameter → a pinned default (what a resolved spec records); applied as ``fixed``.
    quick : bool
        The experiment's smaller ``quick`` defaults for the parameters not given.
    source : str
        Where the spec came from (a file name), for messages; not compared.
    """

    experiment: str
    grid: dict[str, list[ParamValue]]
    fixed: dict[str, ParamValue] = field(default_factory=dict)
    quick: bool = False
    source: str = field(default="<spec>", compare=False)
    defaults: dict[str, ParamValue] = field(default_factory=dict)

    def cells(self) -> list[Cell]:
        """The Cartesian product of the grid, in row-major order of the grid's keys."""
        exp = EXPERIMENTS[self.experiment]
        names = list(self.grid)
        out = []
        for combo in itertools.product(*(self.grid[n] for n in names)):
            values = {**self.defaults, **self.fixed, **dict(zip(names, combo, strict=True))}
            params = resolve_params(exp, values, quick=self.quick)
            out.append(Cell(self.experiment, params, cell_key(self.experiment, params)))
        return out

    def resolved(self) -> dict[str, Any]:
        """The spec as written to ``DIR/spec.yaml``: grid, fixed, and every default used.

        A spec itself: :func:`parse_spec` of it gives an equal spec with the same cells.
        """
        exp = EXPERIMENTS[self.experiment]
        used = resolve_params(exp, self.defaults, quick=self.quick)
        return {
            "experiment": self.experiment,
            "quick": self.quick,
            "grid": {k: list(v) for k, v in self.grid.items()},
            "fixed": dict(self.fixed),
            "defaults": {k: v for k, v in used.items() if k not in self.grid | self.fixed},
            "cells": math.prod(len(v) for v in self.grid.values()),
        }

    def to_dict(self) -> dict[str, Any]:
        """The spec as a spec file holds it (``source`` is not part of it)."""
        out: dict[str, Any] = {
            "experiment": self.experiment,
            "quick": self.quick,
            "grid": {k: list(v) for k, v in self.grid.items()},
            "fixed": dict(self.fixed),
        }
        if self.defaults:
            out["defaults"] = dict(self.defaults)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, name: str = "<spec>") -> SweepSpec:
        """:func:`parse_spec` (``name`` names the spec in messages)."""
        return parse_spec(data, source=name)

    def with_config(self, values: Mapping[str, object], source: str = "<config>") -> SweepSpec:
        """The spec with ``values`` (parameter → value) merged under it as fixed values.

        A parameter already in ``grid``, ``fixed`` or ``defaults`` keeps the spec's value.

        Raises
        ------
        ConfigError
            Naming ``source`` and the key: a parameter the experiment does not have, or a
            value of the wrong type or out of range.
        """
        exp = EXPERIMENTS[self.experiment]
        taken = set(self.grid) | set(self.fixed) | set(self.defaults)
        extra: dict[str, ParamValue] = {}
        for key, value in values.items():
            if not isinstance(key, str) or key not in exp.param_names:
                raise _fail(
                    source,
                    str(key),
                    f"unknown parameter of {self.experiment} (known: {', '.join(exp.param_names)})",
                )
            try:
                coerced = coerce_value(exp.param(key), value)
            except ConfigError as exc:
                raise _fail(source, key, str(exc)) from None
            if key not in taken:
                extra[key] = coerced
        fixed = {**self.fixed, **extra}
        return dataclasses.replace(self, fixed=fixed)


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

    n_cells = math.prod(len(v) for v in grid.values())
    if n_cells > MAX_CELLS:
        sizes = " × ".join(f"{len(v)} {k}" for k, v in grid.items())
        raise _fail(
            source, "grid", f"{sizes} = {n_cells} cells; a sweep may have at most {MAX_CELLS}"
        )

    fixed_raw = data.get("fixed") or {}
    if not isinstance(fixed_raw, Mapping):
        raise _fail(source, "fixed", f"expected a mapping parameter → value, got {fixed_raw!r}")
    fixed: dict[str, ParamValue] = {}
    for key, value in fixed_raw.items():
        param = param_of("fixed", key)
        if key in grid:
            raise _fail(source, f"fixed.{key}", "also in grid; give it in one place")
        fixed[key] = value_of(f"fixed.{key}", param, value)

    defaults_raw = data.get("defaults") or {}
    if not isinstance(defaults_raw, Mapping):
        raise _fail(
            source, "defaults", f"expected a mapping parameter → value, got {defaults_raw!r}"
        )
    defaults: dict[str, ParamValue] = {}
    for key, value in defaults_raw.items():
        param = param_of("defaults", key)
        if key in grid or key in fixed:
            raise _fail(source, f"defaults.{key}", "also in grid or fixed; give it in one place")
        defaults[key] = value_of(f"defaults.{key}", param, value)
    spec = SweepSpec(
        experiment=name, grid=grid, fixed=fixed, quick=quick, source=source, defaults=defaults
    )
    if "cells" in data:
        count = data["cells"]
        n = n_cells
        if isinstance(count, bool) or not isinstance(count, int) or count != n:
            raise _fail(source, "cells", f"the spec says {count!r} cells but its grid gives {n}")
    return spec


def load_spec(
    path: str | os.PathLike[str], config: str | os.PathLike[str] | None = None
) -> SweepSpec:
    """Read and validate a YAML (or JSON) spec file, with an optional config of fixed values.

    Parameters
    ----------
    path : path-like
        The spec (module docstring); a resolved ``DIR/spec.yaml`` is one too.
    config : path-like, optional
        A YAML or JSON mapping of the experiment's parameters, merged under the spec
        (:meth:`SweepSpec.with_config`); a mapping with the single key ``config`` holding
        them is accepted too.

    Raises
    ------
    ConfigError
        If a file is missing, is not YAML/JSON, or fails :func:`parse_spec` or
        :meth:`SweepSpec.with_config` (the message starts with the file's path).
    """
    try:
        import yaml
    except ImportError as exc:  # pragma: no cover - the sweep extra is missing
        raise ConfigError("cinav sweep needs PyYAML and Dask: pip install 'cinav[sweep]'") from exc
    p = Path(path)
    try:
        text = read_text(p, what="a sweep spec (YAML)", max_bytes=MAX_SPEC_BYTES)
    except DatasetError as exc:
        if not os.path.lexists(p):
            raise ConfigError(f"{p}: no such sweep spec") from None
        raise ConfigError(str(exc)) from None
    try:
        data = safe_yaml_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "YAML"
        raise ConfigError(
            f"{p}: {where}: not valid YAML ({getattr(exc, 'problem', None) or exc})"
        ) from None
    except (ValueError, TypeError, RecursionError) as exc:  # bad !!int values and the like
        raise ConfigError(f"{p}: not valid YAML ({exc})") from None
    spec = parse_spec(data, source=str(p))
    if config is None:
        return spec
    values = read_mapping(config)
    if set(values) == {"config"} and isinstance(values["config"], Mapping):
        values = dict(values["config"])
    return spec.with_config(values, source=str(config))
