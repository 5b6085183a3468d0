"""Run a sweep's cells on Dask distributed and keep its results table up to date.

:func:`run_sweep` is what ``cinav sweep`` calls: it expands the spec into cells, skips those
that ``DIR/results.csv`` already holds with status ``ok`` (a failed cell is run again),
submits the rest to a Dask cluster — a :class:`distributed.LocalCluster` of single-threaded
worker processes by default, or an existing scheduler by address — and writes each cell's
row as soon as it finishes (the table is rewritten atomically every time, see
:mod:`cinav.sweep.table`). ``DIR/spec.yaml`` records the resolved spec.
"""

from __future__ import annotations

import logging
import os
import re
import time
import uuid
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cinav.errors import ConfigError
from cinav.io import atomic_write_text
from cinav.sweep.experiments import EXPERIMENTS, run_cell
from cinav.sweep.spec import Cell, SweepSpec
from cinav.sweep.table import ResultsTable

__all__ = ["MAX_WAIT_S", "MAX_WORKERS", "SweepResult", "check_scheduler_address", "run_sweep"]

Progress = Callable[[int, int, "Mapping[str, Any] | None"], None]
"""``progress(done, total, row)``: once with ``row=None`` before the first cell is submitted
(``total`` is the number of cells to run), then after each finished cell with its row."""


@dataclass
class SweepResult:
    """What a run of :func:`run_sweep` did.

    Attributes
    ----------
    out_dir, table_path, spec_path : Path
    cells : int
        Cells of the spec.
    skipped : int
        Cells already in the table with status ``ok`` (not run again).
    executed : int
        Cells run now; ``failed`` of them ended with an error.
    workers : tuple of str
        The distinct workers that ran this run's cells.
    seconds : float
        Wall time of the run.
    rows : list of dict
        This run's rows, in the order they finished.
    """

    out_dir: Path
    table_path: Path
    spec_path: Path
    cells: int
    skipped: int
    executed: int
    failed: int
    workers: tuple[str, ...]
    seconds: float
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every cell of the spec has a successful row now."""
        return self.failed == 0


def _row(cell: Cell, outcome: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "key": cell.key,
        "experiment": cell.experiment,
        **cell.params,
        **outcome.get("metrics", {}),
        "elapsed_s": float(outcome.get("elapsed_s", 0.0)),
        "worker": outcome.get("worker", ""),
        "status": outcome.get("status", "error"),
        "error": outcome.get("error", ""),
    }


def _write_spec(spec: SweepSpec, path: Path) -> None:
    import yaml

    text = (
        "# resolved by cinav sweep: the grid, fixed values and every default used;\n"
        "# a spec itself: cinav sweep THIS_FILE --out DIR repeats the run\n"
    )
    text += yaml.safe_dump(spec.resolved(), sort_keys=False, allow_unicode=True)
    atomic_write_text(path, text)


def _connect(scheduler: str | None, n_workers: int, processes: bool, wait_s: float):
    """A client (and the LocalCluster it owns, or ``None``)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - the sweep extra is missing
        raise ConfigError("cinav sweep needs Dask: pip install 'cinav[sweep]'") from exc
    if scheduler is None:
        kwargs: dict[str, Any] = {}
        if processes:
            # One thread per worker also for numba's kernels (OMP/MKL/OpenBLAS are
            # limited to one thread by distributed's nanny already).
            kwargs["env"] = {"NUMBA_NUM_THREADS": "1"}
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=processes,
            dashboard_address=None,
            silence_logs=logging.ERROR,
            **kwargs,
        )
        return Client(cluster), cluster
    try:
        client = Client(scheduler, timeout=wait_s)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(
            f"--scheduler {scheduler}: cannot connect ({' '.join(str(exc).split())})"
        ) from None
    try:
        client.wait_for_workers(1, timeout=wait_s)
    except (OSError, TimeoutError):
        client.close()
        raise ConfigError(
            f"--scheduler {scheduler}: no worker joined within {wait_s:g} s"
        ) from None
    return client, None


#: The most LocalCluster workers (``--workers``).
MAX_WORKERS = 256

#: The longest ``--wait`` (s) for a scheduler to answer and a worker to join.
MAX_WAIT_S = 3600.0

_ADDRESS_RE = re.compile(
    r"(?:(?P<scheme>tcp|tls|ws|wss|ucx)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)"
    r":(?P<port>[0-9]{1,5})/?"
)


def check_scheduler_address(address: str) -> str:
    """Return ``address`` if it reads as a Dask scheduler address, else raise.

    Accepted: ``[tcp|tls|ws|wss|ucx://]HOST:PORT`` (``HOST`` a name, an IPv4 address or a
    bracketed IPv6 one, ``PORT`` 1–65535) and ``inproc://…``; checked before Dask parses it,
    whose own errors are a bare ``ValueError``.

    Raises
    ------
    ConfigError
        Naming ``--scheduler`` and the form expected.
    """
    text = address.strip() if isinstance(address, str) else ""
    if text.startswith("inproc://") and len(text) > len("inproc://") and " " not in text:
        return address
    m = _ADDRESS_RE.fullmatch(text)
    if m is None or not 1 <= int(m.group("port")) <= 65535:
        raise ConfigError(
            f"--scheduler {address}: not a scheduler address; expected tcp://HOST:PORT "
            "(PORT 1-65535), e.g. tcp://127.0.0.1:8786"
        )
    return address


def _check_out(out: Path, inputs: Iterable[str | os.PathLike[str]]) -> None:
    """The output folder and its two files, checked before any cell runs."""
    from cinav.io.files import check_output

    check_output(out, option="--out", folder=True)
    existing = [p for p in inputs if os.path.lexists(p)]
    if out.is_dir():
        for name in ("spec.yaml", "results.csv"):
            check_output(out / name, option="--out", inputs=existing)


def _close(client: Any, cluster: Any) -> None:
    if client is not None:
        client.close()
    if cluster is not None:
        cluster.close()


def run_sweep(
    spec: SweepSpec,
    out_dir: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    n_workers: int = 2,
    processes: bool = True,
    progress: Progress | None = None,
    wait_s: float = 30.0,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> SweepResult:
    """Run the cells of ``spec`` not yet done and record them in ``out_dir/results.csv``.

    Parameters
    ----------
    spec : SweepSpec
        From :func:`cinav.sweep.load_spec` or :func:`cinav.sweep.parse_spec`.
    out_dir : path-like
        Created if missing; holds ``results.csv`` and ``spec.yaml``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); by default a
        :class:`~distributed.LocalCluster` is started for the run and closed after it.
    n_workers : int, default 2
        Workers of the LocalCluster (one thread each); ignored with ``scheduler``.
    processes : bool, default True
        LocalCluster workers as processes (False: threads of this process, for tests).
    progress : callable, optional
        See :data:`Progress`.
    wait_s : float, default 30
        How long to wait for a scheduler to answer and for its first worker (at most
        :data:`MAX_WAIT_S`).
    inputs : iterable of path-like
        Files the run read (the spec's ``source`` is one): ``out_dir/spec.yaml`` and
        ``out_dir/results.csv`` must not be one of them.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        Bad ``n_workers``, ``wait_s`` or ``out_dir``, a scheduler address that is not one,
        or a scheduler that cannot be reached; checked before anything is written.
    DatasetError
        ``out_dir/results.csv`` exists but is not a sweep's table.

    Notes
    -----
    Cells are submitted with ``pure=False`` under the key ``sweep-<cell key>-<run>``, so a
    cell shows up by its key on the Dask dashboard and two runs never share a task. A cell
    that raises is recorded with status ``error`` and its exception; a worker that dies
    under a cell (the scheduler gives up on it) is recorded the same way. On Ctrl-C the
    pending cells are cancelled and the table holds every cell finished so far.
    """
    if (
        isinstance(n_workers, bool)
        or not isinstance(n_workers, int)
        or not 1 <= n_workers <= MAX_WORKERS
    ):
        raise ConfigError(
            f"--workers must be an integer from 1 to {MAX_WORKERS}, got {n_workers!r}"
        )
    if (
        isinstance(wait_s, bool)
        or not isinstance(wait_s, (int, float))
        or not (0 < wait_s <= MAX_WAIT_S)
    ):
        raise ConfigError(f"--wait must be > 0 and at most {MAX_WAIT_S:g} s, got {wait_s!r}")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    if spec.experiment not in EXPERIMENTS:
        raise ConfigError(f"{spec.source}: unknown experiment {spec.experiment!r}")
    t0 = time.perf_counter()
    out = Path(out_dir)
    spec_path, table_path = out / "spec.yaml", out / "results.csv"
    _check_out(out, [*inputs, spec.source])
    cells = spec.cells()
    table = ResultsTable.load(table_path)
    table.add_columns(EXPERIMENTS[spec.experiment].param_names)
    todo = [c for c in cells if table.status(c.key) != "ok"]
    # connect before anything is written: a scheduler that cannot be reached leaves no trace
    client, cluster = _connect(scheduler, n_workers, processes, wait_s) if todo else (None, None)
    try:
        out.mkdir(exist_ok=True)
        _write_spec(spec, spec_path)
    except OSError as write_error:
        _close(client, cluster)
        why = write_error.strerror or write_error
        raise ConfigError(f"--out {out}: cannot write ({why})") from None
    except BaseException:
        _close(client, cluster)
        raise
    result = SweepResult(
        out_dir=out,
        table_path=table_path,
        spec_path=spec_path,
        cells=len(cells),
        skipped=len(cells) - len(todo),
        executed=0,
        failed=0,
        workers=(),
        seconds=0.0,
    )
    if progress is not None:
        progress(0, len(todo), None)
    if client is None:
        if not table_path.exists():
            table.save()
        result.seconds = time.perf_counter() - t0
        return result

    from distributed import as_completed

    run = uuid.uuid4().hex[:8]  # names this run's tasks only; no result depends on it
    futures = {}
    workers: set[str] = set()
    try:
        for cell in todo:
            fut = client.submit(
                run_cell, cell.experiment, cell.params, pure=False, key=f"sweep-{cell.key}-{run}"
            )
            futures[fut.key] = (fut, cell)
        for fut in as_completed([f for f, _ in futures.values()]):
            cell = futures[fut.key][1]
            if fut.status == "finished":
                outcome = fut.result()
            else:  # the task itself failed: its worker died, or it was lost
                exc = fut.exception()
                outcome = {
                    "status": "error",
                    "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                    "worker": "",
                }
            row = _row(cell, outcome)
            table.upsert(row)
            table.save()
            result.rows.append(row)
            result.executed += 1
            result.failed += row["status"] != "ok"
            if row["worker"]:
                workers.add(str(row["worker"]))
            if progress is not None:
                progress(result.executed, len(todo), row)
    except BaseException:
        client.cancel([f for f, _ in futures.values()])
        raise
    finally:
        _close(client, cluster)
    result.workers = tuple(sorted(workers))
    result.seconds = time.perf_counter() - t0
    return result
