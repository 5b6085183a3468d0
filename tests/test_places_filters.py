"""The voting filter (thesis 2.5, our documented reading) and the sequence filter."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.places.filters import (
    enhance_contrast,
    error_structure,
    sequence_filter,
    sequence_scores,
    vote_filter,
)


def test_vote_filter_hand_worked_sequence():
    raw = [0, 0, 1, 0, 5, 1, 1, 2, 2, 9, 9, 9, 3]
    # t4: 5 is a forbidden jump, 0 and 1 tie, 0 is more recent; t10: 9 forbidden, keep 2;
    # t11: three 9s relocalise; t12: 3 is forbidden from 9
    expected = [0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 9, 9]
    assert vote_filter(raw).tolist() == expected


def test_vote_filter_three_way_tie_goes_to_the_most_recent_allowed():
    assert vote_filter([0, 0, 0, 2, 1, 3]).tolist() == [0, 0, 0, 0, 1, 3]
    # the most recent voter is forbidden (|5 - 1| > 2): the next most recent allowed one wins
    assert vote_filter([1, 1, 1, 0, 2, 5]).tolist() == [1, 1, 1, 1, 2, 2]


def test_vote_filter_forbidden_jumps_never_pass_without_unanimity():
    rng = np.random.default_rng(3)
    raw = rng.integers(0, 30, size=400)
    out = vote_filter(raw, max_jump=2)
    r = np.asarray(raw)
    unanimous = np.zeros(400, dtype=bool)
    unanimous[2:] = (r[2:] == r[1:-1]) & (r[1:-1] == r[:-2])
    jumps = np.abs(np.diff(out)) > 2
    assert np.all(unanimous[1:][jumps])
    # every output is one of its voters or the previous output
    for t in range(1, 400):
        assert out[t] in set(r[max(0, t - 2) : t + 1]) | {out[t - 1]}


def test_vote_filter_without_restriction_is_the_majority():
    assert vote_filter([4, 9, 4, 9, 9, 1], max_jump=None).tolist() == [4, 9, 4, 9, 9, 9]


def test_vote_filter_rejects_bad_input():
    with pytest.raises(InputError):
        vote_filter([[1, 2]])
    with pytest.raises(InputError):
        vote_filter([0.5, 1.0])
    with pytest.raises(ConfigError):
        vote_filter([1, 2], window=0)


def test_enhance_contrast_is_row_standardised_locally():
    D = np.tile(np.arange(20.0), (3, 1)) * np.array([[1.0], [10.0], [0.1]])
    E = enhance_contrast(D, window=5)
    assert np.allclose(E[0], E[1]) and np.allclose(E[0], E[2])


def test_sequence_filter_recovers_a_diagonal_from_noise():
    rng = np.random.default_rng(0)
    n = 120
    D = rng.normal(1.0, 0.3, size=(n, n))
    D[np.arange(n), np.arange(n)] -= 0.4  # a weak true diagonal
    single = np.mean(np.argmin(D, axis=1) == np.arange(n))
    seq = sequence_filter(D, ds=20, enhance=30)
    assert single < 0.5
    assert np.mean(np.abs(seq - np.arange(n)) <= 1) > 0.9


def test_sequence_scores_follow_the_velocity():
    n = 60
    D = np.ones((n, 2 * n))
    D[np.arange(n), 2 * np.arange(n)] = 0.0  # the query moves 2 references per frame
    S = sequence_scores(D, ds=9, velocities=(1.0, 2.0))
    assert np.array_equal(np.argmin(S[5:-5], axis=1), 2 * np.arange(5, n - 5))
    S1 = sequence_scores(D, ds=9, velocities=(1.0,))
    assert S1[30, 60] > S[30, 60]


def test_sequence_filter_causal_uses_only_the_past():
    rng = np.random.default_rng(1)
    D = rng.normal(size=(40, 40))
    D2 = D.copy()
    D2[30:] = rng.normal(size=(10, 40))
    a = sequence_filter(D, causal=True, enhance=None)
    b = sequence_filter(D2, causal=True, enhance=None)
    assert np.array_equal(a[:30], b[:30])


def test_error_structure_bounds_what_the_vote_repairs():
    rng = np.random.default_rng(0)
    truth = np.repeat(np.arange(20), 15)
    flicker = truth.copy()
    flicker[rng.choice(np.arange(2, truth.size), 30, replace=False)] += 1  # scattered errors
    runs = truth.copy()
    runs[90:105] += 1  # the same number of wrong frames in two runs, each within one landmark
    runs[150:165] += 1
    e_f, e_r = error_structure(flicker, truth), error_structure(runs, truth)
    assert e_f["wrong_frames"] == e_r["wrong_frames"] == 30
    assert e_r["mean_wrong_run"] == e_r["max_wrong_run"] == 15 and e_r["isolated"] == 0.0
    assert e_f["isolated"] > 0.05 and e_f["off_by_one"] == e_r["off_by_one"] == 1.0
    for rec, e in ((flicker, e_f), (runs, e_r)):
        repaired = np.mean(vote_filter(rec) == truth) - e["correct"]
        assert repaired <= e["isolated"] + 1e-12  # never more than the isolated errors
    assert np.mean(vote_filter(flicker) == truth) > e_f["correct"]
    assert np.mean(vote_filter(runs) == truth) <= e_r["correct"]
    with pytest.raises(InputError):
        error_structure([0, 1], [0])
