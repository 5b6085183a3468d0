"""One entry point for every place-recognition method on frame-aligned traversals.

``evaluate_traversals(reference, query, method=...)`` runs a method of chapter 2 (or one of
the illumination-robust additions) with the reference traversal as the map and scores it
by recall@1: a query frame i is correct when the recognised reference frame is within
``tolerance`` frames of i. This is what ``cinav places evaluate --reference --query`` calls.

Methods
-------
``lham``        dual-LHAM view memory, the thesis's XOR rule, strict recall (2.3)
``lham-rank``   the same memories, the reference of least violation (a ranking)
``convex``      convex coordinates: PCA → EIHA → unmixing → k-NN over landmarks (2.4)
``pca``         PCA coefficients → k-NN over landmarks (2.4's baseline)
``dct-online``  10×10 DCT, on-line EIHA landmarks, nearest landmark (2.5)
``dct``, ``pixels``, ``patchnorm``, ``hog``
                nearest reference frame in that feature space (``hog`` and ``patchnorm``
                are the illumination-robust features the thesis's conclusion asks for)

Filters: ``vote`` (the thesis's voting filter over the recognised indices, section 2.5)
for every method; ``sequence`` (SeqSLAM-style sequence matching on the feature distance
matrix) for the feature methods.

:class:`EvaluationConfig` is everything ``cinav places evaluate`` runs besides its data:
the method, filter, tolerance and matcher options of a traversal pair, or the protocol
(:data:`PROTOCOLS`) and its config for a walk. :func:`run_evaluation` and
:func:`run_protocol` run it; ``--config FILE`` reads it and the command writes the resolved
one beside its result, so that the written file repeats the run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav._checks import check_int
from cinav.config import Config
from cinav.errors import ConfigError, DatasetError, InputError
from cinav.places._common import check_choice
from cinav.places.protocol_convex import ConvexProtocolConfig
from cinav.places.protocol_lham import LHAMProtocolConfig
from cinav.places.protocol_online import OnlineProtocolConfig

__all__ = [
    "FEATURE_METHODS",
    "FILTERS",
    "METHODS",
    "PROTOCOLS",
    "EvaluationConfig",
    "EvaluationResult",
    "evaluate_traversals",
    "run_evaluation",
    "run_protocol",
]

FEATURE_METHODS = ("dct", "pixels", "patchnorm", "hog")

#: the filters of :func:`evaluate_traversals` (None: no filter)
FILTERS = (None, "vote", "sequence")

#: the thesis protocols on a walk: 2.3 (dual LHAM), 2.4 (tables 2.1–2.6), 2.5 (2.7–2.8)
PROTOCOLS = ("lham", "convex", "online")


def _lham(ref, query, **kw):
    from cinav.places.protocol_lham import match_traversals

    return match_traversals(ref, query, method="xor", **kw)


def _lham_rank(ref, query, **kw):
    from cinav.places.protocol_lham import match_traversals

    return match_traversals(ref, query, method="rank", **kw)


def _convex(ref, query, **kw):
    from cinav.places.protocol_convex import match_traversals

    return match_traversals(ref, query, method="convex", **kw)


def _pca(ref, query, **kw):
    from cinav.places.protocol_convex import match_traversals

    return match_traversals(ref, query, method="pca", **kw)


def _dct_online(ref, query, *, alpha: float = 0.5, size=(157, 61), **kw):
    # the recognised landmark stands for its own view: its frame index in the reference
    from cinav.places.baselines import prepare_frames
    from cinav.places.online import OnlineLandmarks

    if kw:
        raise ConfigError(f"dct-online: unknown options {sorted(kw)}")
    R, Q = prepare_frames(ref, size=size), prepare_frames(query, size=size)
    model = OnlineLandmarks(alpha=alpha, feature="dct").fit(R)
    return model.landmark_indices_[model.predict(Q)]


def _feature(name: str) -> Callable[..., np.ndarray]:
    def run(ref, query, *, filter: str | None = None, **kw):
        from cinav.places.protocol_online import match_traversals

        return match_traversals(ref, query, method=name, filter=filter, **kw)

    run.__name__ = f"_{name}"
    return run


#: method name → matcher(reference_frames, query_frames, **options) → recognised indices
METHODS: dict[str, Callable[..., np.ndarray]] = {
    "lham": _lham,
    "lham-rank": _lham_rank,
    "convex": _convex,
    "pca": _pca,
    "dct-online": _dct_online,
    **{name: _feature(name) for name in FEATURE_METHODS},
}


@dataclass(frozen=True)
class EvaluationConfig(Config):
    """What ``cinav places evaluate`` runs, besides its data (frozen, checked, round-trips).

    Attributes
    ----------
    method : str
        A key of :data:`METHODS` (the module docstring), for a traversal pair.
    filter : {None, "vote", "sequence"}
        Filter of the recognised indices (``sequence``: feature methods only).
    tolerance : int
        A query i is correct when its recognised reference j has ``|i − j| ≤ tolerance``.
    options : dict
        Keyword options of the method's matcher (e.g. ``n_components``, ``alpha`` for
        ``convex``); lists are kept as tuples.
    protocol : {None, "lham", "convex", "online"}
        A thesis protocol on a walk instead of a traversal pair (:data:`PROTOCOLS`).
    lham : LHAMProtocolConfig
        The 2.3 protocol's parameters (``protocol="lham"``).
    convex : ConvexProtocolConfig
        The 2.4 protocol's parameters (``protocol="convex"``).
    online : OnlineProtocolConfig
        The 2.5 protocol's parameters (``protocol="online"``).
    """

    method: str = "hog"
    filter: str | None = None
    tolerance: int = 2
    options: dict[str, Any] = field(default_factory=dict)
    protocol: str | None = None
    lham: LHAMProtocolConfig = field(default_factory=LHAMProtocolConfig)
    convex: ConvexProtocolConfig = field(default_factory=ConvexProtocolConfig)
    online: OnlineProtocolConfig = field(default_factory=OnlineProtocolConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"method must be one of {sorted(METHODS)}, got {self.method!r}")
        if self.filter not in FILTERS:
            raise ConfigError(f"filter must be vote, sequence or none, got {self.filter!r}")
        if self.filter == "sequence" and self.method not in FEATURE_METHODS:
            raise ConfigError(
                f"the sequence filter needs a feature distance matrix; it works with "
                f"{', '.join(FEATURE_METHODS)}, not {self.method!r}"
            )
        try:
            check_int("tolerance", self.tolerance)
        except ConfigError:
            raise ConfigError(f"tolerance must be an integer ≥ 0, got {self.tolerance!r}") from None
        if not isinstance(self.options, dict) or not all(isinstance(k, str) for k in self.options):
            raise ConfigError(f"options: expected a mapping name → value, got {self.options!r}")
        options = {k: tuple(v) if isinstance(v, list) else v for k, v in self.options.items()}
        object.__setattr__(self, "options", options)
        if self.protocol is not None:
            check_choice("protocol", self.protocol, PROTOCOLS)

    def as_dict(self) -> dict[str, Any]:
        """Same as :meth:`to_dict`."""
        return self.to_dict()


@dataclass
class EvaluationResult:
    """Outcome of :func:`evaluate_traversals` (JSON-ready via :meth:`as_dict`)."""

    method: str
    filter: str | None
    tolerance: int
    recall_at_1: float
    n_queries: int
    n_reference: int
    ms_per_query: float
    answered: float  # fraction of queries with a recognition (≥ 0)
    predictions: list[int] = field(repr=False, default_factory=list)
    options: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "filter": self.filter,
            "tolerance": self.tolerance,
            "recall_at_1": self.recall_at_1,
            "n_queries": self.n_queries,
            "n_reference": self.n_reference,
            "ms_per_query": self.ms_per_query,
            "answered": self.answered,
            "options": self.options,
            "predictions": self.predictions,
        }


def evaluate_traversals(
    reference: Sequence[np.ndarray] | np.ndarray,
    query: Sequence[np.ndarray] | np.ndarray,
    *,
    method: str = "hog",
    filter: str | None = None,
    tolerance: int = 2,
    **options: Any,
) -> EvaluationResult:
    """Recognise every query frame among the reference frames and score recall@1.

    Parameters
    ----------
    reference, query : sequences of 2-D (or RGB) frames, frame-aligned
        Query frame i shows the place of reference frame i.
    method : str
        A key of :data:`METHODS` (module docstring).
    filter : {None, "vote", "sequence"}
    tolerance : int
        A query i is correct when its recognised reference index j has ``|i − j| ≤
        tolerance``; "none" (−1) and "multiple" (−2) answers are wrong.
    **options
        Passed to the method's matcher.

    Returns
    -------
    EvaluationResult
    """
    cfg = EvaluationConfig(method=method, filter=filter, tolerance=tolerance)
    if len(query) == 0 or len(reference) == 0:
        raise InputError(
            f"nothing to evaluate: reference {len(reference)}, query {len(query)} frames; "
            "expected at least one frame in each"
        )
    if len(reference) != len(query):
        raise InputError(
            f"frame-aligned traversals must have equal lengths: reference {len(reference)}, "
            f"query {len(query)} frames"
        )
    t0 = time.perf_counter()
    if method in FEATURE_METHODS:
        pred = METHODS[method](reference, query, filter=filter, **options)
    else:
        pred = np.asarray(METHODS[method](reference, query, **options))
        if filter == "vote":
            from cinav.places.filters import vote_filter

            answered = pred >= 0
            pred = pred.copy()
            if answered.any():
                pred[answered] = vote_filter(pred[answered].astype(np.intp))
    seconds = time.perf_counter() - t0
    pred = np.asarray(pred, dtype=np.intp)
    ok = (pred >= 0) & (np.abs(pred - np.arange(pred.size)) <= int(tolerance))
    return EvaluationResult(
        method=method,
        filter=filter,
        tolerance=int(cfg.tolerance),
        recall_at_1=float(ok.mean()),
        n_queries=int(pred.size),
        n_reference=len(reference),
        ms_per_query=1000.0 * seconds / max(1, pred.size),
        answered=float((pred >= 0).mean()),
        predictions=pred.tolist(),
        options={k: v for k, v in options.items() if isinstance(v, (int, float, str, bool))},
    )


def run_evaluation(
    reference: Sequence[np.ndarray], query: Sequence[np.ndarray], config: EvaluationConfig
) -> EvaluationResult:
    """:func:`evaluate_traversals` with the method, filter, tolerance and options of ``config``.

    What ``cinav places evaluate --reference --query`` calls.
    """
    return evaluate_traversals(
        reference,
        query,
        method=config.method,
        filter=config.filter,
        tolerance=config.tolerance,
        **config.options,
    )


def run_protocol(walk: Any, config: EvaluationConfig) -> Any:
    """Run ``config.protocol`` on an opened walk with that protocol's config.

    Parameters
    ----------
    walk : cinav.datasets.optical_walk.OpticalWalk
        Travel 1 is the map (training) travel.
    config : EvaluationConfig
        ``protocol`` is ``"lham"`` (section 2.3), ``"convex"`` (2.4) or ``"online"`` (2.5).

    Returns
    -------
    LHAMProtocolResult, ConvexProtocolResult or OnlineProtocolResult

    Raises
    ------
    DatasetError
        If the walk has fewer than two travels (one to train on, one to test), or the
        protocol's config leaves no travel to test on: a run that evaluated nothing is an
        error, not an empty result.
    """
    if config.protocol in PROTOCOLS and len(walk) < 2:
        where = getattr(walk, "folder", "the walk")
        raise DatasetError(
            f"{where}: {len(walk)} travel(s); the {config.protocol} protocol needs at least "
            "two (travel 1 to train on, the others to test)"
        )
    if config.protocol == "lham":
        from cinav.places.protocol_lham import run_lham_protocol

        res = run_lham_protocol(walk, config.lham)
        if not res.travels:
            raise DatasetError(
                f"{getattr(walk, 'folder', 'the walk')}: the lham protocol tested no travel "
                f"(query_travels {config.lham.query_travels!r}); expected at least one "
                "travel besides the map travel"
            )
        return res
    if config.protocol == "convex":
        from cinav.places.protocol_convex import run_convex_protocol

        return run_convex_protocol(walk, config.convex)
    if config.protocol == "online":
        from cinav.places.protocol_online import run_online_protocol

        return run_online_protocol(walk, config.online)
    raise ConfigError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {config.protocol!r}")
