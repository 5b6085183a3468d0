"""Benchmark of ``cinav sweep``: cells per minute on a LocalCluster of 1 and of 2 workers.

Two grids — EIHA's endmember count over α and seeds (thesis A.4: ``eiha-count`` at its full
size, 1000 × 230 mixtures, cells of ~0.2 s; ``--quick`` has 4 seeds instead of 10) and the
thesis's ES on the first 12 frames of simulated walks over rooms, walks, fitness and seeds
(``egomotion-walk``, cells of seconds; ``--quick``: the clockwise walks only) — each run through
:func:`cinav.sweep.run_sweep` — the function the command calls — on a fresh LocalCluster of
single-threaded worker processes, once with 1 and once with 2 workers, each into an empty
folder (nothing skipped). Reported: wall time of the whole run (cluster start, cells, table
writes, shutdown), cells per minute, the sum of the cells' own times, the steady rate
(cells finished after the first one, per minute between the first and the last finish: no
cluster start, no worker warm-up), and the 2-worker / 1-worker ratios (the peer is the
1-worker run; ≤ 2 by construction, lower where the machine's cores are shared).

    python benchmarks/sweep.py [--quick] [--json PATH] [--seed N]
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import load_note, machine_info, make_parser, print_machine, print_table, write_json
from cinav.sweep import parse_spec, run_sweep


def _spec(quick: bool, seed: int):
    return parse_spec(
        {
            "experiment": "eiha-count",
            "quick": False,
            "grid": {
                "alpha": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                "seed": list(range(seed, seed + (4 if quick else 10))),
            },
            "fixed": {"data_seed": seed},
        },
        source="benchmarks/sweep.py",
    )


def _spec_egomotion(quick: bool, seed: int):
    """Cells of seconds: the thesis's ES on the first 12 frames of a simulated walk."""
    return parse_spec(
        {
            "experiment": "egomotion-walk",
            "quick": True,
            "grid": {
                "room": ["125", "126"],
                "walk": ["cw", "ccw", "zz"] if not quick else ["cw"],
                "fitness": ["median", "mean"],
                "seed": [seed, seed + 1],
            },
            "fixed": {"method": "es"},
        },
        source="benchmarks/sweep.py",
    )


def _run(spec, n_workers: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="cinav-sweep-bench-") as tmp:
        finished: list[float] = []

        def progress(done: int, total: int, row) -> None:
            if row is not None:
                finished.append(time.perf_counter())

        t0 = time.perf_counter()
        res = run_sweep(spec, Path(tmp), n_workers=n_workers, progress=progress)
        wall = time.perf_counter() - t0
    span = finished[-1] - finished[0] if len(finished) > 1 else float("nan")
    cell_s = sum(float(r["elapsed_s"]) for r in res.rows)
    return {
        "workers": n_workers,
        "cells": res.executed,
        "failed": res.failed,
        "workers_used": len(res.workers),
        "wall_s": wall,
        "cells_per_min": 60.0 * res.executed / wall,
        "steady_cells_per_min": 60.0 * (len(finished) - 1) / span,
        "cell_seconds_sum": cell_s,
        "cell_seconds_mean": cell_s / max(1, res.executed),
    }


def main() -> None:
    args = make_parser(__doc__.splitlines()[0]).parse_args()
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    info = machine_info()
    print_machine(info)
    grids = {
        "eiha-count (1000 × 230), cells of a fraction of a second": _spec(args.quick, args.seed),
        "egomotion-walk (ES, 12 frames, quick), cells of seconds": _spec_egomotion(
            args.quick, args.seed
        ),
    }
    results = {}
    for title, spec in grids.items():
        runs = [_run(spec, 1), _run(spec, 2)]
        ratio = runs[1]["cells_per_min"] / runs[0]["cells_per_min"]
        steady = runs[1]["steady_cells_per_min"] / runs[0]["steady_cells_per_min"]
        results[spec.experiment] = {
            "cells": len(spec.cells()),
            "runs": runs,
            "throughput_ratio_2_over_1": ratio,
            "steady_ratio_2_over_1": steady,
        }
        print_table(
            f"cinav sweep: {len(spec.cells())} cells of {title}; LocalCluster of "
            "single-threaded worker processes",
            ["workers", "cells", "failed", "wall", "cells/min", "steady/min", "Σ cell s", "mean s"],
            [
                [
                    r["workers"],
                    r["cells"],
                    r["failed"],
                    f"{r['wall_s']:.1f} s",
                    f"{r['cells_per_min']:.0f}",
                    f"{r['steady_cells_per_min']:.0f}",
                    f"{r['cell_seconds_sum']:.1f}",
                    f"{r['cell_seconds_mean']:.2f}",
                ]
                for r in runs
            ],
            notes=[
                f"2 workers / 1 worker throughput: {ratio:.2f}× end to end, {steady:.2f}× steady",
                "wall includes the cluster's start and shutdown and the atomic table rewrite "
                "after every cell",
            ],
        )
    note = load_note(load)
    print(note)
    payload = {
        "benchmark": "sweep",
        "seed": args.seed,
        "quick": args.quick,
        "machine": info,
        "grids": results,
        "load": note,
    }
    if args.json:
        write_json(args.json, payload)


if __name__ == "__main__":
    main()
