"""Filters on a stream of place recognitions (thesis section 2.5, table 2.8), pure.

:func:`vote_filter` is the thesis's mechanism: "the voting between the three last
recognitions … The winning landmark is the one recognized. … we restrict the transitions to
those between neighboring nodes whose index distance is two or less." :func:`sequence_filter`
is the stronger filter of the "beyond the thesis" item: SeqSLAM's (Milford & Wyeth 2012)
contrast-enhanced difference matrix and best straight-line sequence score.

Our reading of the voting filter (the text leaves the cases below open)
-----------------------------------------------------------------------
At step t the voters are the raw recognitions ``r[t−window+1 … t]`` (fewer at the start).
The previous output is ``y[t−1]``; a landmark ``l`` is *allowed* when
``|l − y[t−1]| ≤ max_jump`` (every landmark is allowed at t = 0).

1. **Unanimity relocalises.** When every one of ``window`` (three) voters names the same
   landmark, it wins even if the jump is forbidden. Without this rule one wrong early output
   would lock the filter away from the true landmark for ever (a forbidden landmark could
   never be reached); three agreeing views are the strongest evidence the filter ever sees.
2. Otherwise the winner is the **allowed** landmark with the most votes.
3. **Ties** (e.g. a 3-way tie, three different recognitions) go to the allowed landmark
   recognised most recently.
4. **No allowed voter** (all voters forbidden, not unanimous): the previous output is kept.

The landmark index is the node number of the topological map, landmarks numbered in the
order they were discovered along the map travel, so "index distance" is distance along the
route.

Our sequence filter
-------------------
Given the difference matrix ``D`` (query × reference), each row is contrast-enhanced over a
local window of ``enhance`` references (``(D − local mean) / local std``, SeqSLAM's "local
contrast enhancement"), then every (query i, reference j) is scored by the mean enhanced
difference along the best straight line through (i, j) over the ``ds`` queries centred on i,
with slopes (references per query) in ``velocities``. The recognised reference of query i is
the j of the lowest score. Centred windows use future frames: this is the offline
(map-to-map) form; ``causal=True`` uses the ``ds`` queries ending at i, as a robot would.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from cinav.errors import ConfigError, InputError

__all__ = [
    "OnlineVoteFilter",
    "enhance_contrast",
    "error_structure",
    "sequence_filter",
    "sequence_scores",
    "vote_filter",
]


def error_structure(recognitions: object, truth: object) -> dict[str, float]:
    """How the wrong recognitions of a stream are laid out in time: what a vote can repair.

    A majority of the last three recognitions corrects a wrong frame only where the two
    frames before it named the right landmark; a run of wrong frames outvotes it. So the
    fraction of *isolated* errors is what the vote of table 2.8 can add to table 2.7 (section
    2.5), apart from the wrong recognitions its jump rule rejects (more than ``max_jump``
    landmarks from the previous output), which ``off_by_one`` errors never are.

    Parameters
    ----------
    recognitions, truth : array_like of int, shape (n,)
        Recognised and true landmark per frame, in time order.

    Returns
    -------
    dict
        ``correct`` (fraction), ``wrong_frames`` (count), ``mean_wrong_run`` and
        ``max_wrong_run`` (frames in a run of consecutive wrong recognitions), ``isolated``
        (fraction of frames wrong with the two previous frames recognised as this frame's true
        landmark), ``off_by_one`` (fraction of the wrong
        frames recognised as a neighbouring landmark, index ±1: the boundary between two
        landmarks' regions), ``switch_rate`` (fraction of frames whose recognition differs from
        the previous one's) and ``true_switch_rate`` (the same of ``truth``).

    Examples
    --------
    >>> e = error_structure([0, 0, 1, 0, 2, 2, 2], [0, 0, 0, 0, 1, 1, 1])
    >>> e["wrong_frames"], e["isolated"], e["mean_wrong_run"]
    (4, 0.14285714285714285, 2.0)
    """
    r, g = np.asarray(recognitions), np.asarray(truth)
    if r.ndim != 1 or r.shape != g.shape:
        raise InputError(
            f"error_structure: expected two 1-D sequences of one length, got {r.shape} "
            f"and {g.shape}"
        )
    if r.size == 0:
        raise InputError("error_structure: no recognitions")
    wrong = r != g
    edges = np.diff(np.r_[0, wrong.astype(np.int8), 0])
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    isolated = np.zeros(r.size, dtype=bool)
    isolated[2:] = wrong[2:] & (r[1:-1] == g[2:]) & (r[:-2] == g[2:])
    n_wrong = int(wrong.sum())
    return {
        "correct": float(np.mean(~wrong)),
        "wrong_frames": n_wrong,
        "mean_wrong_run": float(runs.mean()) if runs.size else 0.0,
        "max_wrong_run": int(runs.max()) if runs.size else 0,
        "isolated": float(np.mean(isolated)),
        "off_by_one": float(np.mean(np.abs(r[wrong] - g[wrong]) == 1)) if n_wrong else 0.0,
        "switch_rate": float(np.mean(r[1:] != r[:-1])) if r.size > 1 else 0.0,
        "true_switch_rate": float(np.mean(g[1:] != g[:-1])) if g.size > 1 else 0.0,
    }


def vote_filter(recognitions: object, *, window: int = 3, max_jump: int | None = 2) -> np.ndarray:
    """The voting filter of section 2.5 (table 2.7 → 2.8); module docstring: our reading.

    Parameters
    ----------
    recognitions : array_like of int, shape (n,)
        Raw landmark index recognised for each view, in time order.
    window : int, default 3
        How many of the latest recognitions vote.
    max_jump : int or None, default 2
        Largest allowed change of landmark index between consecutive outputs; ``None``:
        no restriction (plain majority vote).

    Returns
    -------
    ndarray of int, shape (n,)
        The filtered recognitions.

    Examples
    --------
    >>> vote_filter([0, 0, 1, 0, 7, 1, 2]).tolist()
    [0, 0, 0, 0, 0, 1, 2]
    """
    r = np.asarray(recognitions)
    if r.ndim != 1 or (r.size and not np.issubdtype(r.dtype, np.integer)):
        raise InputError(f"vote_filter: expected a 1-D integer sequence, got shape {r.shape}")
    if isinstance(window, bool) or int(window) < 1:
        raise ConfigError(f"vote_filter: window must be ≥ 1, got {window!r}")
    if max_jump is not None and max_jump < 0:
        raise ConfigError(f"vote_filter: max_jump must be ≥ 0 or None, got {max_jump!r}")
    filt = OnlineVoteFilter(window=int(window), max_jump=max_jump)
    out = np.empty_like(r)
    for t in range(r.size):
        out[t] = filt.step(int(r[t]))
    return out


class OnlineVoteFilter:
    """The voting filter of :func:`vote_filter`, one recognition at a time (causal).

    ``OnlineVoteFilter().step(r)`` returns the filtered recognition of the latest raw
    recognition ``r``; fed a whole sequence it gives exactly :func:`vote_filter`'s output
    (the same rules, module docstring). What the live localiser runs.

    Examples
    --------
    >>> f = OnlineVoteFilter()
    >>> [f.step(r) for r in [0, 0, 1, 0, 7, 1, 2]]
    [0, 0, 0, 0, 0, 1, 2]
    """

    def __init__(self, *, window: int = 3, max_jump: int | None = 2) -> None:
        if isinstance(window, bool) or int(window) < 1:
            raise ConfigError(f"vote_filter: window must be ≥ 1, got {window!r}")
        if max_jump is not None and max_jump < 0:
            raise ConfigError(f"vote_filter: max_jump must be ≥ 0 or None, got {max_jump!r}")
        self.window, self.max_jump = int(window), max_jump
        self.reset()

    def reset(self) -> None:
        self._voters: list[int] = []
        self._prev: int | None = None

    def step(self, recognition: int) -> int:
        window, max_jump, prev = self.window, self.max_jump, self._prev
        self._voters = [*self._voters, int(recognition)][-window:]
        voters = self._voters
        if len(voters) == window and len(set(voters)) == 1:
            self._prev = voters[0]  # rule 1: unanimity relocalises
            return voters[0]
        best, best_key = None, None
        for age, v in enumerate(reversed(voters)):  # age 0 = the current recognition
            if prev is not None and max_jump is not None and abs(v - prev) > max_jump:
                continue
            key = (voters.count(v), -age)  # rule 2 votes, rule 3 recency
            if best_key is None or key > best_key:
                best, best_key = v, key
        if best is not None:
            self._prev = best
        assert self._prev is not None  # the first step always has an allowed voter
        return self._prev  # rule 4 keeps the previous output


def enhance_contrast(D: object, window: int = 10, eps: float = 1e-12) -> np.ndarray:
    """SeqSLAM local contrast enhancement of each row of a difference matrix.

    Each entry becomes ``(D[i, j] − μ) / σ`` with μ, σ the mean and standard deviation of
    ``D[i, j − window/2 … j + window/2]`` (edges reflected).
    """
    A = np.asarray(D, dtype=np.float64)
    if A.ndim != 2:
        raise InputError(f"enhance_contrast: expected a 2-D matrix, got shape {A.shape}")
    w = max(1, int(window))
    mu = uniform_filter1d(A, w, axis=1, mode="reflect")
    var = uniform_filter1d(A * A, w, axis=1, mode="reflect") - mu * mu
    return (A - mu) / np.sqrt(np.maximum(var, 0.0) + eps)


def sequence_scores(
    D: object,
    *,
    ds: int = 20,
    velocities: object = (0.8, 0.9, 1.0, 1.1, 1.25),
    causal: bool = False,
) -> np.ndarray:
    """Best straight-line sequence score of every (query, reference) pair (lower is better).

    Parameters
    ----------
    D : array_like, shape (n_query, n_reference)
        (Enhanced) differences, lower = more alike.
    ds : int, default 10
        Queries in the sequence window.
    velocities : sequence of float
        Slopes tried, references per query (negative slopes: reversed traversal).
    causal : bool, default False
        Window ``i − ds + 1 … i`` instead of centred on i.

    Returns
    -------
    ndarray, shape (n_query, n_reference)
        The smallest over velocities of the mean of ``D`` along the line through (i, j);
        samples falling outside the matrix are left out of the mean.
    """
    A = np.asarray(D, dtype=np.float64)
    if A.ndim != 2 or A.size == 0:
        raise InputError(f"sequence_scores: expected a non-empty 2-D matrix, got {A.shape}")
    if isinstance(ds, bool) or int(ds) < 1:
        raise ConfigError(f"sequence_scores: ds must be ≥ 1, got {ds!r}")
    V = np.atleast_1d(np.asarray(velocities, dtype=np.float64))
    nq, nr = A.shape
    offsets = np.arange(-(ds - 1), 1) if causal else np.arange(ds) - (ds - 1) // 2
    best = np.full((nq, nr), np.inf)
    qi = np.arange(nq)[:, None]
    rj = np.arange(nr)[None, :]
    for v in V:
        total = np.zeros((nq, nr))
        count = np.zeros((nq, nr))
        for k in offsets:
            q = qi + k
            r = np.rint(rj + v * k).astype(np.intp)
            ok = (q >= 0) & (q < nq) & (r >= 0) & (r < nr)
            qq = np.broadcast_to(np.clip(q, 0, nq - 1), ok.shape)
            rr = np.clip(r, 0, nr - 1)
            total += np.where(ok, A[qq, rr], 0.0)
            count += ok
        best = np.minimum(best, total / np.maximum(count, 1))
    return best


def sequence_filter(
    D: object,
    *,
    ds: int = 20,
    velocities: object = (0.8, 0.9, 1.0, 1.1, 1.25),
    enhance: int | None = 30,
    causal: bool = False,
) -> np.ndarray:
    """SeqSLAM-style sequence matching: the best reference for every query.

    Parameters
    ----------
    D : array_like, shape (n_query, n_reference)
        Feature-space differences between query and reference frames.
    ds, velocities, causal
        As in :func:`sequence_scores`.
    enhance : int or None, default 10
        Window of :func:`enhance_contrast` (None: no enhancement).

    Returns
    -------
    ndarray of int, shape (n_query,)

    Examples
    --------
    >>> import numpy as np
    >>> D = 1.0 - np.eye(30)
    >>> D[5, 20] = -5.0  # one strong false match
    >>> int(sequence_filter(D)[5])
    5
    """
    A = np.asarray(D, dtype=np.float64)
    if enhance is not None:
        A = enhance_contrast(A, enhance)
    return np.argmin(sequence_scores(A, ds=ds, velocities=velocities, causal=causal), axis=1)
