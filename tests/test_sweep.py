"""``cinav sweep``: specs, cell keys, the results table and runs on Dask distributed."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
yaml = pytest.importorskip("yaml")

from cinav.cli import main  # noqa: E402
from cinav.errors import ConfigError  # noqa: E402
from cinav.sweep import (  # noqa: E402
    EXPERIMENTS,
    ResultsTable,
    cell_key,
    load_spec,
    parse_spec,
    run_cell,
    run_sweep,
)

REPO = Path(__file__).resolve().parent.parent

#: a small LAAM grid: each cell takes milliseconds
TINY = {
    "experiment": "laam-endmembers",
    "grid": {"n_endmembers": [2, 3, 4], "data_seed": [0, 1]},
    "fixed": {"n_samples": 40, "n_features": 12, "n_true": 3},
}


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _write(path: Path, data: object) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


# --- specs ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "where", "what"),
    [
        ([1, 2], "", "must be a mapping"),
        (
            {"experiment": "eiha-count", "grid": {"alpha": [1]}, "colour": 1},
            "colour",
            "unknown key",
        ),
        ({"grid": {"alpha": [1]}}, "experiment", "missing"),
        ({"experiment": "nope", "grid": {"alpha": [1]}}, "experiment", "unknown experiment"),
        ({"experiment": "eiha-count", "grid": {}}, "grid", "empty"),
        ({"experiment": "eiha-count"}, "grid", "empty"),
        ({"experiment": "eiha-count", "grid": {"beta": [1]}}, "grid.beta", "unknown parameter"),
        ({"experiment": "eiha-count", "grid": {"alpha": []}}, "grid.alpha", "empty list"),
        ({"experiment": "eiha-count", "grid": {"alpha": 3}}, "grid.alpha", "expected a list"),
        ({"experiment": "eiha-count", "grid": {"alpha": [1, "x"]}}, "grid.alpha[1]", "number"),
        ({"experiment": "eiha-count", "grid": {"alpha": [-1]}}, "grid.alpha[0]", "≥ 0"),
        ({"experiment": "eiha-count", "grid": {"alpha": [1, 1.0]}}, "grid.alpha", "repeated"),
        ({"experiment": "eiha-count", "grid": {"seed": [0.5]}}, "grid.seed[0]", "integer"),
        (
            {"experiment": "egomotion-walk", "grid": {"room": [127]}},
            "grid.room[0]",
            "one of 125, 126",
        ),
        (
            {"experiment": "eiha-count", "grid": {"alpha": [1]}, "fixed": {"alpha": 2}},
            "fixed.alpha",
            "also in grid",
        ),
        ({"experiment": "eiha-count", "grid": {"alpha": [1]}, "fixed": {"k": 2}}, "fixed.k", ""),
        ({"experiment": "eiha-count", "grid": {"alpha": [1]}, "quick": "yes"}, "quick", ""),
    ],
)
def test_bad_specs_name_the_file_and_the_key(tmp_path, data, where, what):
    path = _write(tmp_path / "bad.yaml", data)
    with pytest.raises(ConfigError) as info:
        load_spec(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {where}")
    assert what in message


def test_missing_and_unparsable_spec_files(tmp_path):
    with pytest.raises(ConfigError, match="no such sweep spec"):
        load_spec(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: [unclosed\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.yaml: line \d+: not valid YAML"):
        load_spec(bad)


def test_cells_are_the_product_of_the_grid_with_complete_typed_params():
    spec = parse_spec(
        {
            "experiment": "eiha-count",
            "quick": True,
            "grid": {"alpha": [1, 2.5], "seed": [0, 1, 2]},
            "fixed": {"n_true": 4},
        }
    )
    cells = spec.cells()
    assert len(cells) == 6
    assert [(c.params["alpha"], c.params["seed"]) for c in cells[:3]] == [
        (1.0, 0),
        (1.0, 1),
        (1.0, 2),
    ]
    for c in cells:
        assert list(c.params) == list(EXPERIMENTS["eiha-count"].param_names)
        assert isinstance(c.params["alpha"], float)
        assert c.params["n_true"] == 4
        assert c.params["n_samples"] == 400  # the quick default
    assert len({c.key for c in cells}) == 6
    full = parse_spec({"experiment": "eiha-count", "grid": {"alpha": [1]}}).cells()[0]
    assert full.params["n_samples"] == 1000
    assert full.key != cells[0].key


def test_cell_keys_are_stable():
    # pinned: a change of the key's definition would make every rerun redo every cell
    assert cell_key("eiha-count", {"alpha": 3.0, "seed": 0}) == cell_key(
        "eiha-count", {"seed": 0, "alpha": 3.0}
    )
    assert cell_key("eiha-count", {"alpha": 3.0, "seed": 0}) == "a9725f6d853db71b"
    assert cell_key("eiha-count", {"alpha": 3.0}) != cell_key("laam-endmembers", {"alpha": 3.0})
    # YAML's 5 and 5.0 for a float parameter, 125 and "125" for a string one: one cell
    a = parse_spec({"experiment": "eiha-count", "grid": {"alpha": [5]}}).cells()[0]
    b = parse_spec({"experiment": "eiha-count", "grid": {"alpha": [5.0]}}).cells()[0]
    assert a.key == b.key
    r1 = parse_spec({"experiment": "egomotion-walk", "grid": {"room": [125]}}).cells()[0]
    r2 = parse_spec({"experiment": "egomotion-walk", "grid": {"room": ["125"]}}).cells()[0]
    assert r1.key == r2.key and r1.params["room"] == "125"


def test_registry_metrics_do_not_shadow_parameters():
    from cinav.egomotion.evaluate import METHOD_ROWS

    assert set(EXPERIMENTS["egomotion-walk"].param("method").choices) == set(METHOD_ROWS)
    r = run_cell("laam-endmembers", parse_spec(TINY).cells()[0].params)
    assert r["status"] == "ok"
    assert not set(r["metrics"]) & set(EXPERIMENTS["laam-endmembers"].param_names)


@pytest.mark.parametrize("path", sorted((REPO / "examples" / "sweeps").glob("*.yaml")))
def test_example_specs_are_valid(path):
    spec = load_spec(path)
    assert spec.quick
    assert 1 <= len(spec.cells()) <= 24


def test_spec_round_trips_and_the_resolved_spec_is_a_spec():
    from cinav.sweep import SweepSpec

    spec = parse_spec(TINY, source="tiny.yaml")
    assert SweepSpec.from_dict(spec.to_dict()) == spec
    resolved = spec.resolved()
    assert resolved["defaults"] == {"noise": 0.1}  # the only parameter not given
    again = parse_spec(resolved, source="spec.yaml")
    assert again.defaults == {"noise": 0.1} and SweepSpec.from_dict(again.to_dict()) == again
    assert [c.key for c in again.cells()] == [c.key for c in spec.cells()]
    assert again.resolved() == resolved  # feeding it back writes the same spec.yaml
    with pytest.raises(ConfigError, match=r"spec\.yaml: cells: the spec says 5 cells but its grid"):
        parse_spec({**resolved, "cells": 5}, source="spec.yaml")
    with pytest.raises(
        ConfigError, match=r"spec\.yaml: defaults\.n_samples: also in grid or fixed"
    ):
        parse_spec({**resolved, "defaults": {"n_samples": 3}}, source="spec.yaml")


def test_config_values_go_under_the_spec_fixed(tmp_path):
    spec_path = _write(tmp_path / "s.yaml", {**TINY, "fixed": {"n_samples": 40}})
    config = tmp_path / "fixed.json"
    config.write_text(json.dumps({"n_samples": 99, "n_features": 12, "n_true": 3}))
    spec = load_spec(spec_path, config=config)
    # the spec's own fixed value wins; the others become fixed values
    assert spec.fixed == {"n_samples": 40, "n_features": 12, "n_true": 3}
    assert [c.key for c in spec.cells()] == [c.key for c in parse_spec(TINY).cells()]
    (tmp_path / "wrapped.yaml").write_text("config:\n  noise: 0.2\n")
    assert load_spec(spec_path, config=tmp_path / "wrapped.yaml").fixed["noise"] == 0.2
    for text, says in (('{"alpha": 1}', "alpha: unknown parameter of laam-endmembers"),
                       ('{"n_true": "x"}', "n_true: expected an integer"),
                       ("[1, 2]", "expected a mapping")):  # fmt: skip
        config.write_text(text)
        with pytest.raises(ConfigError, match=f"^{re.escape(str(config))}: .*{re.escape(says)}"):
            load_spec(spec_path, config=config)


def test_cells_are_seeded_and_their_numbers_mean_something():
    params = (
        parse_spec(
            {
                "experiment": "eiha-count",
                "grid": {"alpha": [1.5]},
                "fixed": {"n_samples": 300, "n_features": 40, "n_true": 4},
            }
        )
        .cells()[0]
        .params
    )
    a, b = run_cell("eiha-count", params), run_cell("eiha-count", params)
    assert a["status"] == "ok", a["error"]
    assert a["metrics"]["n_endmembers"] == b["metrics"]["n_endmembers"]
    assert a["metrics"]["true_endmembers_found"] == 4  # all of a 4-endmember mixture
    assert a["worker"] == "local"


# --- runs -------------------------------------------------------------------------------------


def test_local_cluster_run_writes_every_row_and_a_rerun_skips_them(tmp_path):
    spec = parse_spec(TINY)
    seen = []
    res = run_sweep(
        spec, tmp_path, n_workers=2, processes=False, progress=lambda d, t, r: seen.append(d)
    )
    assert (res.cells, res.executed, res.skipped, res.failed) == (6, 6, 0, 0)
    assert seen == [0, 1, 2, 3, 4, 5, 6]
    rows = _rows(tmp_path / "results.csv")
    assert {r["key"] for r in rows} == {c.key for c in spec.cells()}
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows)
    assert all(float(r["elapsed_s"]) > 0 and r["worker"] for r in rows)
    assert {int(r["endmembers_returned"]) for r in rows} == {2, 3, 4}
    residual = {(r["data_seed"], r["n_endmembers"]): float(r["relative_residual"]) for r in rows}
    for seed in ("0", "1"):  # more LAAM endmembers span more of a 3-endmember mixture
        assert residual[seed, "2"] > residual[seed, "3"] > residual[seed, "4"] > 0
        assert residual[seed, "4"] < 0.5
    resolved = yaml.safe_load((tmp_path / "spec.yaml").read_text())
    assert resolved["grid"] == TINY["grid"] and resolved["cells"] == 6
    assert resolved["defaults"]["noise"] == 0.1

    again = run_sweep(spec, tmp_path, processes=False)
    assert (again.executed, again.skipped) == (0, 6)
    assert _rows(tmp_path / "results.csv") == rows

    # a partial table (two rows lost) resumes with exactly those two cells
    table = ResultsTable.load(tmp_path / "results.csv")
    lost = list(table.rows)[1:3]
    for key in lost:
        del table.rows[key]
    table.save()
    resumed = run_sweep(spec, tmp_path, n_workers=1, processes=False)
    assert (resumed.executed, resumed.skipped) == (2, 4)
    assert sorted(r["key"] for r in resumed.rows) == sorted(lost)
    assert len(_rows(tmp_path / "results.csv")) == 6
    assert not list(tmp_path.glob(".*.tmp"))


def test_failing_cell_is_recorded_and_retried(tmp_path):
    data = dict(TINY, grid={"n_endmembers": [2, 3, 50]})  # 50 > n_features = 12
    spec = parse_spec(data)
    res = run_sweep(spec, tmp_path, processes=False)
    assert (res.executed, res.failed) == (3, 1)
    by_n = {r["n_endmembers"]: r for r in _rows(tmp_path / "results.csv")}
    assert by_n["50"]["status"] == "error"
    assert by_n["50"]["error"].startswith("ConfigError: n_endmembers 50 > n_features 12")
    assert by_n["50"]["endmembers_returned"] == ""
    assert by_n["2"]["status"] == by_n["3"]["status"] == "ok"
    again = run_sweep(spec, tmp_path, processes=False)
    assert (again.executed, again.skipped, again.failed) == (1, 2, 1)
    assert len(_rows(tmp_path / "results.csv")) == 3


def test_interrupted_run_leaves_a_complete_table(tmp_path):
    spec = parse_spec(TINY)

    def stop_after_two(done, total, row):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, n_workers=1, processes=False, progress=stop_after_two)
    rows = _rows(tmp_path / "results.csv")
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    assert not list(tmp_path.glob(".*.tmp"))
    res = run_sweep(spec, tmp_path, n_workers=1, processes=False)
    assert (res.executed, res.skipped) == (4, 2)


def test_table_round_trips_and_rejects_foreign_csv(tmp_path):
    t = ResultsTable(tmp_path / "results.csv")
    t.upsert({"key": "a", "experiment": "x", "p": 0.1 + 0.2, "status": "ok", "error": ""})
    t.upsert({"key": "b", "experiment": "x", "q": 'with "quotes", commas\nand lines'})
    t.save()
    back = ResultsTable.load(t.path)
    assert float(back.rows["a"]["p"]) == 0.1 + 0.2
    assert back.rows["b"]["q"] == 'with "quotes", commas\nand lines'
    assert back.status("a") == "ok" and back.status("b") is None and back.status("c") is None
    (tmp_path / "other.csv").write_text("x,y\n1,2\n")
    with pytest.raises(Exception, match="not a sweep results table"):
        ResultsTable.load(tmp_path / "other.csv")


# --- command line -----------------------------------------------------------------------------


def test_cli_runs_a_sweep(tmp_path, capsys):
    spec = _write(tmp_path / "tiny.yaml", TINY)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    assert len(_rows(out / "results.csv")) == 6
    assert "6 cells of laam-endmembers: 6 run now (0 failed)" in capsys.readouterr().out
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    assert "0 run now (0 failed), 6 already done" in capsys.readouterr().out


def test_cli_config_and_the_written_spec_repeat_the_run(tmp_path, capsys):
    spec = _write(tmp_path / "s.yaml", {**TINY, "fixed": {"n_samples": 40}})
    config = _write(tmp_path / "fixed.yaml", {"n_features": 12, "n_true": 3})
    out, out2 = tmp_path / "out", tmp_path / "out2"
    assert main(["sweep", str(spec), "--config", str(config), "--out", str(out), "-n", "1"]) == 0
    assert main(["sweep", str(out / "spec.yaml"), "--out", str(out2), "-n", "1"]) == 0
    assert (out / "spec.yaml").read_text() == (out2 / "spec.yaml").read_text()
    timing = ("elapsed_s", "fit_seconds", "worker")

    def untimed(folder):
        return sorted(
            (
                {k: v for k, v in r.items() if k not in timing}
                for r in _rows(folder / "results.csv")
            ),
            key=lambda r: r["key"],
        )

    assert untimed(out) == untimed(out2) and len(untimed(out)) == 6
    assert {r["key"] for r in untimed(out)} == {c.key for c in parse_spec(TINY).cells()}
    bad = _write(tmp_path / "bad.yaml", {"n_featurez": 12})
    capsys.readouterr()
    assert main(["sweep", str(spec), "--config", str(bad), "--out", str(tmp_path / "o3")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"cinav: error: {bad}: n_featurez: unknown parameter") and "\n" not in err


def test_cli_bad_spec_is_one_line_and_exit_1(tmp_path, capsys):
    spec = _write(tmp_path / "bad.yaml", {"experiment": "eiha-count", "grid": {"beta": [1]}})
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("cinav: error: ") and "grid.beta" in err and "\n" not in err
    assert not (tmp_path / "out").exists()
    assert main(["sweep", str(tmp_path / "tiny.yaml"), "--out", str(tmp_path), "-n", "0"]) == 1
    assert "no such sweep spec" in capsys.readouterr().err


def test_cli_bad_scheduler_is_one_line(tmp_path, capsys):
    spec = _write(tmp_path / "tiny.yaml", TINY)
    out = str(tmp_path / "o")
    code = main(["sweep", str(spec), "--out", out, "--scheduler", "tcp://x:1", "--wait", "2"])
    assert code == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("cinav: error: --scheduler tcp://x:1: ") and "\n" not in err


# --- a real scheduler and two workers -----------------------------------------------------------


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
    for p in reversed(procs):
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def test_sweep_through_a_dask_scheduler_and_two_workers(tmp_path, capsys):
    from distributed import Client

    sched_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen] = []
    logs = []

    def spawn(*args: str) -> None:
        log = (tmp_path / f"proc{len(procs)}.log").open("w")
        logs.append(log)
        procs.append(subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=log))

    try:
        spawn(
            "distributed.cli.dask_scheduler",
            "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
            "--scheduler-file", str(sched_file),
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, "the scheduler exited"
            assert time.monotonic() < deadline, "no scheduler file after 60 s"
            time.sleep(0.2)
        for _ in range(2):
            spawn(
                "distributed.cli.dask_worker",
                "--scheduler-file", str(sched_file), "--host", "127.0.0.1",
                "--nthreads", "1", "--no-dashboard", "--no-nanny",
            )  # fmt: skip
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            workers = set(client.scheduler_info()["workers"])
        assert len(workers) == 2

        data = {
            "experiment": "eiha-count",
            "grid": {"alpha": [1.0, 2.0, 3.0, 4.0], "seed": [0, 1]},
            "fixed": {"n_samples": 150, "n_features": 30, "n_true": 4},
        }
        spec = _write(tmp_path / "eiha.yaml", data)
        out = tmp_path / "out"
        assert main(["sweep", str(spec), "--out", str(out), "--scheduler", address]) == 0
        rows = _rows(out / "results.csv")
        assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
        used = {r["worker"] for r in rows}
        assert used <= workers
        assert len(used) == 2, f"all cells ran on {used}"
        assert all(math.isfinite(float(r["n_endmembers"])) for r in rows)
        assert "2 worker(s)" in capsys.readouterr().out
    finally:
        _stop(procs)
        for log in logs:
            log.close()
    assert all(p.poll() is not None for p in procs)


# --- bounds and addresses checked before anything runs (issue 15) -----------------------------


@pytest.mark.parametrize(
    "address",
    ["tcp://127.0.0.1:8786", "127.0.0.1:8786", "tls://sched.example.org:443", "tcp://[::1]:8786",
     "inproc://10.0.0.1/1234/1", "ws://host-1:9000/"],
)  # fmt: skip
def test_scheduler_addresses_dask_reads_are_accepted(address):
    from cinav.sweep.runner import check_scheduler_address

    assert check_scheduler_address(address) == address


@pytest.mark.parametrize(
    "address", ["not-an-address", "tcp://host", "tcp://host:0", "tcp://host:70000", "", "tcp://:1"]
)
def test_bad_scheduler_addresses_are_a_config_error(address):
    from cinav.sweep.runner import check_scheduler_address

    with pytest.raises(ConfigError, match="--scheduler"):
        check_scheduler_address(address)


def test_grid_is_bounded_before_its_cells_are_built():
    from cinav.sweep.spec import MAX_CELLS

    side = int(MAX_CELLS**0.5)
    ok = {"experiment": "eiha-count", "grid": {"alpha": list(range(side)), "seed": [0]}}
    assert len(parse_spec(ok).grid["alpha"]) == side
    big = {"experiment": "eiha-count", "grid": {"alpha": list(range(side + 1)),
           "seed": list(range(side))}}  # fmt: skip
    with pytest.raises(ConfigError, match=f"at most {MAX_CELLS}"):
        parse_spec(big)
