"""The evaluate_traversals entry point and ``cinav places evaluate``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from cinav import ConfigError, InputError
from cinav.cli import main
from cinav.places.evaluate import METHODS, evaluate_traversals


def places(n=24, seed=0):
    """n distinct blocky scenes; a query copy has noise and a brightness change."""
    rng = np.random.default_rng(seed)
    ref = [np.kron(rng.uniform(30, 220, (6, 16)), np.ones((20, 20))) for _ in range(n)]
    qry = [np.clip(0.8 * r + 20 + rng.normal(0, 4, r.shape), 0, 255) for r in ref]
    return [r.astype(np.uint8) for r in ref], [q.astype(np.uint8) for q in qry]


def write(folder, frames):
    folder.mkdir()
    for i, f in enumerate(frames):
        Image.fromarray(f).save(folder / f"frame{i:03d}.png")


@pytest.mark.parametrize("method", ["dct", "hog", "patchnorm", "pca", "lham-rank"])
def test_methods_recognise_noisy_copies(method):
    ref, qry = places()
    r = evaluate_traversals(ref, qry, method=method, tolerance=0)
    assert r.recall_at_1 >= 0.9, (method, r.predictions)
    assert r.n_queries == 24 and r.ms_per_query > 0


def test_shuffled_queries_are_not_recognised():
    ref, qry = places()
    order = np.random.default_rng(1).permutation(len(qry))
    r = evaluate_traversals(ref, [qry[i] for i in order], method="hog", tolerance=0)
    assert r.recall_at_1 == np.mean(order == np.arange(len(order)))  # right only by luck


def test_vote_filter_applies_to_index_methods_and_errors():
    ref, qry = places()
    r = evaluate_traversals(ref, qry, method="pca", filter="vote", tolerance=2)
    assert r.filter == "vote" and 0 <= r.recall_at_1 <= 1
    with pytest.raises(ConfigError, match="sequence filter"):
        evaluate_traversals(ref, qry, method="convex", filter="sequence")
    with pytest.raises(ConfigError, match="method must be one of"):
        evaluate_traversals(ref, qry, method="sift")
    with pytest.raises(InputError, match="reference 24, query 3"):
        evaluate_traversals(ref, qry[:3])
    assert {"lham", "convex", "pca", "dct", "dct-online", "hog"} <= set(METHODS)


def test_cli_evaluate_traversals(tmp_path, capsys):
    ref, qry = places()
    write(tmp_path / "ref", ref)
    write(tmp_path / "qry", qry)
    out = tmp_path / "r.json"
    args = ["places", "evaluate", "--reference", str(tmp_path / "ref"), "--query"]
    code = main([*args, str(tmp_path / "qry"), "--method", "dct", "--json", str(out)])
    assert code == 0
    d = json.loads(out.read_text())
    assert d["method"] == "dct" and d["n_queries"] == 24 and d["recall_at_1"] >= 0.9
    assert "ms_per_query" in d
    code = main([*args, str(tmp_path / "qry"), "--method", "lham", "--filter", "sequence"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and err[0].startswith("cinav: error:")


def test_cli_protocol_on_a_simulated_walk(tmp_path):
    from cinav.simulate.optical_walk import simulate_walk

    simulate_walk(1, tmp_path / "w", travels=2, seed=0, max_frames=150)
    out = tmp_path / "p.json"
    assert main(["places", "evaluate", str(tmp_path / "w"), "--protocol", "online",
                 "--json", str(out)]) == 0  # fmt: skip
    d = json.loads(out.read_text())
    assert len(d["raw_rates"]) == 2 and d["n_landmarks"] >= 3
    assert d["raw_rates"][1] > 2.0 / d["n_landmarks"]
    assert main(["places", "evaluate", str(tmp_path / "w"), "--protocol", "maze"]) == 1
    assert main(["places", "evaluate", "--protocol", "online"]) == 1
