"""Parameter sweeps on Dask distributed: the thesis's parameter studies as grids of cells.

A YAML spec (:mod:`cinav.sweep.spec`) names an experiment of
:data:`cinav.sweep.experiments.EXPERIMENTS` and a grid of its parameters; :func:`run_sweep`
(:mod:`cinav.sweep.runner`) runs the cells on a LocalCluster or an existing scheduler and
keeps ``DIR/results.csv`` (:mod:`cinav.sweep.table`) up to date, one row per cell. Needs the
``sweep`` extra (Dask distributed and PyYAML), imported only when a sweep runs.
"""

from __future__ import annotations

from cinav.sweep.experiments import EXPERIMENTS, Experiment, Param, run_cell
from cinav.sweep.runner import SweepResult, run_sweep
from cinav.sweep.spec import Cell, SweepSpec, cell_key, load_spec, parse_spec
from cinav.sweep.table import ResultsTable

__all__ = [
    "EXPERIMENTS",
    "Cell",
    "Experiment",
    "Param",
    "ResultsTable",
    "SweepResult",
    "SweepSpec",
    "cell_key",
    "load_spec",
    "parse_spec",
    "run_cell",
    "run_sweep",
]
