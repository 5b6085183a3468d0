"""``cinav places evaluate --config``: the written config repeats the run; bad files: one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from cinav.cli import main
from cinav.config import load_config
from cinav.errors import ConfigError
from cinav.places import (
    ConvexProtocolConfig,
    EvaluationConfig,
    LHAMProtocolConfig,
    OnlineProtocolConfig,
)

TIMING = ("ms_per_query", "seconds", "views_per_s")


def _scenes(folder, seed, n=16):
    """n blocky scenes written as PNGs; the query is a darker, noisy copy (same seed)."""
    rng = np.random.default_rng(seed)
    ref = [np.kron(rng.uniform(30, 220, (6, 16)), np.ones((20, 20))) for _ in range(n)]
    qry = [np.clip(0.8 * r + 20 + rng.normal(0, 4, r.shape), 0, 255) for r in ref]
    for name, frames in (("ref", ref), ("qry", qry)):
        (folder / name).mkdir()
        for i, f in enumerate(frames):
            Image.fromarray(f.astype(np.uint8)).save(folder / name / f"frame{i:03d}.png")
    return folder / "ref", folder / "qry"


def _untimed(d):
    if isinstance(d, dict):
        return {k: _untimed(v) for k, v in d.items() if k not in TIMING}
    if isinstance(d, list):
        return [_untimed(v) for v in d]
    return d


def test_evaluation_config_round_trips_with_nested_protocol_configs():
    cfg = EvaluationConfig(
        method="convex",
        filter="vote",
        tolerance=1,
        options={"n_components": 12, "size": [80, 30]},
        protocol="convex",
        lham=LHAMProtocolConfig(tolerance=0.5),
        convex=ConvexProtocolConfig(n_runs=2, pca_sets=(10,)),
        online=OnlineProtocolConfig(alpha=0.35),
    )
    assert cfg.options["size"] == (80, 30)  # lists from a file equal tuples from code
    assert EvaluationConfig.from_dict(cfg.to_dict()) == cfg
    assert EvaluationConfig.from_dict(EvaluationConfig().to_dict()) == EvaluationConfig()
    with pytest.raises(ConfigError, match="sequence filter"):
        EvaluationConfig(method="lham", filter="sequence")
    with pytest.raises(ConfigError, match="protocol"):
        EvaluationConfig(protocol="maze")


def test_config_file_gives_the_run_and_the_written_config_repeats_it(tmp_path, capsys):
    ref, qry = _scenes(tmp_path, seed=3)
    given = tmp_path / "given.yaml"
    given.write_text("method: pca\nfilter: vote\ntolerance: 1\noptions:\n  n_components: 6\n")
    args = ["places", "evaluate", "--reference", str(ref), "--query", str(qry)]
    assert main([*args, "--config", str(given), "--json", str(tmp_path / "a.json")]) == 0
    written = tmp_path / "a.config.yaml"
    assert f"wrote {tmp_path / 'a.json'} and {written}" in capsys.readouterr().out
    cfg = load_config(written, EvaluationConfig)
    assert (cfg.method, cfg.filter, cfg.tolerance, cfg.options) == ("pca", "vote", 1, {
        "n_components": 6
    })  # fmt: skip
    assert main([*args, "--config", str(written), "--json", str(tmp_path / "b.json")]) == 0
    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert a["options"] == {"n_components": 6} and a["filter"] == "vote"
    assert _untimed(a) == _untimed(b)
    assert load_config(tmp_path / "b.config.yaml", EvaluationConfig) == cfg
    # an option on the command line overrides the file, and is what gets written
    assert main([*args, "--config", str(written), "--filter", "none",
                 "--json", str(tmp_path / "c.json")]) == 0  # fmt: skip
    assert load_config(tmp_path / "c.config.yaml", EvaluationConfig).filter is None
    assert json.loads((tmp_path / "c.json").read_text())["filter"] is None


def test_protocol_config_file_repeats_a_walk_protocol(tmp_path):
    from cinav.simulate.optical_walk import simulate_walk

    simulate_walk(1, tmp_path / "w", travels=2, seed=0, max_frames=60)
    given = tmp_path / "p.json"
    given.write_text(json.dumps({"protocol": "online", "online": {"alpha": 0.3, "window": 2}}))
    walk = str(tmp_path / "w")
    assert main(["places", "evaluate", walk, "--config", str(given),
                 "--json", str(tmp_path / "a.json")]) == 0  # fmt: skip
    written = tmp_path / "a.config.yaml"
    assert load_config(written, EvaluationConfig).online == OnlineProtocolConfig(
        alpha=0.3, window=2
    )
    assert main(["places", "evaluate", walk, "--config", str(written),
                 "--json", str(tmp_path / "b.json")]) == 0  # fmt: skip
    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert a["config"]["alpha"] == 0.3 and a["config"]["window"] == 2
    assert _untimed(a) == _untimed(b)


@pytest.mark.parametrize(
    ("text", "suffix", "says"),
    [
        ("method: pca\nmethd: hog\n", ".yaml", "unknown key(s) methd"),
        ("method: [pca\n", ".yaml", "not valid YAML"),
        ('{"tolerance": -1}', ".json", "tolerance must be an integer"),
        ('{"convex": {"n_runs": 0}}', ".json", "ConvexProtocolConfig.n_runs"),
        ("- pca\n", ".yaml", "expected a mapping"),
    ],
)
def test_bad_config_file_is_one_line_and_exit_1(tmp_path, capsys, text, suffix, says):
    ref, qry = _scenes(tmp_path, seed=1, n=4)
    bad = tmp_path / f"bad{suffix}"
    bad.write_text(text)
    rc = main(["places", "evaluate", "--reference", str(ref), "--query", str(qry),
               "--config", str(bad)])  # fmt: skip
    out, err = capsys.readouterr()
    assert rc == 1 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("cinav: error: "), err
    assert str(bad) in lines[0] and says in lines[0], lines[0]


def test_missing_config_file_is_one_line(tmp_path, capsys):
    rc = main(["places", "evaluate", "--reference", "r", "--query", "q",
               "--config", str(tmp_path / "nope.yaml")])  # fmt: skip
    err = capsys.readouterr().err.splitlines()
    assert rc == 1 and len(err) == 1 and err[0].startswith("cinav: error: ")
    assert "nope.yaml: cannot read the config file" in err[0]


# --- cinav places map / localise (issue 17) ---------------------------------------------


def test_map_then_localise_a_folder_writes_one_record_per_frame(tmp_path, capsys):
    ref, qry = _scenes(tmp_path, seed=4, n=10)
    out = tmp_path / "m.npz"
    assert main(["places", "map", str(ref), "--method", "hog", "--out", str(out)]) == 0
    assert "hog map of 10 places" in capsys.readouterr().out
    lines = tmp_path / "loc.jsonl"
    args = ["places", "localise", "--map", str(out), str(qry), "--json-lines", str(lines)]
    assert main([*args, "--filter", "vote"]) == 0
    records = [json.loads(x) for x in lines.read_text().splitlines()]
    assert [r["frame"] for r in records] == list(range(10))
    assert np.mean([r["place"] == r["frame"] for r in records]) >= 0.8
    assert {"place", "raw_place", "outcome", "score", "seconds", "map_frame"} <= set(records[0])
    capsys.readouterr()
    assert main(["places", "localise", "--map", str(out), str(qry), "--max-frames", "3",
                 "--json-lines", "-"]) == 0  # fmt: skip
    assert len(capsys.readouterr().out.strip().splitlines()) == 3


def test_map_and_localise_bad_inputs_are_one_line_errors(tmp_path, capsys):
    ref, qry = _scenes(tmp_path, seed=5, n=6)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 truncated")
    cases = [
        (["places", "localise", "--map", str(bad), str(qry)], str(bad)),
        (["places", "localise", "--map", str(tmp_path / "nope.npz"), str(qry)], "nope.npz"),
        (["places", "map", str(ref), "--out", str(tmp_path / "no" / "m.npz")], "does not exist"),
        (["places", "map", str(ref), "--spacing", "0.6", "--out", str(tmp_path / "m.npz")],
         "odometry"),
        (["places", "map", str(ref), "--method", "sift", "--out", str(tmp_path / "m.npz")],
         "method"),
    ]  # fmt: skip
    for argv, needle in cases:
        assert main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert needle in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "m.npz").exists()
    assert main(["places", "map", str(ref), "--out", str(tmp_path / "m.npz")]) == 0
    # the output is checked before any frame is read: a missing folder fails at once
    argv = ["places", "localise", "--map", str(tmp_path / "m.npz"), str(tmp_path / "missing"),
            "--json-lines", str(tmp_path / "no" / "x.jsonl")]  # fmt: skip
    assert main(argv) == 1
    assert "--json-lines" in capsys.readouterr().err
